"""Benchmark: trials/s of the study runner with 1, 2 and 4 local worker processes.

The model is analytic with a fixed per-trial cost: a numba loop tuned to
about 20 ms per trial, standing in for a solver run. Each configuration runs
the same LHS study into a fresh JSONL store (so store writes are included)
through a process pool (``knee_solver.workers.process_pool``: one BLAS thread
per worker); the table reports trials/s and the scaling efficiency (speedup /
workers). On a machine with fewer cores than workers the efficiency is bounded
by cores / workers.

Run: PYTHONPATH=src/probabilistic python src/probabilistic/benchmarks/bench_study.py [--trials N]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np
from numba import njit

from knee_solver.workers import process_pool

from probabilistic.core.study import run_study

INPUTS = [{"name": f"x{i}", "distribution": "normal", "mean": 1.0, "sd": 0.1} for i in range(7)]


@njit(cache=True)
def _busy(x, n_iter):
    acc = 0.0
    for k in range(n_iter):
        acc += np.sin(acc + x[k % x.shape[0]]) * 1e-3
    return acc


class Model:
    """Batch model: (m, 7) -> (m, 3), about ``cost_s`` of CPU per trial."""

    def __init__(self, n_iter: int):
        self.n_iter = n_iter

    def __call__(self, x):
        out = np.empty((x.shape[0], 3))
        for i in range(x.shape[0]):
            b = _busy(x[i], self.n_iter)
            out[i] = (x[i].sum() + b, x[i, 0] * x[i, 1], b)
        return out


def calibrate_iterations(target_s: float) -> int:
    x = np.ones(7)
    _busy(x, 10)
    n = 100_000
    while True:
        t0 = time.perf_counter()
        _busy(x, n)
        dt = time.perf_counter() - t0
        if dt > 0.005:
            return int(n * target_s / dt)
        n *= 4


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=48)
    parser.add_argument("--cost-ms", type=float, default=20.0)
    args = parser.parse_args()
    n_iter = calibrate_iterations(args.cost_ms / 1000.0)
    model = Model(n_iter)
    t0 = time.perf_counter()
    model(np.ones((5, 7)))
    per_trial = (time.perf_counter() - t0) / 5
    spec = {"method": "lhs", "n_trials": args.trials, "seed": 1, "inputs": INPUTS}
    print(f"{args.trials} trials, measured {per_trial * 1e3:.1f} ms per trial in-process, "
          f"{os.cpu_count()} CPUs visible")
    print(f"{'workers':>8}{'wall s':>9}{'trials/s':>10}{'speedup':>9}{'efficiency':>12}  identical")
    base = ref = None
    for workers in (1, 2, 4):
        with tempfile.TemporaryDirectory() as tmp, process_pool(workers) as pool:
            list(pool.map(abs, range(workers)))  # start the workers before timing
            t0 = time.perf_counter()
            res = run_study(spec, model, revision="bench", store_path=Path(tmp) / "s.jsonl", dispatcher=pool,
                            max_in_flight=2 * workers)
            wall = time.perf_counter() - t0
        if base is None:
            base, ref = wall, res.y
        speedup = base / wall
        print(f"{workers:>8}{wall:>9.2f}{args.trials / wall:>10.1f}{speedup:>9.2f}{speedup / workers:>12.2f}"
              f"  {np.array_equal(res.y, ref)}")


if __name__ == "__main__":
    main()
