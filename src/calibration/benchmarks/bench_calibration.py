"""Benchmark: laxity-test speed per settle method, then phase I and II of the dual-phase calibration vs
dual_annealing and CMA-ES on the same cost.

    python src/calibration/benchmarks/bench_calibration.py [--config tka_dual_phase] [--evals N] [--workers K]
    python src/calibration/benchmarks/bench_calibration.py --laxity-only [--angles-deg 30 60 90]

First table (issue 6): the config's cost protocol on its specimen with the phase I
ligaments, one flexion angle at a time, run with ``settle.method: relaxation`` (the
reference path: dynamic relaxation throughout) and ``settle.method: newton``
(relaxation until near equilibrium, then a static Newton solve), side by side in
one process after a JIT warm-up of both: seconds per angle, the largest response
difference between the two (deg), evaluations per minute (an evaluation runs every
angle of the protocol) and the projected phase I wall time (the phase's max_evals
over the annealer's workers, which evaluate a sweep in parallel).

The 'experiment' is the default specimen (ps_tka) with its 16 variables
perturbed to a known 'true' set (seeded, within the bounds) measured with the
config's cost protocol plus 0.2 deg noise, with the last phase's ligament
representation (the richest model: for tka_dual_phase, the collaterals as
fibre-reinforced sheets). Each optimizer gets the same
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


def laxity_speed_table(study, *, angles_rad=None, methods=("relaxation", "newton"), workers: int = 1) -> list[dict]:
    """Time one laxity angle of ``study.protocol`` per settle method; prints the table, returns its rows.

    Rows: ``{"flexion_rad", "<method>_s", "<method>_steps_converged", "max_diff_deg"}`` per angle, then the
    totals (``flexion_rad`` NaN). ``max_diff_deg``: largest |response difference| of the second method
    from the first over the angle's load steps (deg; m for force tests, reported in mm).
    """
    from calibration.core.cost import _base_parts
    from knee_solver.core.model import ModelOptions
    from knee_solver.core.protocols import build_laxity_model, parse_protocol, run_laxity

    spec, contact = _base_parts(str(Path(study.specimen_dir).resolve()))
    first = study.annealing.phases[0]
    rep = study.representation[first.name]
    base = study.protocol.to_dict()
    angles = list(angles_rad) if angles_rad is not None else list(study.protocol.flexion_rad)

    def protocol(method, flexion, loads=None):
        d = {**base, "flexion_rad": [float(flexion)], "settle": {**base["settle"], "method": method}}
        if loads is not None:
            d["tests"] = [{**t, "loads": loads} for t in base["tests"]]
        return parse_protocol(d, source=f"{study.protocol.source} ({method})")

    model = build_laxity_model(spec, study.protocol, options=ModelOptions(ligament_representation=rep),
                               contact_model=contact)
    for m in methods:  # JIT warm-up of both paths
        run_laxity(model, protocol(m, angles[0], loads=[float(base["tests"][0]["loads"][-1])]))
    rows = []
    for a in angles:
        row = {"flexion_rad": a}
        curves = {}
        for m in methods:
            t = time.perf_counter()
            curves[m] = run_laxity(model, protocol(m, a))
            row[f"{m}_s"] = time.perf_counter() - t
            row[f"{m}_steps_converged"] = (sum(int(c.converged.sum()) for c in curves[m]),
                                           sum(c.converged.size for c in curves[m]))
        diffs = [np.abs(x.response - y.response).max() * (180.0 / math.pi if x.curve_kind == "torque" else 1e3)
                 for x, y in zip(curves[methods[0]], curves[methods[-1]])]
        row["max_diff_deg"] = float(max(diffs))
        rows.append(row)
    total = {"flexion_rad": float("nan"), "max_diff_deg": max(r["max_diff_deg"] for r in rows)}
    for m in methods:
        total[f"{m}_s"] = sum(r[f"{m}_s"] for r in rows)
    rows.append(total)
    n_steps = sum(t.loads.size - int(np.any(t.loads == 0)) for t in study.protocol.tests)
    print(f"laxity speed: {study.protocol.name} on {Path(study.specimen_dir).name}, {rep} ligaments, "
          f"{n_steps} load steps per angle; {methods[0]} (before) vs {methods[-1]} (after)")
    print(f"{'flexion_deg':>11s} {'before_s':>9s} {'after_s':>9s} {'speedup':>8s} {'max_diff_deg':>12s} "
          f"{'converged_before':>16s} {'converged_after':>15s}")
    for r in rows[:-1]:
        b, a_ = r[f"{methods[0]}_s"], r[f"{methods[-1]}_s"]
        cb, ca = r[f"{methods[0]}_steps_converged"], r[f"{methods[-1]}_steps_converged"]
        print(f"{math.degrees(r['flexion_rad']):11.1f} {b:9.2f} {a_:9.2f} {b / a_:8.2f} {r['max_diff_deg']:12.3f} "
              f"{f'{cb[0]}/{cb[1]}':>16s} {f'{ca[0]}/{ca[1]}':>15s}")
    b, a_ = total[f"{methods[0]}_s"], total[f"{methods[-1]}_s"]
    print(f"{'per angle':>11s} {b / len(angles):9.2f} {a_ / len(angles):9.2f} {b / a_:8.2f} {total['max_diff_deg']:12.3f}")
    n_eval_angles = len(study.protocol.flexion_rad)
    for label, sec in (("before", b), ("after", a_)):
        per_eval = sec / len(angles) * n_eval_angles
        print(f"{label}: {per_eval:.1f} s per evaluation ({n_eval_angles} angles), "
              f"{60.0 / per_eval:.1f} evaluations per minute per worker; projected phase I "
              f"({first.max_evals} evaluations, {workers} workers): {first.max_evals * per_eval / workers / 60.0:.1f} min")
    return rows


def print_table(rows, budget: int, workers: int, truth_rep: str) -> None:
    print(f"budget {budget} evaluations per optimizer; annealer workers {workers}; "
          f"'experiment' from representation {truth_rep}; RMS over the cost's points with the phase's representation")
    print(f"{'optimizer':22s} {'phase':5s} {'nfev':>6s} {'nfev_all':>8s} {'time_s':>9s} {'cost_rad':>10s} {'rms_deg':>8s}")
    for name, ph, nf, nt, ts, c, r in rows:
        print(f"{name:22s} {ph:5s} {nf:6d} {nt:8d} {ts:9.1f} {c:10.5f} {r:8.2f}")
    sys.stdout.flush()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", default="tka_dual_phase")
    ap.add_argument("--evals", type=int, default=None)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--skip", nargs="*", default=[], choices=["phase_ii", "dual_annealing", "cma"])
    ap.add_argument("--laxity-only", action="store_true", help="print the laxity speed table only")
    ap.add_argument("--angles-deg", nargs="*", type=float, default=None,
                    help="flexion angles of the laxity speed table (default: the protocol's)")
    args = ap.parse_args(argv)
    from calibration.core.cost import evaluate_curves
    from calibration.core.curves import Curve, write_curves_csv
    from calibration.core.study import available_workers, costs_for, load_study, rms_deg, run_calibration

    study = load_study(args.config)
    laxity_speed_table(study, angles_rad=None if args.angles_deg is None else [math.radians(a) for a in args.angles_deg],
                       workers=args.workers or available_workers())
    if args.laxity_only:
        return 0
    variables = study.annealing.variables
    rng = np.random.default_rng(args.seed)
    lo = np.array([v.lower for v in variables])
    hi = np.array([v.upper for v in variables])
    x0 = np.array([v.initial for v in variables])
    x_true = np.clip(x0 + rng.uniform(-0.5, 0.5, x0.size) * (hi - lo) * 0.5, lo, hi)
    true = {v.name: float(x) for v, x in zip(variables, x_true)}
    first = study.annealing.phases[0]
    budget = args.evals or first.max_evals
    phases = [dataclasses.replace(first, max_evals=budget)]
    if "phase_ii" not in args.skip:
        phases += list(study.annealing.phases[1:])
    # The 'real knee' is the richest model the run uses: the last phase's representation.
    truth_rep = study.representation[phases[-1].name]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        t = time.perf_counter()
        truth = evaluate_curves(study.specimen_dir, study.protocol, true, representation=truth_rep)
        t_eval = time.perf_counter() - t
        noise = np.random.default_rng(args.seed + 1)
        exp = [Curve(c.test, "experiment", c.flexion_rad, c.load_kind, c.load,
                     c.response + noise.normal(0, math.radians(0.2), c.response.shape), c.converged) for c in truth]
        write_curves_csv(tmp / "experiment.csv", exp)
        print(f"one evaluation (true specimen, {study.protocol.name}, representation {truth_rep}): {t_eval:.1f} s",
              flush=True)
        s1 = dataclasses.replace(study, annealing=dataclasses.replace(study.annealing, phases=tuple(phases)))
        res, summary = run_calibration(s1, tmp / "experiment.csv", tmp / "sa", workers=args.workers, outputs=False)
        costs = costs_for(study, exp)

        def rms(phase_name, values):
            return rms_deg(costs[phase_name].curves(values), exp, study.cost)

        start = {v.name: v.initial for v in variables}
        rows.append(("literature values", first.name, 0, 0, float("nan"), costs[first.name](start),
                     rms(first.name, start)))
        for p in res.phases:
            rows.append(("simulated annealing", p.name, p.result.nfev, p.result.nfev_total, p.wall_time_s,
                         p.result.fun, rms(p.name, p.values)))
        rows.append(("simulated annealing", "all", res.nfev, sum(p.result.nfev_total for p in res.phases),
                     summary["wall_time_s"], res.fun, summary["rms_after_deg"]))
        print_table(rows, budget, args.workers or available_workers(), truth_rep)  # the annealer's rows, early
        cost = costs[first.name]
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
            rows.append(("scipy dual_annealing", first.name, n[0], n[0], time.perf_counter() - t, float(r.fun),
                         rms(first.name, dict(zip(names, map(float, r.x))))))
            print(f"dual_annealing done: {rows[-1]}", flush=True)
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
            best = lo + np.asarray(es.result.xbest) * scale
            rows.append(("CMA-ES (pycma)", first.name, n_cma, n_cma, time.perf_counter() - t, float(es.result.fbest),
                         rms(first.name, dict(zip(names, map(float, best))))))
    print_table(rows, budget, args.workers or available_workers(), truth_rep)
    return 0


if __name__ == "__main__":
    sys.exit(main())
