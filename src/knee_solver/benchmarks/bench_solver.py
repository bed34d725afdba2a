"""Solver speed: deep knee bend, contact queries, one I-E laxity curve; numba vs plain NumPy.

Run: ``PYTHONPATH=src/knee_solver python src/knee_solver/benchmarks/bench_solver.py``.
Uses the bundled ``ps_tka`` specimen when present, otherwise the analytic test
knee of ``test/test_model_knee.py`` (the table says which). Timings are wall
clock of this process on one core; JIT compilation is cached (``cache=True``)
and excluded by a warm-up call.
"""

from __future__ import annotations

import os
import pathlib
import sys
import time

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "test"))

from knee_solver.core import bodies as B  # noqa: E402
from knee_solver.core import contact as ct  # noqa: E402
from knee_solver.core import model as km  # noqa: E402
from knee_solver.core import rig as rg  # noqa: E402


def build():
    cfg = rg.load_rig_config()
    try:
        from knee_solver.core.specimen import bundled_specimen_path, load_specimen
        spec = load_specimen(bundled_specimen_path("ps_tka"))
        return km.KneeModel(spec, cfg), "ps_tka"
    except (FileNotFoundError, ImportError) as err:
        import test_model_knee as kf
        print(f"# ps_tka not available ({err}); using the analytic test knee")
        return kf.synthetic_knee(cfg, cache_dir=os.environ.get("KNEESIM_SDF_CACHE")), "analytic test knee"


def deep_knee_bend(m, duration_s=4.0, control_dt_s=1e-3):
    """Quadriceps ramp out and back; hip I-S load held at 200 N compressive by a PI loop on the load cell."""
    n_ctrl = int(duration_s / control_dt_s)
    steps_per_ctrl = max(1, int(round(control_dt_s / m.dt_s)))
    kp, ki = 0.5, 20.0
    integ = 0.0
    target = -200.0
    cmd = np.zeros(7)
    flex = []
    t0 = time.perf_counter()
    for i in range(n_ctrl):
        s = i / n_ctrl
        cmd[rg.CHANNEL_INDEX["quadriceps"]] = -0.04 * np.sin(np.pi * s)  # let out, then pull back
        meas = m.outputs()["actuators"]["hip_is"]["load"] if i % 50 == 0 else cmd[0]
        err = target - meas
        integ += err * control_dt_s
        cmd[0] = target + kp * err + ki * integ
        try:
            m.step(steps_per_ctrl, cmd)
        except np.linalg.LinAlgError:
            print(f"# DKB diverged (non-finite state) at t = {m.clock[0]:.3f} s")
            n_ctrl = i
            break
        if i % 100 == 0:
            flex.append(float(m.tibiofemoral().flexion_rad[0]))
    wall = time.perf_counter() - t0
    steps = n_ctrl * steps_per_ctrl
    return steps, wall, steps * m.dt_s, np.degrees([min(flex), max(flex)]) if flex else (np.nan, np.nan)


def contact_rates(m, n=2000):
    R, p, v, w = m.body_states()
    F = np.zeros((B.N_BODIES, 3))
    M = np.zeros((B.N_BODIES, 3))
    stats = np.zeros((m.contact.n_pairs, ct.N_STATS))
    ct.accumulate_contact_wrenches(m.contact, R, p, v, w, F, M, stats)
    t0 = time.perf_counter()
    for _ in range(n):
        ct.accumulate_contact_wrenches(m.contact, R, p, v, w, F, M, stats)
    kern = n / (time.perf_counter() - t0)
    nr = 5
    t0 = time.perf_counter()
    for _ in range(nr):
        ct.contact_wrenches_reference(m.contact, R, p, v, w)
    ref = nr / (time.perf_counter() - t0)
    return kern, ref


def ligament_rates(m, n=20000):
    R, p, v, w = m.body_states()
    F = np.zeros((B.N_BODIES, 3))
    M = np.zeros((B.N_BODIES, 3))
    out = np.zeros((m.ligaments.body_a.shape[0], 4))
    km.ligament_kernel(m.ligaments, R, p, v, w, F, M, out)
    t0 = time.perf_counter()
    for _ in range(n):
        km.ligament_kernel(m.ligaments, R, p, v, w, F, M, out)
    kern = n / (time.perf_counter() - t0)
    t0 = time.perf_counter()
    for _ in range(200):
        km.ligament_kernel_reference(m.ligaments, R, p, v, w)
    return kern, 200 / (time.perf_counter() - t0)


def laxity_curve(m, flexion_rad=0.5, torques_nm=np.linspace(1.0, 10.0, 10)):
    t0 = time.perf_counter()
    rows = []
    for tq in torques_nm:
        r = m.settle(modes={"quadriceps": "load"}, loads={"hip_is": -50.0, "ankle_ie": float(tq), "quadriceps": 0.0},
                     hold_flexion_rad=flexion_rad, force_tol_n=0.5, moment_tol_nm=0.05,
                     kinetic_energy_tol_j=1e-5, max_iterations=40000)
        rows.append((tq, float(m.tibiofemoral().internal_rad[0]), r.converged, r.iterations))
    return time.perf_counter() - t0, rows


def main():
    m, name = build()
    m.step(2)  # compile / load the cache
    print(f"# specimen: {name}; dt = {m.dt_s:.3e} s (automatic, safety {m.options.safety})")
    steps, wall, sim, flex = deep_knee_bend(m)
    m2, _ = build()
    kc, kr = contact_rates(m2)
    lk, lr = ligament_rates(m2)
    lax_wall, rows = laxity_curve(m2)
    print(f"{'quantity':44s} {'numba':>14s} {'plain NumPy':>14s}")
    print(f"{'DKB steps/s':44s} {steps / wall:14.0f} {'-':>14s}")
    print(f"{'DKB real-time factor (sim s / wall s)':44s} {sim / wall:14.2f} {'-':>14s}")
    print(f"{'DKB knee flexion range reached, deg':44s} {f'{flex[0]:.0f}..{flex[1]:.0f}':>14s}")
    print(f"{'contact queries/s (all pairs)':44s} {kc:14.0f} {kr:14.1f}")
    print(f"{'ligament evaluations/s':44s} {lk:14.0f} {lr:14.0f}")
    print(f"{'I-E laxity curve, 10 levels, wall s':44s} {lax_wall:14.2f} {'-':>14s}")
    conv = sum(r[2] for r in rows)
    print(f"# laxity: {conv}/10 converged; internal rotation deg at 1..10 N m: "
          + " ".join(f"{np.degrees(r[1]):.1f}" for r in rows))


if __name__ == "__main__":
    main()
