"""Generate the bundled specimens reproducibly.

Usage::

    python -m knee_solver.core.generate_specimens --out <dir> [--side left] [names...]

writes ``<dir>/<name>/specimen.yaml`` and ``<dir>/<name>/meshes/*.stl`` for
``ps_tka``, ``cr_tka``, ``natural`` and ``ps_tka_anatomic`` (left knees get
a ``_left`` suffix). Output bytes are a function of :class:`KneeDimensions`
only: binary STL with a fixed header, YAML with fixed key order and rounded
numbers.

Ligament parameters (k: whole-bundle linear stiffness, N per unit strain;
eps_r: reference strain at full extension) follow METHODS Appendix A:
implanted knees the A3 TKA set, natural knee the A1 healthy set, A2 where
those are silent. Attachment points start from the A1 mean attachments
(converted from OpenSim right-leg axes (x, y_sup, z_lat) to REP 103 as
(x, -z_lat, y_sup)), are moved where this geometry needs it (noted per
ligament) and are then projected onto the bone surface, 0.3 mm outside it
(points on the ``quadriceps`` clamp are not projected).
"""

from __future__ import annotations

import argparse
import dataclasses
import pathlib
import sys
from typing import Any

import numpy as np
import trimesh
import yaml

from .geometry import knee
from .geometry.dimensions import KneeDimensions
from .geometry.mesh_queries import closest_points, winding_number
from .geometry.primitives import merge, mirror_y, signed_volume
from .geometry.stl import stl_bytes
from .specimen import FORMAT, SI_UNITS, fibre_offsets

SPECIMEN_NAMES = ("ps_tka", "cr_tka", "natural", "ps_tka_anatomic")

#: Natural cruciate fibres: the longest length of each along the unloaded passive path 0-90 deg
#: (50 N compression, the other five degrees of freedom free), mm, in the fibre order of the
#: specimen file; the fixed point of ``python -m knee_solver.core.recruitment natural amACL
#: plACL alPCL pmPCL`` for the bundled file (a test re-derives it).
NATURAL_CRUCIATE_RECRUITMENT_MM: dict[str, tuple[float, ...]] = {
    "amACL": (38.947, 31.126, 31.150, 25.849),
    "plACL": (28.375, 30.918, 27.999, 22.139),
    "alPCL": (39.851, 46.982, 50.404, 56.476),
    "pmPCL": (43.249, 47.755, 55.163, 59.874),
}
SNAP_OFFSET_M = 0.0003
_DECIMALS = 7           # 0.1 um, 1e-7 of SI units: YAML numbers are rounded to this


def _r(value: float) -> float:
    return float(round(float(value), _DECIMALS)) + 0.0


def _vec(values) -> list[float]:
    return [_r(v) for v in np.asarray(values, dtype=np.float64).ravel()]


def _inertia(inertia) -> list[list[float]]:
    """Inertia rounded to 6 significant digits, entries below 1e-9 of the largest zeroed."""
    inertia = np.asarray(inertia, dtype=np.float64)
    floor = 1e-9 * np.abs(inertia).max()
    return [[float(f"{v:.6e}") + 0.0 if abs(v) > floor else 0.0 for v in row]
            for row in inertia]


class _Dumper(yaml.SafeDumper):
    """Plain YAML: no anchors or aliases for repeated dictionaries."""

    def ignore_aliases(self, data):
        return True


def _opensim(x: float, y_sup: float, z_lat: float) -> np.ndarray:
    """OpenSim right-leg point (x anterior, y superior, z lateral) in REP 103 (right knee)."""
    return np.array([x, -z_lat, y_sup])


@dataclasses.dataclass
class _Build:
    """Mutable scratch state while one specimen is assembled."""

    dims: KneeDimensions
    meshes: dict[str, tuple[np.ndarray, np.ndarray]] = dataclasses.field(default_factory=dict)
    bone: dict[str, tuple[np.ndarray, np.ndarray]] = dataclasses.field(default_factory=dict)
    snaps_m: dict[str, float] = dataclasses.field(default_factory=dict)

    def snap(self, body: str, points: np.ndarray) -> np.ndarray:
        """Project points onto the bone surface, SNAP_OFFSET_M outside it."""
        if body not in self.bone:
            return np.asarray(points, dtype=np.float64)
        vertices, faces = self.bone[body]
        pts = np.atleast_2d(np.asarray(points, dtype=np.float64))
        closest, _, face = closest_points(vertices, faces, pts)
        tri = vertices[faces[face]]
        normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        normal /= np.linalg.norm(normal, axis=1, keepdims=True)
        out = closest + SNAP_OFFSET_M * normal
        # A face inside another overlapping shell: march outwards until outside.
        for _ in range(60):
            inside = winding_number(vertices, faces, out) > 0.5
            if not inside.any():
                break
            out[inside] += 0.0005 * normal[inside]
        return out


