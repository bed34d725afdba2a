"""Trials per second over ROS with 1, 2 and 4 trial_worker processes on this machine.

    python src/probabilistic/benchmarks/bench_distributed.py [--trials 80] [--cost-s 0.05]
        [--solver-trials 4] [--workers 1 2 4] [--ch4-amv-workers 1 2]

For each worker count: start the workers (``ros2 run knee_solver trial_worker``)
on a private domain with localhost discovery, dispatch a Monte Carlo study of
the analytic protocol (fixed per-trial cost, ``sleep`` = the machinery's
overhead and scaling; ``busy`` = CPU-bound like the solver) through
``RosTrialDispatcher`` and report trials/s and the scaling efficiency
``rate(n) / (n rate(1))``. Then time the real laxity protocol (one ch. 4 load
case trial: settle + 4 loads) with 1 and 2 workers; finally run the whole
chapter 4 AMV study (``--ch4-amv-workers``, default 1 and 2 workers: all four
load cases, side by side) and report its wall time, measured, and 1000 Monte
Carlo trials extrapolated at that rate.
"""

from __future__ import annotations

import argparse
import copy
import os
import random
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

STUDY = """
name: bench
trial:
  protocol: {{type: analytic, function: smooth, n_points: 3, cost_s: {cost}, cost_mode: {mode}}}
inputs:
  - {{name: a, distribution: normal, mean: 1.0, sd: 0.2}}
  - {{name: b, distribution: normal, mean: -0.5, sd: 0.3}}
analyses:
  - {{name: mc, method: mc, n_trials: {n}, seed: {seed}}}
"""


def start_workers(n: int, log_dir: Path) -> list[subprocess.Popen]:
    procs = []
    for i in range(n):
        log = open(log_dir / f"worker{i}.log", "wb")
        procs.append(subprocess.Popen(["ros2", "run", "knee_solver", "trial_worker", "--ros-args", "-p",
                                       f"worker_name:=bench_w{i}"], stdout=log, stderr=subprocess.STDOUT,
                                      start_new_session=True))
    return procs


