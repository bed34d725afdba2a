"""Cross-checks of probabilistic.core.amv and sampling against OpenTURNS (skipped without it)."""

import numpy as np
import pytest
from scipy.special import ndtri

from probabilistic.core.amv import amv
from probabilistic.core.distributions import InputSet, Normal, StudyInput
from probabilistic.core.sampling import sample
from probabilistic.core.statistics import summarize


ot = pytest.importorskip("openturns")

SMOOTH_MEANS = np.array([1.0, 2.0, 0.5])
SMOOTH_SDS = np.array([0.2, 0.3, 0.1])


def smooth(x):
    """A smooth, mildly nonlinear response of three normal inputs."""
    return x[:, 0] * x[:, 1] + np.sin(x[:, 2]) + 0.3 * x[:, 0] ** 2


def _ot_setup():
    dist = ot.JointDistribution([ot.Normal(float(m), float(s)) for m, s in zip(SMOOTH_MEANS, SMOOTH_SDS)])
    fun = ot.PythonFunction(3, 1, lambda v: [float(smooth(np.asarray(v)[None, :])[0])])
    return dist, fun


def _smooth_inputs():
    return InputSet(tuple(StudyInput(f"x{i}", Normal(m, s)) for i, (m, s) in enumerate(zip(SMOOTH_MEANS, SMOOTH_SDS))))


def test_openturns_form_agrees_with_amv_plus_mpp():
    """FORM at threshold z_0.95 (from AMV+) must find beta = 1.645 and the same importance factors."""
    res = amv(smooth, _smooth_inputs(), levels=(0.95,), perturbation_sd=1e-4, amv_plus_iterations=20,
              tolerance=1e-9)
    z95 = float(res.quantiles[0, 0])
    dist, fun = _ot_setup()
    y = ot.CompositeRandomVector(fun, ot.RandomVector(dist))
    event = ot.ThresholdEvent(y, ot.Greater(), z95)
    solver = ot.AbdoRackwitz()
    solver.setMaximumIterationNumber(200)
    solver.setStartingPoint(dist.getMean())
    form = ot.FORM(solver, event)
    form.run()
    result = form.getResult()
    assert result.getHasoferReliabilityIndex() == pytest.approx(ndtri(0.95), abs=1e-3)
    ot_if = np.array(result.getImportanceFactors())
    ours = (res.mpp_u[0, 0] / ndtri(0.95)) ** 2
    np.testing.assert_allclose(ours, ot_if, atol=2e-3)
    # The mean-value importance factors (plain AMV) are close for this mildly nonlinear response.
    np.testing.assert_allclose(res.importance_factors[0], ot_if, atol=0.05)


def test_openturns_monte_carlo_quantiles_agree_with_ours():
    n = 40_000
    ours = summarize(smooth(sample(_smooth_inputs(), n, rng=np.random.default_rng(3)).x))
    dist, fun = _ot_setup()
    ot.RandomGenerator.SetSeed(7)
    xs = np.array(dist.getSample(n))
    theirs = ot.Sample(smooth(xs)[:, None])
    sd = ours.sd[0]
    # Standard error of a 5% quantile ~ sqrt(p (1-p) / n) / pdf ~ 0.01 sd here; allow ~4 standard errors.
    assert ours.lower[0] == pytest.approx(theirs.computeQuantilePerComponent(0.05)[0], abs=0.04 * sd)
    assert ours.upper[0] == pytest.approx(theirs.computeQuantilePerComponent(0.95)[0], abs=0.04 * sd)
    amv_res = amv(smooth, _smooth_inputs(), levels=(0.05, 0.95))
    np.testing.assert_allclose(amv_res.quantiles[:, 0],
                               [theirs.computeQuantilePerComponent(p)[0] for p in (0.05, 0.95)], atol=0.05 * sd)
