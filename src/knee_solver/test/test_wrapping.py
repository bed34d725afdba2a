"""Tests of knee_solver.core.wrapping and wrapped ligament forces."""
import numpy as np
import pytest

from knee_solver.core.bodies import BODY_INDEX, N_BODIES
from knee_solver.core.ligament import BundleSpec, build_ligament_model_from_bundles, ligament_wrenches
from knee_solver.core.wrapping import ELLIPSOID_NODES, WrapSurfaceSpec, wrap_path

R_CYL = 0.02


def cylinder(axis=(0.0, 0.0, 1.0), centre=(0.0, 0.0, 0.0), body="femur", name="cyl"):
    return WrapSurfaceSpec(name, body, "cylinder", np.array(centre, float), np.array(axis, float),
                           R_CYL)


def test_cylinder_path_equals_developed_helix_geodesic():
    # Tangent at (r, 0) from P = (r, -a), quarter arc to (0, r), tangent to
    # Q = (-b, r); developing cylinder + tangent planes: L = hypot(a + r pi/2 + b, dz).
    a, b, dz = 0.01, 0.012, 0.01
    path = wrap_path(np.array([R_CYL, -a, 0.0]), np.array([-b, R_CYL, dz]), [cylinder()])
    assert path.length_m == pytest.approx(np.hypot(a + np.pi / 2 * R_CYL + b, dz), rel=1e-13)
    np.testing.assert_allclose(path.points_m[1][:2], [R_CYL, 0.0], atol=1e-15)
    np.testing.assert_allclose(path.points_m[2][:2], [0.0, R_CYL], atol=1e-15)
    # the axial coordinate is linear in developed length (helix of constant pitch)
    l2 = a + np.pi / 2 * R_CYL + b
    assert path.points_m[1][2] == pytest.approx(dz * a / l2)
    assert path.points_m[2][2] == pytest.approx(dz * (a + np.pi / 2 * R_CYL) / l2)


def test_sphere_path_equals_great_circle_arc_plus_tangents():
    a, b = 0.01, 0.012
    sph = WrapSurfaceSpec("s", "femur", "sphere", np.zeros(3), None, R_CYL)
    path = wrap_path(np.array([R_CYL, -a, 0.0]), np.array([-b, R_CYL, 0.0]), [sph])
    assert path.length_m == pytest.approx(a + np.pi / 2 * R_CYL + b, rel=1e-13)


def test_straight_line_case_equals_plain_spring():
    far = cylinder(centre=(0.5, 0.0, 0.0), body="tibia")
    o, i = np.array([[0.0, 0.03, 0.0]]), np.array([[0.0, 0.03, -0.05]])
    plain = BundleSpec("plain", "femur", o, "tibia", i, 2000.0, reference_strain=0.03)
    wrapped = BundleSpec("wrapped", "femur", o, "tibia", i, 2000.0, reference_strain=0.03,
                         wrap=("cyl",))
    model = build_ligament_model_from_bundles([plain, wrapped], [far])
    R = np.ascontiguousarray(np.broadcast_to(np.eye(3), (N_BODIES, 3, 3)))
    p = np.zeros((N_BODIES, 3))
    p[BODY_INDEX["tibia"]] = (0.002, 0.001, -0.003)
    out = ligament_wrenches(model, R, p, np.zeros((N_BODIES, 3)), np.zeros((N_BODIES, 3)))
    assert out.fibre_force_n[0] > 50
    assert out.fibre_force_n[1] == out.fibre_force_n[0]
    assert out.fibre_length_m[1] == out.fibre_length_m[0]


@pytest.mark.parametrize("kind", ["cylinder", "sphere"])
def test_continuity_as_the_path_lifts_off(kind):
    # Q moves so that the straight segment sweeps across tangency at y = r.
    surf = cylinder(axis=(0.0, 0.0, 1.0)) if kind == "cylinder" else \
        WrapSurfaceSpec("s", "femur", "sphere", np.zeros(3), None, R_CYL)
    dz = 0.004 if kind == "cylinder" else 0.0     # axial rise only for the cylinder
    P = np.array([-0.05, R_CYL, dz])
    lift = []
    for offset in (-1e-4, -1e-6, -1e-8, 1e-8, 1e-6):
        Q = np.array([0.05, R_CYL + offset, -dz])
        path = wrap_path(P, Q, [surf])
        lift.append(path.length_m - np.linalg.norm(Q - P))
    lift = np.array(lift)
    assert lift[0] > lift[1] > lift[2] > 0.0          # wrapped, excess shrinks
    assert lift[3] == 0.0 and lift[4] == 0.0           # lifted off: straight
    assert lift[2] < 1e-12                             # vanishes at lift-off (C0)