def stop(procs) -> None:
    for p in procs:
        try:
            os.killpg(p.pid, signal.SIGINT)
        except ProcessLookupError:
            pass
    for p in procs:
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--trials", type=int, default=80)
    ap.add_argument("--cost-s", type=float, default=0.05)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2, 4])
    ap.add_argument("--solver-trials", type=int, default=4, help="0 = skip the solver protocol")
    ap.add_argument("--ch4-amv-workers", type=int, nargs="*", default=[1, 2],
                    help="run the whole chapter 4 AMV study (all four load cases) with these worker counts; "
                         "none = skip")
    opts = ap.parse_args()
    os.environ["ROS_DOMAIN_ID"] = str(random.randint(10, 101))
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

    import rclpy
    from rclpy.executors import MultiThreadedExecutor

    from probabilistic.core.studyfile import load_study_file, parse_study_file, run_study_file
    from probabilistic.ros.dispatcher import RosTrialDispatcher
    import yaml

    rclpy.init()
    node = rclpy.create_node("bench_distributed")
    ex = MultiThreadedExecutor(num_threads=4)
    ex.add_node(node)
    threading.Thread(target=ex.spin, daemon=True).start()
    tmp = Path(tempfile.mkdtemp(prefix="bench_distributed_"))

    def timed(study, warm, n_workers: int, tag: str, failures_allowed: bool = False):
        procs = start_workers(n_workers, tmp)
        disp = RosTrialDispatcher(node, discovery_period_s=0.2, heartbeat_timeout_s=30.0)
        try:
            deadline = time.monotonic() + 60
            while disp.n_workers < n_workers and time.monotonic() < deadline:
                time.sleep(0.1)
            if disp.n_workers < n_workers:
                raise RuntimeError(f"only {disp.n_workers} of {n_workers} workers appeared")
            # one warm-up trial per worker (imports, model build) is not timed: a separate store
            run_study_file(warm, tmp / f"warm_{tag}_{n_workers}", dispatcher=disp)
            t0 = time.monotonic()
            res = run_study_file(study, tmp / f"{tag}_{n_workers}", dispatcher=disp)
            wall = time.monotonic() - t0
            assert failures_allowed or all(r.ok.all() for r in res), [r.failures for r in res]
            return (wall, res) if failures_allowed else wall
        finally:
            disp.close()
            stop(procs)

    rows = []
    for mode in ("sleep", "busy"):
        base = None
        for n in opts.workers:
            study = parse_study_file(yaml.safe_load(STUDY.format(cost=opts.cost_s, mode=mode, n=opts.trials,
                                                                 seed=100 + n)), source="bench")
            warm = parse_study_file(yaml.safe_load(STUDY.format(cost=0.0, mode=mode, n=max(2, n),
                                                                seed=200 + n)), source="bench-warm")
            wall = timed(study, warm, n, mode)
            rate = opts.trials / wall
            base = base or rate
            rows.append((f"analytic {mode} {opts.cost_s * 1e3:.0f} ms", n, opts.trials, wall, rate, rate / (n * base)))
    ch4 = load_study_file("ch4_natural_laxity")
    ch4_raw = yaml.safe_load(Path(ch4.source).read_text())
    if opts.solver_trials:
        case = ch4.cases[0]
        raw = copy.deepcopy(ch4_raw)
        raw["cases"] = [c for c in raw["cases"] if c["name"] == case.name]
        raw["analyses"] = [{"name": "mc", "method": "mc", "n_trials": opts.solver_trials, "seed": 9}]
        base = None
        for n in [w for w in opts.workers if w <= 2]:
            raw["analyses"][0].update(seed=9 + n, n_trials=opts.solver_trials)
            study = parse_study_file(raw, source="bench-solver")
            raw["analyses"][0].update(seed=50 + n, n_trials=max(2, n))
            warm = parse_study_file(raw, source="bench-solver-warm")
            wall = timed(study, warm, n, "solver")
            rate = opts.solver_trials / wall
            base = base or rate
            rows.append((f"laxity {case.name} (settle + 4 loads)", n, opts.solver_trials, wall, rate,
                         rate / (n * base)))
    if opts.ch4_amv_workers:
        # the real thing, not an extrapolation: the bundled study's AMV analysis, every case
        raw = copy.deepcopy(ch4_raw)
        raw["analyses"] = [a for a in raw["analyses"] if a["method"] == "amv"]
        study = parse_study_file(raw, source="bench-ch4-amv")
        warm_raw = copy.deepcopy(ch4_raw)
        base = None
        for n in opts.ch4_amv_workers:
            warm_raw["analyses"] = [{"name": "mc", "method": "mc", "n_trials": max(2, n), "seed": 70 + n}]
            warm = parse_study_file(warm_raw, source="bench-ch4-warm")
            # a trial the settle cannot converge is recorded failed (as in a study), not a benchmark error
            wall, res = timed(study, warm, n, "ch4amv", failures_allowed=True)
            k = sum(r.x.shape[0] for r in res)
            n_failed = sum(len(r.failures) for r in res)
            rate = k / wall
            base = base or rate
            rows.append((f"chapter 4 AMV study ({n_failed} failed)", n, k, wall, rate, rate / (n * base)))
    print(f"\n{'protocol':38s} {'workers':>7s} {'trials':>6s} {'wall s':>8s} {'trials/s':>9s} {'efficiency':>10s}")
    for name, n, k, wall, rate, eff in rows:
        print(f"{name:38s} {n:7d} {k:6d} {wall:8.2f} {rate:9.2f} {eff:10.2f}")
    amv_rows = [r for r in rows if r[0].startswith("chapter 4 AMV")]
    if amv_rows:
        for name, n, k, wall, rate, eff in amv_rows:
            print(f"\nchapter 4 AMV study, all four load cases ({k} trials), {n} worker(s): {wall:.1f} s measured; "
                  f"1000 Monte Carlo trials of the same cases at that rate: {1000 / rate:.0f} s (extrapolated)")
    solver = [r for r in rows if r[0].startswith("laxity")]
    if solver and not amv_rows:
        best = max(r[4] for r in solver)
        n_in = 36
        amv = 4 * (n_in + 1 + 4 * 2)
        print(f"\nchapter 4 AMV (4 load cases x ({n_in} + 1 + 4 points x 2 levels) = {amv} trials): "
              f"{amv / best:.0f} s at the rate of the {solver[0][0].split()[1]} case, the cheapest "
              f"({best:.3f} trials/s; extrapolated)")
    ex.shutdown()
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
