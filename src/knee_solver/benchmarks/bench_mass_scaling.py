"""Speed against accuracy of the mass-scaling target increment, on the ps_tka deep knee bend.

Run: ``python src/knee_solver/benchmarks/bench_mass_scaling.py [--dt-s 2.5e-4 5e-4 1e-3 2.5e-3]``
(project env sourced).

Runs the 12 s deep knee bend of ``test/test_model_knee.deep_knee_bend``
(10 -> 105 -> 10 deg, 200 N hip load, PI loops at a 5 ms tick) once per
``ModelOptions.mass_scaling_dt_s`` in ``--dt-s``, in this one process, and
prints a table: the increment used, the real-time factor of the ``step``
calls, and the differences from the run at the smallest increment (taken as
the reference) at every recorded tick: knee flexion (RMS and largest, deg),
quadriceps load (RMS, N) and contact normal force per compartment (RMS, N).
The differences combine the integration error and the added inertia, which
grows with the target increment. Wall clock on a shared machine: compare
the rows of one run.
"""

from __future__ import annotations

import argparse
import pathlib
import sys

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "test"))

import test_model_knee as kf  # noqa: E402

from knee_solver.core import model as km  # noqa: E402
from knee_solver.core import rig as rg  # noqa: E402
from knee_solver.core.specimen import bundled_specimen_path, load_specimen  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dt-s", type=float, nargs="+", default=[2.5e-4, 5e-4, 1e-3, 2.5e-3],
                    help="mass-scaling target increments, s (the smallest is the reference)")
    ap.add_argument("--specimen", default="ps_tka")
    args = ap.parse_args(argv)
    spec = load_specimen(bundled_specimen_path(args.specimen))
    cfg = rg.load_rig_config()
    kf.deep_knee_bend(km.KneeModel(spec, cfg), duration_s=12.0, max_ticks=4)   # load the JIT caches
    runs = {}
    for dt in sorted(args.dt_s):
        m = km.KneeModel(spec, cfg, km.ModelOptions(mass_scaling_dt_s=dt))
        r = kf.deep_knee_bend(m, duration_s=12.0, hip_load_n=-200.0, low_deg=10.0, high_deg=105.0)
        runs[dt] = (m.dt_s, r)
        print(f"  mass_scaling_dt_s {dt:.2e}: {r['steps']} increments, step wall {r['wall_s']:.2f} s", flush=True)
    ref_dt = min(runs)
    ref = runs[ref_dt][1]
    default = km.ModelOptions().mass_scaling_dt_s
    print(f"\n# {args.specimen} DKB 10 -> 105 -> 10 deg, 12 s simulated; differences from the run at "
          f"{ref_dt:.2e} s; default mass_scaling_dt_s {default:.2e} s")
    print(f"{'target s':>9} {'dt s':>9} {'RTF':>6} {'flex RMS deg':>12} {'flex max deg':>12} {'quad RMS N':>10} "
          f"{'contact RMS N (med lat pf cam)':>31}")
    for dt, (dt_used, r) in runs.items():
        rtf = r["ticks"] * kf.DKB_CONTROL_PERIOD_S / r["wall_s"]
        n = min(len(r["flexion_rad"]), len(ref["flexion_rad"]))
        dfl = np.degrees(r["flexion_rad"][:n] - ref["flexion_rad"][:n])
        dq = r["load"][:n, rg.CHANNEL_INDEX["quadriceps"]] - ref["load"][:n, rg.CHANNEL_INDEX["quadriceps"]]
        dc = np.sqrt(np.mean((r["contact_n"][:n] - ref["contact_n"][:n]) ** 2, axis=0))
        print(f"{dt:9.2e} {dt_used:9.2e} {rtf:6.2f} {np.sqrt(np.mean(dfl ** 2)):12.3f} {np.max(np.abs(dfl)):12.3f} "
              f"{np.sqrt(np.mean(dq ** 2)):10.1f} {' '.join(f'{x:7.1f}' for x in dc):>31}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
