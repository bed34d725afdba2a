"""Generated specimen geometry: mesh primitives, queries, reproducibility, anatomy."""

from __future__ import annotations

import hashlib
import math

import numpy as np
import pytest
import trimesh

from knee_solver.core import generate_specimens as gen
from knee_solver.core.geometry import knee, primitives
from knee_solver.core.geometry.dimensions import KneeDimensions
from knee_solver.core.geometry.mesh_queries import (closest_points, signed_distance_m,
                                                    winding_number)
from knee_solver.core.geometry.stl import stl_bytes
from knee_solver.core.specimen import bundled_specimen_path, load_specimen, slave_face_mask

DIMS = KneeDimensions()


# ---------------------------------------------------------------- primitives and queries

def test_closest_points_match_trimesh_pairwise_reference():
    rng = np.random.default_rng(7)
    mesh = trimesh.creation.icosphere(subdivisions=1, radius=0.03)
    points = rng.normal(scale=0.04, size=(40, 3))
    closest, dist, face = closest_points(mesh.vertices, mesh.faces, points)
    for p, q, d, f in zip(points, closest, dist, face):
        ref = trimesh.triangles.closest_point(mesh.triangles, np.repeat(p[None], len(mesh.faces), 0))
        ref_d = np.linalg.norm(ref - p, axis=1)
        assert d == pytest.approx(ref_d.min(), abs=1e-12)
        assert np.linalg.norm(q - p) == pytest.approx(d, abs=1e-12)
        assert ref_d[f] == pytest.approx(d, abs=1e-12)