def _body_entry(build: _Build, name: str, mesh_file: str, landmarks: dict[str, Any],
                shells: list[tuple[np.ndarray, np.ndarray]]) -> dict[str, Any]:
    """Mass properties from the closed shells at the stated bone density."""
    density = build.dims.bone_density_kg_per_m3
    mass = 0.0
    first = np.zeros(3)
    second = np.zeros((3, 3))
    for vertices, faces in shells:
        mesh = trimesh.Trimesh(vertices, faces, process=False)
        m = mesh.volume * density
        mass += m
        first += m * mesh.center_mass
        # Inertia about the origin from the shell's own COM inertia.
        c = mesh.center_mass
        second += mesh.moment_inertia * density + m * (np.dot(c, c) * np.eye(3)
                                                         - np.outer(c, c))
    com = first / mass
    inertia = second - mass * (np.dot(com, com) * np.eye(3) - np.outer(com, com))
    inertia = 0.5 * (inertia + inertia.T)
    return {
        "mesh": mesh_file,
        "mass_kg": _r(mass),
        "com_m": _vec(com),
        "inertia_kg_m2": _inertia(inertia),
        "landmarks_m": {k: _vec(v) for k, v in landmarks.items()},
    }


def _ligament(build: _Build, name: str, bundle: str, origin_body: str, origin,
              insertion_body: str, insertion, *, k: float, eps_r: float | None = None,
              slack: float | None = None, fibres: int = 1, spread_m: float = 0.002,
              origin_points=None, insertion_points=None, wrap=(), via_nodes: int = 0,
              representation: str = "spring") -> dict[str, Any]:
    origin = np.asarray(origin, dtype=np.float64)
    insertion = np.asarray(insertion, dtype=np.float64)
    entry: dict[str, Any] = {"name": name, "bundle": bundle, "representation": representation,
                             "fibres": fibres}
    for key, body, point, explicit in (("origin", origin_body, origin, origin_points),
                                       ("insertion", insertion_body, insertion,
                                        insertion_points)):
        if fibres == 1:
            snapped = build.snap(body, point[None, :])
            build.snaps_m[f"{name}.{key}"] = float(np.linalg.norm(snapped[0] - point))
            entry[key] = {"body": body, "point_m": _vec(snapped[0])}
        else:
            if explicit is None:
                offsets = fibre_offsets(insertion - origin, fibres, spread_m)
                explicit = point[None, :] + offsets
            explicit = np.asarray(explicit, dtype=np.float64)
            snapped = build.snap(body, explicit)
            build.snaps_m[f"{name}.{key}"] = float(np.linalg.norm(snapped - explicit, axis=1).max())
            entry[key] = {"body": body, "points_m": [_vec(p) for p in snapped]}
    entry["linear_stiffness"] = _r(k)
    if eps_r is not None:
        entry["reference_strain"] = _r(eps_r)
    else:
        entry["slack_length"] = _r(slack)
    entry["transition_strain"] = 0.06
    entry["damping_coefficient"] = 0.003
    if wrap:
        entry["wrap"] = list(wrap)
        entry["via_nodes"] = via_nodes
    return entry


def _quadrants(centre, axis_a, axis_b, half_a: float, half_b: float) -> np.ndarray:
    """Centroids of the four quadrants of a rectangular attachment area."""
    a = np.asarray(axis_a, dtype=np.float64)
    b = np.asarray(axis_b, dtype=np.float64)
    signs = ((1, 1), (1, -1), (-1, 1), (-1, -1))
    return np.array([np.asarray(centre) + sa * 0.5 * half_a * a + sb * 0.5 * half_b * b
                     for sa, sb in signs])


def _wraps(dims: KneeDimensions) -> list[dict[str, Any]]:
    cp = dims.posterior_centre_xz_m
    cd = dims.distal_centre_xz_m
    j = dims.joint_line_z_m
    return [
        {"name": "femur_medial_condyle", "body": "femur", "type": "ellipsoid",
         "centre_m": _vec([cp[0] + 0.001, dims.condyle_y_m, j + 0.016]),
         "radii_m": _vec([0.024, 0.016, 0.016])},
        {"name": "femur_lateral_condyle", "body": "femur", "type": "ellipsoid",
         "centre_m": _vec([cp[0] + 0.001, -dims.condyle_y_m, j + 0.016]),
         "radii_m": _vec([0.024, 0.016, 0.016])},
        {"name": "femur_posterior_condyles", "body": "femur", "type": "cylinder",
         "centre_m": _vec([cp[0], 0.0, cp[1]]), "axis": [0.0, 1.0, 0.0],
         "radius_m": _r(dims.posterior_radius_m + 0.0005)},
        {"name": "femur_trochlea", "body": "femur", "type": "cylinder",
         "centre_m": _vec([cd[0], 0.0, cd[1]]), "axis": [0.0, 1.0, 0.0],
         "radius_m": _r(dims.distal_radius_m - dims.trochlear_groove_depth_m - 0.0005)},
    ]


def _uhmwpe_law(dims: KneeDimensions) -> dict[str, Any]:
    # METHODS sec. 4 / A4: UHMWPE E = 572 MPa, nu = 0.45; layer 5 mm (A4: 3-5 mm).
    return {"type": "linear", "elastic_modulus": 5.72e8, "poissons_ratio": 0.45,
            "thickness": 0.005}


def _cartilage_law() -> dict[str, Any]:
    # METHODS A4 (lenhart2015): E = 5 MPa, nu = 0.45, 3 mm, nonlinear law.
    return {"type": "nonlinear", "elastic_modulus": 5.0e6, "poissons_ratio": 0.45,
            "thickness": 0.003}


