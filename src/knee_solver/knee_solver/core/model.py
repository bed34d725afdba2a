"""The virtual knee in the virtual KKS: assembly, explicit stepping, settling, outputs.

A :class:`KneeModel` holds the mounted rig (:mod:`.rig`), the contact model
(:mod:`.contact`), the ligament arrays, and the state:

- ``q`` (7,) rig coordinates and ``qd`` (7,) their mid-step rates;
- the free patella: COM position (3,) m, orientation quaternion (4,)
  ``(w, x, y, z)``, COM velocity (3,) and angular velocity (3,) (world);
- actuator lag states (7, 2);
- accumulated work of every force group (J).

``step`` advances the dynamic mode in one numba loop
(:func:`_advance`, central difference as in :mod:`.integrator`); ``settle``
runs the same loop with kinetic damping (dynamic relaxation) with chosen
coordinates fixed, loaded or free, optionally holding knee flexion with a
stiff torsional servo between femur and tibia (the hand of the examiner);
``outputs`` reports poses, Grood-Suntay kinematics (with side), ligament
and contact results, actuator channels and energies.

Ligaments
---------
When ``knee_solver.core.ligament`` is not available the model uses its own
straight-line bundle kernel (:func:`ligament_kernel`): parallel
tension-only Blankevoort (1991) fibres between body-fixed points,
``f = 0.25 k e^2 / e_l`` in the toe (``0 <= e <= 2 e_l``) and
``k (e - e_l)`` beyond, plus ``c de/dt`` while taut; wrapping surfaces and
mid-nodes are ignored there (reported in ``KneeModel.notes``).

Mass scaling adds inertia only; gravity acts on the physical masses.
Determinism: no clocks or RNG; the same inputs give identical arrays.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numba import njit

from . import bodies as B
from . import contact as ct
from . import integrator as itg
from . import kinematics as kin
from . import rig as rg
from .spatial import matrix_to_quat, quat_integrate, quat_to_matrix

__all__ = ["LigamentArrays", "ligament_arrays_from_specimen", "ligament_kernel", "ligament_kernel_reference",
           "ModelOptions", "KneeModel", "BodyLoad", "SettleResult", "Trajectory"]

FEMUR, TIBIA, PATELLA, QUAD = (B.BODY_INDEX[n] for n in ("femur", "tibia", "patella", "quadriceps"))
# energy/work slots
W_LIGAMENT, W_CONTACT, W_ACTUATOR, W_EXTERNAL, W_DISSIPATED, W_HOLD = range(6)
N_WORK = 6


# ---------------------------------------------------------------- straight-line ligaments

class LigamentArrays(NamedTuple):
    """Fibres of all bundles packed for the kernel.

    Attributes
    ----------
    body_a, body_b : (n,) int64, body slot of origin / insertion
    point_a_m, point_b_m : (n, 3) float64, m, body coordinates
    stiffness_n_per_strain : (n,) float64, per fibre
    slack_length_m : (n,) float64
    half_toe_strain : (n,) float64, e_l (= transition strain / 2)
    damping_n_s_per_strain : (n,) float64, per fibre
    bundle : (n,) int64, bundle index of each fibre
    """

    body_a: np.ndarray
    body_b: np.ndarray
    point_a_m: np.ndarray
    point_b_m: np.ndarray
    stiffness_n_per_strain: np.ndarray
    slack_length_m: np.ndarray
    half_toe_strain: np.ndarray
    damping_n_s_per_strain: np.ndarray
    bundle: np.ndarray


def ligament_arrays_from_specimen(specimen) -> tuple[LigamentArrays, tuple[str, ...], tuple[str, ...]]:
    """Straight-line fibre arrays of every ligament of a specimen.

    Returns
    -------
    arrays : LigamentArrays
    fibre_names : tuple of str, ``'<ligament>[i]'``
    bundle_names : tuple of str, ligament names in order
    """
    rows = []
    fibre_names = []
    bundle_names = []
    for li, lig in enumerate(specimen.ligaments):
        bundle_names.append(lig.name)
        n = lig.n_fibres
        ref = np.linalg.norm(np.asarray(lig.insertion_m) - np.asarray(lig.origin_m), axis=1)
        if lig.slack_length_m is not None:
            l0 = np.full(n, float(lig.slack_length_m))
        else:
            l0 = ref / (1.0 + float(lig.reference_strain))
        for i in range(n):
            rows.append((B.BODY_INDEX[lig.origin_body], B.BODY_INDEX[lig.insertion_body],
                         lig.origin_m[i], lig.insertion_m[i], lig.linear_stiffness_n_per_strain / n, l0[i],
                         0.5 * lig.transition_strain, lig.damping_coefficient_n_s_per_strain / n, li))
            fibre_names.append(f"{lig.name}[{i}]")
    return pack_ligaments(rows), tuple(fibre_names), tuple(bundle_names)


def pack_ligaments(rows: Sequence[tuple]) -> LigamentArrays:
    """Pack ``(body_a, body_b, point_a, point_b, k, l0, e_l, c, bundle)`` rows."""
    n = len(rows)
    cols = list(zip(*rows)) if n else [()] * 9
    return LigamentArrays(
        body_a=np.array(cols[0], dtype=np.int64), body_b=np.array(cols[1], dtype=np.int64),
        point_a_m=np.ascontiguousarray(np.reshape(np.array(cols[2], dtype=np.float64), (n, 3))),
        point_b_m=np.ascontiguousarray(np.reshape(np.array(cols[3], dtype=np.float64), (n, 3))),
        stiffness_n_per_strain=np.array(cols[4], dtype=np.float64), slack_length_m=np.array(cols[5], dtype=np.float64),
        half_toe_strain=np.array(cols[6], dtype=np.float64),
        damping_n_s_per_strain=np.array(cols[7], dtype=np.float64), bundle=np.array(cols[8], dtype=np.int64))


@njit(cache=True)
def _blankevoort(k, e_l, e):
    if e <= 0.0:
        return 0.0, 0.0
    if e <= 2.0 * e_l:
        return 0.25 * k * e * e / e_l, k * e * e * e / (12.0 * e_l)
    u_toe = k * 8.0 * e_l * e_l / 12.0
    return k * (e - e_l), u_toe + k * (0.5 * (e * e - 4.0 * e_l * e_l) - e_l * (e - 2.0 * e_l))


@njit(cache=True)
def ligament_kernel(lig, R, p, v, w, force_out, moment_out, fibre_out):
    """Add straight-line ligament wrenches; fill per-fibre results.

    Parameters
    ----------
    lig : LigamentArrays
    R : (n_bodies, 3, 3); p, v, w : (n_bodies, 3) float64 (see core/bodies.py)
    force_out, moment_out : (n_bodies, 3) float64, N / N m about body origins, added to
    fibre_out : (n_fibres, 4) float64, out: length m, strain, force N, strain energy J
    """
    for i in range(lig.body_a.shape[0]):
        a = lig.body_a[i]
        b = lig.body_b[i]
        ra = R[a] @ lig.point_a_m[i]
        rb = R[b] @ lig.point_b_m[i]
        xa = p[a] + ra
        xb = p[b] + rb
        d = xb - xa
        length = np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        l0 = lig.slack_length_m[i]
        e = (length - l0) / l0
        f, u = _blankevoort(lig.stiffness_n_per_strain[i], lig.half_toe_strain[i], e)
        n = d / max(length, 1e-12)
        if f > 0.0:
            va = v[a] + np.cross(w[a], ra)
            vb = v[b] + np.cross(w[b], rb)
            edot = np.dot(vb - va, n) / l0
            f = max(f + lig.damping_n_s_per_strain[i] * edot, 0.0)
            fa = f * n
            force_out[a] += fa
            moment_out[a] += np.cross(ra, fa)
            force_out[b] -= fa
            moment_out[b] -= np.cross(rb, fa)
        fibre_out[i, 0] = length
        fibre_out[i, 1] = e
        fibre_out[i, 2] = f
        fibre_out[i, 3] = u


def ligament_kernel_reference(lig: LigamentArrays, R, p, v, w):
    """Plain-NumPy reference of :func:`ligament_kernel` (vectorized over fibres)."""
    ra = np.einsum("nij,nj->ni", R[lig.body_a], lig.point_a_m)
    rb = np.einsum("nij,nj->ni", R[lig.body_b], lig.point_b_m)
    d = p[lig.body_b] + rb - p[lig.body_a] - ra
    length = np.linalg.norm(d, axis=1)
    e = (length - lig.slack_length_m) / lig.slack_length_m
    k, el = lig.stiffness_n_per_strain, lig.half_toe_strain
    f = np.where(e <= 0, 0.0, np.where(e <= 2 * el, 0.25 * k * e ** 2 / el, k * (e - el)))
    n = d / length[:, None]
    va = v[lig.body_a] + np.cross(w[lig.body_a], ra)
    vb = v[lig.body_b] + np.cross(w[lig.body_b], rb)
    edot = np.einsum("ni,ni->n", vb - va, n) / lig.slack_length_m
    f = np.where(f > 0, np.maximum(f + lig.damping_n_s_per_strain * edot, 0.0), 0.0)
    F = np.zeros((B.N_BODIES, 3))
    M = np.zeros((B.N_BODIES, 3))
    np.add.at(F, lig.body_a, f[:, None] * n)
    np.add.at(M, lig.body_a, np.cross(ra, f[:, None] * n))
    np.add.at(F, lig.body_b, -f[:, None] * n)
    np.add.at(M, lig.body_b, -np.cross(rb, f[:, None] * n))
    return F, M, length, e, f


# ---------------------------------------------------------------- the step kernel

class StepParams(NamedTuple):
    """Scalars and small arrays of one kernel call (see ``_advance``)."""

    dt_s: np.ndarray              # (1,)
    mode: np.ndarray              # (7,) int64
    added_mass: np.ndarray        # (13,) rig 7, patella translation 3 (kg), rotation 3 (kg m^2, body axes)
    body_force_n: np.ndarray      # (n_bodies, 3) external, world
    body_moment_nm: np.ndarray    # (n_bodies, 3) external, world, about body origins
    hold: np.ndarray              # (5,): enabled, target flexion rad, stiffness N m/rad, damping N m s/rad, unused
    hold_axis_femur: np.ndarray   # (3,) unit flexion axis in femur body coordinates
    relax: np.ndarray             # (2,): kinetic damping on (1) / off (0), viscous rate 1/s


@njit(cache=True)
def _evaluate(rig, cargs, lig, prm, q, qd, pc, pq, pv, pw, act, R, p, v, w, F, Mo, stats, fibres, Q, Mm, h, load):
    """All forces at the current state; fills the generalized system."""
    rg.rig_body_states(rig, q, qd, R, p, v, w)
    Rp = quat_to_matrix(pq)
    R[PATELLA] = Rp
    p[PATELLA] = pc - Rp @ rig.patella_com_m
    w[PATELLA] = pw
    v[PATELLA] = pv + np.cross(pw, p[PATELLA] - pc)
    F[:, :] = 0.0
    Mo[:, :] = 0.0
    ct.contact_kernel(*cargs, R, p, v, w, F, Mo, stats)
    Fc = F.copy()
    Mc = Mo.copy()
    ligament_kernel(lig, R, p, v, w, F, Mo, fibres)
    F += prm.body_force_n
    Mo += prm.body_moment_nm
    hold_m = 0.0
    if prm.hold[0] > 0.5:
        e1 = R[FEMUR] @ prm.hold_axis_femur
        Rft = R[FEMUR].T @ R[TIBIA]
        a = prm.hold_axis_femur
        # flexion about the hold axis: rotation of the tibia's x axis in the femur plane normal to a
        xt = Rft[:, 0]
        ref = np.array([1.0, 0.0, 0.0])
        ref = ref - np.dot(ref, a) * a
        ref /= np.sqrt(np.dot(ref, ref))
        xt = xt - np.dot(xt, a) * a
        ang = np.arctan2(np.dot(np.cross(ref, xt), a), np.dot(ref, xt))
        rate = np.dot(w[TIBIA] - w[FEMUR], e1)
        hold_m = -prm.hold[2] * (ang - prm.hold[1]) - prm.hold[3] * rate
        Mo[TIBIA] += hold_m * e1
        Mo[FEMUR] -= hold_m * e1
    Q[:] = 0.0
    rg.actuator_generalized_forces(rig, prm.mode, q, qd, act, Q, load)
    rg.rig_project_wrench(rig, q, F, Mo, p, Q)
    rg.rig_dynamics(rig, q, qd, Mm, h)
    for j in range(7):
        Mm[j, j] += prm.added_mass[j]
    return Fc, Mc, hold_m


@njit(cache=True)
def _advance(rig, cargs, lig, prm, cmd, n_steps, q, qd, pc, pq, pv, pw, act, clock, work, record_every,
             rec_t, rec_q, rec_pc, rec_pq, rec_load, residual):
    """Advance ``n_steps`` explicit steps; optional kinetic damping; record every k steps.

    ``cmd`` is (n_steps, 7) or (1, 7). ``clock`` (3,): time s, dt_old s, last
    kinetic energy J. ``work`` (N_WORK,) accumulates J. ``residual`` (3,) out:
    max force imbalance N, max moment imbalance N m, kinetic energy J at the end.
    Returns the number of records written.
    """
    nb = B.N_BODIES
    R = np.zeros((nb, 3, 3))
    p = np.zeros((nb, 3))
    v = np.zeros((nb, 3))
    w = np.zeros((nb, 3))
    F = np.zeros((nb, 3))
    Mo = np.zeros((nb, 3))
    stats = np.zeros((cargs[6].shape[0], ct.N_STATS))
    fibres = np.zeros((lig.body_a.shape[0], 4))
    Q = np.zeros(7)
    Mm = np.zeros((7, 7))
    h = np.zeros(7)
    load = np.zeros(7)
    dt = prm.dt_s[0]
    g = rig.gravity_m_per_s2
    m_phys = rig.patella_mass_kg[0]
    m_tot = m_phys + prm.added_mass[7]
    mass_add_t = prm.added_mass[7]
    free = np.zeros(7, dtype=np.bool_)
    for j in range(7):
        free[j] = prm.mode[j] != 3
    nf = 0
    for j in range(7):
        if free[j]:
            nf += 1
    idx = np.zeros(nf, dtype=np.int64)
    c = 0
    for j in range(7):
        if free[j]:
            idx[c] = j
            c += 1
    n_rec = 0
    a_rig = np.zeros(7)
    for s in range(n_steps):
        cs = cmd[min(s, cmd.shape[0] - 1)]
        rg.actuator_update(rig, cs, act, dt)
        Fc, Mc, hold_m = _evaluate(rig, cargs, lig, prm, q, qd, pc, pq, pv, pw, act, R, p, v, w, F, Mo,
                                   stats, fibres, Q, Mm, h, load)
        # rig accelerations on the free coordinates
        rhs = Q - h
        a_rig[:] = 0.0
        if nf > 0:
            Mf = np.empty((nf, nf))
            bf = np.empty(nf)
            for i in range(nf):
                bf[i] = rhs[idx[i]]
                for k in range(nf):
                    Mf[i, k] = Mm[idx[i], idx[k]]
            af = np.linalg.solve(Mf, bf)
            for i in range(nf):
                a_rig[idx[i]] = af[i]
        # patella Newton-Euler about its COM
        Rp = R[PATELLA]
        Fp = F[PATELLA] + m_phys * g
        Mcom = Mo[PATELLA] + np.cross(p[PATELLA] - pc, F[PATELLA])
        Ib = rig.patella_inertia_kg_m2.copy()
        for k in range(3):
            Ib[k, k] += prm.added_mass[10 + k]
        Iw = Rp @ Ib @ Rp.T
        a_p = Fp / m_tot
        al_p = np.linalg.solve(Iw, Mcom - np.cross(pw, Iw @ pw))
        # power of the force groups at v_{n-1/2} (work by rectangle rule)
        pw_contact = 0.0
        pw_lig = 0.0
        for b in range(nb):
            fl = F[b] - Fc[b] - prm.body_force_n[b]
            ml = Mo[b] - Mc[b] - prm.body_moment_nm[b]
            pw_contact += np.dot(Fc[b], v[b]) + np.dot(Mc[b], w[b])
            pw_lig += np.dot(fl, v[b]) + np.dot(ml, w[b])
            work[W_EXTERNAL] += dt * (np.dot(prm.body_force_n[b], v[b]) + np.dot(prm.body_moment_nm[b], w[b]))
        if prm.hold[0] > 0.5:
            pw_lig -= hold_m * np.dot(w[TIBIA] - w[FEMUR], R[FEMUR] @ prm.hold_axis_femur)
            work[W_HOLD] += dt * hold_m * np.dot(w[TIBIA] - w[FEMUR], R[FEMUR] @ prm.hold_axis_femur)
        work[W_CONTACT] += dt * pw_contact
        work[W_LIGAMENT] += dt * pw_lig
        for j in range(7):
            if free[j]:
                work[W_ACTUATOR] += dt * load[j] * qd[j]
        # viscous relaxation damping (mass proportional)
        rate = prm.relax[1]
        if rate > 0.0:
            for j in range(7):
                a_rig[j] -= rate * qd[j]
            a_p -= rate * pv
            al_p -= rate * pw
        # central difference
        itg.cd_velocity_update(qd, a_rig, clock[1], dt)
        itg.cd_velocity_update(pv, a_p, clock[1], dt)
        itg.cd_velocity_update(pw, al_p, clock[1], dt)
        for j in range(7):
            if not free[j]:
                qd[j] = 0.0
        clock[1] = dt
        if prm.relax[0] > 0.5:
            ke = 0.5 * (qd @ (Mm @ qd)) + 0.5 * m_tot * np.dot(pv, pv) + 0.5 * (pw @ (Iw @ pw))
            if ke < clock[2]:
                qd[:] = 0.0
                pv[:] = 0.0
                pw[:] = 0.0
                ke = 0.0
                clock[1] = 0.0
            clock[2] = ke
        itg.cd_position_update(q, qd, dt)
        itg.cd_position_update(pc, pv, dt)
        pq[:] = quat_integrate(pq, pw, dt)
        clock[0] += dt
        if record_every > 0 and (s + 1) % record_every == 0 and n_rec < rec_t.shape[0]:
            rec_t[n_rec] = clock[0]
            rec_q[n_rec] = q
            rec_pc[n_rec] = pc
            rec_pq[n_rec] = pq
            rec_load[n_rec] = load
            n_rec += 1
    # residuals at the end state (static imbalance, velocities treated as zero)
    zero7 = np.zeros(7)
    pv0 = np.zeros(3)
    Fc, Mc, hold_m = _evaluate(rig, cargs, lig, prm, q, zero7, pc, pq, pv0, pv0, act, R, p, v, w, F, Mo,
                               stats, fibres, Q, Mm, h, load)
    rhs = Q - h
    rf = np.max(np.abs(F[PATELLA] + m_phys * g))
    rm = np.max(np.abs(Mo[PATELLA] + np.cross(p[PATELLA] - pc, F[PATELLA])))
    for j in range(7):
        if free[j]:
            if rig.jtype[j] == 1:
                rf = max(rf, abs(rhs[j]))
            else:
                rm = max(rm, abs(rhs[j]))
    residual[0] = rf
    residual[1] = rm
    Rp = R[PATELLA]
    Iw = Rp @ rig.patella_inertia_kg_m2 @ Rp.T
    residual[2] = 0.5 * (qd @ (Mm @ qd)) + 0.5 * m_tot * np.dot(pv, pv) + 0.5 * (pw @ (Iw @ pw))
    return n_rec


# ---------------------------------------------------------------- Python API

@dataclass(frozen=True)
class ModelOptions:
    """Options of :class:`KneeModel`.

    Attributes
    ----------
    safety : float, fraction of the stable increment used
    dt_s : float or None, s, fixed increment (None: automatic)
    mass_scaling_dt_s : float or None, s, target increment for fixed mass scaling
    contact_area_m2 : float, m^2, contact area per pair assumed by the stiffness estimate
    contact_options : Mapping, passed to ``contact.build_contact_model``
    hold_stiffness_n_m_per_rad : float, flexion-hold servo used by ``settle``
    hold_damping_n_m_s_per_rad : float
    """

    safety: float = 0.8
    dt_s: float | None = None
    mass_scaling_dt_s: float | None = None
    contact_area_m2: float = 4e-4
    contact_options: Mapping = field(default_factory=dict)
    hold_stiffness_n_m_per_rad: float = 2000.0
    hold_damping_n_m_s_per_rad: float = 2.0


@dataclass(frozen=True)
class BodyLoad:
    """A force and moment applied to a body at a body-fixed point.

    Attributes
    ----------
    body : str, one of ``femur``, ``tibia``, ``patella``
    force_n : (3,) float64, N
    moment_nm : (3,) float64, N m
    point_m : (3,) float64, m, body coordinates (application point of the force)
    frame : str, ``'world'`` or ``'body'`` (axes of force and moment; body axes rotate with the body)
    """

    body: str
    force_n: np.ndarray
    moment_nm: np.ndarray = field(default_factory=lambda: np.zeros(3))
    point_m: np.ndarray = field(default_factory=lambda: np.zeros(3))
    frame: str = "world"


@dataclass(frozen=True)
class SettleResult(itg.RelaxationResult):
    """:class:`~.integrator.RelaxationResult` plus the settled flexion (rad)."""

    flexion_rad: float = float("nan")


@dataclass(frozen=True)
class Trajectory:
    """Sampled states of a ``step`` call.

    t_s : (n,) s; q : (n, 7); patella_com_m : (n, 3); patella_quat : (n, 4); load : (n, 7) load cells.
    """

    t_s: np.ndarray
    q: np.ndarray
    patella_com_m: np.ndarray
    patella_quat: np.ndarray
    load: np.ndarray


class KneeModel:
    """Specimen + rig + ligaments + contact, with explicit stepping and settling.

    Parameters
    ----------
    specimen : Specimen (core/specimen.py)
    rig_config : RigConfig
    options : ModelOptions
    contact_model : ContactModel, optional (built from the specimen otherwise)
    ligaments : (LigamentArrays, fibre names, bundle names), optional
    rig_data : RigSpecimenData, optional (from the specimen otherwise)
    frames : AnatomicalFrames, optional (from the specimen otherwise)
    """

    def __init__(self, specimen, rig_config: rg.RigConfig, options: ModelOptions | None = None, *,
                 contact_model: ct.ContactModel | None = None, ligaments=None, rig_data=None, frames=None):
        self.options = options or ModelOptions()
        self.notes: list[str] = []
        self.specimen = specimen
        self.rig_config = rig_config
        data = rig_data if rig_data is not None else rg.rig_specimen_data_from_specimen(specimen)
        self.side = data.side
        self.mounted = rg.build_rig(data, rig_config)
        self.rig = self.mounted.arrays
        self.frames = frames if frames is not None else kin.anatomical_frames_from_specimen(specimen)
        self.contact = contact_model if contact_model is not None else ct.build_contact_model(
            specimen, **dict(self.options.contact_options))
        if ligaments is None:
            ligaments = ligament_arrays_from_specimen(specimen)
            if any(l.wrap or l.via_nodes for l in specimen.ligaments):
                self.notes.append("straight-line ligament kernel: wrapping surfaces and via nodes ignored")
        self.ligaments, self.fibre_names, self.bundle_names = ligaments
        self.mode = self.rig.mode.copy()
        self.added_mass = np.zeros(13)
        self._reset_state()
        inc = self.stable_increment()
        self.increment = inc
        if self.options.mass_scaling_dt_s is not None:
            Mv, K, C = self._stiffness_estimate()
            ms = itg.mass_scaling(Mv, K, C, dt_target_s=self.options.mass_scaling_dt_s, safety=self.options.safety)
            self.added_mass = ms.added_mass.copy()
            self.mass_scaling = ms
            self.increment = ms.increment
        else:
            self.mass_scaling = None
        self.dt_s = float(self.options.dt_s) if self.options.dt_s is not None else float(self.increment.dt_s)

    # ---------------------------------------------------------- state

    def _reset_state(self) -> None:
        self.q = np.zeros(7)
        self.qd = np.zeros(7)
        self.patella_com_m = self.rig.R_world_patella0 @ self.rig.patella_com_m + self.rig.p_world_patella0_m
        self.patella_quat = matrix_to_quat(np.ascontiguousarray(self.rig.R_world_patella0))
        self.patella_v = np.zeros(3)
        self.patella_w = np.zeros(3)
        self.act = np.zeros((7, 2))
        self.clock = np.zeros(3)
        self.work = np.zeros(N_WORK)
        self.command = np.zeros(7)

    def reset(self) -> None:
        """Back to the mounting pose at t = 0, at rest, with zero commands."""
        self._reset_state()

    def state_vector(self) -> np.ndarray:
        """(34,) float64: q, qd, patella COM, quaternion, v, w, actuator states (for determinism checks)."""
        return np.concatenate([self.q, self.qd, self.patella_com_m, self.patella_quat, self.patella_v,
                               self.patella_w, self.act.ravel()])

    def _params(self, *, mode=None, body_force=None, body_moment=None, hold=None, relax=(0.0, 0.0)):
        hold_arr = np.zeros(5)
        if hold is not None:
            hold_arr[:4] = (1.0, hold, self.options.hold_stiffness_n_m_per_rad, self.options.hold_damping_n_m_s_per_rad)
        return StepParams(
            dt_s=np.array([self.dt_s]),
            mode=np.ascontiguousarray(self.mode if mode is None else mode, dtype=np.int64),
            added_mass=self.added_mass,
            body_force_n=np.zeros((B.N_BODIES, 3)) if body_force is None else body_force,
            body_moment_nm=np.zeros((B.N_BODIES, 3)) if body_moment is None else body_moment,
            hold=hold_arr,
            hold_axis_femur=np.ascontiguousarray(self.frames.T_femur_anat[:3, 1]),
            relax=np.array(relax, dtype=np.float64))

    # ---------------------------------------------------------- stable increment

    def _stiffness_estimate(self):
        """Velocity-space M (13x13), K and C bounds from the stiffest elements at the current pose."""
        n = 13
        Mv = np.zeros((n, n))
        Mm = np.zeros((7, 7))
        h = np.zeros(7)
        rg.rig_dynamics(self.rig, self.q, np.zeros(7), Mm, h)
        Mv[:7, :7] = Mm
        Mv[7:10, 7:10] = np.eye(3) * self.rig.patella_mass_kg[0]
        Rp = quat_to_matrix(self.patella_quat)
        Mv[10:, 10:] = Rp @ self.rig.patella_inertia_kg_m2 @ Rp.T
        R, p, v, w = self.body_states()
        K = np.zeros((n, n))
        C = np.zeros((n, n))

        def point_jac(body, x):
            J = np.zeros((3, n))
            if body == PATELLA:
                J[:, 7:10] = np.eye(3)
                r = x - self.patella_com_m
                J[:, 10:] = -np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
            else:
                Jr = np.zeros((3, 7))
                rg.rig_point_jacobian(self.rig, self.q, body, x, Jr)
                J[:, :7] = Jr
            return J

        lig = self.ligaments
        for i in range(lig.body_a.shape[0]):
            a, b = lig.body_a[i], lig.body_b[i]
            xa = R[a] @ lig.point_a_m[i] + p[a]
            xb = R[b] @ lig.point_b_m[i] + p[b]
            d = xb - xa
            nrm = d / np.linalg.norm(d)
            Je = nrm @ (point_jac(b, xb) - point_jac(a, xa))
            l0 = lig.slack_length_m[i]
            K += lig.stiffness_n_per_strain[i] / l0 * np.outer(Je, Je)
            C += lig.damping_n_s_per_strain[i] / l0 * np.outer(Je, Je)
        kc = ct.contact_stiffness_estimate(self.contact, contact_area_m2=self.options.contact_area_m2)
        cm = self.contact
        for k in range(cm.n_pairs):
            sb, mb = int(cm.pair_slave_body[k]), int(cm.pair_master_body[k])
            s0, s1 = cm.pair_sample_start[k], cm.pair_sample_start[k + 1]
            nrm_b = np.sum(cm.sample_normal[s0:s1] * cm.sample_area_m2[s0:s1, None], axis=0)
            nrm = R[sb] @ (nrm_b / max(np.linalg.norm(nrm_b), 1e-12))
            x = R[sb] @ cm.pair_centre_m[k] + p[sb]
            for direction, stiff in ((nrm, kc[k]),):
                Je = direction @ (point_jac(sb, x) - point_jac(mb, x))
                K += stiff * np.outer(Je, Je)
        for j in range(7):
            if self.mode[j] == rg.MODE_POSITION:
                K[j, j] += self.rig.servo_stiffness[j]
                C[j, j] += self.rig.servo_damping[j]
            K[j, j] += self.rig.stop_stiffness[j]
            C[j, j] += self.rig.damping[j] + self.rig.stop_damping[j] + self.rig.friction[j] / self.rig.friction_velocity[j]
        # flexion hold used by settle
        e1 = R[FEMUR] @ self.frames.T_femur_anat[:3, 1]
        Jh = np.zeros(n)
        Jw = np.zeros((3, 7))
        for body, sign in ((TIBIA, 1.0), (FEMUR, -1.0)):
            Jw[:] = 0.0
            eps = 1e-7
            # angular Jacobian by finite differences of the body rotation
            for j in range(7):
                dq = np.zeros(7)
                dq[j] = eps
                Rp_, _, _, _ = self.body_states(q=self.q + dq)
                Wd = (Rp_[body] - R[body]) / eps @ R[body].T
                Jw[:, j] = [Wd[2, 1], Wd[0, 2], Wd[1, 0]]
            Jh[:7] += sign * e1 @ Jw
        K += self.options.hold_stiffness_n_m_per_rad * np.outer(Jh, Jh)
        C += self.options.hold_damping_n_m_s_per_rad * np.outer(Jh, Jh)
        # mass scaling adds to the diagonal (patella rotation in body axes -> world)
        Mv[np.arange(7), np.arange(7)] += self.added_mass[:7]
        Mv[7:10, 7:10] += np.diag(self.added_mass[7:10])
        Mv[10:, 10:] += Rp @ np.diag(self.added_mass[10:]) @ Rp.T
        return Mv, K, C

    def stable_increment(self) -> itg.StableIncrement:
        """Stable increment at the current pose from ligaments, contact, servos and stops."""
        Mv, K, C = self._stiffness_estimate()
        return itg.stable_increment(Mv, K, C, safety=self.options.safety)

    # ---------------------------------------------------------- body states

    def body_states(self, q=None):
        """World rotations (4,3,3), origins (4,3) m, velocities (4,3) m/s, angular velocities (4,3) rad/s."""
        q = self.q if q is None else q
        R = np.zeros((B.N_BODIES, 3, 3))
        p = np.zeros((B.N_BODIES, 3))
        v = np.zeros((B.N_BODIES, 3))
        w = np.zeros((B.N_BODIES, 3))
        rg.rig_body_states(self.rig, np.ascontiguousarray(q, dtype=np.float64), self.qd, R, p, v, w)
        Rp = quat_to_matrix(self.patella_quat)
        R[PATELLA] = Rp
        p[PATELLA] = self.patella_com_m - Rp @ self.rig.patella_com_m
        w[PATELLA] = self.patella_w
        v[PATELLA] = self.patella_v + np.cross(self.patella_w, p[PATELLA] - self.patella_com_m)
        return R, p, v, w

    # ---------------------------------------------------------- dynamic mode

    def _commands(self, commands, n_steps):
        if commands is None:
            cmd = self.command[None, :]
        elif isinstance(commands, Mapping):
            cmd = self.command.copy()
            for name, value in commands.items():
                if name not in rg.CHANNEL_INDEX:
                    raise ValueError(f"commands.{name}: unknown channel; known: {list(rg.CHANNELS)}")
                cmd[rg.CHANNEL_INDEX[name]] = float(value)
            cmd = cmd[None, :]
        else:
            cmd = np.ascontiguousarray(commands, dtype=np.float64)
            if cmd.ndim == 1:
                cmd = cmd[None, :]
            if cmd.ndim != 2 or cmd.shape[1] != 7 or cmd.shape[0] not in (1, n_steps):
                raise ValueError(f"commands: expected a channel mapping, (7,), (1, 7) or ({n_steps}, 7), got {cmd.shape}")
        self.command = cmd[-1].copy()
        return np.ascontiguousarray(cmd)

    def step(self, n_steps: int, commands=None, *, record_every: int = 0) -> Trajectory:
        """Advance the dynamic mode by ``n_steps`` increments of ``self.dt_s``.

        Parameters
        ----------
        n_steps : int
        commands : mapping channel -> value, (7,), or (n_steps, 7) float64, optional
            Load (N, N m) or position (m, rad) demands in channel order
            ``rig.CHANNELS``; the last command persists.
        record_every : int, record the state every this many steps (0: none)

        Returns
        -------
        Trajectory (empty when ``record_every`` is 0)
        """
        if n_steps < 0:
            raise ValueError(f"n_steps: must be >= 0, got {n_steps}")
        cmd = self._commands(commands, n_steps)
        return self._run(n_steps, cmd, self._params(), record_every)

    def _run(self, n_steps, cmd, prm, record_every, residual=None):
        n_rec = n_steps // record_every if record_every > 0 else 0
        rec = (np.zeros(n_rec), np.zeros((n_rec, 7)), np.zeros((n_rec, 3)), np.zeros((n_rec, 4)), np.zeros((n_rec, 7)))
        res = np.zeros(3) if residual is None else residual
        _advance(self.rig, self.contact.kernel_args, self.ligaments, prm, cmd, n_steps, self.q, self.qd,
                 self.patella_com_m, self.patella_quat, self.patella_v, self.patella_w, self.act, self.clock,
                 self.work, record_every, *rec, res)
        return Trajectory(*rec)

    # ---------------------------------------------------------- quasi-static mode

    def settle(self, *, modes: Mapping[str, str] | None = None, loads: Mapping[str, float] | None = None,
               body_loads: Sequence[BodyLoad] = (), hold_flexion_rad: float | None = None,
               force_tol_n: float = 0.05, moment_tol_nm: float = 0.005, kinetic_energy_tol_j: float = 1e-7,
               max_iterations: int = 200_000, check_every: int = 500, viscous_rate_per_s: float = 0.0) -> SettleResult:
        """Quasi-static equilibrium by dynamic relaxation.

        Parameters
        ----------
        modes : mapping channel -> 'free' | 'load' | 'position' | 'fixed', optional
            Overrides of the configured channel modes for this settle.
        loads : mapping channel -> value, optional
            Demands (N, N m for load channels; m, rad for position channels);
            the actuator lag is skipped (the demand applies at once).
        body_loads : sequence of BodyLoad
            Extra forces/moments on bodies (e.g. an A-P force on the tibia).
        hold_flexion_rad : float, optional
            Hold knee flexion (about the femoral M-L axis) with a stiff servo.
        force_tol_n, moment_tol_nm, kinetic_energy_tol_j : convergence tolerances
        max_iterations, check_every : int
        viscous_rate_per_s : float, extra mass-proportional damping

        Returns
        -------
        SettleResult
        """
        mode = self.mode.copy()
        for name, m in (modes or {}).items():
            if name not in rg.CHANNEL_INDEX:
                raise ValueError(f"modes.{name}: unknown channel; known: {list(rg.CHANNELS)}")
            if m not in rg.MODES:
                raise ValueError(f"modes.{name}: {m!r} not one of {list(rg.MODES)}")
            mode[rg.CHANNEL_INDEX[name]] = rg.MODES.index(m)
        cmd = self._commands(dict(loads or {}), 1)
        for j in range(7):  # demands apply without lag in the quasi-static mode
            self.act[j, 0] = cmd[0, j]
            self.act[j, 1] = 0.0
        rig_bw = self.rig.bandwidth_rad_per_s.copy()
        F = np.zeros((B.N_BODIES, 3))
        M = np.zeros((B.N_BODIES, 3))
        R, p, _, _ = self.body_states()
        for load in body_loads:
            if load.body not in ("femur", "tibia", "patella"):
                raise ValueError(f"body_loads.body: {load.body!r} not one of femur, tibia, patella")
            b = B.BODY_INDEX[load.body]
            f = np.asarray(load.force_n, dtype=np.float64)
            m = np.asarray(load.moment_nm, dtype=np.float64)
            if load.frame == "body":
                f, m = R[b] @ f, R[b] @ m
            elif load.frame != "world":
                raise ValueError(f"body_loads.frame: {load.frame!r} not 'world' or 'body'")
            F[b] += f
            M[b] += m + np.cross(R[b] @ np.asarray(load.point_m, dtype=np.float64), f)
        prm = self._params(mode=mode, body_force=F, body_moment=M, hold=hold_flexion_rad,
                           relax=(1.0, viscous_rate_per_s))
        self.qd[:] = 0.0
        self.patella_v[:] = 0.0
        self.patella_w[:] = 0.0
        self.clock[1] = 0.0
        self.clock[2] = 0.0
        residual = np.zeros(3)
        try:
            self.rig.bandwidth_rad_per_s[:] = 1e12  # demands held exactly during relaxation
            def chunk(n):
                self._run(n, cmd, prm, 0, residual)
                return residual[2], residual[0], residual[1]
            res = itg.dynamic_relaxation(chunk, force_tol_n=force_tol_n, moment_tol_nm=moment_tol_nm,
                                         kinetic_energy_tol_j=kinetic_energy_tol_j, max_iterations=max_iterations,
                                         check_every=check_every)
        finally:
            self.rig.bandwidth_rad_per_s[:] = rig_bw
        self.qd[:] = 0.0
        self.patella_v[:] = 0.0
        self.patella_w[:] = 0.0
        tf = self.tibiofemoral()
        return SettleResult(res.converged, res.residual_force_n, res.residual_moment_nm, res.kinetic_energy_j,
                            res.iterations, res.message, float(tf.flexion_rad[0]))

    # ---------------------------------------------------------- outputs

    def tibiofemoral(self, q=None) -> kin.TibiofemoralKinematics:
        R, p, _, _ = self.body_states(q)
        return kin.tibiofemoral_kinematics(_pose(R[FEMUR], p[FEMUR]), _pose(R[TIBIA], p[TIBIA]), self.frames)

    def trajectory_kinematics(self, traj: Trajectory):
        """Grood-Suntay TF and PF kinematics of a recorded trajectory."""
        n = traj.t_s.shape[0]
        Tf = np.zeros((n, 4, 4))
        Tt = np.zeros((n, 4, 4))
        Tp = np.zeros((n, 4, 4))
        R = np.zeros((B.N_BODIES, 3, 3))
        p = np.zeros((B.N_BODIES, 3))
        v = np.zeros((B.N_BODIES, 3))
        w = np.zeros((B.N_BODIES, 3))
        for i in range(n):
            rg.rig_body_states(self.rig, traj.q[i], np.zeros(7), R, p, v, w)
            Tf[i] = _pose(R[FEMUR], p[FEMUR])
            Tt[i] = _pose(R[TIBIA], p[TIBIA])
            Rp = quat_to_matrix(traj.patella_quat[i])
            Tp[i] = _pose(Rp, traj.patella_com_m[i] - Rp @ self.rig.patella_com_m)
        return (kin.tibiofemoral_kinematics(Tf, Tt, self.frames),
                kin.patellofemoral_kinematics(Tf, Tp, self.frames, Tt))

    def outputs(self) -> dict:
        """Everything reported at the current state (SI units, world frame, sides named).

        Keys: ``time_s``, ``side``, ``T_world_body`` (4, 4, 4) in ``bodies.BODY_NAMES``
        order, ``tibiofemoral`` and ``patellofemoral`` (kinematics dataclasses),
        ``ligaments`` (per-fibre names, length_m, strain, force_n; per-bundle force_n),
        ``contact`` (per-compartment CompartmentStats), ``actuators`` (per channel:
        position, velocity, load, command, mode), ``energy_j`` (kinetic, ligament
        strain, work of contact/ligaments/actuators/external loads).
        """
        R, p, v, w = self.body_states()
        T = np.stack([_pose(R[b], p[b]) for b in range(B.N_BODIES)])
        fibres = np.zeros((self.ligaments.body_a.shape[0], 4))
        F = np.zeros((B.N_BODIES, 3))
        M = np.zeros((B.N_BODIES, 3))
        ligament_kernel(self.ligaments, R, p, v, w, F, M, fibres)
        _, _, stats = ct.contact_wrenches(self.contact, R, p, v, w)
        bundle_force = np.zeros(len(self.bundle_names))
        np.add.at(bundle_force, self.ligaments.bundle, fibres[:, 2])
        Mm = np.zeros((7, 7))
        h = np.zeros(7)
        rg.rig_dynamics(self.rig, self.q, self.qd, Mm, h)
        Rp = R[PATELLA]
        Iw = Rp @ self.rig.patella_inertia_kg_m2 @ Rp.T
        ke = 0.5 * self.qd @ Mm @ self.qd + 0.5 * self.rig.patella_mass_kg[0] * self.patella_v @ self.patella_v \
            + 0.5 * self.patella_w @ Iw @ self.patella_w
        load = np.zeros(7)
        Q = np.zeros(7)
        rg.actuator_generalized_forces(self.rig, self.mode, self.q, self.qd, self.act, Q, load)
        g = self.rig.gravity_m_per_s2
        v_grav = -self.rig.patella_mass_kg[0] * g @ self.patella_com_m
        Rl = np.zeros((7, 3, 3))
        pl, wl, vl, ab, aa, ax, org = (np.zeros((7, 3)) for _ in range(7))
        rg.rig_links(self.rig, self.q, self.qd, Rl, pl, wl, vl, ab, aa, ax, org)
        for k in range(7):
            v_grav -= self.rig.link_mass_kg[k] * g @ (pl[k] + Rl[k] @ self.rig.link_com_m[k])
        return {
            "time_s": float(self.clock[0]),
            "side": self.side,
            "T_world_body": T,
            "tibiofemoral": kin.tibiofemoral_kinematics(T[FEMUR], T[TIBIA], self.frames),
            "patellofemoral": kin.patellofemoral_kinematics(T[FEMUR], T[PATELLA], self.frames, T[TIBIA]),
            "ligaments": {"fibre_names": self.fibre_names, "fibre_bundle": np.asarray(self.ligaments.bundle).copy(),
                          "length_m": fibres[:, 0].copy(),
                          "strain": fibres[:, 1].copy(), "force_n": fibres[:, 2].copy(),
                          "bundle_names": self.bundle_names, "bundle_force_n": bundle_force},
            "contact": stats.by_compartment(),
            "actuators": {name: {"position": float(self.q[j]), "velocity": float(self.qd[j]),
                                 "load": float(load[j]), "command": float(self.command[j]),
                                 "mode": rg.MODES[int(self.mode[j])]} for j, name in enumerate(rg.CHANNELS)},
            "energy_j": {"kinetic": float(ke), "gravity_potential": float(v_grav),
                         "ligament_strain": float(np.sum(fibres[:, 3])),
                         "work_contact": float(self.work[W_CONTACT]), "work_ligament": float(self.work[W_LIGAMENT]),
                         "work_actuators": float(self.work[W_ACTUATOR]),
                         "work_external": float(self.work[W_EXTERNAL]), "work_flexion_hold": float(self.work[W_HOLD])},
        }


def _pose(R, p):
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T
