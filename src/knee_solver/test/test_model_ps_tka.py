"""KneeModel on the bundled ps_tka in the full KKS rig: equilibrium, laxity, deep knee bend.

Numbers measured on this machine are in the report of the commit that added
these tests; the assertions are the physical requirements with stated
tolerances.
"""

import os
import sys
import time

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))
import test_model_knee as kf  # noqa: E402
from knee_solver.core import contact as ct
from knee_solver.core import ligament as lg
from knee_solver.core import model as km
from knee_solver.core import rig as rg
from knee_solver.core import sdf
from knee_solver.core.bodies import BODY_INDEX
from knee_solver.core.specimen import bundled_specimen_path, load_specimen

PATELLA = BODY_INDEX["patella"]
LAXITY_FLEXION_RAD = np.radians(30.0)


@pytest.fixture(scope="module")
def specimen():
    return load_specimen(bundled_specimen_path("ps_tka"))


@pytest.fixture(scope="module")
def model(specimen):
    return km.KneeModel(specimen, rg.load_rig_config())


def laxity_loads(m, ie_torque_nm):
    """Passive laxity: 50 N total compressive hip load (sled weight carried), 20 N quadriceps
    tone, ankle flexion torque and M-L load zero, I-E torque applied; flexion held."""
    Mm, h = np.zeros((7, 7)), np.zeros(7)
    rg.rig_dynamics(m.rig, np.zeros(7), np.zeros(7), Mm, h)
    return dict(hip_is=-50.0 + h[0], quadriceps=20.0, ankle_flexion=0.0, ankle_ml=0.0, ankle_ie=ie_torque_nm)


def settle_laxity(m, ie_torque_nm, max_iterations=20000):
    return m.settle(modes={"quadriceps": "load"}, loads=laxity_loads(m, ie_torque_nm),
                    hold_flexion_rad=LAXITY_FLEXION_RAD, force_tol_n=0.5, moment_tol_nm=0.05,
                    kinetic_energy_tol_j=1e-5, max_iterations=max_iterations)


def _hold_moment(m, hold_target_rad):
    """The flexion hold as an external load, from its definition (ModelOptions)."""
    R, p, _, _ = m.body_states()
    a = m.frames.T_femur_anat[:3, 1]
    e1 = R[0] @ a
    xt = (R[0].T @ R[1])[:, 0]
    ref = np.array([1.0, 0.0, 0.0]) - a[0] * a
    ref /= np.linalg.norm(ref)
    xt = xt - (xt @ a) * a
    ang = np.arctan2(np.cross(ref, xt) @ a, ref @ xt)
    hm = np.clip(-m.options.hold_stiffness_n_m_per_rad * (ang - hold_target_rad),
                 -m.options.hold_moment_limit_n_m, m.options.hold_moment_limit_n_m)
    M = np.zeros((4, 3))
    M[1] += hm * e1
    M[0] -= hm * e1
    return M


def test_settled_laxity_state_is_in_static_equilibrium(model):
    """After settling at 30 deg under 5 N m I-E torque: the net force and moment on the free
    patella and the net generalized force on every free rig coordinate vanish (0.5 N,
    0.05 N m), recomputed here from the public force functions, not the step kernel."""
    m = model
    m.reset()
    settle_laxity(m, 0.0)
    res = settle_laxity(m, 5.0)
    assert res.converged, res.message
    R, p, v, w = m.body_states()
    v[:] = 0.0
    w[:] = 0.0
    Fc, Mc, _ = ct.contact_wrenches(m.contact, R, p, v, w)
    lr = lg.ligament_wrenches(m.ligaments, R, p, v, w, m.node_x)
    F = Fc + lr.body_force_n
    M = Mc + lr.body_moment_n_m
    net_f = F[PATELLA] + m.rig.patella_mass_kg[0] * m.rig.gravity_m_per_s2
    net_m = M[PATELLA] + np.cross(p[PATELLA] - m.patella_com_m, F[PATELLA])
    assert np.max(np.abs(net_f)) < 0.5
    assert np.max(np.abs(net_m)) < 0.05
    Q = np.zeros(7)
    rg.rig_project_wrench(m.rig, m.q, F, M + _hold_moment(m, LAXITY_FLEXION_RAD), p, Q)
    mode = m.mode.copy()
    mode[rg.CHANNEL_INDEX["quadriceps"]] = rg.MODE_LOAD
    load = np.zeros(7)
    rg.actuator_generalized_forces(m.rig, mode, m.q, np.zeros(7), m.act, Q, load)
    Mm, h = np.zeros((7, 7)), np.zeros(7)
    rg.rig_dynamics(m.rig, m.q, np.zeros(7), Mm, h)
    r = Q - h
    prismatic = [j for j in range(7) if m.rig.jtype[j] == 1]
    revolute = [j for j in range(7) if m.rig.jtype[j] == 0]
    assert np.max(np.abs(r[prismatic])) < 0.5, r
    assert np.max(np.abs(r[revolute])) < 0.05, r
    assert abs(m.tibiofemoral().flexion_rad[0] - LAXITY_FLEXION_RAD) < np.radians(3.0)


