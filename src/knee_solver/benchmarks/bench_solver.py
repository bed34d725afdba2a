"""Solver speed on the bundled ps_tka in the full KKS rig, numba kernels vs plain NumPy.

Run: ``python src/knee_solver/benchmarks/bench_solver.py`` (project env sourced).

Prints one table:

- deep knee bend (12 s simulated, 10 -> 105 -> 10 deg, 200 N total hip load,
  PI load loops at a 5 ms tick, ``test/test_model_knee.deep_knee_bend``):
  increments/s and real-time factor of the whole loop (controllers included)
  and of the ``step`` calls alone;
- contact queries/s (all four pairs, one loaded DKB state);
- one I-E laxity curve (1..10 N m internal at 30 deg, each level settled
  from the previous).

The plain-NumPy column is the same computation with the NumPy references
(``contact.contact_wrenches_reference`` on the grid field and
``ligament.ligament_wrenches_reference``) per increment: it is timed on a few
increments and extrapolated to the increments the numba run took (the rig and
integrator arithmetic are not included in the reference, so it is a lower
bound of a NumPy solver's cost). Wall clock of this process on one core; JIT
compilation is cached (``cache=True``) and excluded by a warm-up.
Also prints the effect of mass scaling on a DKB segment (scaled to the default
``ModelOptions.mass_scaling_dt_s`` vs unscaled 1e-4 s increments).
"""

from __future__ import annotations

import pathlib
import sys
import time

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "test"))

import test_model_knee as kf  # noqa: E402
from knee_solver.core import contact as ct  # noqa: E402
from knee_solver.core import ligament as lg  # noqa: E402
from knee_solver.core import model as km  # noqa: E402
from knee_solver.core import rig as rg  # noqa: E402
from knee_solver.core.bodies import N_BODIES  # noqa: E402
from knee_solver.core.specimen import bundled_specimen_path, load_specimen  # noqa: E402


def reference_increment_s(m, n=3):
    """Wall time of one increment's force evaluation with the NumPy references."""
    R, p, v, w = m.body_states()
    t0 = time.perf_counter()
    for _ in range(n):
        ct.contact_wrenches_reference(m.contact, R, p, v, w, distance="grid")
        lg.ligament_wrenches_reference(m.ligaments, R, p, v, w, m.node_x, m.node_v)
    return (time.perf_counter() - t0) / n


def contact_rates(m, n=2000):
    R, p, v, w = m.body_states()
    F = np.zeros((N_BODIES, 3))
    M = np.zeros((N_BODIES, 3))
    stats = np.zeros((m.contact.n_pairs, ct.N_STATS))
    ct.accumulate_contact_wrenches(m.contact, R, p, v, w, F, M, stats)
    t0 = time.perf_counter()
    for _ in range(n):
        ct.accumulate_contact_wrenches(m.contact, R, p, v, w, F, M, stats)
    kern = n / (time.perf_counter() - t0)
    t0 = time.perf_counter()
    for _ in range(3):
        ct.contact_wrenches_reference(m.contact, R, p, v, w, distance="grid")
    return kern, 3 / (time.perf_counter() - t0)


def laxity_curve(m):
    Mm, h = np.zeros((7, 7)), np.zeros(7)
    rg.rig_dynamics(m.rig, np.zeros(7), np.zeros(7), Mm, h)
    base = dict(hip_is=-50.0 + h[0], quadriceps=20.0, ankle_flexion=0.0, ankle_ml=0.0)
    kw = dict(modes={"quadriceps": "load"}, hold_flexion_rad=np.radians(30.0), force_tol_n=0.5,
              moment_tol_nm=0.05, kinetic_energy_tol_j=1e-5, max_iterations=20000)
    m.settle(loads={**base, "ankle_ie": 0.0}, **kw)
    ie0 = m.tibiofemoral().internal_rad[0]
    t0 = time.perf_counter()
    rows = []
    for tq in range(1, 11):
        r = m.settle(loads={**base, "ankle_ie": float(tq)}, **kw)
        rows.append((tq, np.degrees(m.tibiofemoral().internal_rad[0] - ie0), r.converged, r.iterations))
    return time.perf_counter() - t0, rows


