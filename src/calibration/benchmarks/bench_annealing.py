"""Benchmark: our annealing vs scipy dual_annealing vs CMA-ES on a 16-variable stand-in cost.

The cost stands in for the phase I calibration (16 variables, bounded,
coupled, several local minima): a rotated, ill-conditioned Rastrigin-type
function with its minimum (0) shifted off-centre inside the box,

    z = R D (x - x*),   f(x) = sum(z^2) + 2 sum(1 - cos(2 pi z)),

R a fixed random rotation (non-separable), D scales 1 ... 10. Every method
gets the same budget of evaluations and the same start point; the table
reports the median over seeds of the best cost, evaluations used, and time.

Second table: speculative parallel evaluation of our annealing with a cost
of fixed latency (a sleep standing in for a remote solver worker) on a
ThreadPoolExecutor: the chain and its result are identical for every
worker count; wall time and rounds show the speedup.

Run: PYTHONPATH=src/calibration python src/calibration/benchmarks/bench_annealing.py [--budgets 2000,40000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from calibration.core.annealing import anneal

N_VARS = 16
_rng = np.random.default_rng(20240601)
_Q, _ = np.linalg.qr(_rng.normal(size=(N_VARS, N_VARS)))
_SCALE = np.geomspace(1.0, 10.0, N_VARS)
X_STAR = _rng.uniform(-2.0, 2.0, N_VARS)
BOUNDS = np.array([[-5.0, 5.0]] * N_VARS)
X0 = np.full(N_VARS, 4.0)


def cost(x: np.ndarray) -> float:
    z = _Q @ (_SCALE * (np.asarray(x) - X_STAR)) / 4.0
    return float(z @ z + 2.0 * np.sum(1.0 - np.cos(2.0 * np.pi * z)))


class Counted:
    def __init__(self, fun, budget):
        self.fun, self.budget, self.n, self.best = fun, budget, 0, np.inf

    def __call__(self, x):
        self.n += 1
        v = self.fun(x)
        if self.n <= self.budget:
            self.best = min(self.best, v)
        return v


def run_ours(seed, budget):
    f = Counted(cost, budget)
    anneal(f, X0, BOUNDS, T0=10.0, rt=0.85, ns=20, nt=5, max_evals=budget, seed=seed)
    return f


def run_dual_annealing(seed, budget):
    from scipy.optimize import dual_annealing

    f = Counted(cost, budget)
    dual_annealing(f, BOUNDS, x0=X0, maxfun=budget, seed=seed, maxiter=10**7)
    return f


def run_cma(seed, budget):
    """CMA-ES with IPOP restarts (population doubled per restart) until the budget is spent."""
    import cma

    f = Counted(cost, budget)
    popsize = 4 + int(3 * np.log(N_VARS))
    restart = 0
    while f.n < budget:
        opts = {"bounds": [BOUNDS[:, 0].tolist(), BOUNDS[:, 1].tolist()], "maxfevals": budget - f.n,
                "seed": 1000 * seed + restart + 1, "verbose": -9, "popsize": popsize}
        es = cma.CMAEvolutionStrategy(X0.tolist(), 2.5, opts)
        while not es.stop() and f.n < budget:
            xs = es.ask()
            es.tell(xs, [f(np.asarray(x)) for x in xs])
        popsize *= 2
        restart += 1
    return f


def compare(budget: int, seeds: list[int]) -> None:
    print(f"16-variable rotated Rastrigin-type cost, budget {budget} evaluations, seeds {seeds}")
    print(f"{'method':<24}{'median best':>14}{'min best':>12}{'max best':>12}{'evals':>9}{'time s':>9}")
    for name, fn in (("ours (Corana/Goffe SA)", run_ours), ("scipy dual_annealing", run_dual_annealing),
                     ("CMA-ES IPOP (pycma)", run_cma)):
        bests, evals, times = [], [], []
        for s in seeds:
            t0 = time.perf_counter()
            f = fn(s, budget)
            times.append(time.perf_counter() - t0)
            bests.append(f.best)
            evals.append(min(f.n, budget))
        print(f"{name:<24}{np.median(bests):>14.4g}{min(bests):>12.4g}{max(bests):>12.4g}"
              f"{int(np.median(evals)):>9d}{np.median(times):>9.2f}")


def sleepy_cost(x):
    time.sleep(0.002)
    return cost(x)


def speculation(n_evals: int) -> None:
    print(f"\nSpeculative parallel evaluation, cost with 2 ms latency, {n_evals} chain evaluations")
    print(f"{'workers':>8}{'rounds':>9}{'evals total':>13}{'trials/round':>14}{'wall s':>9}{'speedup':>9}  identical")
    ref = None
    base = None
    for w in (1, 2, 4, 8):
        t0 = time.perf_counter()
        r = anneal(sleepy_cost, X0, BOUNDS, T0=10.0, max_evals=n_evals, seed=0, workers=w)
        wall = time.perf_counter() - t0
        if ref is None:
            ref, base = r, wall
        same = np.array_equal(r.x, ref.x) and r.fun == ref.fun and r.history == ref.history
        print(f"{w:>8}{r.n_rounds:>9}{r.nfev_total:>13}{r.nfev / r.n_rounds:>14.2f}{wall:>9.2f}"
              f"{base / wall:>9.2f}  {same}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budgets", default="2000,40000", help="comma-separated evaluation budgets")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--speculation-evals", type=int, default=1500)
    args = parser.parse_args()
    for budget in (int(b) for b in args.budgets.split(",")):
        compare(budget, list(range(args.seeds)))
        print()
    speculation(args.speculation_evals)


if __name__ == "__main__":
    main()
