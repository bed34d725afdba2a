"""Real-time factor of the deep knee bend: distributed graph vs composed rig.

    python src/kks_rig/benchmarks/bench_rig.py [--repeats 2] [--activity deep_knee_bend] [--specimen ps_tka]

Runs ``ros2 run kks_rig run_experiment`` with ``--rig distributed`` (solver
and five controllers as separate processes over DDS) and ``--rig composed``
(solver and controllers in one process), alternately, ``--repeats`` times
each, without recording, and prints a table of the run-phase real-time factor
(simulated s per wall s, from the experiment node's summary) and the wall
time of each run. The two are measured side by side in one invocation because
this machine is shared and its absolute speed drifts; read the ratio.
Needs the environment of ``scripts/env.sh``.
"""

from __future__ import annotations

import argparse
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

RTF = re.compile(r"real-time factor\s+([0-9.]+)")
FLEXION = re.compile(r"flexion range reached\s+([-0-9.]+) to\s+([-0-9.]+) deg")


def run_once(rig: str, activity: str, specimen: str, work: Path) -> dict:
    argv = ["ros2", "run", "kks_rig", "run_experiment", "--rig", rig, "--activity", activity, "--specimen", specimen,
            "--no-record", "--compare-with", "none", "--bag", str(work / f"{rig}_{time.monotonic_ns()}")]
    wall0 = time.monotonic()
    proc = subprocess.run(argv, capture_output=True, text=True, stdin=subprocess.DEVNULL, timeout=3600)
    wall_s = time.monotonic() - wall0
    rtf, flexion = RTF.search(proc.stdout), FLEXION.search(proc.stdout)
    if proc.returncode != 0 or rtf is None or flexion is None:
        raise SystemExit(f"bench_rig: {rig} run failed (exit {proc.returncode}):\n{proc.stdout[-3000:]}{proc.stderr[-2000:]}")
    return {"rtf": float(rtf.group(1)), "wall_s": wall_s,
            "flexion_deg": (float(flexion.group(1)), float(flexion.group(2)))}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--activity", default="deep_knee_bend")
    parser.add_argument("--specimen", default="ps_tka")
    args = parser.parse_args(argv)
    runs: dict[str, list[dict]] = {"distributed": [], "composed": []}
    with tempfile.TemporaryDirectory(prefix="bench_rig_") as tmp:
        for i in range(args.repeats):
            for rig in runs:
                r = run_once(rig, args.activity, args.specimen, Path(tmp))
                runs[rig].append(r)
                print(f"  run {i + 1}/{args.repeats} {rig:<11} RTF {r['rtf']:5.2f}  wall {r['wall_s']:6.1f} s  "
                      f"flexion {r['flexion_deg'][0]:.1f}-{r['flexion_deg'][1]:.1f} deg", flush=True)
    print()
    print(f"{args.activity} on {args.specimen}, {args.repeats} run(s) each, run phase, no recording")
    print(f"{'rig':<12} {'RTF median':>10} {'RTF min':>8} {'RTF max':>8} {'wall s median':>14}")
    for rig, rs in runs.items():
        rtf = [r["rtf"] for r in rs]
        print(f"{rig:<12} {statistics.median(rtf):10.2f} {min(rtf):8.2f} {max(rtf):8.2f} "
              f"{statistics.median(r['wall_s'] for r in rs):14.1f}")
    ratio = statistics.median(r["rtf"] for r in runs["composed"]) / statistics.median(r["rtf"] for r in runs["distributed"])
    print(f"composed / distributed RTF: {ratio:.2f}x   (issue 4 target: distributed >= 5x real time)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
