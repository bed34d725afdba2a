"""Benchmark: phase I and II of the dual-phase calibration vs dual_annealing and CMA-ES on the same cost.

    python src/calibration/benchmarks/bench_calibration.py [--config tka_dual_phase] [--evals N] [--workers K]

The 'experiment' is the default specimen (ps_tka) with its 16 variables
perturbed to a known 'true' set (seeded, within the bounds) measured with the
config's cost protocol plus 0.2 deg noise. Each optimizer gets the same
evaluation budget (``--evals``, default: the config's phase I max_evals) on
the phase I cost (spring ligaments); phase II then runs from phase I's result.
Prints a table: optimizer, phase, evaluations, wall time, final cost (rad),
RMS (deg). Wall times are on this machine with ``--workers`` processes for
the annealer (dual_annealing and CMA-ES evaluate serially, as they do).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", default="tka_dual_phase")
    ap.add_argument("--evals", type=int, default=None)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--skip", nargs="*", default=[], choices=["phase_ii", "dual_annealing", "cma"])
    args = ap.parse_args(argv)
    from calibration.core import calibrate as cal
    from calibration.core.cost import evaluate_curves
    from calibration.core.curves import Curve, write_curves_csv
    from calibration.core.study import available_workers, costs_for, load_study, run_calibration

    study = load_study(args.config)
    variables = study.annealing.variables
    rng = np.random.default_rng(args.seed)
    lo = np.array([v.lower for v in variables])
    hi = np.array([v.upper for v in variables])
    x0 = np.array([v.initial for v in variables])
    x_true = np.clip(x0 + rng.uniform(-0.5, 0.5, x0.size) * (hi - lo) * 0.5, lo, hi)
    true = {v.name: float(x) for v, x in zip(variables, x_true)}
    first = study.annealing.phases[0]
    budget = args.evals or first.max_evals
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        t = time.perf_counter()
        truth = evaluate_curves(study.specimen_dir, study.protocol, true, representation=study.representation[first.name])
        t_eval = time.perf_counter() - t
        noise = np.random.default_rng(args.seed + 1)
        exp = [Curve(c.test, "experiment", c.flexion_rad, c.load_kind, c.load,
                     c.response + noise.normal(0, math.radians(0.2), c.response.shape), c.converged) for c in truth]
        write_curves_csv(tmp / "experiment.csv", exp)
        print(f"one evaluation (true specimen, {study.protocol.name}): {t_eval:.1f} s", flush=True)
        phases = [dataclasses.replace(first, max_evals=budget)]
        if "phase_ii" not in args.skip:
            phases += list(study.annealing.phases[1:])
        s1 = dataclasses.replace(study, annealing=dataclasses.replace(study.annealing, phases=tuple(phases)))
        t = time.perf_counter()
        res, summary = run_calibration(s1, tmp / "experiment.csv", tmp / "sa", workers=args.workers, outputs=False)
        for p in res.phases:
            rows.append(("simulated annealing", p.name, p.result.nfev, p.result.nfev_total,
                         summary["wall_time_s"] if len(res.phases) == 1 else float("nan"), p.result.fun))
        rows.append(("simulated annealing", "all", res.nfev, sum(p.result.nfev_total for p in res.phases),
                     summary["wall_time_s"], res.fun))
        cost = costs_for(study, exp)[first.name]
        names = [v.name for v in variables]
        f = lambda x: cost(dict(zip(names, map(float, x))))  # noqa: E731
        if "dual_annealing" not in args.skip:
            from scipy.optimize import dual_annealing

            n = [0]

            def counted(x):
                n[0] += 1
                v = f(x)
                return v if math.isfinite(v) else 1e6

            t = time.perf_counter()
            r = dual_annealing(counted, list(zip(lo, hi)), x0=x0, maxfun=budget, seed=args.seed, no_local_search=True)
            rows.append(("scipy dual_annealing", "I", n[0], n[0], time.perf_counter() - t, float(r.fun)))
        if "cma" not in args.skip:
            import cma

            scale = hi - lo
            t = time.perf_counter()
            es = cma.CMAEvolutionStrategy(((x0 - lo) / scale).tolist(), 0.2,
                                          {"bounds": [0, 1], "maxfevals": budget, "seed": args.seed + 7, "verbose": -9})
            n_cma = 0
            while not es.stop():
                X = es.ask()
                vals = [f(lo + np.asarray(xx) * scale) for xx in X]
                n_cma += len(X)
                es.tell(X, [v if math.isfinite(v) else 1e6 for v in vals])
            rows.append(("CMA-ES (pycma)", "I", n_cma, n_cma, time.perf_counter() - t, float(es.result.fbest)))
    print(f"budget {budget} evaluations per optimizer; annealer workers {args.workers or available_workers()}")
    print(f"{'optimizer':22s} {'phase':5s} {'nfev':>6s} {'nfev_all':>8s} {'time_s':>9s} {'cost_rad':>10s}")
    for name, ph, nf, nt, ts, c in rows:
        print(f"{name:22s} {ph:5s} {nf:6d} {nt:8d} {ts:9.1f} {c:10.5f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