def _patella_landmarks(centre, dims: KneeDimensions) -> dict[str, np.ndarray]:
    c = np.asarray(centre)
    return {"superior_pole": c + [0, 0, 0.5 * dims.patella_is_m],
            "inferior_pole": c - [0, 0, 0.5 * dims.patella_is_m],
            "medial_border": c + [0, 0.5 * dims.patella_ml_m, 0],
            "lateral_border": c - [0, 0.5 * dims.patella_ml_m, 0]}


def _tibiofemoral_landmarks(dims: KneeDimensions):
    e = dims.epicondylar_half_width_m
    xd = dims.distal_centre_xz_m[0]
    femur = {"hip_centre": np.array(dims.hip_centre_m),
             "medial_epicondyle": np.array([0.0, e, 0.0]),
             "lateral_epicondyle": np.array([0.0, -e, 0.0])}
    tibia = {"ankle_centre": np.array(dims.ankle_centre_m),
             "medial_plateau": np.array([xd, dims.condyle_y_m, dims.joint_line_z_m]),
             "lateral_plateau": np.array([xd, -dims.condyle_y_m, dims.joint_line_z_m])}
    return femur, tibia


def _extensor_ligaments(build: _Build, patella_centre: np.ndarray, *, pt_k: float,
                        pt_eps: float, mpfl: tuple[float, float],
                        lpfl: tuple[float, float]) -> list[dict[str, Any]]:
    dims = build.dims
    c = patella_centre
    inferior = c + [0.004, 0.0, -0.5 * dims.patella_is_m + 0.002]
    superior_z = c[2] + 0.5 * dims.patella_is_m
    clamp_z = superior_z + 0.050           # quadriceps tendon ~50 mm (METHODS sec. 3)
    # Quadriceps tendon split by the ch. 5 cross-section shares RF 15 : VI 20,
    # stiffness taken equal to the patellar tendon (no value in Appendix A).
    k_rf = pt_k * 15.0 / 35.0
    k_vi = pt_k * 20.0 / 35.0
    return [
        _ligament(build, "PT", "PT", "patella", inferior,
                  "tibia", _opensim(0.0349, -0.0482, 0.0134), k=pt_k, eps_r=pt_eps,
                  fibres=3, spread_m=0.006, wrap=["femur_trochlea"], via_nodes=2),
        _ligament(build, "RF", "quadriceps_tendon", "quadriceps",
                  [c[0] - 0.002, c[1] + 0.004, clamp_z],
                  "patella", [c[0] + 0.006, c[1], superior_z - 0.002],
                  k=k_rf, eps_r=0.0, wrap=["femur_trochlea"], via_nodes=2),
        _ligament(build, "VI", "quadriceps_tendon", "quadriceps",
                  [c[0] - 0.010, c[1] + 0.002, clamp_z],
                  "patella", [c[0] - 0.002, c[1], superior_z - 0.002],
                  k=k_vi, eps_r=0.0, wrap=["femur_trochlea"], via_nodes=2),
        _ligament(build, "MPFL", "MPFL", "femur", _opensim(0.0149, 0.0104, -0.0387),
                  "patella", c + [0.0012, 0.0196, -0.0008], k=mpfl[0], eps_r=mpfl[1],
                  fibres=3, spread_m=0.004),
        _ligament(build, "LPFL", "LPFL", "femur", _opensim(0.0213, 0.0060, 0.0350),
                  "patella", c + [-0.0012, -0.0203, 0.0021], k=lpfl[0], eps_r=lpfl[1],
                  fibres=3, spread_m=0.004),
    ]


