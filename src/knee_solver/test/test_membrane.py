"""Tests of knee_solver.core.membrane: fibre-reinforced ligament sheets."""
import numpy as np
import pytest

from knee_solver.core.bodies import BODY_INDEX, N_BODIES
from knee_solver.core.ligament import (BundleSpec, blankevoort_force_reference,
                                       build_ligament_model_from_bundles, ligament_wrenches,
                                       ligament_wrenches_reference)
from knee_solver.core.membrane import MembraneParams, relax_membrane
from knee_solver.core.wrapping import WrapSurfaceSpec, wrap_path

TIBIA = BODY_INDEX["tibia"]
K_BUNDLE = 3000.0
LENGTH = 0.05
WIDTH = 0.02


def eye_pose():
    R = np.ascontiguousarray(np.broadcast_to(np.eye(3), (N_BODIES, 3, 3)))
    return R, np.zeros((N_BODIES, 3))


def flat_sheet(reference_strain=0.0, wrap=(), x_offset=0.0):
    ys = np.linspace(0.0, WIDTH, 3)
    origin = np.stack([np.full(3, x_offset), ys, np.zeros(3)], axis=1)
    insertion = np.stack([np.full(3, x_offset), ys, np.full(3, -LENGTH)], axis=1)
    return BundleSpec("sheet", "femur", origin, "tibia", insertion, K_BUNDLE,
                      reference_strain=reference_strain, wrap=wrap,
                      representation="fibre_reinforced")


@pytest.fixture(scope="module")
def sheet_model():
    return build_ligament_model_from_bundles([flat_sheet()])


def test_uniaxial_pull_matches_equivalent_spring_bundle(sheet_model):
    # Chapter 3's uni-axial pull: a flat sheet stretched 5 % along its fibres
    # carries the spring bundle's force plus a little from the low-modulus
    # ground substance (E h w eps = 2 MPa * 1 mm * 20 mm * 0.05 = 2 N here).
    R, p = eye_pose()
    p[TIBIA, 2] = -0.05 * LENGTH
    relaxed = relax_membrane(sheet_model, R, p, force_tolerance_n=1e-4)
    assert relaxed.converged
    zeros = np.zeros((N_BODIES, 3))
    out = ligament_wrenches(sheet_model, R, p, zeros, zeros, relaxed.node_x_m)
    spring = 3 * float(blankevoort_force_reference(0.05, 0.0, K_BUNDLE / 3, 0.06))
    pulled = out.body_force_n[TIBIA, 2]           # the sheet pulls the tibia up
    assert out.bundle_force_n[0] == pytest.approx(spring, rel=0.01)
    assert spring < pulled < 1.06 * spring
    matrix = sheet_model.membrane.elastic_modulus_pa * sheet_model.membrane.thickness_m \
        * WIDTH * 0.05
    assert pulled - out.bundle_force_n[0] == pytest.approx(matrix, rel=0.5)
    # equilibrium: the femur gets the opposite wrench, nodes carry no net force
    np.testing.assert_allclose(out.body_force_n.sum(axis=0), -out.node_force_n.sum(axis=0),
                               atol=1e-9)
    assert np.abs(out.node_force_n).max() < 1e-4


def test_relaxation_converges_and_pretension_gives_reference_strain():
    model = build_ligament_model_from_bundles([flat_sheet(reference_strain=0.04)])
    R, p = eye_pose()
    start = model.node_x_m + np.random.default_rng(0).normal(size=model.node_x_m.shape) * 1e-3
    relaxed = relax_membrane(model, R, p, node_x_m=start, force_tolerance_n=1e-4)
    assert relaxed.converged and relaxed.iterations < 20000
    zeros = np.zeros((N_BODIES, 3))
    out = ligament_wrenches(model, R, p, zeros, zeros, relaxed.node_x_m)
    # pre-tension by the translated border: fibres sit at the reference strain
    np.testing.assert_allclose(out.fibre_strain, 0.04, atol=2e-4)