def test_signed_distance_of_icosphere_is_analytic_within_facet_error():
    radius = 0.02
    mesh = trimesh.creation.icosphere(subdivisions=4, radius=radius)
    rng = np.random.default_rng(3)
    directions = rng.normal(size=(30, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    points = directions * rng.uniform(0.3, 1.7, size=(30, 1)) * radius
    sd = signed_distance_m(mesh.vertices, mesh.faces, points)
    expected = radius - np.linalg.norm(points, axis=1)          # positive inside
    # Facet sagitta of a level-4 icosphere: about 1e-3 of the radius.
    np.testing.assert_allclose(sd, expected, atol=2e-3 * radius)
    assert np.all(np.sign(sd) == np.sign(expected))


def test_winding_number_counts_overlapping_shells():
    a = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
    v, f = primitives.merge((a.vertices, a.faces), (a.vertices + [0.5, 0, 0], a.faces))
    w = winding_number(v, f, np.array([[0.25, 0, 0], [-0.8, 0, 0], [3.0, 0, 0]]))
    np.testing.assert_allclose(w, [2.0, 1.0, 0.0], atol=1e-9)


def test_sheet_solid_of_flat_grids_is_a_closed_box():
    u, v = np.meshgrid(np.linspace(0, 0.02, 5), np.linspace(0, 0.03, 7), indexing="ij")
    top = np.stack([u, v, np.full_like(u, 0.01)], -1)
    bottom = np.stack([u, v, np.zeros_like(u)], -1)
    vertices, faces = primitives.sheet_solid(top, bottom)
    mesh = trimesh.Trimesh(vertices, faces)
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.volume == pytest.approx(0.02 * 0.03 * 0.01, rel=1e-12)


def test_tube_solid_volume_is_the_polygonal_prism():
    n = 24
    rings = np.array([primitives.superellipse_ring((0, 0), (0.01,) * 4, 2.0, n, z)
                      for z in (0.0, 0.02, 0.05)])
    vertices, faces = primitives.tube_solid(rings)
    mesh = trimesh.Trimesh(vertices, faces)
    assert mesh.is_watertight
    assert mesh.volume == pytest.approx(0.5 * n * math.sin(2 * math.pi / n) * 1e-4 * 0.05,
                                        rel=1e-12)


def test_stl_bytes_are_deterministic_and_round_trip():
    mesh = trimesh.creation.icosphere(subdivisions=1, radius=0.01)
    data = stl_bytes(mesh.vertices, mesh.faces)
    assert data == stl_bytes(mesh.vertices.copy(), mesh.faces.copy())
    assert len(data) == 84 + 50 * len(mesh.faces)
    loaded = trimesh.load_mesh(trimesh.util.wrap_as_stream(data), file_type="stl")
    assert loaded.is_watertight
    assert loaded.volume == pytest.approx(mesh.volume, rel=1e-6)


# ---------------------------------------------------------------- reproducibility

def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


@pytest.mark.parametrize("name", gen.SPECIMEN_NAMES)
def test_generator_reproduces_bundled_specimen_byte_for_byte(tmp_path, name):
    assert gen.main(["--out", str(tmp_path), name]) == 0
    bundled = bundled_specimen_path(name)
    fresh = tmp_path / name
    assert (fresh / "specimen.yaml").read_text() == (bundled / "specimen.yaml").read_text()
    fresh_meshes = sorted(p.name for p in (fresh / "meshes").iterdir())
    assert fresh_meshes == sorted(p.name for p in (bundled / "meshes").iterdir())
    for mesh_name in fresh_meshes:
        assert _digest((fresh / "meshes" / mesh_name).read_bytes()) == _digest(
            (bundled / "meshes" / mesh_name).read_bytes()), mesh_name
    size = sum(p.stat().st_size for p in fresh.rglob("*") if p.is_file())
    assert size < 3.0e6


# ---------------------------------------------------------------- mirroring

@pytest.fixture(scope="module")
def left_ps(tmp_path_factory):
    out = tmp_path_factory.mktemp("left")
    text, files, _ = gen.build_specimen("ps_tka", side="left")
    gen.write_specimen(out, "ps_tka_left", text, files)
    return load_specimen(out / "ps_tka_left")


def test_mirrored_specimen_is_valid_watertight_and_mirrored(left_ps):
    right = load_specimen(bundled_specimen_path("ps_tka"))
    assert left_ps.side == "left" and left_ps.name == "ps_tka_left"
    flip = np.array([1.0, -1.0, 1.0])
    for name in list(right.components) + list(right.bodies):
        _, r_mesh = right.surface(name)
        _, l_mesh = left_ps.surface(name)
        assert l_mesh.is_watertight == r_mesh.is_watertight
        assert l_mesh.is_winding_consistent
        assert l_mesh.volume == pytest.approx(r_mesh.volume, rel=1e-9)
        np.testing.assert_allclose(l_mesh.bounds[:, [0, 2]], r_mesh.bounds[:, [0, 2]])
        np.testing.assert_allclose(l_mesh.bounds[:, 1], -r_mesh.bounds[::-1, 1])
    for body in right.bodies:
        for lm, point in right.bodies[body].landmarks_m.items():
            np.testing.assert_allclose(left_ps.bodies[body].landmarks_m[lm], point * flip)
        np.testing.assert_allclose(left_ps.bodies[body].inertia_kg_m2,
                                   np.diag(flip) @ right.bodies[body].inertia_kg_m2
                                   @ np.diag(flip), rtol=1e-5, atol=1e-12)
    for r_lig, l_lig in zip(right.ligaments, left_ps.ligaments):
        np.testing.assert_allclose(l_lig.origin_m, r_lig.origin_m * flip)
        np.testing.assert_allclose(l_lig.insertion_m, r_lig.insertion_m * flip)
    # Medial is +y on the right knee and -y on the left: the medial contact
    # pair selects mirrored faces.
    for r_pair, l_pair in zip(right.contact_pairs, left_ps.contact_pairs):
        r_sel = slave_face_mask(right.surface(r_pair.slave)[1], r_pair.slave_region)
        l_sel = slave_face_mask(left_ps.surface(l_pair.slave)[1], l_pair.slave_region)
        assert r_sel.sum() == l_sel.sum()
    medial = next(p for p in left_ps.contact_pairs if p.name == "tf_medial")
    assert "y_max_m" in medial.slave_region and medial.slave_region["y_max_m"] < 0


# ---------------------------------------------------------------- anatomy

def _axis_angle_deg(a, b) -> float:
    c = abs(np.dot(a, b)) / (np.linalg.norm(a) * np.linalg.norm(b))
    return math.degrees(math.acos(min(1.0, c)))


@pytest.fixture(scope="module", params=gen.SPECIMEN_NAMES)
def bundled(request):
    return load_specimen(bundled_specimen_path(request.param))


def test_femoral_frame_from_landmarks(bundled):
    lm = bundled.bodies["femur"].landmarks_m
    e1 = lm["medial_epicondyle"] - lm["lateral_epicondyle"]
    assert _axis_angle_deg(e1, [0, 1, 0]) < 2.0           # e1 along y (right: +y medial)
    assert e1[1] > 0
    centre = 0.5 * (lm["medial_epicondyle"] + lm["lateral_epicondyle"])
    np.testing.assert_allclose(centre, 0.0, atol=1e-9)    # origin at the epicondyle midpoint
    assert _axis_angle_deg(lm["hip_centre"] - centre, [0, 0, 1]) < 8.0
    tl = bundled.bodies["tibia"].landmarks_m
    assert _axis_angle_deg(0.5 * (tl["medial_plateau"] + tl["lateral_plateau"])
                           - tl["ankle_centre"], [0, 0, 1]) < 3.0


def test_implant_dimensions_match_the_stated_ones():
    spec = load_specimen(bundled_specimen_path("ps_tka"))
    fem = spec.components["femoral_component"].mesh
    ml = fem.bounds[1, 1] - fem.bounds[0, 1]
    ap = fem.bounds[1, 0] - fem.bounds[0, 0]
    assert ml == pytest.approx(0.070, abs=5e-4)
    assert 0.060 <= ap <= 0.066
    insert = spec.components["tibial_insert"].mesh
    art = slave_face_mask(insert, {"y_min_m": 0.015, "normal_z_min": 0.9})
    dish_bottom = insert.triangles_center[art, 2].min()
    assert dish_bottom - insert.bounds[0, 2] == pytest.approx(DIMS.insert_thickness_m, abs=2e-4)
    button = spec.components["patellar_component"].mesh
    extent = button.bounds[1] - button.bounds[0]
    assert extent[0] == pytest.approx(DIMS.button_dome_height_m, abs=1e-4)
    assert extent[1] == pytest.approx(DIMS.button_diameter_m, abs=2e-4)
    assert extent[2] == pytest.approx(DIMS.button_diameter_m, abs=2e-4)


def test_anatomic_component_is_lateral_facet_dominant():
    spec = load_specimen(bundled_specimen_path("ps_tka_anatomic"))
    comp = spec.components["patellar_component"].mesh
    art = comp.vertices[comp.vertices[:, 0] < comp.bounds[1, 0] - 1e-4]
    ridge = art[np.argmin(art[:, 0])]
    centre_y = 0.5 * (comp.bounds[0, 1] + comp.bounds[1, 1])
    # Ridge medial of centre (+y on a right knee): the lateral facet is wider.
    assert ridge[1] - centre_y == pytest.approx(DIMS.anatomic_ridge_y_m, abs=1.5e-3)
    assert comp.bounds[1, 0] - comp.bounds[0, 0] <= DIMS.button_dome_height_m + 1e-6


# Straight-line reference lengths against the tissue dimensions of METHODS
# sec. 3 (ch. 7). These are tissue lengths; the model's spring runs straight
# between attachment centroids (wrapping adds a few mm), so the ranges below
# are the stated ranges widened where METHODS gives only "about".
LENGTH_RANGES_M = {
    "sMCL": (0.100, 0.120),          # stated 100-120 mm
    "LCL": (0.060, 0.070),           # stated 60-70 mm
    "PT": (0.035, 0.055),            # "about 40 mm"; A1 slack 41-52 mm
    "quadriceps_tendon": (0.045, 0.060),   # "about 50 mm" to the clamp
    "MPFL": (0.040, 0.065),          # "about 60 mm"; A1 attachments give 45 mm
}


def test_ligament_reference_lengths_within_tissue_ranges(bundled):
    seen = set()
    for lig in bundled.ligaments:
        if lig.bundle in LENGTH_RANGES_M:
            lo, hi = LENGTH_RANGES_M[lig.bundle]
            length = lig.reference_length_m.mean()
            assert lo <= length <= hi, (lig.name, length)
            seen.add(lig.bundle)
    assert seen == set(LENGTH_RANGES_M)


def test_attachments_outside_their_wrapping_surfaces(bundled):
    for lig in bundled.ligaments:
        for name in lig.wrap:
            w = bundled.wrapping_surfaces[name]
            for p in np.concatenate([lig.origin_m, lig.insertion_m]):
                d = p - w.centre_m
                if w.kind == "cylinder":
                    r = np.linalg.norm(d - np.dot(d, w.axis) * w.axis) / w.radius_m
                elif w.kind == "sphere":
                    r = np.linalg.norm(d) / w.radius_m
                else:
                    r = np.linalg.norm(d / w.radii_m)
                assert r > 1.0, (lig.name, name)


def _min_signed_gap(master, points):
    """Smallest gap (negative = penetration) of points to a master mesh, m."""
    return -signed_distance_m(master.vertices, master.faces, points).max()


@pytest.mark.parametrize("name", ["ps_tka", "natural", "ps_tka_anatomic"])
def test_articular_surfaces_touch_at_the_reference_pose(name):
    """Seated at generation: each compartment's slave surface touches its master."""
    spec = load_specimen(bundled_specimen_path(name))
    for pair in spec.contact_pairs:
        if pair.compartment == "post_cam":
            continue
        _, master = spec.surface(pair.master)
        _, slave = spec.surface(pair.slave)
        centres = slave.triangles_center[slave_face_mask(slave, pair.slave_region)]
        # Coarse unsigned pass to find the contact, signed pass on the faces around it.
        coarse = centres[::10]
        first = coarse[np.argmin(closest_points(master.vertices, master.faces, coarse)[1])]
        near = np.linalg.norm(centres - first, axis=1) < 0.003
        assert near.sum() > 5
        gap = _min_signed_gap(master, centres[near])
        # Seated to 1 um against the analytic (bilinear) surface; the triangulated
        # master and the face centroids deviate from it by up to ~0.2 mm in the
        # trochlear groove, never towards penetration beyond 0.05 mm.
        assert -5e-5 < gap < 2.5e-4, (pair.name, gap)


def _post_cam(spec):
    pair = next(p for p in spec.contact_pairs if p.name == "post_cam")
    _, master = spec.surface(pair.master)
    _, insert = spec.surface(pair.slave)
    return master, insert.triangles_center[slave_face_mask(insert, pair.slave_region)]


def test_ps_cam_clears_the_post_at_extension_and_engages_it_in_flexion():
    """Femur turned about the posterior condylar axis, rolling back a quarter of the arc.

    Design intent (KneeDimensions): cam 3 mm behind the post at extension, post
    1 mm inside each box wall; engagement between 60 and 90 deg.
    """
    master, post = _post_cam(load_specimen(bundled_specimen_path("ps_tka")))
    cp = np.array([DIMS.posterior_centre_xz_m[0], 0.0, DIMS.posterior_centre_xz_m[1]])
    gaps = {}
    for flexion_deg in (0.0, 30.0, 60.0, 90.0):
        a = math.radians(-flexion_deg)       # flexion turns the femoral shaft posteriorly
        rot = np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0],
                        [-math.sin(a), 0, math.cos(a)]])
        shift = np.array([-0.25 * DIMS.posterior_radius_m * math.radians(flexion_deg), 0, 0])
        in_femur = (post - cp - shift) @ rot + cp
        gaps[flexion_deg] = _min_signed_gap(master, in_femur)
    assert gaps[0.0] > 5e-4 and gaps[30.0] > 5e-4
    assert gaps[90.0] < 0.0 < gaps[60.0] + 1e-3