def _implant_specimen(dims: KneeDimensions, name: str) -> tuple[dict, _Build]:
    design = "cr" if name == "cr_tka" else "ps"
    anatomic = name == "ps_tka_anatomic"
    build = _Build(dims)
    j = dims.joint_line_z_m

    femoral = knee.femoral_sheet(dims, design)
    build.meshes["femoral_component"] = femoral.mesh()
    insert = knee.tibial_insert(dims, design)
    # Seat the insert so it just touches the femoral component at the reference pose.
    top = insert[0][insert[0][:, 2] > j - 0.5 * dims.insert_thickness_m]
    dz = knee.seat_offset(femoral.contains, top, np.array([0.0, 0.0, -1.0]), search_m=0.004)
    insert = (insert[0] + [0.0, 0.0, -dz], insert[1])
    build.meshes["tibial_insert"] = insert
    insert_bottom_z = float(insert[0][:, 2].min())

    # Patella: button apex in the trochlear groove at patella_centre_z, seated along -x.
    y_c, z_c = dims.trochlear_groove_y_m, dims.patella_centre_z_m
    builder = knee.anatomic_button if anatomic else knee.domed_button
    x0 = femoral.front_x(y_c, z_c) + dims.button_dome_height_m
    button0 = builder(dims, y_c, z_c, x0)
    art = button0[0][button0[0][:, 0] < x0 - 0.0005]
    dx = knee.seat_offset(femoral.contains, art, np.array([1.0, 0.0, 0.0]), search_m=0.006)
    base_x = x0 + dx
    button = (button0[0] + [dx, 0.0, 0.0], button0[1])
    build.meshes["patellar_component"] = button
    patella = knee.patella_bone(dims, y_c, z_c, base_x, natural=False)
    femur = knee.femur_bone(dims, natural=False, condyles=None)
    tibia = knee.tibia_bone(dims, top_z=insert_bottom_z, natural=False)
    build.bone = {"femur": femur, "tibia": tibia, "patella": patella}
    for key, mesh in build.bone.items():
        build.meshes[key] = mesh

    femur_lm, tibia_lm = _tibiofemoral_landmarks(dims)
    patella_mesh = trimesh.Trimesh(*patella, process=False)
    patella_centre = np.array(patella_mesh.center_mass)
    bodies = {
        "femur": _body_entry(build, "femur", "meshes/femur.stl", femur_lm, [femur]),
        "tibia": _body_entry(build, "tibia", "meshes/tibia.stl", tibia_lm,
                             _shells(tibia, 3)),
        "patella": _body_entry(build, "patella", "meshes/patella.stl",
                               _patella_landmarks([base_x + 0.007, y_c, z_c], dims), [patella]),
    }
    cocr = {"name": "CoCr", "elastic_modulus": 2.1e11, "poissons_ratio": 0.3, "density": 8300.0}
    pe = {"name": "UHMWPE", "elastic_modulus": 5.72e8, "poissons_ratio": 0.45, "density": 940.0}
    components = {
        "femoral_component": {"body": "femur", "mesh": "meshes/femoral_component.stl",
                              "material": cocr,
                              "mass_kg": _mass(build.meshes["femoral_component"], 8300.0)},
        "tibial_insert": {"body": "tibia", "mesh": "meshes/tibial_insert.stl", "material": pe,
                          "mass_kg": _mass(insert, 940.0)},
        "patellar_component": {"body": "patella", "mesh": "meshes/patellar_component.stl",
                               "material": pe, "mass_kg": _mass(button, 940.0)},
    }

    ligs = []
    # LCL: A3 1800 / 0.06, three bundles (ch. 7 calibrates per bundle); tibial
    # insertion 5 mm lower than A1 so the length matches 60-70 mm (METHODS sec. 3).
    lcl_f = _opensim(-0.0012, 0.0047, 0.0360)
    lcl_t = _opensim(-0.0129, -0.0507 - 0.005, 0.0451)
    # sMCL: A3 2200 / 0.03; tibial insertion 23 mm lower than A1 for a 100-120 mm
    # tissue length (METHODS sec. 3).
    mcl_f = _opensim(0.0021, 0.0122, -0.0401)
    mcl_t = _opensim(0.0101, -0.0649 - 0.023, -0.0169)
    for part, dx_f in (("anterior", 0.005), ("middle", 0.0), ("posterior", -0.005)):
        ligs.append(_ligament(build, f"LCL_{part}", "LCL", "femur", lcl_f + [dx_f, 0, 0],
                              "tibia", lcl_t + [0.6 * dx_f, 0, 0], k=1800.0 / 3, eps_r=0.06))
    for part, dx_f in (("anterior", 0.005), ("middle", 0.0), ("posterior", -0.005)):
        ligs.append(_ligament(build, f"sMCL_{part}", "sMCL", "femur", mcl_f + [dx_f, 0, 0],
                              "tibia", mcl_t + [1.4 * dx_f, 0, 0], k=2200.0 / 3, eps_r=0.03,
                              wrap=["femur_medial_condyle"], via_nodes=2))
    ligs.append(_ligament(build, "PFL", "PFL", "femur", _opensim(0.0014, -0.0045, 0.0349),
                          "tibia", _opensim(-0.0224, -0.0404, 0.0370), k=3000.0, eps_r=-0.01))
    # ALC: A3 silent; A2 lateral capsule 2500 / 0.064. From the lateral epicondyle on
    # the flexion axis, 1.2 mm anterior and 4.7 mm distal of the LCL origin (the
    # anterolateral ligament's origin "slightly anterior" to the LCL's, Claes et al.
    # 2013), to the anterolateral tibial rim. An origin 12 mm anterior of the axis
    # (before) stretched it to 87 % strain (2.1 kN) by 90 deg of the chapter 5 squat,
    # lifting off the medial condyle from 30 deg of the deep knee bend on. Reference
    # strain 0 (just taut at the reference pose) rather than A2's 0.064, as chosen
    # for that origin, whose pre-strain held the unloaded knee near extension; the
    # stiffness stays A2's.
    ligs.append(_ligament(build, "ALC", "ALC", "femur", [0.0, -0.036, 0.0],
                          "tibia", [0.012, -0.031, j - 0.014], k=2500.0, eps_r=0.0,
                          fibres=3, spread_m=0.004))
    # Posterior capsule: A3 pCAP 4000 / 0.08 split medial/lateral, wrapping the
    # posterior condyles.
    for side, sign in (("medial", 1.0), ("lateral", -1.0)):
        ligs.append(_ligament(build, f"PCAP_{side}", "PCAP", "femur",
                              [-0.015, sign * 0.020, 0.026], "tibia",
                              [-0.026, sign * 0.020, j - 0.014], k=2000.0, eps_r=0.08,
                              fibres=3, spread_m=0.005, wrap=["femur_posterior_condyles"],
                              via_nodes=2))
    if design == "cr":
        # PCL retained: the natural set's PCL (below), tibial attachments 8 mm more
        # posterior than A1, on the posterior facet, stiffness 4500 / 1500 N, reference
        # strain -0.02 / -0.09. A3's PCLal 5700 / 0.01 and PCLpm 2400 / -0.06 at A1's
        # tibial attachments stretched the al bundle by about 45 % in 40 deg of flexion
        # on this component: with the ALC it carried the deep knee bend's hip load
        # (500-900 N at 26-40 deg) while the quadriceps went slack and the knee stalled.
        ligs.append(_ligament(build, "PCL_al", "PCL", "femur", _opensim(0.0045, -0.0032, -0.0076),
                              "tibia", _opensim(-0.0203, -0.0292, 0.0015), k=4500.0,
                              eps_r=-0.02))
        ligs.append(_ligament(build, "PCL_pm", "PCL", "femur", _opensim(0.0040, -0.0071, -0.0096),
                              "tibia", _opensim(-0.0230, -0.0319, -0.0046), k=1500.0,
                              eps_r=-0.09))
    # Extensors: A3 PT 14700 / 0.02, mPFL 1000 / -0.05, lPFL 800 / 0.01.
    ligs += _extensor_ligaments(build, patella_centre, pt_k=14700.0, pt_eps=0.02,
                                mpfl=(1000.0, -0.05), lpfl=(800.0, 0.01))

    law = _uhmwpe_law(dims)
    post_half = 0.5 * dims.post_width_m + 0.001
    pairs = [
        {"name": "tf_medial", "compartment": "medial", "master": "femoral_component",
         "slave": "tibial_insert", "slave_region": {"y_min_m": _r(post_half),
                                                    "normal_z_min": 0.3},
         "law": law, "friction_coefficient": 0.04},
        {"name": "tf_lateral", "compartment": "lateral", "master": "femoral_component",
         "slave": "tibial_insert", "slave_region": {"y_max_m": _r(-post_half),
                                                    "normal_z_min": 0.3},
         "law": law, "friction_coefficient": 0.04},
        {"name": "patellofemoral", "compartment": "patellofemoral",
         "master": "femoral_component", "slave": "patellar_component",
         "slave_region": {"normal_x_max": -0.3}, "law": law, "friction_coefficient": 0.04},
    ]
    if design == "ps":
        pairs.append({"name": "post_cam", "compartment": "post_cam",
                      "master": "femoral_component", "slave": "tibial_insert",
                      "slave_region": {"y_min_m": _r(-post_half), "y_max_m": _r(post_half),
                                       "z_min_m": _r(j + 0.004), "normal_x_max": -0.2},
                      "law": law, "friction_coefficient": 0.04})
    label = {"ps_tka": "posterior-stabilized TKA, domed patellar button",
             "cr_tka": "cruciate-retaining TKA (PCL retained), domed patellar button",
             "ps_tka_anatomic": "posterior-stabilized TKA, anatomic patellar component"}[name]
    data = _top(name, f"Generated {label}; dimensions in "
                      "knee_solver.core.geometry.dimensions.KneeDimensions.",
                bodies, components, ligs, _wraps(dims), pairs)
    return data, build


