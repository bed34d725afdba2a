"""Tests of calibration.core.annealing (Corana 1987, Goffe 1994)."""

from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import numpy as np
import pytest
from scipy.optimize import minimize

from annealing_cases import corana, judge, quadratic
from calibration.core.annealing import _adjust_step, anneal, anneal_multistart

JUDGE_LOCAL = (2.4986, -0.9826)  # the second (local) minimum, f = 20.482


def _same(a, b):
    assert np.array_equal(a.x, b.x)
    assert a.fun == b.fun
    assert a.nfev == b.nfev
    assert a.nit == b.nit
    assert a.status == b.status
    assert a.history == b.history
    assert np.array_equal(a.step, b.step)
    assert a.temperature == b.temperature


def test_corana_1987_function_4d_finds_global_minimum():
    result = anneal(corana, [1.0, 1.0, 1.0, 1.0], [[-10.0, 10.0]] * 4, T0=100.0, seed=0,
                    max_evals=200_000)
    assert result.success, result.message
    assert result.fun == 0.0
    assert np.all(np.abs(result.x) < 0.05)


def test_goffe_1994_judge_function_escapes_local_minimum():
    # A local optimizer started at the local minimum stays there ...
    local = minimize(judge, JUDGE_LOCAL, method="Nelder-Mead")
    assert local.fun == pytest.approx(20.4823, abs=1e-3)
    # ... annealing from the same point finds the global one.
    result = anneal(judge, JUDGE_LOCAL, [[-5.0, 5.0], [-5.0, 5.0]], T0=5.0, rt=0.5, seed=1)
    assert result.success, result.message
    assert result.fun == pytest.approx(16.0817, abs=1e-4)
    np.testing.assert_allclose(result.x, [0.8648, 1.2357], atol=2e-3)


def test_bounds_respected_and_out_of_bounds_trials_redrawn():
    seen = []

    def linear(x):
        seen.append(x.copy())
        return float(np.sum(x))  # minimum at the lower corner

    lower, upper = np.array([-1.0, 0.5, 2.0]), np.array([1.0, 3.0, 2.5])
    result = anneal(linear, [0.0, 1.0, 2.2], np.column_stack([lower, upper]), T0=1.0, seed=3,
                    max_evals=5000)
    pts = np.array(seen)
    assert np.all(pts >= lower) and np.all(pts <= upper)
    assert result.n_out_of_bounds > 0
    assert sum(h["n_out_of_bounds"] for h in result.history) <= result.n_out_of_bounds
    np.testing.assert_allclose(result.x, lower, atol=0.05)  # budget-limited run


def test_determinism_by_seed():
    kw = dict(T0=5.0, rt=0.5, max_evals=3000)
    a = anneal(judge, JUDGE_LOCAL, [[-5, 5], [-5, 5]], seed=11, **kw)
    b = anneal(judge, JUDGE_LOCAL, [[-5, 5], [-5, 5]], seed=11, **kw)
    c = anneal(judge, JUDGE_LOCAL, [[-5, 5], [-5, 5]], rng=np.random.default_rng(11), **kw)
    d = anneal(judge, JUDGE_LOCAL, [[-5, 5], [-5, 5]], seed=12, **kw)
    _same(a, b)
    _same(a, c)
    assert a.seed == 11 and c.seed is None
    assert a.history != d.history


class _Interrupt(Exception):
    pass


def test_checkpoint_resume_gives_identical_result(tmp_path):
    kw = dict(T0=5.0, rt=0.5, seed=5)
    bounds = [[-5, 5], [-5, 5]]
    reference = anneal(judge, JUDGE_LOCAL, bounds, **kw)
    assert reference.nit > 6

    ckpt = tmp_path / "sa.json"

    def kill_after_3(state):
        if state.nit == 3:
            raise _Interrupt

    with pytest.raises(_Interrupt):
        anneal(judge, JUDGE_LOCAL, bounds, checkpoint_path=ckpt, callback=kill_after_3, **kw)
    assert ckpt.exists()
    resumed = anneal(judge, JUDGE_LOCAL, bounds, checkpoint_path=ckpt, **kw)
    _same(reference, resumed)

    # A finished checkpoint returns the result without evaluating again.
    calls = []
    again = anneal(lambda x: calls.append(1) or judge(x), JUDGE_LOCAL, bounds, checkpoint_path=ckpt, **kw)
    _same(reference, again)
    assert calls == []

    # Another problem's checkpoint is refused.
    with pytest.raises(ValueError, match="different problem"):
        anneal(judge, JUDGE_LOCAL, bounds, checkpoint_path=ckpt, T0=5.0, rt=0.5, seed=6)


def test_resume_with_larger_budget_equals_uninterrupted_run(tmp_path):
    kw = dict(T0=5.0, rt=0.5, seed=8)
    bounds = [[-5, 5], [-5, 5]]
    reference = anneal(judge, JUDGE_LOCAL, bounds, **kw)
    ckpt = tmp_path / "sa.json"
    short = anneal(judge, JUDGE_LOCAL, bounds, checkpoint_path=ckpt, max_evals=1234, **kw)
    assert short.status == 1 and short.nfev == 1234
    resumed = anneal(judge, JUDGE_LOCAL, bounds, checkpoint_path=ckpt, **kw)
    _same(reference, resumed)