def test_internal_external_laxity_curve_is_monotonic_and_plausible(model):
    """1..10 N m internal and external at 30 deg: rotation grows monotonically with torque;
    a PS TKA under 10 N m each way has an envelope of a few tens of degrees. The curve is
    fast after compilation (measured ~1 s for 10 levels on one shared core; asserted < 10 s)."""
    m = model
    m.reset()
    settle_laxity(m, 0.0)
    ie0 = m.tibiofemoral().internal_rad[0]
    curves = {}
    for sign in (1.0, -1.0):
        settle_laxity(m, 0.0)
        t0 = time.perf_counter()
        rot = []
        for torque in range(1, 11):
            res = settle_laxity(m, sign * torque)
            assert res.converged, (sign * torque, res.message)
            rot.append(np.degrees(m.tibiofemoral().internal_rad[0] - ie0))
        curves[sign] = (np.array(rot), time.perf_counter() - t0)
    internal, t_int = curves[1.0]
    external, t_ext = curves[-1.0]
    assert np.all(np.diff(internal) > 0.0) and internal[0] > 0.0
    assert np.all(np.diff(external) < 0.0) and external[0] < 0.0
    envelope = internal[-1] - external[-1]
    assert 10.0 < envelope < 60.0, (internal, external)
    assert t_int < 10.0 and t_ext < 10.0


def test_contact_active_set_gives_exactly_the_full_evaluation(specimen):
    """The active set only skips samples the full kernel would skip: bitwise equal states."""
    cfg = rg.load_rig_config()
    a = km.KneeModel(specimen, cfg)
    b = km.KneeModel(specimen, cfg, km.ModelOptions(contact_active_margin_m=None))
    ra = kf.deep_knee_bend(a, duration_s=12.0, max_ticks=40, record_every_ticks=20)
    rb = kf.deep_knee_bend(b, duration_s=12.0, max_ticks=40, record_every_ticks=20)
    np.testing.assert_array_equal(a.state_vector(), b.state_vector())
    np.testing.assert_array_equal(ra["contact_n"], rb["contact_n"])
    out = a.outputs()["contact"]
    assert out["lateral"].normal_force_n > 10.0 and out["patellofemoral"].normal_force_n > 10.0


def test_contact_outputs_on_the_active_set_equal_the_full_kernel_and_leave_the_run_unchanged(specimen):
    """outputs() evaluates contact on the active set (reselecting the pairs that moved): every
    per-pair statistic is bitwise what the kernel gives on every sample, at states along the
    deep knee bend, and asking for outputs every tick leaves the run bitwise the same."""
    cfg = rg.load_rig_config()
    a = km.KneeModel(specimen, cfg)
    b = km.KneeModel(specimen, cfg)
    compared = []

    def check(m):
        R, p, v, w = m.body_states()
        table = m._contact_stats(R, p, v, w).table
        _, _, full = ct.contact_wrenches(m.contact, R, p, v, w)
        np.testing.assert_array_equal(table, full.table)
        compared.append(float(np.sum(full.normal_force_n)))

    ra = kf.deep_knee_bend(a, duration_s=12.0, max_ticks=60, record_every_ticks=1, on_tick=check)
    rb = kf.deep_knee_bend(b, duration_s=12.0, max_ticks=60, record_every_ticks=30)
    np.testing.assert_array_equal(a.state_vector(), b.state_vector())
    np.testing.assert_array_equal(ra["flexion_rad"][::30], rb["flexion_rad"])
    assert len(compared) == 60 and min(compared) > 20.0


@pytest.fixture(scope="module")
def early_dkb_state(specimen):
    """A model 20 ticks into the deep knee bend (tibiofemoral and patellofemoral contact loaded)."""
    m = km.KneeModel(specimen, rg.load_rig_config())
    kf.deep_knee_bend(m, duration_s=12.0, max_ticks=20)
    return m, m.body_states()


def _pair_samples(args, k):
    """Slave-frame points (n, 3) of pair k's samples in contact kernel arrays (full or active set)."""
    first, end = args[6][args[3][k, 4]], args[6][args[3][k, 5]]
    return args[9][args[8][first]:args[8][end], :3]