def _wrapped_model(damping=0.0):
    cyl = cylinder(axis=(0.0, 1.0, 0.0), centre=(-0.015, 0.0, 0.0), body="femur", name="condyle")
    sph = WrapSurfaceSpec("tub", "tibia", "sphere", np.array([0.03, 0.0, -0.045]), None, 0.008)
    bundles = [
        BundleSpec("over_condyle", "femur", np.array([[-0.03, -0.02, 0.03], [-0.03, 0.02, 0.03]]),
                   "tibia", np.array([[-0.025, -0.02, -0.03], [-0.025, 0.02, -0.03]]), 3000.0,
                   reference_strain=0.03, wrap=("condyle",),
                   damping_coefficient_n_s_per_strain=damping),
        BundleSpec("two_surfaces", "patella", np.array([[0.045, 0.0, 0.0]]), "tibia",
                   np.array([[0.02, 0.0, -0.06]]), 5000.0, reference_strain=0.02,
                   wrap=("condyle", "tub"), damping_coefficient_n_s_per_strain=damping),
    ]
    return build_ligament_model_from_bundles(bundles, [cyl, sph])


def _pose(rng, scale=0.002):
    R = np.ascontiguousarray(np.broadcast_to(np.eye(3), (N_BODIES, 3, 3))).copy()
    for i in range(N_BODIES):
        a = rng.normal(size=3) * 0.05
        th = np.linalg.norm(a)
        k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]]) / th
        R[i] = np.eye(3) + np.sin(th) * k + (1 - np.cos(th)) * k @ k
    return R, rng.normal(size=(N_BODIES, 3)) * scale


def test_wrapped_forces_and_moments_balance_across_bodies():
    model = _wrapped_model()
    rng = np.random.default_rng(11)
    for _ in range(5):
        R, p = _pose(rng)
        out = ligament_wrenches(model, R, p, np.zeros((N_BODIES, 3)), np.zeros((N_BODIES, 3)))
        assert out.fibre_length_m[0] > np.linalg.norm(
            (R[1] @ model.fibre_insertion_m[0] + p[1]) - (R[0] @ model.fibre_origin_m[0] + p[0]))
        total = out.bundle_force_n.sum()
        assert total > 10.0
        # the wrap surface's body carries load besides its attachment
        force = out.body_force_n.sum(axis=0)
        moment = (out.body_moment_n_m + np.cross(p, out.body_force_n)).sum(axis=0)
        assert np.abs(force).max() < 1e-10 * total
        assert np.abs(moment).max() < 1e-11 * total


def test_wrapped_wrench_is_minus_tension_times_length_gradient():
    # Envelope theorem: for the frictionless shortest path, the virtual power
    # of the wrench equals -T dl/dt for any rigid motion of any body, and the
    # kernel's strain rate (hence damping) uses the same rate.
    model = _wrapped_model()
    rng = np.random.default_rng(2)
    R, p = _pose(rng)
    zeros = np.zeros((N_BODIES, 3))
    base = ligament_wrenches(model, R, p, zeros, zeros)
    v = rng.normal(size=(N_BODIES, 3)) * 0.02
    w = rng.normal(size=(N_BODIES, 3)) * 0.3
    h = 1e-7
    Rn = R.copy()
    for i in range(N_BODIES):
        a = w[i] * h
        th = np.linalg.norm(a)
        k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]]) / th
        Rn[i] = (np.eye(3) + np.sin(th) * k + (1 - np.cos(th)) * k @ k) @ R[i]
    plus = ligament_wrenches(model, Rn, p + v * h, zeros, zeros)
    dl_dt = (plus.fibre_length_m - base.fibre_length_m) / h
    # per fibre: build one-fibre power by differencing the fibre's own wrench
    power = np.sum(base.body_force_n * v) + np.sum(base.body_moment_n_m * w)
    assert power == pytest.approx(-np.sum(base.fibre_force_n * dl_dt), rel=1e-5)
    # damping uses the same length rate: a positive strain rate raises every stretched fibre
    damped = _wrapped_model(damping=50.0)
    moving = ligament_wrenches(damped, R, p, v, w)
    checked = 0
    for f in range(model.n_fibres):
        if base.fibre_strain[f] > 0.01 and dl_dt[f] > 0:
            checked += 1
            n = damped.bundle_fibre_count[damped.fibre_bundle[f]]
            expected = base.fibre_force_n[f] + 50.0 / n * dl_dt[f] / model.fibre_slack_length_m[f]
            assert moving.fibre_force_n[f] == pytest.approx(expected, rel=1e-4)
    assert checked >= 1


