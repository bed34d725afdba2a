"""Central difference, stable increment, mass scaling and dynamic relaxation."""

import numpy as np
import pytest

from knee_solver.core import integrator as it


def _run(M, K, C, f, u0, v0, dt, n):
    u = np.zeros((n + 1, len(u0)))
    vh = np.zeros((n, len(u0)))
    it.integrate_linear_system(M, K, C, f, u0, v0, dt, n, u, vh)
    return u, vh


def test_undamped_spring_mass_energy_stays_bounded():
    """Central difference conserves a modified energy: no drift over 1000 periods."""
    m, k = 2.0, 800.0
    omega = np.sqrt(k / m)
    dt = 0.2 * 2 / omega
    n = int(1000 * 2 * np.pi / omega / dt)
    u, vh = _run(np.array([[m]]), np.array([[k]]), np.zeros((1, 1)), np.zeros(1), np.array([0.01]), np.zeros(1), dt, n)
    v_int = 0.5 * (vh[1:] + vh[:-1])[:, 0]
    energy = 0.5 * m * v_int ** 2 + 0.5 * k * u[1:-1, 0] ** 2
    e0 = 0.5 * k * 0.01 ** 2
    assert np.max(np.abs(energy - e0)) / e0 < 0.05  # bounded oscillation, O((omega dt)^2)
    first, last = energy[: n // 10], energy[-n // 10:]
    assert abs(last.mean() - first.mean()) / e0 < 1e-3  # no secular drift


def test_central_difference_is_second_order_in_dt():
    m, k = 1.0, 100.0
    omega = np.sqrt(k / m)
    T = 1.0
    errs = []
    for n in (400, 800, 1600):
        dt = T / n
        u, _ = _run(np.array([[m]]), np.array([[k]]), np.zeros((1, 1)), np.zeros(1), np.array([1.0]), np.zeros(1), dt, n)
        errs.append(abs(u[-1, 0] - np.cos(omega * T)))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    np.testing.assert_allclose(orders, 2.0, atol=0.05)


def test_stable_increment_matches_two_over_omega_max():
    M = np.diag([1.0, 2.0, 0.5])
    K = np.array([[300.0, -100.0, 0.0], [-100.0, 250.0, -150.0], [0.0, -150.0, 150.0]])
    lam = np.linalg.eigvals(np.linalg.solve(M, K)).real
    inc = it.stable_increment(M, K, safety=1.0)
    assert inc.dt_critical_s == pytest.approx(2.0 / np.sqrt(lam.max()), rel=1e-12)
    # and it is the real limit: just above it diverges, just below stays bounded
    for factor, bounded in ((0.99, True), (1.01, False)):
        u, _ = _run(M, K, np.zeros((3, 3)), np.zeros(3), np.array([1e-3, 0, 0]), np.zeros(3),
                    factor * inc.dt_critical_s, 20000)
        assert (np.max(np.abs(u)) < 1.0) == bounded


def test_damping_lowers_the_stable_increment():
    M = np.array([[1.0]])
    K = np.array([[100.0]])
    C = np.array([[4.0]])  # xi = 0.2
    inc = it.stable_increment(M, K, C, safety=1.0)
    assert inc.damping_ratio == pytest.approx(0.2)
    assert inc.dt_critical_s == pytest.approx(2 / 10.0 * (np.sqrt(1.04) - 0.2), rel=1e-12)


def test_mass_scaling_reaches_the_target_and_reports_added_mass():
    M = np.diag([10.0, 0.01, 1.0])
    K = np.array([[1e4, -1e4, 0.0], [-1e4, 2e4, -1e4], [0.0, -1e4, 1e4]])
    base = it.stable_increment(M, K)
    target = 5 * base.dt_s
    ms = it.mass_scaling(M, K, dt_target_s=target)
    assert ms.increment.dt_s >= target * (1 - 1e-9)
    assert ms.added_mass[1] > 0 and np.all(ms.added_mass >= 0)
    assert it.stable_increment(M + np.diag(ms.added_mass), K).dt_s >= target * (1 - 1e-9)


def test_dynamic_relaxation_reaches_the_analytic_equilibrium():
    """Two masses, three springs, gravity-like loads: u* = K^-1 f."""
    M = np.diag([1.0, 3.0])
    K = np.array([[3000.0, -1000.0], [-1000.0, 1500.0]])
    f = np.array([10.0, -20.0])
    u = np.zeros(2)
    v = np.zeros(2)
    state = np.zeros(2)
    dt = it.stable_increment(M, K).dt_s
    fi = np.array([0, 1], dtype=np.int64)
    mi = np.zeros(0, dtype=np.int64)
    res = it.dynamic_relaxation(lambda n: it.relax_linear_chunk(M, K, f, u, v, state, dt, n, 0.0, fi, mi),
                                force_tol_n=1e-6, moment_tol_nm=1.0, kinetic_energy_tol_j=1e-12,
                                max_iterations=100000)
    assert res.converged and res.success
    np.testing.assert_allclose(u, np.linalg.solve(K, f), rtol=1e-8)
    assert res.residual_force_n <= 1e-6


def test_dynamic_relaxation_reports_non_convergence():
    M = np.eye(1)
    K = np.array([[1.0]])
    u, v, state = np.zeros(1), np.zeros(1), np.zeros(2)
    res = it.dynamic_relaxation(
        lambda n: it.relax_linear_chunk(M, K, np.ones(1), u, v, state, 0.01, n, 0.0,
                                        np.array([0], dtype=np.int64), np.zeros(0, dtype=np.int64)),
        force_tol_n=1e-9, moment_tol_nm=1.0, kinetic_energy_tol_j=1e-12, max_iterations=50, check_every=10)
    assert not res.converged and res.iterations == 50 and "not converged" in res.message


def test_bad_matrices_are_named():
    with pytest.raises(ValueError, match="K: expected a square"):
        it.stable_increment(np.eye(2), np.eye(3))
    with pytest.raises(ValueError, match="safety"):
        it.stable_increment(np.eye(2), np.eye(2), safety=1.5)


def test_dynamic_relaxation_stops_a_limit_cycle_but_not_a_slow_creep():
    """stall_checks: a residual that cycles between 2 and 9 times the tolerance (a limit cycle:
    no 10 % gain on its best in 50 checks) stops after 50 checks past its best, reported as
    stalled; one that falls by 0.5 % per check (creeps) runs to convergence."""
    def cycling(n, state=[0]):
        state[0] += 1
        return 0.0, 2.0 + 7.0 * (state[0] % 5) / 4.0, 0.0

    res = it.dynamic_relaxation(cycling, force_tol_n=1.0, moment_tol_nm=1.0, kinetic_energy_tol_j=1.0,
                                max_iterations=200 * 200, check_every=200, stall_checks=50)
    assert not res.converged and res.message.startswith("stalled")
    assert res.iterations == 200 * 55        # its best (2x tolerance) first at check 5
    creep = iter(10.0 * 0.995 ** np.arange(1, 2000))

    def creeping(n):
        return 0.0, float(next(creep)), 0.0

    res = it.dynamic_relaxation(creeping, force_tol_n=1.0, moment_tol_nm=1.0, kinetic_energy_tol_j=1.0,
                                max_iterations=200 * 2000, check_every=200, stall_checks=50)
    assert res.converged, res.message
    with pytest.raises(ValueError):
        it.dynamic_relaxation(creeping, force_tol_n=1.0, moment_tol_nm=1.0, kinetic_energy_tol_j=1.0,
                              max_iterations=10, stall_checks=0)