def _natural_specimen(dims: KneeDimensions) -> tuple[dict, _Build]:
    build = _Build(dims)
    j = dims.joint_line_z_m
    cart = knee.femoral_sheet(dims, "natural", depth_m=0.010)
    build.meshes["femoral_cartilage"] = cart.mesh()
    condyle_bone = knee.femoral_sheet(dims, "natural", offset_m=dims.cartilage_thickness_m,
                                      depth_m=0.012)
    femur = knee.femur_bone(dims, natural=True, condyles=condyle_bone)
    tib_cart = knee.tibial_cartilage(dims)
    top = tib_cart[0][tib_cart[0][:, 2] > j - 0.002]
    dz = knee.seat_offset(cart.contains, top, np.array([0.0, 0.0, -1.0]), search_m=0.004)
    tib_cart = (tib_cart[0] + [0.0, 0.0, -dz], tib_cart[1])
    build.meshes["tibial_cartilage"] = tib_cart
    plateau = knee.tibia_plateau_bone(dims)
    plateau = (plateau[0] + [0.0, 0.0, -dz], plateau[1])
    tibia_loft = knee.tibia_bone(dims, top_z=j - 0.018 - dz, natural=True)
    tibia = merge(plateau, tibia_loft)
    build.meshes["medial_meniscus"] = knee.meniscus(dims, "medial", cart)
    build.meshes["lateral_meniscus"] = knee.meniscus(dims, "lateral", cart)

    y_c, z_c = dims.trochlear_groove_y_m, dims.patella_centre_z_m
    x0 = cart.front_x(y_c, z_c) + 0.006
    pc0 = knee.patellar_cartilage(dims, y_c, z_c, x0)
    art = pc0[0][pc0[0][:, 0] < x0]
    dx = knee.seat_offset(cart.contains, art, np.array([1.0, 0.0, 0.0]), search_m=0.006)
    dx += x0
    build.meshes["patellar_cartilage"] = (pc0[0] + [dx - x0, 0.0, 0.0], pc0[1])
    patella = knee.patella_bone(dims, y_c, z_c, dx, natural=True)
    build.bone = {"femur": femur, "tibia": tibia, "patella": patella}
    for key, mesh in build.bone.items():
        build.meshes[key] = mesh

    femur_lm, tibia_lm = _tibiofemoral_landmarks(dims)
    patella_centre = np.array(trimesh.Trimesh(*patella, process=False).center_mass)
    bodies = {
        "femur": _body_entry(build, "femur", "meshes/femur.stl", femur_lm, _shells(femur, 2)),
        "tibia": _body_entry(build, "tibia", "meshes/tibia.stl", tibia_lm, _shells(tibia, 4)),
        "patella": _body_entry(build, "patella", "meshes/patella.stl",
                               _patella_landmarks([dx + 0.010, y_c, z_c], dims), [patella]),
    }
    cartilage = {"name": "cartilage", "elastic_modulus": 5.0e6, "poissons_ratio": 0.45,
                 "density": 1100.0}
    meniscus = {"name": "meniscus", "elastic_modulus": 1.0e6, "poissons_ratio": 0.45,
                "density": 1100.0}
    components = {
        "femoral_cartilage": {"body": "femur", "mesh": "meshes/femoral_cartilage.stl",
                              "material": cartilage},
        "tibial_cartilage": {"body": "tibia", "mesh": "meshes/tibial_cartilage.stl",
                             "material": cartilage},
        "patellar_cartilage": {"body": "patella", "mesh": "meshes/patellar_cartilage.stl",
                               "material": cartilage},
        "medial_meniscus": {"body": "tibia", "mesh": "meshes/medial_meniscus.stl",
                            "material": meniscus},
        "lateral_meniscus": {"body": "tibia", "mesh": "meshes/lateral_meniscus.stl",
                             "material": meniscus},
    }

    ligs = []
    ex, ey, ez = np.eye(3)
    # Cruciates (ch. 4): 4 parallel springs at the quadrant centroids of each
    # bundle's attachment area (A1 means; areas 8 x 6 mm femoral, 10 x 7 mm tibial).
    # PCL tibial attachments 8 mm more posterior than A1, on the posterior facet of
    # this plateau block (A1's lie inside it).
    # Each cruciate fibre has its bundle's reference strain where it is longest on the unloaded
    # passive path 0-90 deg (NATURAL_CRUCIATE_RECRUITMENT_MM, core/recruitment.py), not at full
    # extension: with one reference pose the quadrant fibres were 20-36 % beyond slack at 90 deg
    # unloaded and locked the drawer. Strains and the amACL stiffness: the lab's calibration
    # against the cadaver drawer corridors and hand steps after it that kept the gait stable
    # (docs/validation/natural_rederivation.md; A1: amACL 4920 / -0.11, plACL -0.03, alPCL
    # -0.02, pmPCL -0.09, at extension).
    cruciates = [
        ("amACL", "ACL", (0.0000, 0.0022, 0.0040), (0.0157, -0.0211, -0.0028), 9810.0, -0.028),
        ("plACL", "ACL", (-0.0023, -0.0023, 0.0066), (0.0122, -0.0214, 0.0026), 4920.0, -0.08),
        ("alPCL", "PCL", (0.0045, -0.0032, -0.0076), (-0.0203, -0.0292, 0.0015), 4500.0, -0.04),
        ("pmPCL", "PCL", (0.0040, -0.0071, -0.0096), (-0.0230, -0.0319, -0.0046), 1500.0, -0.04),
    ]
    for lname, bundle, fem, tib, k, eps in cruciates:
        f = _opensim(*fem)
        t = _opensim(*tib)
        entry = _ligament(build, lname, bundle, "femur", f, "tibia", t, k=k, eps_r=eps,
                          fibres=4, origin_points=_quadrants(f, ex, ez, 0.008, 0.006),
                          insertion_points=_quadrants(t, ex, ey, 0.010, 0.007))
        if lname in NATURAL_CRUCIATE_RECRUITMENT_MM:
            entry["recruitment_lengths_m"] = [_r(v * 1e-3) for v in NATURAL_CRUCIATE_RECRUITMENT_MM[lname]]
        ligs.append(entry)
    mcl_f = _opensim(0.0021, 0.0122, -0.0401)
    mcl_t = _opensim(0.0101, -0.0649 - 0.023, -0.0169)
    # sMCL A1 3000 / 0.045; PMC A1 MCLp 2500 / 0.03, springs in series over bone. Reference
    # strains of these and of the capsule, LCL and OPL below: the A1/A2 value shifted by the
    # corridor calibration (docs/validation/natural_rederivation.md), the A1 value in comments.
    ligs.append(_ligament(build, "sMCL", "sMCL", "femur", mcl_f, "tibia", mcl_t, k=3000.0,
                          eps_r=0.065, fibres=3, spread_m=0.005,   # A1 0.045
                          wrap=["femur_medial_condyle"], via_nodes=2))
    ligs.append(_ligament(build, "PMC", "PMC", "femur", [-0.008, 0.038, 0.012], "tibia",
                          [-0.020, 0.030, j - 0.012], k=2500.0, eps_r=0.029, fibres=3,   # A1 0.03
                          spread_m=0.004, wrap=["femur_medial_condyle"], via_nodes=2))
    # Posterior capsule A1 pCAP 4000 / 0.036 split medial/lateral, seven sets each
    # spread across the condyle, wrapping the posterior condyles.
    for side, sign in (("medial", 1.0), ("lateral", -1.0)):
        ys = sign * dims.condyle_y_m + np.linspace(-0.010, 0.010, 7)
        ligs.append(_ligament(
            build, f"PCAP_{side}", "PCAP", "femur", [-0.015, sign * dims.condyle_y_m, 0.026],
            "tibia", [-0.026, sign * dims.condyle_y_m, j - 0.012], k=2000.0, eps_r=0.075,   # A1 0.036
            fibres=7, origin_points=[[-0.015, y, 0.026] for y in ys],
            insertion_points=[[-0.026, y, j - 0.012] for y in ys],
            wrap=["femur_posterior_condyles"], via_nodes=2))
    lcl_f = _opensim(-0.0012, 0.0047, 0.0360)
    lcl_t = _opensim(-0.0129, -0.0507 - 0.005, 0.0451)
    ligs.append(_ligament(build, "LCL", "LCL", "femur", lcl_f, "tibia", lcl_t, k=2400.0,
                          eps_r=0.032, fibres=3, spread_m=0.002))   # A1 0.06
    ligs.append(_ligament(build, "PFL", "PFL", "femur", _opensim(0.0014, -0.0045, 0.0349),
                          "tibia", _opensim(-0.0224, -0.0404, 0.0370), k=2200.0, eps_r=-0.08,
                          fibres=3, spread_m=0.002))
    # OPL: A2 2000 / 0.0705; semimembranosus insertion (posteromedial tibia) to the
    # posterolateral femoral condyle.
    ligs.append(_ligament(build, "OPL", "OPL", "tibia", [-0.026, 0.020, j - 0.014], "femur",
                          [-0.014, -0.022, 0.024], k=2000.0, eps_r=0.035, fibres=3,   # A2 0.0705
                          spread_m=0.003))
    # Menisci (ch. 4 after Li 1999): two springs in series A-P (one via node riding
    # on the condyle) and one M-L spring, per meniscus. No stiffness in METHODS:
    # 2000 N/strain (the order of the collateral bundles) and zero reference strain,
    # to be calibrated.
    for side, sign in (("medial", 1.0), ("lateral", -1.0)):
        yc = sign * dims.condyle_y_m
        cond = f"femur_{side}_condyle"
        ligs.append(_ligament(build, f"MEN_{side}_AP", "meniscus", "tibia",
                              [0.018, yc - sign * 0.004, j - 0.002], "tibia",
                              [-0.020, yc - sign * 0.004, j - 0.002], k=2000.0, eps_r=0.0,
                              wrap=[cond], via_nodes=1))
        ligs.append(_ligament(build, f"MEN_{side}_ML", "meniscus", "tibia",
                              [0.0, yc + sign * 0.015, j - 0.002], "tibia",
                              [0.0, sign * 0.009, j - 0.002], k=2000.0, eps_r=0.0,
                              wrap=[cond], via_nodes=1))
    # Extensors, A1: PT 18000 / 0.01, mPFL 900 / -0.025, lPFL 1200 / -0.045.
    ligs += _extensor_ligaments(build, patella_centre, pt_k=18000.0, pt_eps=0.01,
                                mpfl=(900.0, -0.025), lpfl=(1200.0, -0.045))

    law = _cartilage_law()
    pairs = [
        {"name": "tf_medial", "compartment": "medial", "master": "femoral_cartilage",
         "slave": "tibial_cartilage", "slave_region": {"y_min_m": 0.004, "normal_z_min": 0.3},
         "law": law, "friction_coefficient": 0.0},
        {"name": "tf_lateral", "compartment": "lateral", "master": "femoral_cartilage",
         "slave": "tibial_cartilage", "slave_region": {"y_max_m": -0.004, "normal_z_min": 0.3},
         "law": law, "friction_coefficient": 0.0},
        {"name": "patellofemoral", "compartment": "patellofemoral",
         "master": "femoral_cartilage", "slave": "patellar_cartilage",
         "slave_region": {"normal_x_max": -0.3}, "law": law, "friction_coefficient": 0.0},
    ]
    data = _top("natural", "Generated natural knee: cartilage on femur, tibia and patella, "
                           "menisci (meshes; represented mechanically by springs, ch. 4), "
                           "cruciates, collaterals and capsule of ch. 4.",
                bodies, components, ligs, _wraps(dims), pairs)
    return data, build