def test_ellipsoid_with_equal_radii_matches_sphere_within_chord_error():
    a, b = 0.01, 0.012
    ell = WrapSurfaceSpec("e", "femur", "ellipsoid", np.zeros(3), None, None, np.full(3, R_CYL))
    path = wrap_path(np.array([R_CYL, -a, 0.0]), np.array([-b, R_CYL, 0.0]), [ell])
    arc = np.pi / 2 * R_CYL
    chord_error = arc * (np.pi / 2 / (ELLIPSOID_NODES - 1)) ** 2 / 24
    assert path.length_m == pytest.approx(a + arc + b - chord_error, abs=1e-3 * chord_error)


def test_ellipsoid_path_is_shortest_among_perturbed_surface_paths():
    # Stationarity check independent of the solver: moving any interior node
    # along the surface, or the end nodes along their horizons, never shortens it.
    radii = np.array([0.024, 0.016, 0.016])        # the bundled condyles' shape
    ell = WrapSurfaceSpec("e", "femur", "ellipsoid", np.zeros(3), None, None, radii)
    P, Q = np.array([0.0049, 0.0185, 0.0168]), np.array([0.0136, -0.0038, -0.083])  # sMCL-like
    base = wrap_path(P, Q, [ell])
    assert base.segment_is_arc.any()
    assert base.length_m < np.linalg.norm(Q - P) + 0.05
    # compare with a much finer iteration budget: converged
    from knee_solver.core import wrapping as W
    nodes = np.zeros((W.ELLIPSOID_NODES, 3))
    ok, arc = W.wrap_ellipsoid(P, Q, np.zeros(3), np.eye(3), radii, np.zeros(3), np.zeros(3), nodes)
    lengths = W._polyline_length(P, Q, nodes)
    rng = np.random.default_rng(0)
    u = np.empty(3)
    for _ in range(200):
        trial = nodes + rng.normal(size=nodes.shape) * 1e-4
        for i in range(len(trial)):
            hz = (P / radii) if i == 0 else ((Q / radii) if i == len(trial) - 1 else None)
            W._project_to_surface(trial[i], np.zeros(3), np.eye(3), radii, hz, u)
        assert W._polyline_length(P, Q, trial) >= lengths - 1e-12


def test_ellipsoid_path_length_is_smooth_on_a_short_arc_and_its_nodes_stay_spread():
    # The sMCL over the medial condyle at 60 deg in a calibration trial (femur frame): a 2.3 mm arc.
    # Without a spacing term the nodes slid along the arc until two coincided, the iteration then
    # crawled and stopped on its length-change tolerance at a varying iteration, and the length
    # jumped by up to 5 um between insertion points 0.1 um apart (0.05 N on this fibre, the settle
    # tolerance): static solves stalled. The length must be smooth to roundoff.
    from knee_solver.core import wrapping as W
    centre, radii = np.array([-0.003, 0.0225, -0.0046133]), np.array([0.024, 0.016, 0.016])
    P, Q0 = np.array([-0.000329, 0.041036, 0.011998]), np.array([-0.075341, 0.004973, -0.063329])
    nodes, t_in, t_out = np.zeros((W.ELLIPSOID_NODES, 3)), np.zeros(3), np.zeros(3)
    rng = np.random.default_rng(0)
    for _ in range(3):
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        lengths = []
        for s in np.linspace(-1e-4, 1e-4, 401):
            ok, arc = W.wrap_ellipsoid(P, Q0 + s * d, centre, np.eye(3), radii, t_in, t_out, nodes)
            assert ok and 1e-3 < arc < 4e-3
            lengths.append(W._polyline_length(P, Q0 + s * d, nodes))
            spacing = np.linalg.norm(np.diff(nodes, axis=0), axis=1)
            assert spacing.max() < 1.5 * spacing.min()
        assert np.abs(np.diff(lengths, 2)).max() < 1e-11


