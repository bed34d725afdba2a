"""Tests of probabilistic.core.sampling."""

import numpy as np
import pytest
from scipy.special import ndtr

from probabilistic.core.distributions import InputSet, Normal, StudyInput, Uniform
from probabilistic.core.sampling import common_random_numbers, lhs_uniform, sample

from prob_cases import normal_inputs


def test_mckay_1979_lhs_one_point_per_stratum():
    n = 50
    s = sample(normal_inputs(), n, rng=np.random.default_rng(1), method="lhs")
    bins = np.floor(ndtr(s.u) * n).astype(int)
    for k in range(s.u.shape[1]):
        assert sorted(bins[:, k]) == list(range(n))
    p = lhs_uniform(np.random.default_rng(2), 7, 3)
    assert np.all((p > 0) & (p < 1))


def test_lhs_columns_are_independently_permuted():
    p = lhs_uniform(np.random.default_rng(3), 200, 2)
    order = np.argsort(p, axis=0)
    assert not np.array_equal(order[:, 0], order[:, 1])
    assert abs(np.corrcoef(p.T)[0, 1]) < 0.25


def test_lhs_estimates_the_mean_better_than_mc():
    rng = np.random.default_rng(4)
    inputs = InputSet((StudyInput("a", Normal(0.0, 1.0)),))
    err = {m: np.std([sample(inputs, 20, rng=rng, method=m).x.mean() for _ in range(200)]) for m in ("mc", "lhs")}
    assert err["lhs"] < 0.5 * err["mc"]


def test_sampling_is_a_function_of_the_seed():
    a = sample(normal_inputs(), 10, rng=np.random.default_rng(9), method="mc")
    b = sample(normal_inputs(), 10, rng=np.random.default_rng(9), method="mc")
    c = sample(normal_inputs(), 10, rng=np.random.default_rng(10), method="mc")
    assert np.array_equal(a.x, b.x) and np.array_equal(a.u, b.u)
    assert not np.array_equal(a.x, c.x)
    np.testing.assert_allclose(normal_inputs().to_standard(a.x), a.u, atol=1e-12)
    assert a.x.shape == (10, 3) and a.x.flags.c_contiguous


def test_common_random_numbers_share_the_draws():
    design_a = InputSet((StudyInput("shift_m", Normal(0.0, 0.001)), StudyInput("tilt", Uniform(-1.0, 1.0))))
    design_b = InputSet((StudyInput("shift_m", Normal(0.002, 0.001)), StudyInput("tilt", Uniform(-1.0, 1.0))))
    u = sample(design_a, 100, rng=np.random.default_rng(5), method="lhs").u
    xa, xb = common_random_numbers(u, design_a, design_b)
    np.testing.assert_allclose(xb[:, 0] - xa[:, 0], 0.002, atol=1e-15)
    np.testing.assert_array_equal(xa[:, 1], xb[:, 1])


def test_bad_arguments():
    with pytest.raises(ValueError, match="method"):
        sample(normal_inputs(), 5, rng=np.random.default_rng(0), method="sobol")
    with pytest.raises(ValueError, match="n_trials"):
        sample(normal_inputs(), 0, rng=np.random.default_rng(0))
    with pytest.raises(TypeError, match="Generator"):
        sample(normal_inputs(), 5, rng=0)