def main():
    spec = load_specimen(bundled_specimen_path("ps_tka"))
    cfg = rg.load_rig_config()
    m = km.KneeModel(spec, cfg)
    kf.deep_knee_bend(m, duration_s=12.0, max_ticks=4)   # compile / load the cache
    m = km.KneeModel(spec, cfg)
    t0 = time.perf_counter()
    r = kf.deep_knee_bend(m, duration_s=12.0, hip_load_n=-200.0, low_deg=10.0, high_deg=105.0)
    loop_wall = time.perf_counter() - t0 - r["settle_wall_s"]
    sim = r["ticks"] * kf.DKB_CONTROL_PERIOD_S
    flex = np.degrees(r["flexion_rad"])
    e = m.outputs()["energy_j"]
    work = sum(abs(e[k]) for k in km.W_NAMES)
    ref_inc = reference_increment_s(m)
    kc, kr = contact_rates(m)
    lax_wall, rows = laxity_curve(km.KneeModel(spec, cfg))
    lax_steps = sum(row[3] for row in rows)
    print(f"# ps_tka in the full KKS rig; dt = {m.dt_s:.1e} s (selective mass scaling), {r['steps']} increments")
    print(f"{'quantity':52s} {'numba':>12s} {'plain NumPy':>14s}")
    print(f"{'DKB increments/s (step calls)':52s} {r['steps'] / r['wall_s']:12.0f} {1.0 / ref_inc:14.1f}")
    print(f"{'DKB real-time factor, step calls only':52s} {sim / r['wall_s']:12.2f} {m.dt_s / ref_inc:14.4f}")
    print(f"{'DKB real-time factor, whole loop (PI, kinematics)':52s} {sim / loop_wall:12.2f} {'-':>14s}")
    print(f"{'contact queries/s (all 4 pairs, loaded state)':52s} {kc:12.0f} {kr:14.1f}")
    print(f"{'I-E laxity curve, 10 levels, wall s':52s} {lax_wall:12.2f} {lax_steps * ref_inc:14.0f}")
    print(f"# plain NumPy: force evaluation per increment timed on 3 increments, extrapolated to the same"
          f" increments ({r['steps']} DKB, {lax_steps} laxity)")
    print(f"# DKB flexion {flex.min():.0f}..{flex.max():.0f} deg, final {flex[-1]:.1f}; max kinetic energy "
          f"{r['kinetic_j'].max():.3f} J; energy balance error {e['balance_error']:.3e} J of {work:.1f} J work; "
          f"work of mass-scaling updates {e['work_mass_scaling']:.3e} J")
    c = r["contact_n"]
    print(f"# DKB contact force range N: medial {c[:, 0].min():.0f}..{c[:, 0].max():.0f}, lateral "
          f"{c[:, 1].min():.0f}..{c[:, 1].max():.0f}, PF {c[:, 2].min():.0f}..{c[:, 2].max():.0f}, post-cam "
          f"{c[:, 3].min():.0f}..{c[:, 3].max():.0f}; quadriceps load max {r['load'][:, 2].max():.0f} N")
    print("# laxity, internal rotation deg at 1..10 N m: " + " ".join(f"{row[1]:.1f}" for row in rows)
          + f"; converged {sum(row[2] for row in rows)}/10")
    # mass scaling effect: the first 1.5 s of the DKB with and without scaling
    seg = {}
    for label, opts in ((f"scaled {km.ModelOptions().mass_scaling_dt_s:g} s", km.ModelOptions()),
                        ("unscaled 1e-4 s", km.ModelOptions(mass_scaling_dt_s=None, dt_s=1e-4))):
        mm = km.KneeModel(spec, cfg, opts)
        rr = kf.deep_knee_bend(mm, duration_s=12.0, max_ticks=300, record_every_ticks=300)
        seg[label] = (np.degrees(mm.tibiofemoral().flexion_rad[0]), mm.outputs()["contact"], rr["wall_s"],
                      np.diag(mm.added_mass_matrix).copy())
    for label, (fl, cs, wall, added) in seg.items():
        print(f"# {label}: flexion after 1.5 s {fl:.2f} deg; contact N medial {cs['medial'].normal_force_n:.0f}, "
              f"lateral {cs['lateral'].normal_force_n:.0f}, PF {cs['patellofemoral'].normal_force_n:.0f}; "
              f"step wall {wall:.2f} s; added mass diag (rig 7, patella 3 kg, 3 kg m^2) {np.round(added, 3)}")


if __name__ == "__main__":
    main()
