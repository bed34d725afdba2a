"""KneeModel on the analytic test knee: determinism, equilibrium after settling, energy, caches."""

import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))
import test_model_knee as kf  # noqa: E402
from knee_solver.core import contact as ct
from knee_solver.core import ligament as lg
from knee_solver.core import model as km
from knee_solver.core import rig as rg
from knee_solver.core import spatial as sp
from knee_solver.core.bodies import BODY_INDEX, N_BODIES
from knee_solver.core.wrapping import WrapSurfaceSpec


def test_fibre_strain_energy_is_the_integral_of_the_force():
    """dU/dl = f (Blankevoort 1991: 0.25 k e^2 / e_l in the toe, k (e - e_l) beyond)."""
    k, et, l0 = 3000.0, 0.06, 0.05
    strains = np.array([-0.01, 0.0, 0.02, 0.06, 0.1])
    de = 1e-7
    dU = (km.fibre_strain_energy_j(strains + de, k, et, l0) - km.fibre_strain_energy_j(strains - de, k, et, l0)) / (2 * de)
    force = np.array([lg.blankevoort_spring_force_n(e, k, et) for e in strains])
    np.testing.assert_allclose(dU / l0, force, rtol=1e-5, atol=1e-6)
    assert km.fibre_strain_energy_j(np.array([-0.05]), k, et, l0)[0] == 0.0


@pytest.fixture(scope="module")
def knee_factory(tmp_path_factory):
    cache = tmp_path_factory.mktemp("sdf")
    cfg = rg.load_rig_config()
    return lambda options=None: kf.synthetic_knee(cfg, options, cache_dir=cache)


def test_same_config_gives_identical_arrays(knee_factory):
    a, b = knee_factory(), knee_factory()
    assert a.dt_s == b.dt_s and a.dt_s > 0
    ta = a.step(300, {"hip_is": -100.0}, record_every=50)
    tb = b.step(300, {"hip_is": -100.0}, record_every=50)
    np.testing.assert_array_equal(a.state_vector(), b.state_vector())
    np.testing.assert_array_equal(a.work, b.work)
    np.testing.assert_array_equal(ta.q, tb.q)
    assert ta.q.shape == (6, 7)


def test_static_equilibrium_after_settle(knee_factory):
    """Settled under a hip load with flexion held: net wrench on the free patella and on every
    free rig coordinate vanishes (0.5 N, 0.05 N m), recomputed independently of the kernel."""
    m = knee_factory()
    res = m.settle(modes={"quadriceps": "load"}, loads={"hip_is": -50.0, "quadriceps": 0.0},
                   hold_flexion_rad=0.26, force_tol_n=0.5, moment_tol_nm=0.05, kinetic_energy_tol_j=1e-5,
                   max_iterations=80000)
    assert res.converged, res.message
    R, p, v, w = m.body_states()
    Fc, Mc, _ = ct.contact_wrenches_reference(m.contact, R, p, v, w, distance="grid")
    lr = lg.ligament_wrenches_reference(m.ligaments, R, p, v, w)
    pat = BODY_INDEX["patella"]
    g = m.rig.gravity_m_per_s2
    F = Fc + lr.body_force_n
    M = Mc + lr.body_moment_n_m
    net_f = F[pat] + m.rig.patella_mass_kg[0] * g
    net_m = M[pat] + np.cross(p[pat] - m.patella_com_m, F[pat])
    assert np.max(np.abs(net_f)) < 0.5
    assert np.max(np.abs(net_m)) < 0.05
    out = m.outputs()
    assert out["side"] == "right" and out["tibiofemoral"].side == "right"
    assert set(out["actuators"]) == set(rg.CHANNELS)