def _rotation(axis_angle):
    angle = np.linalg.norm(axis_angle)
    if angle == 0.0:
        return np.eye(3)
    k = axis_angle / angle
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * K @ K


def _move_slaves(R, p, R0, p0, centre, rot, shift):
    """Tibia and patella (rows 0, 1 of ``rot``/``shift``) rotated about ``centre`` (tibia frame) and shifted."""
    for b, body in enumerate(("tibia", "patella")):
        i = BODY_INDEX[body]
        dR = _rotation(rot[b])
        R[i] = dR @ R0[i]
        c = p0[i] + R0[i] @ centre
        p[i] = c + dR @ (p0[i] - c) + shift[b]


def test_contact_active_set_holds_every_sample_the_kernel_or_mass_scaling_needs_until_reselection(early_dkb_state):
    """Select the active set at a loaded pose, then move the tibia and patella by random rigid
    motions up to the largest that :func:`model._pair_moved` still accepts (each within a few
    percent of the margin). At every moved pose the kernel on the active set gives bitwise the
    full kernel's forces and stats, and every sample within the mass scaling's near-contact
    distance (trilinear) is in the active set. The per-block screens make this depend on
    which block a sample has moved into, so the motions are many and as large as allowed."""
    m, (R0, p0, v, w) = early_dkb_state
    ka = m.contact.kernel_args
    margin = float(m.options.contact_active_margin_m)
    floor = float(m.options.contact_near_m)
    cact = km.active_set_arrays(ka)
    cref = np.zeros((m.contact.n_pairs, 12))
    for k in range(m.contact.n_pairs):
        km._contact_select(ka, cact, cref, R0, p0, margin, floor, k)
    n_active = sum(_pair_samples(cact, k).shape[0] for k in range(m.contact.n_pairs))
    assert 0 < n_active < ka[9].shape[0] // 4
    rng = np.random.default_rng(7)
    centre = np.mean([ka[4][k, 3:6] for k in range(m.contact.n_pairs)], axis=0)
    tested = 0
    for _ in range(60):
        R, p = R0.copy(), p0.copy()
        rot = rng.normal(size=(3, 3)) * 1e-3
        shift = rng.normal(size=(3, 3)) * 1e-4
        lo, hi = 0.0, 1.0
        for _ in range(30):     # the largest scale of this motion every pair still accepts
            mid = 0.5 * (lo + hi)
            _move_slaves(R, p, R0, p0, centre, mid * rot, mid * shift)
            moved = any(km._pair_moved(ka[3], ka[4], cref, R, p, margin, k) for k in range(m.contact.n_pairs))
            lo, hi = (lo, mid) if moved else (mid, hi)
        _move_slaves(R, p, R0, p0, centre, lo * rot, lo * shift)
        out = []
        for args in (ka, cact):
            F, M = np.zeros_like(p), np.zeros_like(p)
            stats = np.zeros((m.contact.n_pairs, ct.N_STATS))
            ct.contact_kernel(*args, R, p, v, w, F, M, stats)
            out.append((F, M, stats))
        for x, y in zip(*out):
            np.testing.assert_array_equal(x, y)
        # near-contact samples (what the selective mass scaling reads) are all active
        for k in range(m.contact.n_pairs):
            mst, slv, g = ka[3][k, 0], ka[3][k, 1], ka[3][k, 2]
            A = R[mst].T @ R[slv]
            t = R[mst].T @ (p[slv] - p[mst])
            pts = _pair_samples(ka, k)
            uvw = ((pts @ A.T + t) - ka[2][g, :3]) * ka[2][g, 4]
            near = [tuple(pts[n]) for n in range(pts.shape[0])
                    if ct._trilinear_index(ka[0], ka[1][g, 0], ka[1][g, 1], ka[1][g, 2], ka[1][g, 3],
                                           *uvw[n]) <= floor]
            active = {tuple(x) for x in _pair_samples(cact, k)}
            assert all(x in active for x in near), k
            tested += len(near)
    assert tested > 1000


def _reachable_blocks(x, r, n_nodes, n_blocks):
    """Brute force: the screen blocks the kernel may look up for an index coordinate within r of x."""
    block = sdf.SCREEN_BLOCK_CELLS
    lo, hi = max(x - r, 0.0), min(x + r, n_nodes - 1.0 - 1e-9)
    return [b for b in range(n_blocks) if lo <= hi and b * block <= hi and (b + 1) * block > lo]


