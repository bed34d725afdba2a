"""Where an explicit increment's time goes: a deep knee bend of ps_tka in the full KKS rig, no ROS.

Run: ``python src/knee_solver/benchmarks/bench_step.py [--high-deg 105] [--samples 24]``
(project env sourced).

Prints one table:

- real-time factor (simulated s per wall s) of the ``model.step`` calls of a
  12 s deep knee bend (``test/test_model_knee.deep_knee_bend``: 10 deg ->
  ``--high-deg`` -> 10 deg, 200 N hip load, PI load loops at a 5 ms tick,
  5 increments of 1 ms per tick at the default mass scaling), and of the whole loop (controllers and
  the per-tick kinematics included);
- time per increment split into contact (active-set upkeep: the motion
  check and reselection of the pairs that moved; the force kernel on the
  active set), ligaments (frozen-path kernel; the wrapped-path refresh,
  every ``wrap_update_every`` increments), selective mass scaling (every
  ``mass_update_every`` increments) and the rest (rig kinematics and
  dynamics, the 13-DOF solve, work accounting, the Python call of each
  ``step``): total minus the parts.

The parts are timed in numba loops at states sampled along the same run
(``--samples`` ticks, each replayed increment by increment to count the
reselections), best of 3, then weighted by how often each part runs; the
total is the measured ``step`` wall time. Wall clock on a shared machine:
compare numbers from one run, not across runs.
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import time

import numpy as np
from numba import njit

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "test"))

import test_model_knee as kf  # noqa: E402
from knee_solver.core import contact as ct  # noqa: E402
from knee_solver.core import ligament as lg  # noqa: E402
from knee_solver.core import model as km  # noqa: E402
from knee_solver.core import rig as rg  # noqa: E402
from knee_solver.core.specimen import bundled_specimen_path, load_specimen  # noqa: E402


@njit(cache=True)
def _time_contact_kernel(cact, R, p, v, w, F, M, stats, n):
    for _ in range(n):
        ct.contact_kernel(*cact, R, p, v, w, F, M, stats)


@njit(cache=True)
def _time_select(cargs, cact, cref, R, p, margin_m, floor_m, n):
    for _ in range(n):
        for k in range(cargs[3].shape[0]):
            km._contact_select(cargs, cact, cref, R, p, margin_m, floor_m, k)


@njit(cache=True)
def _time_moved(cargs, cref, R, p, margin_m, n):
    c = 0
    for _ in range(n):
        for k in range(cargs[3].shape[0]):
            c += km._pair_moved(cargs[3], cargs[4], cref, R, p, margin_m, k)
    return c


@njit(cache=True)
def _time_ligaments(largs, R, p, v, w, nx, nv, ws, pts, body, npts, arc, refresh, n):
    for _ in range(n):
        lg.ligament_kernel_frozen(*largs, R, p, v, w, nx, nv, ws.Fl, ws.Ml, ws.node_f, ws.fl, ws.fs, ws.ff,
                                  ws.bl, ws.bs, ws.bf, pts, body, npts, arc, refresh, ws.lig_tmp)


@njit(cache=True)
def _time_mass(rig, cargs, cact, largs, prm, ws, pc, madd, n):
    for _ in range(n):
        km._selective_mass(rig, cargs, cact, largs, prm, ws, pc, madd)


def _best_s(call, n, repeats=3):
    call(1)
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        call(n)
        best = min(best, time.perf_counter() - t0)
    return best / n


def _part_times(m, n=200):
    """Seconds per call of each part at the model's current state (restored after)."""
    prm = m._step_params()
    ws = km._workspace(m.contact.n_pairs, m.ligaments.n_fibres, m.ligaments.n_bundles, m.ligaments.n_nodes,
                       m._largs[5].shape[0], m._cact[9].shape[0])
    wrap = [a.copy() for a in (m.wrap_points_body_m, m.wrap_point_body, m.wrap_n_points, m.wrap_arc_length_m)]
    cact = tuple(np.array(a, copy=True) for a in m._cact)
    cref = m._cref.copy()
    km._evaluate(m.rig, m.contact.kernel_args, cact, cref, m._largs, prm, m.q, m.qd, m.patella_com_m,
                 m.patella_quat, m.patella_v, m.patella_w, m.act, m.node_x, m.node_v, *wrap, False, ws)
    R, p, v, w = ws.R.copy(), ws.p.copy(), ws.v.copy(), ws.w.copy()
    F, M = np.zeros_like(p), np.zeros_like(p)
    stats = np.zeros((m.contact.n_pairs, ct.N_STATS))
    margin = float(m.options.contact_active_margin_m or 0.0)
    cargs = m.contact.kernel_args
    floor = float(m.options.contact_near_m)
    # scratch copies for the reselection, made once: copying inside the timed call would time
    # the copy of the 24 MB distance grid too
    cact_sel = tuple(np.array(a, copy=True) for a in cact)
    cref_sel = cref.copy()
    out = {
        "contact_kernel": _best_s(lambda k: _time_contact_kernel(cact, R, p, v, w, F, M, stats, k), n),
        "contact_check": _best_s(lambda k: _time_moved(cargs, cref, R, p, margin, k), n),
        "contact_select_all": _best_s(lambda k: _time_select(cargs, cact_sel, cref_sel, R, p, margin, floor, k),
                                      max(n // 10, 2)),
        "ligaments": _best_s(lambda k: _time_ligaments(m._largs, R, p, v, w, m.node_x, m.node_v, ws,
                                                       *[a.copy() for a in wrap], False, k), n),
        "wrap_refresh": _best_s(lambda k: _time_ligaments(m._largs, R, p, v, w, m.node_x, m.node_v, ws,
                                                          *[a.copy() for a in wrap], True, k), max(n // 10, 2)),
        "mass": _best_s(lambda k: _time_mass(m.rig, cargs, cact, m._largs, prm, ws, m.patella_com_m,
                                             m._madd.copy(), k), max(n // 5, 2)),
    }
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--high-deg", type=float, default=105.0, help="peak flexion target of the DKB, deg")
    ap.add_argument("--samples", type=int, default=24, help="ticks at which the parts are timed")
    args = ap.parse_args(argv)
    spec = load_specimen(bundled_specimen_path("ps_tka"))
    cfg = rg.load_rig_config()
    m = km.KneeModel(spec, cfg)
    kf.deep_knee_bend(m, duration_s=12.0, max_ticks=4)      # compile / load the caches
    duration_s = 12.0
    n_ticks = int(round(duration_s / kf.DKB_CONTROL_PERIOD_S))
    sample_ticks = set(np.linspace(20, n_ticks - 20, args.samples).astype(int).tolist())
    m = km.KneeModel(spec, cfg)
    step = m.step
    parts = []
    counters = {"ticks": 0, "sampled_increments": 0, "reselections": 0}

    def sampled_step(n_steps, commands=None, **kw):
        tick = counters["ticks"]
        counters["ticks"] += 1
        if tick not in sample_ticks:
            return step(n_steps, commands, **kw)
        parts.append(_part_times(m))
        # replay the tick increment by increment: how often pairs are reselected
        for _ in range(n_steps):
            before = m._cref.copy()
            step(1, commands)
            counters["reselections"] += int(np.sum(np.any(m._cref != before, axis=1)))
            counters["sampled_increments"] += 1
        return None

    m.step = sampled_step
    kf.deep_knee_bend(m, duration_s=duration_s, hip_load_n=-200.0, low_deg=10.0, high_deg=args.high_deg)
    # the sampled ticks ran increment by increment between timings: the totals come from a clean run
    m2 = km.KneeModel(spec, cfg)
    t0 = time.perf_counter()
    r2 = kf.deep_knee_bend(m2, duration_s=duration_s, hip_load_n=-200.0, low_deg=10.0, high_deg=args.high_deg)
    loop_wall = time.perf_counter() - t0 - r2["settle_wall_s"]
    sim_s = r2["ticks"] * kf.DKB_CONTROL_PERIOD_S
    per_inc = r2["wall_s"] / r2["steps"]
    med = {k: float(np.median([p_[k] for p_ in parts])) for k in parts[0]}
    sel_rate = counters["reselections"] / max(counters["sampled_increments"], 1) / m.contact.n_pairs
    opt = m.options
    contact_s = med["contact_kernel"] + med["contact_check"] + sel_rate * med["contact_select_all"]
    lig_s = med["ligaments"] + (med["wrap_refresh"] - med["ligaments"]) / opt.wrap_update_every
    mass_s = med["mass"] / opt.mass_update_every
    other_s = per_inc - contact_s - lig_s - mass_s
    flex = np.degrees(r2["flexion_rad"])
    print(f"# ps_tka DKB 10 -> {args.high_deg:.0f} -> 10 deg, {duration_s:.0f} s simulated, dt {m2.dt_s:.1e} s, "
          f"{r2['steps']} increments; flexion reached {flex.max():.1f} deg; parts at {len(parts)} sampled ticks")
    print(f"{'real-time factor, step calls (simulated s / wall s)':58s} {sim_s / r2['wall_s']:8.2f}")
    print(f"{'real-time factor, whole loop (PI, kinematics per tick)':58s} {sim_s / loop_wall:8.2f}")
    rows = [
        ("time per increment, total", per_inc),
        ("  contact: force kernel on the active set", med["contact_kernel"]),
        ("  contact: active-set motion check", med["contact_check"]),
        (f"  contact: reselection ({sel_rate:.3f} per pair-increment)", sel_rate * med["contact_select_all"]),
        ("  ligaments: frozen-path kernel", med["ligaments"]),
        (f"  ligaments: wrapped-path refresh (1 in {opt.wrap_update_every})",
         (med["wrap_refresh"] - med["ligaments"]) / opt.wrap_update_every),
        (f"  selective mass scaling (1 in {opt.mass_update_every})", mass_s),
        ("  integration and other (total minus the parts)", other_s),
    ]
    for name, sec in rows:
        print(f"{name:58s} {sec * 1e6:8.1f} us ({100 * sec / per_inc:4.1f} %)")


if __name__ == "__main__":
    main()