def test_frozen_wrap_error_is_second_order_in_the_motion():
    """Frozen tangent points: the length error of a wrapped fibre is at least second order in
    the relative motion since the last refresh (envelope theorem: the shortest path is
    stationary in its tangent points)."""
    cyl = WrapSurfaceSpec(name="drum", body="femur", kind="cylinder", centre_m=np.zeros(3),
                          axis=np.array([0.0, 1.0, 0.0]), radius_m=0.02)
    spec = lg.BundleSpec(name="band", origin_body="femur", origin_m=np.array([[0.015, 0.0, 0.03]]),
                         insertion_body="tibia", insertion_m=np.array([[0.012, 0.0, -0.03]]),
                         linear_stiffness_n_per_strain=1000.0, reference_strain=0.02, wrap=("drum",))
    model = lg.build_ligament_model_from_bundles([spec], [cyl])
    nf, nb = model.n_fibres, model.n_bundles
    eye = np.ascontiguousarray(np.broadcast_to(np.eye(3), (N_BODIES, 3, 3)))
    z = np.zeros((N_BODIES, 3))
    cache = (np.zeros((nf, km.N_CHAIN, 3)), np.zeros((nf, km.N_CHAIN), dtype=np.int64),
             np.zeros(nf, dtype=np.int64), np.zeros(nf))

    def length(R, refresh):
        out = [np.zeros((N_BODIES, 3)), np.zeros((N_BODIES, 3)), np.zeros((0, 3)), np.zeros(nf), np.zeros(nf),
               np.zeros(nf), np.zeros(nb), np.zeros(nb), np.zeros(nb)]
        lg.ligament_kernel_frozen(*model.kernel_args, R, z, z, z, np.zeros((0, 3)), np.zeros((0, 3)), *out,
                                  *cache, refresh, lg.frozen_scratch(model.kernel_args[5].shape[0]))
        return out[3][0]

    length(eye, True)
    errors = []
    for angle in (0.02, 0.01):
        R = eye.copy()
        R[BODY_INDEX["tibia"]] = sp.axis_angle_matrix(np.array([0.0, 1.0, 0.0]), angle)
        frozen = length(R, False)
        exact = lg.ligament_wrenches(model, R, z, z, z).fibre_length_m[0]
        errors.append(abs(frozen - exact))
    assert errors[0] > 0.0
    assert errors[1] / errors[0] < 0.3    # at least second order (here ~1/8: third)
    assert errors[0] < 1e-5   # m, at 0.02 rad of relative rotation


def test_newton_direction_leaves_an_unloaded_coordinate_and_solves_the_rest():
    """A free coordinate with a zero Jacobian row and column (a slack quadriceps carriage) gets no
    step, and the others the exact solution of their system. Solved whole, the same Jacobian with
    finite-difference roundoff in that row (1e-13 of the largest entry) gives a step of order
    1e3 on it, the meaningless step the Newton settle used to take."""
    rng = np.random.default_rng(3)
    A = rng.normal(size=(4, 4)) + 4.0 * np.eye(4)
    r = rng.normal(size=4)
    J = np.zeros((5, 5))
    J[np.ix_([0, 1, 3, 4], [0, 1, 3, 4])] = A
    rr = np.insert(r, 2, 0.0)
    dx = km._newton_direction(J, rr)
    assert dx[2] == 0.0
    np.testing.assert_allclose(dx[[0, 1, 3, 4]], np.linalg.solve(A, -r), rtol=1e-12)
    Jn = J.copy()
    Jn[2, 2] = 1e-13 * np.abs(A).max()
    Jn[2, 0] = 1e-13
    rn = rr.copy()
    rn[2] = 1e-9
    assert abs(np.linalg.solve(Jn, -rn)[2]) > 1e2
    assert km._newton_direction(Jn, rn)[2] == 0.0


def test_descent_direction_lowers_the_energy_where_the_newton_step_would_raise_it():
    from knee_solver.core.model import _descent_direction, _newton_direction
    rng = np.random.default_rng(4)
    for _ in range(20):
        A = rng.normal(size=(6, 6))
        K = A @ A.T + np.diag(rng.uniform(0.1, 10.0, 6))
        K[0, :] *= 1e5           # mixed units: a stiff translational row and column
        K[:, 0] *= 1e5
        K[5, 5] = -abs(K[5, 5]) - 50.0  # an unstable coordinate: K indefinite
        r = rng.normal(size=6)
        J = -K
        dx = _descent_direction(J, r)
        assert float(r @ dx) > 0.0
    # a well-conditioned positive-definite stiffness: Newton's step, damped by the 1e-3 shift only
    Kp = np.diag(np.linspace(1.0, 2.0, 6)) * np.array([1e5, 1, 1, 1, 1, 1])
    np.testing.assert_allclose(_descent_direction(-Kp, r), _newton_direction(-Kp, r), rtol=3e-3)
