"""Tests of probabilistic.core.statistics against numpy/scipy."""

import numpy as np
import pytest
from scipy import stats

from probabilistic.core.statistics import (correlations, cycle_average, drop_failed, slopes, summarize,
                                           welch_t_test)

RNG = np.random.default_rng(0)
X = RNG.normal(size=(200, 3))
Y = np.column_stack([2 * X[:, 0] + RNG.normal(size=200), -X[:, 1] + 0.5 * X[:, 2], RNG.normal(size=200)])


def test_summary_matches_numpy():
    s = summarize(Y)
    np.testing.assert_allclose(s.mean, Y.mean(axis=0))
    np.testing.assert_allclose(s.sd, Y.std(axis=0, ddof=1))
    np.testing.assert_allclose(s.lower, np.percentile(Y, 5, axis=0))
    np.testing.assert_allclose(s.upper, np.percentile(Y, 95, axis=0))


def test_pearson_correlations_match_scipy():
    r = correlations(X, Y)
    assert r.shape == (3, 3)
    for j in range(3):
        for k in range(3):
            assert r[j, k] == pytest.approx(stats.pearsonr(X[:, k], Y[:, j])[0], abs=1e-12)
    np.testing.assert_allclose(cycle_average(r), r.mean(axis=0))
    np.testing.assert_allclose(cycle_average(r, absolute=True), np.abs(r).mean(axis=0))
    assert r[0, 0] > 0.8 and r[1, 1] < -0.7


def test_slopes_match_linregress():
    res = slopes(X, Y, 1)
    for k in range(3):
        ref = stats.linregress(X[:, k], Y[:, 1])
        assert res.slope[k] == pytest.approx(ref.slope, abs=1e-12)
        assert res.intercept[k] == pytest.approx(ref.intercept, abs=1e-12)
        assert res.r2[k] == pytest.approx(ref.rvalue ** 2, abs=1e-12)


def test_welch_t_test_matches_scipy():
    a = RNG.normal(0.0, 1.0, size=(40, 13))
    b = RNG.normal(0.3, 2.5, size=(25, 13))
    res = welch_t_test(a, b, points=range(0, 13, 2))
    ref = stats.ttest_ind(a[:, ::2], b[:, ::2], equal_var=False)
    np.testing.assert_allclose(res.t, ref.statistic, rtol=1e-12)
    np.testing.assert_allclose(res.p_value, ref.pvalue, rtol=1e-10)
    np.testing.assert_array_equal(res.points, np.arange(0, 13, 2))


def test_drop_failed_rows():
    y = Y.copy()
    y[[3, 7], 1] = np.nan
    x2, y2 = drop_failed(X, y)
    assert x2.shape == (198, 3) and not np.isnan(y2).any()


def test_shape_errors():
    with pytest.raises(ValueError, match="same number of trials"):
        correlations(X, Y[:10])
    with pytest.raises(ValueError, match="point 5 out of range"):
        slopes(X, Y, 5)