def _workspace_like(m, fill=None):
    """A fresh increment workspace; with ``fill``, every temporary (the ``*_tmp`` fields) holds garbage:
    NaN in the float arrays, -7 in the integer ones, True in the boolean ones."""
    ws = km._workspace(m.contact.n_pairs, m.ligaments.n_fibres, m.ligaments.n_bundles, m.ligaments.n_nodes,
                       m._largs[5].shape[0], m._cact[9].shape[0])
    if fill is not None:
        for name in ws._fields:
            if name.endswith("_tmp"):
                value = getattr(ws, name)
                for a in (value if isinstance(value, tuple) else (value,)):
                    a[...] = {"f": np.nan, "i": -7, "b": True}[a.dtype.kind]
    return ws


def test_increment_temporaries_are_written_before_they_are_read(early_dkb_state):
    """The increment keeps its temporaries in the workspace (no allocation inside the loop,
    ``knee_solver.core.jit``): whatever they hold before a force evaluation and a selective mass
    update, the forces, the rig dynamics and the added mass come out bitwise the same."""
    m, _ = early_dkb_state
    prm = m._step_params()

    def evaluate(ws, refresh):
        km._evaluate(m.rig, m.contact.kernel_args, m._cact, m._cref, m._largs, prm, m.q, m.qd, m.patella_com_m,
                     m.patella_quat, m.patella_v, m.patella_w, m.act, m.node_x, m.node_v, m.wrap_points_body_m,
                     m.wrap_point_body, m.wrap_n_points, m.wrap_arc_length_m, refresh, ws)
        madd = np.zeros((13, 13))
        km._selective_mass(m.rig, m.contact.kernel_args, m._cact, m._largs, prm, ws, m.patella_com_m, madd)
        return madd

    for refresh in (True, False):
        evaluate(_workspace_like(m), refresh)       # active set and wrapped paths up to date at this state
        clean, dirty = _workspace_like(m), _workspace_like(m, fill="garbage")
        madd_clean, madd_dirty = evaluate(clean, refresh), evaluate(dirty, refresh)
        assert np.all(np.isfinite(madd_clean)) and madd_clean[0, 0] > 0.0
        np.testing.assert_array_equal(madd_dirty, madd_clean)
        for name in clean._fields:
            if not name.endswith("_tmp"):
                np.testing.assert_array_equal(getattr(dirty, name), getattr(clean, name), err_msg=name)
        assert np.abs(clean.Fc).max() > 10.0 and np.abs(clean.Fl).max() > 1.0 and clean.Mm[0, 0] > 0.0


def test_contact_selection_leaves_out_only_samples_above_every_screen_they_can_reach(early_dkb_state):
    """The invariant behind the active set, checked against brute force at a loaded pose: a
    sample left out has trilinear phi above the margin plus the larger of the near-contact
    floor and every block screen within the margin's reach; and ``_screen_near`` returns at
    least the largest such screen for index points on and around block edges and the box."""
    m, (R, p, _, _) = early_dkb_state
    ka = m.contact.kernel_args
    gi, gr, blocks = ka[1][0], ka[2][0], ka[11]
    margin = float(m.options.contact_active_margin_m)
    floor = float(m.options.contact_near_m)
    r = margin * gr[4]
    nb = gi[5:8]
    shape = gi[1:4]

    def brute(u):
        best = -np.inf
        for i in _reachable_blocks(u[0], r, shape[0], nb[0]):
            for j in _reachable_blocks(u[1], r, shape[1], nb[1]):
                for k in _reachable_blocks(u[2], r, shape[2], nb[2]):
                    best = max(best, blocks[gi[4] + (i * nb[1] + j) * nb[2] + k])
        return best

    rng = np.random.default_rng(3)
    block = sdf.SCREEN_BLOCK_CELLS
    edges = rng.integers(0, nb, size=(300, 3)) * block + rng.uniform(-0.4, 0.4, size=(300, 3))
    anywhere = rng.uniform(-2.0, shape + 1.0, size=(300, 3))
    for u in np.vstack([edges, anywhere]):
        assert km._screen_near(blocks, gi, *u, r) >= brute(u), u
    cact = km.active_set_arrays(ka)
    cref = np.zeros((m.contact.n_pairs, 12))
    n_out = n_floor = 0
    for k in range(m.contact.n_pairs):
        km._contact_select(ka, cact, cref, R, p, margin, floor, k)
        mst, slv = ka[3][k, 0], ka[3][k, 1]
        A = R[mst].T @ R[slv]
        t = R[mst].T @ (p[slv] - p[mst])
        pts = _pair_samples(ka, k)
        active = {tuple(x) for x in _pair_samples(cact, k)}
        uvw = ((pts @ A.T + t) - gr[:3]) * gr[4]
        for n in range(pts.shape[0]):
            if tuple(pts[n]) in active:
                continue
            phi = ct._trilinear_index(ka[0], gi[0], gi[1], gi[2], gi[3], *uvw[n])
            if phi > margin + gr[5]:
                continue         # beyond the largest screen: nothing to check
            near = brute(uvw[n])
            assert phi > margin + max(floor, near), (k, n, phi, near)
            n_out += 1
            n_floor += near < floor
    assert n_out > 100 and n_floor > 0, (n_out, n_floor)


