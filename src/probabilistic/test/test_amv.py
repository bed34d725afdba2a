"""Tests of probabilistic.core.amv (Wu, Millwater & Cruse 1990) against exact, Monte Carlo and OpenTURNS."""

import numpy as np
import pytest
from scipy.special import ndtri

from probabilistic.core.amv import amv
from probabilistic.core.distributions import InputSet, LogNormal, Normal, StudyInput, Uniform
from probabilistic.core.sampling import sample
from probabilistic.core.statistics import summarize

from prob_cases import LINEAR_A, LINEAR_B, linear_model, mild_model, normal_inputs

LEVELS = (0.05, 0.5, 0.95)


def test_linear_response_amv_is_exact():
    inputs = normal_inputs()
    res = amv(linear_model, inputs, levels=LEVELS)
    sd = np.linalg.norm(LINEAR_A, axis=0)  # output SD per point (inputs scaled to unit SD)
    exact = LINEAR_B[None, :] + ndtri(np.array(LEVELS))[:, None] * sd[None, :]
    np.testing.assert_allclose(res.quantiles, exact, atol=1e-9)
    np.testing.assert_allclose(res.mv_quantiles, exact, atol=1e-9)
    np.testing.assert_allclose(res.importance_factors, (LINEAR_A / sd).T ** 2, atol=1e-12)
    np.testing.assert_allclose(res.importance_factors.sum(axis=1), 1.0)
    # n + 1 shared gradient trials, then one MPP trial per point and level.
    assert res.n_trials == 3 + 1 + 3 * 3
    assert res.trials_x.shape == (13, 3) and res.trials_y.shape == (13, 3)


def test_curve_points_reuse_the_gradient_trials():
    inputs = normal_inputs()
    full = amv(linear_model, inputs)
    for j in range(3):
        single = amv(lambda x, j=j: linear_model(x)[:, j], inputs)
        np.testing.assert_allclose(full.quantiles[:, j], single.quantiles[:, 0], atol=1e-12)
        np.testing.assert_allclose(full.importance_factors[j], single.importance_factors[0], atol=1e-12)


def test_mildly_nonlinear_response_amv_close_to_monte_carlo():
    inputs = normal_inputs()
    res = amv(mild_model, inputs, levels=(0.05, 0.95))
    mc = summarize(mild_model(sample(inputs, 200_000, rng=np.random.default_rng(0)).x))
    mc_q = np.array([mc.lower[0], mc.upper[0]])
    sd = mc.sd[0]
    # AMV within 3% of an output SD of the MC quantiles; the MV model is visibly worse.
    np.testing.assert_allclose(res.quantiles[:, 0], mc_q, atol=0.03 * sd)
    assert np.max(np.abs(res.mv_quantiles[:, 0] - mc_q)) > 2 * np.max(np.abs(res.quantiles[:, 0] - mc_q))
    assert res.n_trials == 3 + 1 + 2


def _sphere_extremum(g, beta, n_grid=200_001):
    """max (beta > 0) or min (beta < 0) of g on the circle |u| = |beta| in 2-D, by brute force."""
    theta = np.linspace(0.0, 2 * np.pi, n_grid)
    u = abs(beta) * np.column_stack([np.cos(theta), np.sin(theta)])
    v = g(u)
    return v.max() if beta > 0 else v.min()


def test_amv_plus_converges_to_the_most_probable_point():
    inputs = InputSet((StudyInput("u1", Normal(0.0, 1.0)), StudyInput("u2", Normal(0.0, 1.0))))

    def g(x):
        return x[:, 0] + 0.6 * x[:, 1] + 0.4 * x[:, 1] ** 2 - 0.2 * x[:, 0] * x[:, 1]

    plain = amv(g, inputs, levels=(0.05, 0.95), perturbation_sd=1e-4)
    plus = amv(g, inputs, levels=(0.05, 0.95), perturbation_sd=1e-4, amv_plus_iterations=60, tolerance=1e-8)
    assert plus.converged.all()
    # Pure AMV+ oscillates and drifts away at the lower level (concave about the MPP), the
    # hybrid mean value step does not.
    pure = amv(g, inputs, levels=(0.05,), perturbation_sd=1e-4, amv_plus_iterations=10, mpp_update="amv+")
    assert abs(pure.quantiles[0, 0] - _sphere_extremum(g, ndtri(0.05))) > 0.1
    for li, p in enumerate((0.05, 0.95)):
        target = _sphere_extremum(g, ndtri(p))
        assert plus.quantiles[li, 0] == pytest.approx(target, abs=1e-5)
        assert abs(plain.quantiles[li, 0] - target) > 10 * abs(plus.quantiles[li, 0] - target)
    np.testing.assert_allclose(np.linalg.norm(plus.mpp_u, axis=-1), abs(ndtri(0.95)), rtol=1e-12)
    assert plus.n_trials == plain.n_trials + int(plus.iterations.sum()) * 3


def test_non_normal_inputs_linearise_at_the_mean():
    inputs = InputSet((StudyInput("k", LogNormal(5000.0, 1500.0)), StudyInput("s", Uniform(-1.0, 1.0))))
    res = amv(lambda x: x[:, 0] * (1.0 + 0.1 * x[:, 1]), inputs, levels=(0.05, 0.95))
    np.testing.assert_allclose(res.trials_x[0], inputs.means)
    assert res.u_mean[0] > 0 and res.u_mean[1] == pytest.approx(0.0, abs=1e-12)
    mc = summarize(sample(inputs, 100_000, rng=np.random.default_rng(1)).x[:, :1] *
                   (1.0 + 0.1 * sample(inputs, 100_000, rng=np.random.default_rng(1)).x[:, 1:]))
    np.testing.assert_allclose(res.quantiles[:, 0], [mc.lower[0], mc.upper[0]], rtol=0.03)


def test_bad_arguments():
    with pytest.raises(ValueError, match="levels"):
        amv(linear_model, normal_inputs(), levels=(0.0, 0.5))
    with pytest.raises(ValueError, match="perturbation_sd"):
        amv(linear_model, normal_inputs(), perturbation_sd=0.0)
    with pytest.raises(ValueError, match="model must return"):
        amv(lambda x: np.zeros((1, 2)), normal_inputs())