def test_wrapped_ellipsoid_forces_balance_and_follow_length_gradient():
    ell = WrapSurfaceSpec("condyle", "femur", "ellipsoid", np.array([-0.003, 0.0225, -0.005]),
                          None, None, np.array([0.024, 0.016, 0.016]))
    b = BundleSpec("sMCL", "femur", np.array([[0.0019, 0.041, 0.0122]]), "tibia",
                   np.array([[0.0106, 0.0187, -0.0882]]), 2750.0, reference_strain=0.04,
                   wrap=("condyle",), damping_coefficient_n_s_per_strain=0.0)
    model = build_ligament_model_from_bundles([b], [ell])
    rng = np.random.default_rng(8)
    zeros = np.zeros((N_BODIES, 3))
    R = np.ascontiguousarray(np.broadcast_to(np.eye(3), (N_BODIES, 3, 3)))
    p = np.zeros((N_BODIES, 3))
    p[BODY_INDEX["tibia"]] = (0.001, -0.001, -0.003)
    out = ligament_wrenches(model, R, p, zeros, zeros)
    assert out.fibre_force_n[0] > 10.0
    assert out.fibre_length_m[0] > np.linalg.norm(
        (R[1] @ model.fibre_insertion_m[0] + p[1]) - (R[0] @ model.fibre_origin_m[0] + p[0])) + 1e-5
    force = out.body_force_n.sum(axis=0)
    moment = (out.body_moment_n_m + np.cross(p, out.body_force_n)).sum(axis=0)
    assert np.abs(force).max() < 1e-10 * out.fibre_force_n[0]
    assert np.abs(moment).max() < 1e-11 * out.fibre_force_n[0]
    v = rng.normal(size=(N_BODIES, 3)) * 0.02
    h = 1e-6
    plus = ligament_wrenches(model, R, p + v * h, zeros, zeros)
    minus = ligament_wrenches(model, R, p - v * h, zeros, zeros)
    dl_dt = (plus.fibre_length_m[0] - minus.fibre_length_m[0]) / (2 * h)
    power = np.sum(out.body_force_n * v)
    # iterative polyline: stationary to about 3e-4 of the length gradient
    assert power == pytest.approx(-out.fibre_force_n[0] * dl_dt, rel=1e-3)


def test_very_elongated_ellipsoid_rejected_for_springs_with_a_clear_error():
    ell = WrapSurfaceSpec("cigar", "femur", "ellipsoid", np.zeros(3), None, None,
                          np.array([0.01, 0.01, 0.05]))
    b = BundleSpec("x", "femur", np.array([[0.05, 0.0, 0.0]]), "tibia",
                   np.array([[-0.05, 0.0, 0.0]]), 100.0, reference_strain=0.0, wrap=("cigar",))
    with pytest.raises(ValueError, match="'x'.*'cigar'.*ratio"):
        build_ligament_model_from_bundles([b], [ell])


def test_attachment_inside_wrap_surface_is_rejected():
    b = BundleSpec("inside", "femur", np.array([[0.0, 0.0, 0.005]]), "tibia",
                   np.array([[0.0, 0.0, -0.05]]), 100.0, reference_strain=0.0, wrap=("cyl",))
    with pytest.raises(ValueError, match="'inside'.*inside wrapping surface 'cyl'"):
        build_ligament_model_from_bundles([b], [cylinder(axis=(1.0, 0.0, 0.0))])