def test_sheet_wraps_over_a_cylinder():
    # cylinder on the femur pushing the sheet anteriorly (+x) between the borders
    cyl = WrapSurfaceSpec("bump", "femur", "cylinder", np.array([-0.012, 0.0, -0.025]),
                          np.array([0.0, 1.0, 0.0]), 0.015)
    model = build_ligament_model_from_bundles([flat_sheet(reference_strain=0.03, wrap=("bump",))],
                                              [cyl])
    R, p = eye_pose()
    relaxed = relax_membrane(model, R, p, force_tolerance_n=1e-3)
    assert relaxed.converged
    zeros = np.zeros((N_BODIES, 3))
    out = ligament_wrenches(model, R, p, zeros, zeros, relaxed.node_x_m)
    x = relaxed.node_x_m
    radial = np.hypot(x[:, 0] + 0.012, x[:, 2] + 0.025)
    assert radial.min() > 0.015 - 5e-4              # penalty contact: sub-millimetre overlap
    assert np.any(radial < 0.0152)                  # and it does touch
    # fibre lengths close to the geometric wrap of the same fibre (polyline chords vs arc)
    for f in range(model.n_fibres):
        geodesic = wrap_path(model.fibre_origin_m[f], model.fibre_insertion_m[f], [cyl]).length_m
        assert out.fibre_length_m[f] == pytest.approx(geodesic, rel=0.01)
    # the bump's body carries the contact reaction: femur pushed posteriorly
    assert out.body_force_n[BODY_INDEX["femur"], 0] < -1.0
    total = out.body_force_n.sum(axis=0) + out.node_force_n.sum(axis=0)
    np.testing.assert_allclose(total, 0.0, atol=1e-9)


def test_membrane_kernel_matches_numpy_reference(sheet_model):
    rng = np.random.default_rng(4)
    ell = WrapSurfaceSpec("egg", "tibia", "ellipsoid", np.array([0.008, 0.01, -0.03]), None, None,
                          np.array([0.01, 0.015, 0.008]))
    model = build_ligament_model_from_bundles([flat_sheet(reference_strain=0.02, wrap=("egg",),
                                                          x_offset=0.0)], [ell], relax=False)
    for m in (sheet_model, model):
        R, p = eye_pose()
        p = p + rng.normal(size=p.shape) * 1e-3
        v = rng.normal(size=(N_BODIES, 3)) * 0.01
        w = rng.normal(size=(N_BODIES, 3)) * 0.1
        x = m.node_x_m + rng.normal(size=m.node_x_m.shape) * 1e-3
        xv = rng.normal(size=x.shape) * 0.01
        a = ligament_wrenches(m, R, p, v, w, x, xv)
        b = ligament_wrenches_reference(m, R, p, v, w, x, xv)
        for name in ("body_force_n", "body_moment_n_m", "node_force_n", "fibre_length_m",
                     "fibre_strain", "fibre_force_n", "bundle_force_n"):
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-9, atol=1e-9,
                                       err_msg=name)
    assert model.contact_point.size > 0


def test_explicit_integration_is_stable_at_the_mass_scaled_step(sheet_model):
    # Central difference at stable_time_step_s with the scaled node masses and
    # only the built-in edge dashpots: the nodes settle (0.3 s of model time)
    # to the quasi-static solution instead of blowing up or ringing.
    R, p = eye_pose()
    p[TIBIA, 2] = -0.05 * LENGTH
    zeros = np.zeros((N_BODIES, 3))
    x = sheet_model.node_x_m + np.random.default_rng(1).normal(size=sheet_model.node_x_m.shape) * 5e-4
    xv = np.zeros_like(x)
    dt = sheet_model.stable_time_step_s
    m = sheet_model.node_mass_kg[:, None]
    for _ in range(3000):
        f = ligament_wrenches(sheet_model, R, p, zeros, zeros, x, xv).node_force_n
        xv += dt * f / m
        x += dt * xv
    relaxed = relax_membrane(sheet_model, R, p, force_tolerance_n=1e-6).node_x_m
    assert np.all(np.isfinite(x))
    assert np.abs(ligament_wrenches(sheet_model, R, p, zeros, zeros, x, xv).node_force_n).max() < 1e-3
    np.testing.assert_allclose(x, relaxed, atol=1e-6)


