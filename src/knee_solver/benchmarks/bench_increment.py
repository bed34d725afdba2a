"""Time per explicit increment at fixed states of the ps_tka deep knee bend (best of many blocks).

Run: ``python src/knee_solver/benchmarks/bench_increment.py [--ticks 200 1100] [--blocks 25]``
(project env sourced).

The deep knee bend of ``test/test_model_knee.deep_knee_bend`` (10 -> 105 -> 10 deg in 12 s,
200 N hip load, 5 ms ticks of 5 increments) is run up to each tick in ``--ticks``; the
model's state there is kept, and ``--blocks`` times it is restored and stepped through
``--calls`` ticks with that tick's commands. Prints, per state, the knee flexion, the best
and median wall time per increment, and a checksum of the end state, which is the same on
every revision that computes bitwise the same physics.

Why best of blocks: this machine's speed varies by 2x within minutes (shared host), so the
whole-run real-time factor of ``bench_step.py`` / ``bench_mass_scaling.py`` moves by as much
between runs. The best block of a fixed state is what the code costs; to compare two
revisions, run this script in each checkout in turn, a few times, and compare the bests.
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import time

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "test"))

import test_model_knee as kf  # noqa: E402
from knee_solver.core import model as km  # noqa: E402
from knee_solver.core import rig as rg  # noqa: E402
from knee_solver.core.specimen import bundled_specimen_path, load_specimen  # noqa: E402


def _state_at(spec, cfg, ticks):
    """The model after ``ticks`` ticks of the deep knee bend, with the last tick's commands."""
    m = km.KneeModel(spec, cfg)
    last = {}
    step = m.step

    def recording_step(n, commands=None, **kw):
        last["n"], last["cmd"] = n, np.array(commands, copy=True)
        return step(n, commands, **kw)

    m.step = recording_step
    kf.deep_knee_bend(m, duration_s=12.0, hip_load_n=-200.0, low_deg=10.0, high_deg=105.0, max_ticks=ticks)
    m.step = step
    arrays = {k: v.copy() for k, v in vars(m).items() if isinstance(v, np.ndarray)}
    tuples = {k: [a.copy() for a in v] for k, v in vars(m).items()
              if isinstance(v, tuple) and v and all(isinstance(a, np.ndarray) for a in v)}
    return m, last["n"], last["cmd"], arrays, tuples


def _restore(m, arrays, tuples):
    for k, v in arrays.items():
        getattr(m, k)[...] = v
    for k, v in tuples.items():
        for a, b in zip(getattr(m, k), v):
            a[...] = b


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, nargs="+", default=[200, 1100],
                    help="deep knee bend ticks (5 ms) before each measured state")
    ap.add_argument("--blocks", type=int, default=25, help="timed blocks per state")
    ap.add_argument("--calls", type=int, default=40, help="step calls (ticks) per block")
    args = ap.parse_args(argv)
    spec = load_specimen(bundled_specimen_path("ps_tka"))
    cfg = rg.load_rig_config()
    print(f"# ps_tka deep knee bend, fixed states; {args.blocks} blocks of {args.calls} ticks each")
    print(f"{'tick':>6s} {'flexion deg':>12s} {'best us/incr':>13s} {'median us/incr':>15s}  end-state checksum")
    for ticks in args.ticks:
        m, n, cmd, arrays, tuples = _state_at(spec, cfg, ticks)
        flex = float(np.degrees(m.tibiofemoral().flexion_rad[0]))
        times = []
        for _ in range(args.blocks):
            _restore(m, arrays, tuples)
            t0 = time.perf_counter()
            for _ in range(args.calls):
                m.step(n, cmd)
            times.append((time.perf_counter() - t0) / (args.calls * n))
        checksum = float(np.sum(m.state_vector() * np.arange(1, m.state_vector().size + 1)))
        print(f"{ticks:6d} {flex:12.1f} {min(times) * 1e6:13.1f} {np.median(times) * 1e6:15.1f}  {checksum!r}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