def _shells(mesh, n_expected: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Split a merged mesh back into its closed shells (connected by faces)."""
    vertices, faces = mesh
    parts = trimesh.Trimesh(vertices, faces, process=False).split(only_watertight=False)
    shells = [(np.asarray(p.vertices), np.asarray(p.faces)) for p in parts]
    if len(shells) != n_expected:
        raise RuntimeError(f"expected {n_expected} shells, found {len(shells)}")
    return shells


def _mass(mesh, density: float) -> float:
    return _r(signed_volume(*mesh) * density)


def _top(name, description, bodies, components, ligaments, wraps, pairs) -> dict[str, Any]:
    return {
        "format": FORMAT,
        "name": name,
        "description": description,
        "side": "right",
        "units": dict(SI_UNITS),
        "bodies": bodies,
        "components": components,
        "ligaments": ligaments,
        "wrapping_surfaces": wraps,
        "contact_pairs": pairs,
        # Bones cut 20 cm from the joint line (METHODS sec. 6); scanned and
        # potted at full extension (ch. 6).
        "mounting": {"femur_fixture_offset_m": 0.2, "tibia_fixture_offset_m": 0.2,
                     "flexion_at_mounting_rad": 0.0},
    }


# ---------------------------------------------------------------- mirroring

def _mirror_point(p):
    return [p[0], _r(-p[1]) if p[1] != 0 else 0.0, p[2]]


def mirror_data(data: dict[str, Any]) -> dict[str, Any]:
    """Left-knee copy of a right-knee specimen dictionary (y -> -y)."""
    out = yaml.safe_load(yaml.safe_dump(data, sort_keys=False))
    out["side"] = "left" if data["side"] == "right" else "right"
    out["name"] = f"{data['name']}_left" if data["side"] == "right" else data["name"]
    for body in out["bodies"].values():
        body["com_m"] = _mirror_point(body["com_m"])
        m = np.diag([1.0, -1.0, 1.0])
        body["inertia_kg_m2"] = _inertia(m @ np.array(body["inertia_kg_m2"]) @ m)
        body["landmarks_m"] = {k: _mirror_point(v) for k, v in body["landmarks_m"].items()}
    for lig in out["ligaments"]:
        for key in ("origin", "insertion"):
            end = lig[key]
            if "point_m" in end:
                end["point_m"] = _mirror_point(end["point_m"])
            else:
                end["points_m"] = [_mirror_point(p) for p in end["points_m"]]
    for wrap in out["wrapping_surfaces"]:
        wrap["centre_m"] = _mirror_point(wrap["centre_m"])
        if "axis" in wrap:
            wrap["axis"] = _mirror_point(wrap["axis"])
    for pair in out["contact_pairs"]:
        region = pair.get("slave_region")
        if not region:
            continue
        mirrored = {}
        for key, value in region.items():
            if key in ("y_min_m", "y_max_m"):
                other = "y_max_m" if key == "y_min_m" else "y_min_m"
                mirrored[other] = _r(-value)
            elif key in ("normal_y_min", "normal_y_max"):
                other = "normal_y_max" if key == "normal_y_min" else "normal_y_min"
                mirrored[other] = _r(-value)
            else:
                mirrored[key] = value
        pair["slave_region"] = mirrored
    return out


# ---------------------------------------------------------------- output

def build_specimen(name: str, *, dims: KneeDimensions | None = None,
                   side: str = "right") -> tuple[str, dict[str, bytes], dict[str, float]]:
    """Build one specimen in memory.

    Returns
    -------
    yaml_text : str, the ``specimen.yaml`` content
    files : dict of relative path to bytes (the meshes)
    snaps_m : dict of 'ligament.end' to the distance, m, by which the stated
        attachment point was moved onto the bone surface
    """
    dims = dims or KneeDimensions()
    if name not in SPECIMEN_NAMES:
        raise ValueError(f"unknown specimen {name!r}; known: {SPECIMEN_NAMES}")
    if side not in ("right", "left"):
        raise ValueError(f"side must be 'right' or 'left', got {side!r}")
    data, build = _natural_specimen(dims) if name == "natural" else _implant_specimen(dims, name)
    meshes = build.meshes
    if side == "left":
        data = mirror_data(data)
        meshes = {k: mirror_y(*v) for k, v in meshes.items()}
    files = {f"meshes/{k}.stl": stl_bytes(*v) for k, v in sorted(meshes.items())}
    header = ("# Generated by `python -m knee_solver.core.generate_specimens`; do not edit.\n"
              "# Format: docs/specimen_format.md\n")
    text = header + yaml.dump(data, Dumper=_Dumper, sort_keys=False, default_flow_style=None,
                              width=100)
    return text, files, build.snaps_m


def write_specimen(out_dir: pathlib.Path, name: str, text: str, files: dict[str, bytes]) -> None:
    root = pathlib.Path(out_dir) / name
    (root / "meshes").mkdir(parents=True, exist_ok=True)
    (root / "specimen.yaml").write_text(text, encoding="utf-8")
    for rel, content in files.items():
        (root / rel).write_bytes(content)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", required=True, type=pathlib.Path, help="output directory")
    parser.add_argument("--side", default="right", choices=("right", "left"))
    parser.add_argument("names", nargs="*", default=list(SPECIMEN_NAMES),
                        help=f"specimens to build (default: all of {', '.join(SPECIMEN_NAMES)})")
    args = parser.parse_args(argv)
    for name in args.names:
        text, files, snaps = build_specimen(name, side=args.side)
        out_name = name if args.side == "right" else f"{name}_left"
        write_specimen(args.out, out_name, text, files)
        worst = max(snaps.items(), key=lambda kv: kv[1])
        size = sum(len(b) for b in files.values()) + len(text)
        print(f"{out_name}: {len(files)} meshes, {size / 1e6:.2f} MB; largest attachment "
              f"projection {worst[1] * 1e3:.1f} mm ({worst[0]})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
