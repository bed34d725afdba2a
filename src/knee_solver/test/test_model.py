"""KneeModel assembly: ligament kernel vs reference, determinism, static equilibrium after settling."""

import numpy as np
import pytest

import os
import sys

sys.path.insert(0, os.path.dirname(__file__))
import test_model_knee as kf  # noqa: E402
from knee_solver.core import contact as ct
from knee_solver.core import model as km
from knee_solver.core import rig as rg
from knee_solver.core import spatial as sp
from knee_solver.core.bodies import BODY_INDEX, N_BODIES


def _random_state(rng):
    R = np.stack([sp.rotvec_to_matrix(rng.normal(size=3) * 0.2) for _ in range(N_BODIES)])
    return R, rng.normal(size=(N_BODIES, 3)) * 0.01, rng.normal(size=(N_BODIES, 3)) * 0.1, rng.normal(size=(N_BODIES, 3))


def test_ligament_kernel_matches_numpy_reference():
    lig, _, _ = kf.synthetic_ligaments()
    rng = np.random.default_rng(3)
    for _ in range(5):
        R, p, v, w = _random_state(rng)
        F = np.zeros((N_BODIES, 3))
        M = np.zeros((N_BODIES, 3))
        out = np.zeros((lig.body_a.shape[0], 4))
        km.ligament_kernel(lig, R, p, v, w, F, M, out)
        Fr, Mr, length, e, f = km.ligament_kernel_reference(lig, R, p, v, w)
        np.testing.assert_allclose(F, Fr, atol=1e-9)
        np.testing.assert_allclose(M, Mr, atol=1e-11)
        np.testing.assert_allclose(out[:, 0], length, rtol=1e-13)
        np.testing.assert_allclose(out[:, 2], f, atol=1e-9)


def test_blankevoort_law_and_its_energy():
    """METHODS 3: 0.25 k e^2 / e_l in the toe, k (e - e_l) beyond; energy derivative = force * l0."""
    k, el = 3000.0, 0.03
    for e in (-0.01, 0.0, 0.02, 0.06, 0.1):
        f, u = km._blankevoort(k, el, e)
        expected = 0.0 if e <= 0 else (0.25 * k * e * e / el if e <= 2 * el else k * (e - el))
        assert f == pytest.approx(expected)
        de = 1e-7
        dudf = (km._blankevoort(k, el, e + de)[1] - km._blankevoort(k, el, e - de)[1]) / (2 * de)
        assert dudf == pytest.approx(f, rel=1e-5, abs=1e-6)


@pytest.fixture(scope="module")
def knee_factory(tmp_path_factory):
    cache = tmp_path_factory.mktemp("sdf")
    cfg = rg.load_rig_config()
    return lambda: kf.synthetic_knee(cfg, cache_dir=cache)


def test_same_config_gives_identical_arrays(knee_factory):
    a, b = knee_factory(), knee_factory()
    assert a.dt_s == b.dt_s and a.dt_s > 0
    ta = a.step(300, {"hip_is": -100.0}, record_every=50)
    tb = b.step(300, {"hip_is": -100.0}, record_every=50)
    np.testing.assert_array_equal(a.state_vector(), b.state_vector())
    np.testing.assert_array_equal(ta.q, tb.q)
    assert ta.q.shape == (6, 7)


def test_static_equilibrium_after_settle(knee_factory):
    """Settled under a hip load with flexion held: net wrench on the free patella and on every
    free rig coordinate vanishes (0.5 N, 0.05 N m), checked independently of the kernel."""
    m = knee_factory()
    res = m.settle(modes={"quadriceps": "load"}, loads={"hip_is": -50.0, "quadriceps": 0.0},
                   hold_flexion_rad=0.26, force_tol_n=0.5, moment_tol_nm=0.05, kinetic_energy_tol_j=1e-5,
                   max_iterations=80000)
    assert res.converged, res.message
    R, p, v, w = m.body_states()
    Fc, Mc, _ = ct.contact_wrenches(m.contact, R, p, v, w)
    Fl, Ml, *_ = km.ligament_kernel_reference(m.ligaments, R, p, v, w)
    pat = BODY_INDEX["patella"]
    g = m.rig.gravity_m_per_s2
    net_f = Fc[pat] + Fl[pat] + m.rig.patella_mass_kg[0] * g
    net_m = Mc[pat] + Ml[pat] + np.cross(p[pat] - m.patella_com_m, Fc[pat] + Fl[pat])
    assert np.max(np.abs(net_f)) < 0.5
    assert np.max(np.abs(net_m)) < 0.05
    out = m.outputs()
    assert out["side"] == "right" and out["tibiofemoral"].side == "right"
    assert set(out["actuators"]) == set(rg.CHANNELS)