def test_params_and_sheet_errors():
    with pytest.raises(ValueError, match="n_segments"):
        MembraneParams(n_segments=1)
    one = BundleSpec("thin", "femur", np.zeros((1, 3)), "tibia", np.array([[0, 0, -0.05]]), 100.0,
                     reference_strain=0.0, representation="fibre_reinforced")
    with pytest.raises(ValueError, match="'thin'.*at least 2 fibres"):
        build_ligament_model_from_bundles([one])


def one_fibre_entries(bundle="sheet", bodies=("femur", "tibia")):
    """flat_sheet's three fibres as three one-fibre entries of one bundle, each a third of its stiffness."""
    whole = flat_sheet()
    return [BundleSpec(f"sheet_{part}", bodies[0], whole.origin_m[i:i + 1], bodies[1], whole.insertion_m[i:i + 1],
                       K_BUNDLE / 3, reference_strain=0.0, bundle=bundle, representation="fibre_reinforced")
            for i, part in enumerate(("anterior", "middle", "posterior"))]


def test_one_fibre_entries_of_a_bundle_share_one_sheet(sheet_model):
    # The seed's 2D collaterals: anterior, middle and posterior fibres in one membrane.
    split = build_ligament_model_from_bundles(one_fibre_entries())
    assert split.n_nodes == sheet_model.n_nodes
    assert list(split.bundle_grid_cols) == [3, 0, 0]
    R, p = eye_pose()
    p[TIBIA, 2] = -0.05 * LENGTH
    zeros = np.zeros((N_BODIES, 3))
    outs = []
    for model in (sheet_model, split):
        relaxed = relax_membrane(model, R, p, force_tolerance_n=1e-4)
        assert relaxed.converged
        outs.append(ligament_wrenches(model, R, p, zeros, zeros, relaxed.node_x_m))
    whole, parts = outs
    np.testing.assert_allclose(parts.body_force_n, whole.body_force_n, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(parts.bundle_force_n, whole.fibre_force_n, rtol=1e-6, atol=1e-9)
    assert parts.bundle_force_n.sum() == pytest.approx(whole.bundle_force_n[0], rel=1e-6)


def test_a_mapping_picks_the_representation_per_bundle_or_ligament():
    entries = one_fibre_entries()
    springs = [BundleSpec(**{**e.__dict__, "representation": "spring"}) for e in entries]
    by_bundle = build_ligament_model_from_bundles(springs, representation={"sheet": "fibre_reinforced"})
    assert by_bundle.bundle_representations == ("fibre_reinforced",) * 3 and by_bundle.n_nodes > 0
    # a ligament's own name wins over its bundle's
    mixed = build_ligament_model_from_bundles(
        springs, representation={"sheet": "fibre_reinforced", "sheet_posterior": "spring"})
    assert mixed.bundle_representations == ("fibre_reinforced", "fibre_reinforced", "spring")
    assert list(mixed.bundle_grid_cols) == [2, 0, 0]
    with pytest.raises(ValueError, match="representation.LCL: no ligament or bundle"):
        build_ligament_model_from_bundles(springs, representation={"LCL": "fibre_reinforced"})
    with pytest.raises(ValueError, match="representation.sheet: 'membrane'"):
        build_ligament_model_from_bundles(springs, representation={"sheet": "membrane"})


def test_a_shared_sheet_needs_the_same_bodies():
    entries = one_fibre_entries()
    entries[2] = BundleSpec(**{**entries[2].__dict__, "insertion_body": "patella"})
    with pytest.raises(ValueError, match="'sheet_middle' and 'sheet_posterior'.*same insertion_body"):
        build_ligament_model_from_bundles(entries)