@pytest.mark.parametrize("workers", [2, 3, 5])
def test_speculative_parallel_evaluation_is_identical_to_serial(workers):
    kw = dict(T0=5.0, rt=0.5, seed=2, max_evals=4000)
    bounds = [[-5, 5], [-5, 5]]
    serial = anneal(judge, JUDGE_LOCAL, bounds, **kw)
    parallel = anneal(judge, JUDGE_LOCAL, bounds, workers=workers, **kw)
    _same(serial, parallel)
    assert serial.n_rounds == serial.nfev == serial.nfev_total
    assert parallel.n_rounds < serial.nfev < parallel.nfev_total
    # With acceptance near 0.5 the best-first tree resolves about log2(k + 1) trials per round.
    advance = serial.nfev / parallel.n_rounds
    expected = {2: 1.5, 3: 2.0, 5: 2.5}[workers]
    assert advance == pytest.approx(expected, rel=0.15)


def test_speculative_parallel_with_process_pool_is_identical():
    kw = dict(T0=100.0, seed=4, max_evals=1500)
    bounds = [[-10.0, 10.0]] * 4
    serial = anneal(corana, [1.0] * 4, bounds, **kw)
    with ProcessPoolExecutor(max_workers=2) as pool:
        parallel = anneal(corana, [1.0] * 4, bounds, workers=3, executor=pool, **kw)
    _same(serial, parallel)


def test_corana_step_rule():
    step = np.full(5, 2.0)
    ratio = np.array([0.8, 0.2, 0.5, 0.6, 1.0])
    new = _adjust_step(step, ratio, np.full(5, 2.0), np.array([10, 10, 10, 10, 5.0]))
    np.testing.assert_allclose(new, [4.0, 1.0, 2.0, 2.0, 5.0])  # last capped at upper - lower


def test_step_control_keeps_acceptance_near_half_on_a_quadratic():
    result = anneal(quadratic, np.full(4, 30.0), [[-100.0, 100.0]] * 4, T0=100.0, rt=0.85, ns=20,
                    nt=5, eps=1e-12, max_temperatures=40, seed=9)
    ratios = np.array([h["acceptance_ratio"] for h in result.history])
    assert len(ratios) == 40
    # The first temperatures adapt the initial step; after that the control holds the window.
    assert np.all((ratios[3:] > 0.4) & (ratios[3:] < 0.6)), ratios
    assert abs(np.mean(ratios[3:]) - 0.5) < 0.05


def test_max_evals_and_max_temperatures():
    r = anneal(quadratic, [5.0, 5.0], [[-10, 10]] * 2, T0=1.0, seed=1, max_evals=777)
    assert r.status == 1 and r.nfev == 777 and not r.success
    r = anneal(quadratic, [5.0, 5.0], [[-10, 10]] * 2, T0=1.0, seed=1, max_temperatures=2)
    assert r.status == 3 and r.nit == 2
    r = anneal(quadratic, [5.0, 5.0], [[-10, 10]] * 2, T0=1.0, seed=1, callback=lambda s: s.nit == 1)
    assert r.status == 2 and r.nit == 1


def test_multistart_runs_independent_chains_in_parallel():
    kw = dict(T0=5.0, rt=0.5, max_evals=20_000)
    bounds = [[-5, 5], [-5, 5]]
    with ThreadPoolExecutor(max_workers=2) as pool:
        multi = anneal_multistart(judge, JUDGE_LOCAL, bounds, seeds=[1, 2, 3], executor=pool, **kw)
    assert multi.agree
    assert multi.best.fun == pytest.approx(16.0817, abs=1e-4)
    _same(multi.results[1], anneal(judge, JUDGE_LOCAL, bounds, seed=2, **kw))


@pytest.mark.parametrize("kwargs, match", [
    (dict(x0=[6.0, 0.0]), "outside bounds"),
    (dict(bounds=[[-5, 5]]), "bounds must have shape"),
    (dict(bounds=[[-5, 5], [1, 1]]), "upper must exceed lower"),
    (dict(T0=0.0), "T0"),
    (dict(rt=1.0), "rt"),
    (dict(seed=None), "seed or rng"),
    (dict(ns=0), "ns"),
])
def test_bad_arguments_raise_clear_errors(kwargs, match):
    args = dict(x0=[0.0, 0.0], bounds=[[-5, 5], [-5, 5]], T0=1.0, seed=1)
    args.update(kwargs)
    x0, bounds = args.pop("x0"), args.pop("bounds")
    with pytest.raises(ValueError, match=match):
        anneal(judge, x0, bounds, **args)


def test_non_finite_costs_are_never_accepted():
    def holey(x):
        return np.inf if x[0] > 0 else float(x[0] ** 2 + x[1] ** 2)

    r = anneal(holey, [-1.0, 1.0], [[-2, 2], [-2, 2]], T0=1.0, seed=0, max_evals=3000)
    assert np.isfinite(r.fun) and r.x[0] <= 0