def test_deep_knee_bend_reaches_deep_flexion_and_returns(specimen):
    """KKS deep knee bend, 12 s, 200 N total hip load, ankle loads under PI control at zero,
    quadriceps travel from a flexion loop: flexion 10 -> >= 100 deg -> back within 5 deg,
    no divergence, quasi-static (kinetic energy < 1 J), ankle I-E torque and M-L load within
    0.01 N m / 0.1 N of zero, energy balance error < 1 % of the work done."""
    m = km.KneeModel(specimen, rg.load_rig_config())
    r = kf.deep_knee_bend(m, duration_s=12.0, hip_load_n=-200.0, low_deg=10.0, high_deg=105.0)
    flex = np.degrees(r["flexion_rad"])
    assert np.all(np.isfinite(r["q"]))
    assert flex.max() >= 100.0
    assert abs(flex[-1] - 10.0) < 5.0
    assert np.max(r["kinetic_j"]) < 1.0
    ie = r["load"][:, rg.CHANNEL_INDEX["ankle_ie"]]
    ml = r["load"][:, rg.CHANNEL_INDEX["ankle_ml"]]
    assert np.max(np.abs(ie)) < 0.01 and np.max(np.abs(ml)) < 0.1
    e = m.outputs()["energy_j"]
    work = sum(abs(e[k]) for k in km.W_NAMES)
    assert abs(e["balance_error"]) < 0.01 * work
    # lateral tibiofemoral and patellofemoral contact throughout
    assert np.min(r["contact_n"][:, 1]) > 10.0 and np.min(r["contact_n"][5:, 2]) > 10.0


def test_deep_knee_bend_is_deterministic(specimen):
    cfg = rg.load_rig_config()
    runs = []
    for _ in range(2):
        m = km.KneeModel(specimen, cfg)
        r = kf.deep_knee_bend(m, duration_s=12.0, max_ticks=40)
        runs.append((m.state_vector(), r["flexion_rad"], m.work.copy()))
    for x, y in zip(runs[0], runs[1]):
        np.testing.assert_array_equal(x, y)


def test_deep_knee_bend_passes_120_deg_without_patellar_rotation_instability(specimen):
    """Deep flexion: the DKB driven to a 120 deg target passes 120 deg (the flexion loop
    overshoots it) with no period-two oscillation of the patella. Without the load stiffness
    of the tendon and contact forces in the patella's selective mass, the patella's rotation
    about its contact patch (physical inertia ~1e-5 kg m^2, ~200 N m/rad of kN tendon forces
    turning with it) exceeded the stability limit from ~75 deg: an odd-even oscillation of
    10-70 um grew with flexion and diverged at ~127 deg (measured at 78..127 deg)."""
    m = km.KneeModel(specimen, rg.load_rig_config())
    step = m.step
    amplitude_m = []

    def step_by_increment(n_steps, commands=None, **kw):
        x = []
        for _ in range(n_steps):
            step(1, commands)
            x.append(m.patella_com_m.copy())
        x = np.asarray(x)
        # amplitude of the period-two component (the central-difference instability's signature)
        amplitude_m.append(np.max(np.abs(x[2:] - 2.0 * x[1:-1] + x[:-2])) / 4.0)

    m.step = step_by_increment
    r = kf.deep_knee_bend(m, duration_s=12.0, hip_load_n=-200.0, low_deg=10.0, high_deg=120.0,
                          max_ticks=1100, record_every_ticks=10)
    flex = np.degrees(r["flexion_rad"])
    assert np.all(np.isfinite(r["q"])) and np.all(np.isfinite(m.state_vector()))
    assert flex.max() >= 120.0, flex.max()
    # measured with the fix: < 3 um anywhere (start-up and flexion-loop transients), ~0.1 um beyond 90 deg
    assert np.max(amplitude_m) < 5e-6, (np.max(amplitude_m), int(np.argmax(amplitude_m)))
    assert np.max(r["kinetic_j"]) < 1.0
    assert np.min(r["contact_n"][5:, 2]) > 10.0       # the patella stays on the femoral component