def test_natural_patellar_cartilage_covers_the_articular_part_and_sits_on_the_bone():
    """The natural patellar cartilage spans the stated articular width and the proximal
    part of the height (top rim 1.8 mm below the superior pole, distal apex bare), and its
    back lies on the patella bone: the bone's posterior surface, built on another grid, is
    the same facet surface moved by the cartilage thickness (0.5 mm overlap)."""
    spec = load_specimen(bundled_specimen_path("natural"))
    _, cart = spec.surface("patellar_cartilage")
    patella = spec.bodies["patella"]
    lm = patella.landmarks_m
    lo, hi = cart.bounds
    assert hi[1] - lo[1] == pytest.approx(DIMS.patella_articular_ml_fraction * DIMS.patella_ml_m, abs=5e-4)
    assert hi[2] - lo[2] == pytest.approx(DIMS.patella_articular_is_fraction * DIMS.patella_is_m, abs=5e-4)
    assert lm["superior_pole"][2] - hi[2] == pytest.approx(DIMS.patella_articular_top_rim_m, abs=2e-4)
    assert lo[2] - lm["inferior_pole"][2] > 0.2 * DIMS.patella_is_m      # the apex is bare
    # back face of the cartilage (its normals point anteriorly, into the bone), away from the rim
    centres = cart.triangles_center
    inner = (cart.face_normals[:, 0] > 0.9) & (
        ((centres[:, 1] - 0.5 * (lo[1] + hi[1])) / (0.45 * (hi[1] - lo[1]))) ** 2
        + ((centres[:, 2] - 0.5 * (lo[2] + hi[2])) / (0.45 * (hi[2] - lo[2]))) ** 2 < 1.0)
    assert inner.sum() > 100
    depth = signed_distance_m(patella.mesh.vertices, patella.mesh.faces, centres[inner][::4])
    # positive: inside the bone, by the 0.5 mm the cartilage is made thicker than its layer
    np.testing.assert_allclose(depth, 5e-4, atol=1.5e-4)


def test_meniscus_top_follows_femur_without_overlap():
    spec = load_specimen(bundled_specimen_path("natural"))
    _, femur = spec.surface("femoral_cartilage")
    for side in ("medial_meniscus", "lateral_meniscus"):
        _, men = spec.surface(side)
        top = slave_face_mask(men, {"normal_z_min": 0.2})
        inside = winding_number(femur.vertices, femur.faces, men.triangles_center[top][::3]) > 0.5
        assert not inside.any()                     # no meniscus face inside the femur
        assert men.bounds[1, 2] - men.bounds[0, 2] > 0.004


def test_radial_sheet_contains_agrees_with_mesh_winding():
    sheet = knee.femoral_sheet(DIMS, "ps", n_phi=40, n_y=25)
    vertices, faces = sheet.mesh()
    rng = np.random.default_rng(11)
    points = rng.uniform([-0.03, -0.035, -0.025], [0.045, 0.035, 0.04], size=(300, 3))
    inside_mesh = winding_number(vertices, faces, points) > 0.5
    inside_sheet = sheet.contains(points)
    # Bilinear radii versus flat triangles differ only within the facet sagitta.
    assert np.mean(inside_mesh == inside_sheet) > 0.97
