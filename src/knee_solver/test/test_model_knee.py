"""A synthetic right knee of analytic shapes for the model tests and the benchmark fallback.

Two spherical femoral condyles on a flat insert, a spherical trochlea against a
domed patellar button, straight collateral, cruciate and extensor springs.
Landmarks and masses as in ``test_rig.synthetic_rig_data``.
"""

import numpy as np
import trimesh

from knee_solver.core import contact as ct
from knee_solver.core import kinematics as kin
from knee_solver.core import model as km
from knee_solver.core.bodies import BODY_INDEX as BI


def _sphere(centre, radius, subdivisions=4):
    m = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)
    m.apply_translation(centre)
    return m


def _box(extents, centre):
    m = trimesh.creation.box(extents=extents)
    m.apply_translation(centre)
    return m


def synthetic_contact_model(cache_dir=None):
    insert = _box((0.06, 0.09, 0.01), (0.0, 0.0, -0.005))
    button = _sphere((0.042, 0.0, 0.03), 0.012, 3)
    law = dict(law="linear", elastic_modulus_pa=6e6, poissons_ratio=0.45, thickness_m=0.004)
    pairs = [
        ct.ContactPairGeometry(name="tf_medial", compartment="medial", master_body="femur",
                               master_mesh=_sphere((0.0, 0.022, 0.02), 0.02), slave_body="tibia", slave_mesh=insert,
                               slave_region={"y_min_m": 0.0, "z_min_m": -0.001}, **law),
        ct.ContactPairGeometry(name="tf_lateral", compartment="lateral", master_body="femur",
                               master_mesh=_sphere((0.0, -0.022, 0.02), 0.02), slave_body="tibia", slave_mesh=insert,
                               slave_region={"y_max_m": 0.0, "z_min_m": -0.001}, **law),
        ct.ContactPairGeometry(name="pf", compartment="patellofemoral", master_body="femur",
                               master_mesh=_sphere((0.0, 0.0, 0.03), 0.03), slave_body="patella", slave_mesh=button,
                               slave_region={"x_max_m": 0.038}, **law),
    ]
    return ct.build_contact_model_from_meshes(pairs, grid_spacing_m=1e-3, band_m=4e-3, cache_dir=cache_dir)


def _fibre(a, b, pa, pb, k, ref_strain, bundle, el=0.03, c=0.003):
    pa, pb = np.asarray(pa, float), np.asarray(pb, float)
    l0 = np.linalg.norm(pb - pa) / (1.0 + ref_strain)
    return (BI[a], BI[b], pa, pb, k, l0, el, c, bundle)


def synthetic_ligaments():
    rows = [
        _fibre("femur", "tibia", (0.0, 0.045, 0.02), (0.0, 0.040, -0.06), 2750.0, 0.04, 0),     # MCL
        _fibre("femur", "tibia", (0.0, -0.045, 0.02), (-0.01, -0.045, -0.05), 2000.0, 0.04, 1),  # LCL
        _fibre("femur", "tibia", (-0.01, -0.008, 0.015), (0.015, 0.0, -0.002), 5000.0, 0.02, 2),  # ACL
        _fibre("femur", "tibia", (0.005, 0.008, 0.015), (-0.02, 0.0, -0.005), 9000.0, 0.0, 3),   # PCL
        _fibre("patella", "tibia", (0.045, 0.0, 0.012), (0.035, 0.0, -0.04), 18000.0, 0.02, 4),  # PT
        _fibre("quadriceps", "patella", (0.03, 0.0, 0.12), (0.045, 0.0, 0.048), 20000.0, 0.01, 5),  # QT
    ]
    return km.pack_ligaments(rows), tuple(f"f{i}" for i in range(len(rows))), ("MCL", "LCL", "ACL", "PCL", "PT", "QT")


def synthetic_landmarks():
    return {
        "femur": {"hip_centre": np.array([0.01, 0.0, 0.42]), "medial_epicondyle": np.array([0.0, 0.04, 0.0]),
                  "lateral_epicondyle": np.array([0.0, -0.04, 0.0])},
        "tibia": {"ankle_centre": np.array([-0.01, 0.0, -0.38]), "medial_plateau": np.array([0.0, 0.022, -0.01]),
                  "lateral_plateau": np.array([0.0, -0.022, -0.01])},
        "patella": {"superior_pole": np.array([0.045, 0.0, 0.05]), "inferior_pole": np.array([0.045, 0.0, 0.01]),
                    "medial_border": np.array([0.045, 0.02, 0.03]), "lateral_border": np.array([0.045, -0.02, 0.03])},
    }


def synthetic_knee(rig_config, options=None, cache_dir=None, flexion_rad=0.26):
    import os
    import sys
    sys.path.insert(0, os.path.dirname(__file__))
    from test_rig import synthetic_rig_data
    import dataclasses
    data = synthetic_rig_data("right", flexion_rad)
    data = dataclasses.replace(data, patella=dataclasses.replace(data.patella, com_m=np.array([0.045, 0.0, 0.03])))
    frames = kin.anatomical_frames(synthetic_landmarks(), "right")
    return km.KneeModel(None, rig_config, options, contact_model=synthetic_contact_model(cache_dir),
                        ligaments=synthetic_ligaments(), rig_data=data, frames=frames)
