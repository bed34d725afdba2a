"""The virtual knee in the virtual KKS: assembly, explicit stepping, settling, outputs.

A :class:`KneeModel` holds the mounted rig (:mod:`.rig`), the contact model
(:mod:`.contact`), the ligament model (:mod:`.ligament`: Blankevoort 1991
bundles with geometric wrapping, or fibre-reinforced membrane sheets) and the
state:

- ``q`` (7,) rig coordinates and ``qd`` (7,) their mid-step rates;
- the free patella: COM position (3,) m, orientation quaternion (4,)
  ``(w, x, y, z)``, COM velocity (3,) and angular velocity (3,) (world);
- membrane particle nodes ``node_x`` / ``node_v`` (n_nodes, 3), world;
- actuator lag states (7, 2);
- the wrapped-path cache (tangent points of each wrapped spring fibre);
- accumulated work of every force group (J).

``step`` advances the dynamic mode in one numba call (:func:`_advance`,
central difference as in :mod:`.integrator`, every degree of freedom -- rig
coordinates, patella, membrane nodes -- in the same loop); ``settle`` runs
the same loop with kinetic damping (dynamic relaxation) with chosen
coordinates fixed, loaded or free, optionally holding knee flexion with a
stiff torsional servo between femur and tibia (the hand of the examiner);
``outputs`` reports poses, Grood-Suntay kinematics (with side), ligament
and contact results, actuator channels and energies.

Increment and mass scaling (METHODS 5)
--------------------------------------
The stiffest elements are the elastic-foundation contacts: a UHMWPE layer
(K = 2.2 GPa foundation modulus over 5 mm) loaded over 4 cm^2 is a
1.7e8 N/m spring, which on the 0.03 kg patella limits central difference to
about 20 us. ``ModelOptions.mass_scaling_dt_s`` (default 1e-3 s) adds a
fixed diagonal mass so the stable increment (with ``safety``) reaches that
target: the contact stiffness is taken isotropic (every direction as stiff
as the normal), so the bound holds whatever the pose. The added mass is
inertia only (gravity acts on the physical masses) and is reported in
``added_mass`` (13,) (rig coordinates 7, patella translation 3 kg,
patella rotation 3 kg m^2, isotropic). In a deep knee bend the bodies
accelerate at well under 1 m/s^2, so the added inertial forces stay a few
newtons against hundreds of newtons of joint load; ``bench_solver.py`` and
``test_model_ps_tka.py`` compare a segment with and without scaling.

Wrapped ligament paths are resolved every ``wrap_update_every`` increments
and frozen in between (:func:`ligament.ligament_kernel_frozen`; the length
error is second order in the tangent points' sliding).

Work and energy
---------------
Each force group's work is accumulated to second order: with forces F_n at
step n and mid-step rates v_{n-1/2}, v_{n+1/2},
``W += F_n . (dt_old v_{n-1/2} + dt_new v_{n+1/2}) / 2``, which is exactly
the central-difference kinetic-energy change ``0.5 v M v`` for a constant
mass matrix, so ``outputs()['energy_j']['balance_error']`` (kinetic plus
gravity potential minus all work) measures only the configuration
dependence of M and rounding. Groups: ligaments (bodies and nodes),
contact, actuator outputs, rig losses (damping, friction, end stops),
external body loads, the flexion hold, and the energy removed by kinetic
damping in ``settle``. Gravity enters through its potential. Membrane
nodes carry no gravity.

Determinism: no clocks or RNG; the same inputs give identical arrays.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
import dataclasses
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numba import njit

from . import bodies as B
from . import contact as ct
from . import integrator as itg
from . import kinematics as kin
from . import ligament as lg
from . import rig as rg
from . import sdf
from .membrane import MembraneParams
from .jit import allocates, noalloc
from .spatial import (matrix_to_quat, quat_integrate, quat_integrate_inplace, quat_to_matrix,
                      quat_to_matrix_into)

__all__ = ["ModelOptions", "KneeModel", "BodyLoad", "SettleResult", "Trajectory", "fibre_strain_energy_j",
           "W_NAMES"]

FEMUR, TIBIA, PATELLA, QUAD = (B.BODY_INDEX[n] for n in ("femur", "tibia", "patella", "quadriceps"))
# work slots
W_LIGAMENT, W_CONTACT, W_ACTUATOR, W_LOSSES, W_EXTERNAL, W_HOLD, W_RELAX, W_MASS = range(8)
N_WORK = 8
W_NAMES = ("work_ligament", "work_contact", "work_actuators", "work_rig_losses", "work_external",
           "work_flexion_hold", "work_relaxation", "work_mass_scaling")
N_CHAIN = 2 + 2 * lg.MAX_SURFACES_PER_PATH


def fibre_strain_energy_j(strain, stiffness_n_per_strain, transition_strain, slack_length_m) -> np.ndarray:
    """Elastic energy of Blankevoort 1991 fibres, ``l0 * integral of f d(strain)``.

    Parameters
    ----------
    strain, stiffness_n_per_strain, transition_strain, slack_length_m : (n,) float64

    Returns
    -------
    (n,) float64, J
    """
    e = np.asarray(strain, dtype=np.float64)
    k = np.asarray(stiffness_n_per_strain, dtype=np.float64)
    et = np.asarray(transition_strain, dtype=np.float64)
    l0 = np.asarray(slack_length_m, dtype=np.float64)
    ep = np.maximum(e, 0.0)
    toe = k * np.minimum(ep, et) ** 3 / (6.0 * et)
    lin = np.where(ep > et, k * (0.5 * (ep ** 2 - et ** 2) - 0.5 * et * (ep - et)), 0.0)
    return l0 * (toe + lin)


# ---------------------------------------------------------------- contact active set

_SCREEN_BLOCK = sdf.SCREEN_BLOCK_CELLS

@noalloc
def _pair_map(R, p, m, s, A, t):
    for i in range(3):
        for j in range(3):
            A[i, j] = R[m, 0, i] * R[s, 0, j] + R[m, 1, i] * R[s, 1, j] + R[m, 2, i] * R[s, 2, j]
    d0 = p[s, 0] - p[m, 0]
    d1 = p[s, 1] - p[m, 1]
    d2 = p[s, 2] - p[m, 2]
    for i in range(3):
        t[i] = R[m, 0, i] * d0 + R[m, 1, i] * d1 + R[m, 2, i] * d2


@noalloc
def _pair_moved(pair_int, pair_real, cref, R, p, margin_m, k):
    """True when a slave point of pair ``k`` may have moved by more than the active-set margin allows.

    ``cref`` (n_pairs, 12): slave-to-master map (A row major, t) at the pair's
    last selection (NaN: none yet). A slave point x of the pair's sample sphere
    (centre c, radius r, slave frame) moves in the master frame by
    ``dA x + dt = (dA c + dt) + dA (x - c)``, at most
    ``|dA c + dt| + ||dA||_2 r``: the motion of the sphere's centre plus its
    rotation over the radius. (Bounding ``dA x`` by ``||dA||_2 (|c| + r)``
    instead charges the rotation over the distance to the slave origin --
    the tibia's is ~0.4 m from the joint.) A and its reference are rotations, so
    ``dA = A_ref (A_ref^T A - I)`` and ``||dA||_2 = 2 sin(theta / 2) = ||dA||_F / sqrt(2)``
    for the angle theta between them (a 1e-9 relative allowance covers roundoff in
    their orthogonality); the Frobenius norm alone overstates the rotation by sqrt(2)
    and reselected the pairs that much more often. The trilinear field is
    sqrt(3)-Lipschitz, so a sample left out (trilinear phi > screen + margin
    at selection) stays above the kernel's screen while
    ``sqrt(3) * that bound < margin``. ``pair_int``, ``pair_real``: ``ContactModel.kernel_args[3:5]``.
    """
    if not (cref[k, 0] == cref[k, 0]):
        return True
    m = pair_int[k, 0]
    s = pair_int[k, 1]
    # A and t of _pair_map, entry by entry (the same sums in the same order)
    d0 = p[s, 0] - p[m, 0]
    d1 = p[s, 1] - p[m, 1]
    d2 = p[s, 2] - p[m, 2]
    da = 0.0
    dc2 = 0.0
    for i in range(3):
        dci = (R[m, 0, i] * d0 + R[m, 1, i] * d1 + R[m, 2, i] * d2) - cref[k, 9 + i]
        for j in range(3):
            dA = (R[m, 0, i] * R[s, 0, j] + R[m, 1, i] * R[s, 1, j] + R[m, 2, i] * R[s, 2, j]) - cref[k, 3 * i + j]
            da += dA ** 2
            dci += dA * pair_real[k, 3 + j]
        dc2 += dci * dci
    bound = math.sqrt(dc2) + math.sqrt(0.5 * da) * (1.0 + 1e-9) * pair_real[k, 6]
    return math.sqrt(3.0) * bound >= margin_m


def active_set_arrays(kernel_args):
    """Empty contact active-set arrays for ``ContactModel.kernel_args`` (see :func:`_contact_select`).

    Each pair owns a fixed slot range in the cluster, patch and sample arrays
    (its full count, plus one spare start entry per pair in the cluster and
    patch arrays), so one pair is reselected without moving the others.
    Grid, pair_real and settings are shared with the full arrays. Initially
    every sample is selected (what the selective mass scaling reads when the
    active set is off).
    """
    n_pairs = kernel_args[3].shape[0]
    cl, pa, sa = kernel_args[5], kernel_args[7], kernel_args[9]
    cact = (kernel_args[0], kernel_args[1], kernel_args[2], np.array(kernel_args[3], copy=True), kernel_args[4],
            np.zeros((cl.shape[0] + n_pairs, cl.shape[1])), np.zeros(cl.shape[0] + n_pairs + 1, dtype=np.int64),
            np.zeros((pa.shape[0] + n_pairs, pa.shape[1])), np.zeros(pa.shape[0] + n_pairs + 1, dtype=np.int64),
            np.zeros_like(sa), kernel_args[10], kernel_args[11])
    R = np.repeat(np.eye(3)[None], B.N_BODIES, axis=0)
    p = np.zeros((B.N_BODIES, 3))
    cref = np.zeros((n_pairs, 12))
    for k in range(n_pairs):
        _contact_select(kernel_args, cact, cref, R, p, math.inf, 0.0, k)
    return cact


@noalloc
def _contact_select(cargs, cact, cref, R, p, margin_m, floor_m, k):
    """Fill pair ``k``'s slots of the active-set arrays ``cact`` with its samples whose trilinear phi is at most
    ``margin_m`` plus the larger of ``floor_m`` and the kernel's screen near the sample.

    "Near the sample": the largest per-block screen (``sdf.SignedDistanceGrid.screen_blocks_m``)
    of the blocks the sample can reach while :func:`_pair_moved` is False (it moves less than
    ``margin_m`` meanwhile). A sample left out therefore stays above the screen of whatever block
    it is in, which the kernel skips, and above ``floor_m``: the selective mass scaling reads the
    samples within its near-contact distance from the active set, so it passes that distance.
    (The grid's largest screen, a third of a spacing at the component's rims, is 8x its
    smallest; using it everywhere kept about twice the samples the kernel then screens out.)

    Clusters and patches keep their original bounding spheres (they still
    bound the subset) and the samples their original order, so
    ``contact_kernel(*cact, ...)`` returns exactly what ``contact_kernel(*cargs, ...)``
    returns while :func:`_pair_moved` is False for every pair. Pair k's slots
    (:func:`active_set_arrays`) start at its first full cluster / patch index
    plus k, and at its first full sample index. Returns the number of samples selected.
    """
    grid_values = cargs[0]
    grid_int = cargs[1]
    grid_real = cargs[2]
    pair_int = cargs[3]
    cluster_real = cargs[5]
    cluster_patch_start = cargs[6]
    patch_real = cargs[7]
    patch_sample_start = cargs[8]
    sample_real = cargs[9]
    a_pair_int = cact[3]
    a_cluster_real = cact[5]
    a_cps = cact[6]
    a_patch_real = cact[7]
    a_pss = cact[8]
    a_sample_real = cact[9]
    # the pair's slave -> master map, written straight into its reference row
    A = cref[k, :9].reshape((3, 3))
    t = cref[k, 9:12]
    sq3 = math.sqrt(3.0)
    m = pair_int[k, 0]
    s = pair_int[k, 1]
    g = pair_int[k, 2]
    cl0 = pair_int[k, 4]
    n_cl = cl0 + k
    n_pa = cluster_patch_start[cl0] + k
    n_sa0 = patch_sample_start[cluster_patch_start[cl0]]
    n_sa = n_sa0
    a_cps[n_cl] = n_pa
    a_pss[n_pa] = n_sa
    _pair_map(R, p, m, s, A, t)
    off = grid_int[g, 0]
    nx = grid_int[g, 1]
    ny = grid_int[g, 2]
    nz = grid_int[g, 3]
    inv_h = grid_real[g, 4]
    ox = grid_real[g, 0]
    oy = grid_real[g, 1]
    oz = grid_real[g, 2]
    reach = margin_m + max(floor_m, grid_real[g, 5])
    # at or below this every block's screen passes: no block lookup
    reach_low = margin_m + max(floor_m, grid_real[g, 6])
    screen_blocks = cargs[11]
    a_pair_int[k, 4] = n_cl
    for cl in range(pair_int[k, 4], pair_int[k, 5]):
        bx, by, bz = cluster_real[cl, 0], cluster_real[cl, 1], cluster_real[cl, 2]
        phi_c = ct._trilinear_index(
            grid_values, off, nx, ny, nz,
            ((A[0, 0] * bx + A[0, 1] * by + A[0, 2] * bz + t[0]) - ox) * inv_h,
            ((A[1, 0] * bx + A[1, 1] * by + A[1, 2] * bz + t[1]) - oy) * inv_h,
            ((A[2, 0] * bx + A[2, 1] * by + A[2, 2] * bz + t[2]) - oz) * inv_h)
        if phi_c - sq3 * cluster_real[cl, 3] > reach:
            continue
        patches_before = n_pa
        for q in range(cluster_patch_start[cl], cluster_patch_start[cl + 1]):
            bx, by, bz = patch_real[q, 0], patch_real[q, 1], patch_real[q, 2]
            phi_q = ct._trilinear_index(
                grid_values, off, nx, ny, nz,
                ((A[0, 0] * bx + A[0, 1] * by + A[0, 2] * bz + t[0]) - ox) * inv_h,
                ((A[1, 0] * bx + A[1, 1] * by + A[1, 2] * bz + t[1]) - oy) * inv_h,
                ((A[2, 0] * bx + A[2, 1] * by + A[2, 2] * bz + t[2]) - oz) * inv_h)
            if phi_q - sq3 * patch_real[q, 3] > reach:
                continue
            samples_before = n_sa
            for n in range(patch_sample_start[q], patch_sample_start[q + 1]):
                sx, sy, sz = sample_real[n, 0], sample_real[n, 1], sample_real[n, 2]
                u = ((A[0, 0] * sx + A[0, 1] * sy + A[0, 2] * sz + t[0]) - ox) * inv_h
                v = ((A[1, 0] * sx + A[1, 1] * sy + A[1, 2] * sz + t[1]) - oy) * inv_h
                w = ((A[2, 0] * sx + A[2, 1] * sy + A[2, 2] * sz + t[2]) - oz) * inv_h
                phi = ct._trilinear_index(grid_values, off, nx, ny, nz, u, v, w)
                if phi > reach:
                    continue
                if phi > reach_low and phi > margin_m + max(floor_m, _screen_near(
                        screen_blocks, grid_int[g], u, v, w, margin_m * inv_h)):
                    continue
                for c in range(sample_real.shape[1]):
                    a_sample_real[n_sa, c] = sample_real[n, c]
                n_sa += 1
            if n_sa > samples_before:
                for c in range(patch_real.shape[1]):
                    a_patch_real[n_pa, c] = patch_real[q, c]
                n_pa += 1
                a_pss[n_pa] = n_sa
        if n_pa > patches_before:
            for c in range(cluster_real.shape[1]):
                a_cluster_real[n_cl, c] = cluster_real[cl, c]
            n_cl += 1
            a_cps[n_cl] = n_pa
    a_pair_int[k, 5] = n_cl
    return n_sa - n_sa0


@noalloc
def _block_range(x, r, n_blocks):
    """First and last screen block (along one axis) holding a grid-index coordinate within ``r`` of ``x``."""
    if x + r < 0.0:
        return 0, -1
    return int(max(x - r, 0.0)) // _SCREEN_BLOCK, min(int(x + r) // _SCREEN_BLOCK, n_blocks - 1)


@noalloc
def _screen_near(screen_blocks, grid_int_row, u, v, w, r):
    """Largest kernel screen (m) over the screen blocks within ``r`` grid steps of index point (u, v, w).

    ``grid_int_row``: the grid's row of ``kernel_args[1]``. The kernel looks a sample up in block
    ``int(u) // SCREEN_BLOCK_CELLS`` (per axis), and only inside the grid box, so the range is
    clamped to the blocks. -inf when no block is in reach.
    """
    boff = grid_int_row[4]
    nby = grid_int_row[6]
    nbz = grid_int_row[7]
    i0, i1 = _block_range(u, r, grid_int_row[5])
    j0, j1 = _block_range(v, r, nby)
    k0, k1 = _block_range(w, r, nbz)
    best = -math.inf
    for i in range(i0, i1 + 1):
        for j in range(j0, j1 + 1):
            for k in range(k0, k1 + 1):
                best = max(best, screen_blocks[boff + (i * nby + j) * nbz + k])
    return best


@noalloc
def _contact_update(cargs, cact, cref, R, p, margin_m, floor_m):
    """Reselect the active set of every pair that may have moved too far (:func:`_pair_moved`).

    Returns the number of pairs reselected."""
    n = 0
    pair_int = cargs[3]
    pair_real = cargs[4]
    for k in range(pair_int.shape[0]):
        if _pair_moved(pair_int, pair_real, cref, R, p, margin_m, k):
            _contact_select(cargs, cact, cref, R, p, margin_m, floor_m, k)
            n += 1
    return n


@noalloc
def _contact_wrenches_at(cargs, cact, cref, R, p, v, w, margin_m, floor_m, force_n, moment_nm, stats):
    """The contact kernel at a state, as an increment evaluates it; adds to ``force_n``, ``moment_nm``.

    With an active-set margin (``margin_m`` > 0) it reselects the pairs that moved too far
    (:func:`_contact_update`) and runs on the active set: the same forces, moments and per-pair
    statistics as on every sample, at the cost of the few hundred samples near contact.
    Without one, it runs on every sample."""
    if margin_m > 0.0:
        _contact_update(cargs, cact, cref, R, p, margin_m, floor_m)
        ct.contact_kernel(*cact, R, p, v, w, force_n, moment_nm, stats)
    else:
        ct.contact_kernel(*cargs, R, p, v, w, force_n, moment_nm, stats)


# ---------------------------------------------------------------- the step kernel

class StepParams(NamedTuple):
    """Scalars and small arrays of one kernel call (see ``_advance``)."""

    dt_s: np.ndarray              # (1,)
    mode: np.ndarray              # (7,) int64
    added_mass: np.ndarray        # (13,) rig 7, patella translation 3 (kg), rotation 3 (kg m^2)
    body_force_n: np.ndarray      # (n_bodies, 3) external, world
    body_moment_nm: np.ndarray    # (n_bodies, 3) external, world, about body origins
    hold: np.ndarray              # (5,): enabled, target flexion rad, stiffness N m/rad, damping N m s/rad, limit N m
    hold_axis_femur: np.ndarray   # (3,) unit flexion axis in femur body coordinates
    relax: np.ndarray             # (2,): 0 off, 1 kinetic damping, 2 quick-min; viscous rate 1/s
    node_mass_kg: np.ndarray      # (n_nodes,)
    wrap_every: np.ndarray        # (1,) int64, increments between wrapped-path refreshes
    contact_margin_m: np.ndarray  # (1,) active-set margin m (0: every sample every increment)
    pair_normal: np.ndarray       # (n_pairs, 3) area-weighted mean slave normal, slave frame
    mass_scaling: np.ndarray      # (10,): selective on, contact area factor, area floor m^2, membrane segments,
    #                               safety, increments between updates, near-contact distance m, floor radius m,
    #                               isotropic share, patella load-stiffness factor


class _MassScratch(NamedTuple):
    """Temporaries of :func:`_selective_mass` (one set per kernel call)."""

    Jt: np.ndarray                # (3, 13) point Jacobians of two bodies
    Jr: np.ndarray
    Jt2: np.ndarray
    Jr2: np.ndarray
    x: np.ndarray                 # (3,)
    cols: np.ndarray              # (13,) int64, for _add_outer
    A: np.ndarray                 # (3, 3) slave -> master map of a contact pair
    t: np.ndarray                 # (3,)
    c: np.ndarray                 # (3,)
    K6: np.ndarray                # (6, 6)
    J6: np.ndarray                # (6, 13)
    KJ: np.ndarray                # (6, 13)
    g6: np.ndarray                # (6,)
    nw: np.ndarray                # (3,)
    d: np.ndarray                 # (3,)
    near_idx: np.ndarray          # (n_samples,) int64
    xa: np.ndarray                # (3,)
    xb: np.ndarray
    u: np.ndarray
    Je: np.ndarray                # (1, 13)


class _Work(NamedTuple):
    """Preallocated arrays of one kernel call."""

    LR: np.ndarray
    Lp: np.ndarray
    Lw: np.ndarray
    Lv: np.ndarray
    Lalb: np.ndarray
    Lab: np.ndarray
    Lax: np.ndarray
    Lorg: np.ndarray
    R: np.ndarray
    p: np.ndarray
    v: np.ndarray
    w: np.ndarray
    Fc: np.ndarray
    Mc: np.ndarray
    Fl: np.ndarray
    Ml: np.ndarray
    Fh: np.ndarray
    Mh: np.ndarray
    node_f: np.ndarray
    stats: np.ndarray
    fl: np.ndarray
    fs: np.ndarray
    ff: np.ndarray
    bl: np.ndarray
    bs: np.ndarray
    bf: np.ndarray
    Mm: np.ndarray
    h: np.ndarray
    Qa: np.ndarray
    Qloss: np.ndarray
    Qc: np.ndarray
    Ql: np.ndarray
    Qe: np.ndarray
    Qh: np.ndarray
    load: np.ndarray
    # patella group forces (about the COM): contact, ligament, external
    pat: np.ndarray               # (6, 3): Fc, Mc, Fl, Ml, Fe, Me
    # temporaries of the rig's forward pass and dynamics
    link_tmp: np.ndarray          # rg.LINKS_SCRATCH_SHAPE
    dyn_tmp: np.ndarray           # rg.DYNAMICS_SCRATCH_SHAPE
    lig_tmp: lg.FrozenScratch     # of the ligament kernel
    mass_tmp: _MassScratch        # of the selective mass scaling


@njit(cache=True)
def _workspace(n_pairs, n_fibres, n_bundles, n_nodes, n_surfaces, n_samples):
    nb = B.N_BODIES
    return _Work(np.zeros((7, 3, 3)), np.zeros((7, 3)), np.zeros((7, 3)), np.zeros((7, 3)), np.zeros((7, 3)),
                 np.zeros((7, 3)), np.zeros((7, 3)), np.zeros((7, 3)),
                 np.zeros((nb, 3, 3)), np.zeros((nb, 3)), np.zeros((nb, 3)), np.zeros((nb, 3)),
                 np.zeros((nb, 3)), np.zeros((nb, 3)), np.zeros((nb, 3)), np.zeros((nb, 3)),
                 np.zeros((nb, 3)), np.zeros((nb, 3)), np.zeros((n_nodes, 3)), np.zeros((n_pairs, ct.N_STATS)),
                 np.zeros(n_fibres), np.zeros(n_fibres), np.zeros(n_fibres),
                 np.zeros(n_bundles), np.zeros(n_bundles), np.zeros(n_bundles),
                 np.zeros((7, 7)), np.zeros(7), np.zeros(7), np.zeros(7), np.zeros(7), np.zeros(7), np.zeros(7),
                 np.zeros(7), np.zeros(7), np.zeros((6, 3)), np.zeros(rg.LINKS_SCRATCH_SHAPE),
                 np.zeros(rg.DYNAMICS_SCRATCH_SHAPE), lg.frozen_scratch(n_surfaces),
                 _MassScratch(np.empty((3, 13)), np.empty((3, 13)), np.empty((3, 13)), np.empty((3, 13)), np.empty(3),
                              np.empty(13, dtype=np.int64), np.empty((3, 3)), np.empty(3), np.empty(3),
                              np.empty((6, 6)), np.empty((6, 13)), np.empty((6, 13)), np.empty(6), np.empty(3),
                              np.empty(3), np.empty(n_samples, dtype=np.int64), np.empty(3), np.empty(3), np.empty(3),
                              np.empty((1, 13))))


@noalloc
def _zero(a):
    a[...] = 0.0


@allocates
def _hold_moment(hold, a, R, w, Mh):
    """The flexion hold's moment (``StepParams.hold`` and ``hold_axis_femur``: ``hold``, ``a``) at body
    rotations ``R`` and angular velocities ``w``; adds it to ``Mh`` (tibia +, femur -) and returns it, N m."""
    e1 = R[FEMUR] @ a
    Rft = R[FEMUR].T @ R[TIBIA]
    # flexion about the hold axis: rotation of the tibia's x axis in the femur plane normal to a
    xt = Rft[:, 0].copy()
    ref = np.array([1.0, 0.0, 0.0])
    ref = ref - np.dot(ref, a) * a
    ref /= np.sqrt(np.dot(ref, ref))
    xt = xt - np.dot(xt, a) * a
    ang = np.arctan2(np.dot(np.cross(ref, xt), a), np.dot(ref, xt))
    rate = np.dot(w[TIBIA] - w[FEMUR], e1)
    hold_m = -hold[2] * (ang - hold[1]) - hold[3] * rate
    lim = hold[4]
    if hold_m > lim:
        hold_m = lim
    elif hold_m < -lim:
        hold_m = -lim
    for i in range(3):
        Mh[TIBIA, i] += hold_m * e1[i]
        Mh[FEMUR, i] -= hold_m * e1[i]
    return hold_m


@noalloc
def _patella_state(com_body_m, pc, pq, pv, pw, R, p, v, w):
    """The patella's row of the body states ``R, p, v, w`` from its COM position ``pc``, orientation
    ``pq``, COM velocity ``pv`` and angular velocity ``pw`` (``com_body_m``: the COM in its frame)."""
    Rp = R[PATELLA]
    quat_to_matrix_into(pq, Rp)
    for i in range(3):
        p[PATELLA, i] = pc[i] - (Rp[i, 0] * com_body_m[0] + Rp[i, 1] * com_body_m[1] + Rp[i, 2] * com_body_m[2])
    r0 = p[PATELLA, 0] - pc[0]
    r1 = p[PATELLA, 1] - pc[1]
    r2 = p[PATELLA, 2] - pc[2]
    for i in range(3):
        w[PATELLA, i] = pw[i]
    v[PATELLA, 0] = pv[0] + pw[1] * r2 - pw[2] * r1
    v[PATELLA, 1] = pv[1] + pw[2] * r0 - pw[0] * r2
    v[PATELLA, 2] = pv[2] + pw[0] * r1 - pw[1] * r0


@njit(cache=True)
def _energies(rig, q, qd, pc, pq, pv, pw, added_diag, madd, node_mass, nv):
    """Kinetic energy (J: rig, patella and membrane nodes, with the added mass ``diag(added_diag) + madd``)
    and gravity potential (J: rig links and patella) at the given state."""
    n = q.shape[0]
    LR = np.empty((n, 3, 3))
    Lp = np.empty((n, 3))
    L3 = np.empty((6, n, 3))
    rg.rig_links(rig, q, qd, LR, Lp, L3[0], L3[1], L3[2], L3[3], L3[4], L3[5])
    M = np.zeros((n, n))
    h = np.zeros(n)
    rg.rig_dynamics_from_links(rig, q, qd, LR, Lp, L3[0], L3[1], L3[2], L3[3], L3[4], L3[5], M, h)
    M13 = madd.copy()
    for a in range(13):
        M13[a, a] += added_diag[a]
    for a in range(n):
        for b in range(n):
            M13[a, b] += M[a, b]
    Rp = quat_to_matrix(pq)
    Iw = np.empty((3, 3))
    _rotate_inertia(Rp, rig.patella_inertia_kg_m2, Iw)
    for i in range(3):
        M13[7 + i, 7 + i] += rig.patella_mass_kg[0]
        for j in range(3):
            M13[10 + i, 10 + j] += Iw[i, j]
    u = np.empty(13)
    u[:n] = qd
    u[7:10] = pv
    u[10:] = pw
    kinetic = _quad_form(M13, u) + _kinetic_nodes(node_mass, nv)
    g = rig.gravity_m_per_s2
    gravity = -rig.patella_mass_kg[0] * (g[0] * pc[0] + g[1] * pc[1] + g[2] * pc[2])
    for k in range(n):
        c = rig.link_com_m[k]
        for i in range(3):
            x = Lp[k, i] + LR[k, i, 0] * c[0] + LR[k, i, 1] * c[1] + LR[k, i, 2] * c[2]
            gravity -= rig.link_mass_kg[k] * g[i] * x
    return kinetic, gravity


@njit(cache=True)
def _body_states(rig, q, qd, pc, pq, pv, pw, R, p, v, w):
    """Every body's world state into ``R, p, v, w`` (see :meth:`KneeModel.body_states`), computed as an
    increment computes it."""
    rg.rig_body_states(rig, q, qd, R, p, v, w)
    _patella_state(rig.patella_com_m, pc, pq, pv, pw, R, p, v, w)


@noalloc
def _evaluate(rig, cargs, cact, cref, largs, prm, q, qd, pc, pq, pv, pw, act, nx, nv, wc_pts, wc_body, wc_n, wc_arc,
              refresh, ws):
    """All forces at the current state (velocities as given); fills ``ws``. Returns the hold moment."""
    rg.rig_links_into(rig, q, qd, ws.LR, ws.Lp, ws.Lw, ws.Lv, ws.Lalb, ws.Lab, ws.Lax, ws.Lorg, ws.link_tmp)
    rg.rig_body_states_from_links(rig, ws.LR, ws.Lp, ws.Lw, ws.Lv, ws.R, ws.p, ws.v, ws.w)
    R = ws.R
    p = ws.p
    _patella_state(rig.patella_com_m, pc, pq, pv, pw, R, p, ws.v, ws.w)
    r0 = p[PATELLA, 0] - pc[0]
    r1 = p[PATELLA, 1] - pc[1]
    r2 = p[PATELLA, 2] - pc[2]
    _zero(ws.Fc)
    _zero(ws.Mc)
    _zero(ws.Fl)
    _zero(ws.Ml)
    _zero(ws.Fh)
    _zero(ws.Mh)
    _zero(ws.node_f)
    _contact_wrenches_at(cargs, cact, cref, R, p, ws.v, ws.w, prm.contact_margin_m[0], prm.mass_scaling[6],
                         ws.Fc, ws.Mc, ws.stats)
    lg.ligament_kernel_frozen(*largs, R, p, ws.v, ws.w, nx, nv, ws.Fl, ws.Ml, ws.node_f, ws.fl, ws.fs, ws.ff,
                              ws.bl, ws.bs, ws.bf, wc_pts, wc_body, wc_n, wc_arc, refresh, ws.lig_tmp)
    hold_m = 0.0
    if prm.hold[0] > 0.5:
        hold_m = _hold_moment(prm.hold, prm.hold_axis_femur, R, ws.w, ws.Mh)
    # generalized forces per group
    bl = rig.body_link
    anc = rig.ancestor
    jty = rig.jtype
    _zero(ws.Qc)
    _zero(ws.Ql)
    _zero(ws.Qe)
    _zero(ws.Qh)
    rg.rig_project_wrench_from_links(bl, anc, jty, ws.Lax, ws.Lorg, ws.Fc, ws.Mc, p, ws.Qc)
    rg.rig_project_wrench_from_links(bl, anc, jty, ws.Lax, ws.Lorg, ws.Fl, ws.Ml, p, ws.Ql)
    rg.rig_project_wrench_from_links(bl, anc, jty, ws.Lax, ws.Lorg, prm.body_force_n, prm.body_moment_nm, p, ws.Qe)
    rg.rig_project_wrench_from_links(bl, anc, jty, ws.Lax, ws.Lorg, ws.Fh, ws.Mh, p, ws.Qh)
    rg.actuator_split_forces(rig, prm.mode, q, qd, act, ws.Qa, ws.Qloss, ws.load)
    rg.rig_dynamics_from_links_into(rig, q, qd, ws.LR, ws.Lp, ws.Lw, ws.Lv, ws.Lalb, ws.Lab, ws.Lax, ws.Lorg,
                                    ws.Mm, ws.h, ws.dyn_tmp)
    # patella group wrenches about its COM
    pat = ws.pat
    for i in range(3):
        pat[0, i] = ws.Fc[PATELLA, i]
        pat[2, i] = ws.Fl[PATELLA, i]
        pat[4, i] = prm.body_force_n[PATELLA, i]
    for g in range(3):
        Fg = pat[2 * g]
        Mo = ws.Mc[PATELLA] if g == 0 else (ws.Ml[PATELLA] if g == 1 else prm.body_moment_nm[PATELLA])
        pat[2 * g + 1, 0] = Mo[0] + r1 * Fg[2] - r2 * Fg[1]
        pat[2 * g + 1, 1] = Mo[1] + r2 * Fg[0] - r0 * Fg[2]
        pat[2 * g + 1, 2] = Mo[2] + r0 * Fg[1] - r1 * Fg[0]
    return hold_m


@noalloc
def _group_power(ws, qd, pv, pw, nv, out):
    """Power (W) of each work group at the given rates; ``out`` (N_WORK,) overwritten (relax slot 0)."""
    pc_ = 0.0
    pl = 0.0
    pa = 0.0
    ploss = 0.0
    pe = 0.0
    ph = 0.0
    for j in range(7):
        pc_ += ws.Qc[j] * qd[j]
        pl += ws.Ql[j] * qd[j]
        pa += ws.Qa[j] * qd[j]
        ploss += ws.Qloss[j] * qd[j]
        pe += ws.Qe[j] * qd[j]
        ph += ws.Qh[j] * qd[j]
    pat = ws.pat
    for i in range(3):
        pc_ += pat[0, i] * pv[i] + pat[1, i] * pw[i]
        pl += pat[2, i] * pv[i] + pat[3, i] * pw[i]
        pe += pat[4, i] * pv[i] + pat[5, i] * pw[i]
    for n in range(nv.shape[0]):
        for i in range(3):
            pl += ws.node_f[n, i] * nv[n, i]
    out[W_LIGAMENT] = pl
    out[W_CONTACT] = pc_
    out[W_ACTUATOR] = pa
    out[W_LOSSES] = ploss
    out[W_EXTERNAL] = pe
    out[W_HOLD] = ph
    out[W_RELAX] = 0.0
    out[W_MASS] = 0.0


@noalloc
def _solve_spd(A, b, n):
    """Solve the leading n x n block of an SPD system by Cholesky, in place (b becomes x)."""
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= A[j, k] * A[j, k]
        d = math.sqrt(s) if s > 0.0 else 1e-300
        A[j, j] = d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= A[i, k] * A[j, k]
            A[i, j] = s / d
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= A[i, k] * b[k]
        b[i] = s / A[i, i]
    for i in range(n - 1, -1, -1):
        s = b[i]
        for k in range(i + 1, n):
            s -= A[k, i] * b[k]
        b[i] = s / A[i, i]


@noalloc
def _rotate_inertia(R, Ib, out):
    """``out = R Ib R^T`` (3, 3)."""
    for i in range(3):
        for j in range(3):
            acc = 0.0
            for a in range(3):
                for b in range(3):
                    acc += R[i, a] * Ib[a, b] * R[j, b]
            out[i, j] = acc


@njit(cache=True)
def _solve3(A, b, x):
    """Solve a 3 x 3 system by Cramer's rule into ``x``."""
    c00 = A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1]
    c01 = A[1, 2] * A[2, 0] - A[1, 0] * A[2, 2]
    c02 = A[1, 0] * A[2, 1] - A[1, 1] * A[2, 0]
    det = A[0, 0] * c00 + A[0, 1] * c01 + A[0, 2] * c02
    inv = 1.0 / det
    x0 = (b[0] * c00 + b[1] * (A[0, 2] * A[2, 1] - A[0, 1] * A[2, 2]) + b[2] * (A[0, 1] * A[1, 2] - A[0, 2] * A[1, 1])) * inv
    x1 = (b[0] * c01 + b[1] * (A[0, 0] * A[2, 2] - A[0, 2] * A[2, 0]) + b[2] * (A[0, 2] * A[1, 0] - A[0, 0] * A[1, 2])) * inv
    x2 = (b[0] * c02 + b[1] * (A[0, 1] * A[2, 0] - A[0, 0] * A[2, 1]) + b[2] * (A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0])) * inv
    x[0] = x0
    x[1] = x1
    x[2] = x2


@noalloc
def _point_jacobians(body_link, ancestor, jtype, Lax, Lorg, body, x, pc, Jt, Jr):
    """Linear (3, 13) and angular (3, 13) velocity Jacobians of a point x fixed to a body.

    Generalized velocity ``u = (qd (7), patella COM velocity (3), patella angular velocity (3))``.
    ``body_link``, ``ancestor``, ``jtype``: those fields of the ``RigModel``. (Passing the whole
    29-array ``RigModel`` to a numba function costs ~0.5 us a call, ten times this function's work.)
    """
    for i in range(3):
        for j in range(13):
            Jt[i, j] = 0.0
            Jr[i, j] = 0.0
    if body == PATELLA:
        r0 = x[0] - pc[0]
        r1 = x[1] - pc[1]
        r2 = x[2] - pc[2]
        for i in range(3):
            Jt[i, 7 + i] = 1.0
            Jr[i, 10 + i] = 1.0
        # v = v_c + w x r  =>  d v / d w = -[r]x
        Jt[0, 11] = r2
        Jt[0, 12] = -r1
        Jt[1, 10] = -r2
        Jt[1, 12] = r0
        Jt[2, 10] = r1
        Jt[2, 11] = -r0
        return
    k = body_link[body]
    for j in range(7):
        if not ancestor[k, j]:
            continue
        if jtype[j] == 0:
            d0 = x[0] - Lorg[j, 0]
            d1 = x[1] - Lorg[j, 1]
            d2 = x[2] - Lorg[j, 2]
            Jt[0, j] = Lax[j, 1] * d2 - Lax[j, 2] * d1
            Jt[1, j] = Lax[j, 2] * d0 - Lax[j, 0] * d2
            Jt[2, j] = Lax[j, 0] * d1 - Lax[j, 1] * d0
            for i in range(3):
                Jr[i, j] = Lax[j, i]
        else:
            for i in range(3):
                Jt[i, j] = Lax[j, i]


@noalloc
def _add_outer(M, c, J, n_rows, cols):
    """``M += c J[:n_rows]^T J[:n_rows]`` for J (>= n_rows, 13); ``cols`` (13,) int64 scratch.

    Only the columns of J with a nonzero entry are visited: a fibre's or contact's Jacobian
    touches the coordinates of two bodies' chains, often 6-9 of the 13, and this runs ~60 times
    per mass update.
    """
    n = 0
    for a in range(13):
        for i in range(n_rows):
            if J[i, a] != 0.0:
                cols[n] = a
                n += 1
                break
    for x in range(n):
        a = cols[x]
        for y in range(n):
            b = cols[y]
            acc = 0.0
            for i in range(n_rows):
                acc += J[i, a] * J[i, b]
            M[a, b] += c * acc


@noalloc
def _selective_mass(rig, cargs, cact, largs, prm, ws, pc, madd):
    """Stiffness-proportional (selective) added mass ``madd`` (13, 13) at the current state.

    ``madd = K_est / omega_a^2 + C_est dt / (2 safety)`` with ``omega_a = 2 safety / dt``:
    for any vector u, ``u^T K_est u / u^T (M + madd) u < omega_a^2``, so the
    elements in ``K_est`` cannot limit the increment, and motions that do not
    strain them -- rolling and gross flexion of the leg -- get no added
    inertia. ``K_est``: each contact pair as an isotropic translational spring
    ``dp/dd * A`` at its centre of pressure plus a rocking spring
    ``dp/dd * A^2 / (4 pi)`` (a disc of area A), with A = ``area_factor`` times
    the current contact area, at least ``area_floor``; spring ligament fibres
    ``k / l0`` along their chord (membrane border segments ``n_segments k / l0``);
    end stops, position servos and the flexion hold. ``C_est``: regularized
    contact friction ``mu N / v_s`` (isotropic), joint damping and friction
    regularization, servo and stop damping.

    Load (geometric) stiffness of the patella: a force F applied at a point r
    from the patella's COM turns with the patella, which adds
    ``(r . F) I - r F^T`` (norm at most ``|r| |F|``) to its rotational
    stiffness whatever the force's own stiffness. The tendon, retinaculum and
    contact forces on the patella (kN in deep flexion, 20-30 mm from its
    COM) make this ~100-200 N m/rad, several times the axial-spring
    stiffness along rotations about the contact patch, where the patella's
    physical inertia is ~1e-5 kg m^2; so ``sum |r| |F|`` over those forces is
    added isotropically to the patella's rotation (the rig bodies' inertias
    are orders of magnitude above such terms over ``omega_a^2``).
    """
    ms = prm.mass_scaling
    dt = prm.dt_s[0]
    safety = ms[4]
    wa2 = (2.0 * safety / dt) ** 2
    cfac = dt / (2.0 * safety)
    area_factor = ms[1]
    area_floor = ms[2]
    n_seg = ms[3]
    near = ms[6]
    for a in range(13):
        for b in range(13):
            madd[a, b] = 0.0
    sc = ws.mass_tmp
    Jt = sc.Jt
    Jr = sc.Jr
    Jt2 = sc.Jt2
    Jr2 = sc.Jr2
    x = sc.x
    cols = sc.cols
    R = ws.R
    p = ws.p
    pair_int = cargs[3]
    pair_real = cargs[4]
    settings = cargs[10]
    v_scale = settings[0]
    cap = settings[1]
    grid_values = cargs[0]
    grid_int = cargs[1]
    grid_real = cargs[2]
    a_cluster_patch_start = cact[6]
    a_patch_sample_start = cact[8]
    a_sample_real = cact[9]
    a_pair_int = cact[3]
    A = sc.A
    t = sc.t
    c = sc.c
    K6 = sc.K6
    J6 = sc.J6
    KJ = sc.KJ
    g6 = sc.g6
    nw = sc.nw
    d = sc.d
    near_idx = sc.near_idx
    bl = rig.body_link
    anc = rig.ancestor
    jty = rig.jtype
    k_load = 0.0      # N m/rad, load stiffness bound of the forces on the patella
    for k in range(pair_int.shape[0]):
        m = pair_int[k, 0]
        sl = pair_int[k, 1]
        g = pair_int[k, 2]
        # slave samples at or near contact (trilinear phi <= threshold), from the active set
        _pair_map(R, p, m, sl, A, t)
        off = grid_int[g, 0]
        nx_ = grid_int[g, 1]
        ny_ = grid_int[g, 2]
        nz_ = grid_int[g, 3]
        ox = grid_real[g, 0]
        oy = grid_real[g, 1]
        oz = grid_real[g, 2]
        inv_h = grid_real[g, 4]
        # first pass: area and centroid of the near-contact samples (world)
        s0 = 0.0
        for i in range(3):
            c[i] = 0.0
        n_near = 0
        for cl in range(a_pair_int[k, 4], a_pair_int[k, 5]):
            for qq in range(a_cluster_patch_start[cl], a_cluster_patch_start[cl + 1]):
                for n in range(a_patch_sample_start[qq], a_patch_sample_start[qq + 1]):
                    sx = a_sample_real[n, 0]
                    sy = a_sample_real[n, 1]
                    sz = a_sample_real[n, 2]
                    phi = ct._trilinear_index(
                        grid_values, off, nx_, ny_, nz_,
                        ((A[0, 0] * sx + A[0, 1] * sy + A[0, 2] * sz + t[0]) - ox) * inv_h,
                        ((A[1, 0] * sx + A[1, 1] * sy + A[1, 2] * sz + t[1]) - oy) * inv_h,
                        ((A[2, 0] * sx + A[2, 1] * sy + A[2, 2] * sz + t[2]) - oz) * inv_h)
                    if phi > near:
                        continue
                    ar = a_sample_real[n, 6]
                    near_idx[n_near] = n
                    n_near += 1
                    s0 += ar
                    for i in range(3):
                        c[i] += ar * (p[sl, i] + R[sl, i, 0] * sx + R[sl, i, 1] * sy + R[sl, i, 2] * sz)
        slope = pair_real[k, 0] / pair_real[k, 1]
        if pair_int[k, 3] == 1:
            ratio = min(ws.stats[k, ct.STAT_MAX_PENETRATION] / pair_real[k, 1], cap)
            slope = slope / (1.0 - ratio)
        for i in range(6):
            for j in range(6):
                K6[i, j] = 0.0
        # the pair's mean normal (slave frame -> world): direction of the floor stiffness
        nb0 = prm.pair_normal[k, 0]
        nb1 = prm.pair_normal[k, 1]
        nb2 = prm.pair_normal[k, 2]
        if s0 > 0.0:
            for i in range(3):
                c[i] /= s0
            for i in range(3):
                x[i] = c[i]
            # exact stiffness of the normal springs of the near samples, about the centroid
            kfac = slope * area_factor
            nb0 = 0.0
            nb1 = 0.0
            nb2 = 0.0
            for e in range(n_near):
                n = near_idx[e]
                sx = a_sample_real[n, 0]
                sy = a_sample_real[n, 1]
                sz = a_sample_real[n, 2]
                ar = a_sample_real[n, 6]
                nb0 += ar * a_sample_real[n, 3]
                nb1 += ar * a_sample_real[n, 4]
                nb2 += ar * a_sample_real[n, 5]
                for i in range(3):
                    nw[i] = R[sl, i, 0] * a_sample_real[n, 3] + R[sl, i, 1] * a_sample_real[n, 4] \
                        + R[sl, i, 2] * a_sample_real[n, 5]
                    d[i] = p[sl, i] + R[sl, i, 0] * sx + R[sl, i, 1] * sy + R[sl, i, 2] * sz - c[i]
                g6[0] = nw[0]
                g6[1] = nw[1]
                g6[2] = nw[2]
                g6[3] = d[1] * nw[2] - d[2] * nw[1]
                g6[4] = d[2] * nw[0] - d[0] * nw[2]
                g6[5] = d[0] * nw[1] - d[1] * nw[0]
                kk = kfac * ar
                for i in range(6):
                    for j in range(6):
                        K6[i, j] += kk * g6[i] * g6[j]
        else:
            for i in range(3):
                x[i] = p[sl, i] + R[sl, i, 0] * pair_real[k, 3] + R[sl, i, 1] * pair_real[k, 4] \
                    + R[sl, i, 2] * pair_real[k, 5]
        # floor: a contact of area_floor closing along the mean normal, rocking as a disc
        nn_ = math.sqrt(nb0 * nb0 + nb1 * nb1 + nb2 * nb2)
        for i in range(3):
            nw[i] = (R[sl, i, 0] * nb0 + R[sl, i, 1] * nb1 + R[sl, i, 2] * nb2) / max(nn_, 1e-300)
        kfl = slope * max(area_floor - area_factor * s0, 0.0)
        rot_floor = kfl * ms[7] * ms[7] / 2.0
        # isotropic share: normals vary over a patch and between updates
        kiso = ms[8] * (slope * area_factor * s0 + kfl)
        for i in range(3):
            for j in range(3):
                K6[i, j] += kfl * nw[i] * nw[j] + (kiso if i == j else 0.0)
                K6[3 + i, 3 + j] += rot_floor * ((1.0 if i == j else 0.0) - nw[i] * nw[j])
        normal_force = ws.stats[k, ct.STAT_NORMAL_FORCE]
        if (m == PATELLA or sl == PATELLA) and ws.stats[k, ct.STAT_N_CONTACT] > 0:
            # load stiffness of the contact force about the patella's COM (see the docstring)
            fnorm = math.sqrt(ws.stats[k, 0] ** 2 + ws.stats[k, 1] ** 2 + ws.stats[k, 2] ** 2)
            lever = math.sqrt((ws.stats[k, ct.STAT_COP] - pc[0]) ** 2 + (ws.stats[k, ct.STAT_COP + 1] - pc[1]) ** 2
                              + (ws.stats[k, ct.STAT_COP + 2] - pc[2]) ** 2)
            k_load += fnorm * lever
        c_fr = pair_real[k, 2] * normal_force / v_scale
        _point_jacobians(bl, anc, jty, ws.Lax, ws.Lorg, sl, x, pc, Jt, Jr)
        _point_jacobians(bl, anc, jty, ws.Lax, ws.Lorg, m, x, pc, Jt2, Jr2)
        for i in range(3):
            for j in range(13):
                J6[i, j] = Jt[i, j] - Jt2[i, j]
                J6[3 + i, j] = Jr[i, j] - Jr2[i, j]
        # madd += J6^T K6 J6 / wa2 + friction damping (isotropic) dt / (2 safety)
        for i in range(6):
            for j in range(13):
                acc = 0.0
                for l in range(6):
                    acc += K6[i, l] * J6[l, j]
                KJ[i, j] = acc / wa2
        for a_ in range(13):
            for b_ in range(13):
                acc = 0.0
                for i in range(6):
                    acc += J6[i, a_] * KJ[i, b_]
                madd[a_, b_] += acc
        _add_outer(madd, c_fr * cfac, J6, 3, cols)
    # ligament fibres along their chords
    fibre_is_membrane = largs[12]
    ob = largs[13]
    om = largs[14]
    ib = largs[15]
    im = largs[16]
    fk = largs[17]
    fl0 = largs[20]
    xa = sc.xa
    xb = sc.xb
    u = sc.u
    Je = sc.Je
    for f in range(ob.shape[0]):
        a_ = ob[f]
        b_ = ib[f]
        for i in range(3):
            xa[i] = p[a_, i] + R[a_, i, 0] * om[f, 0] + R[a_, i, 1] * om[f, 1] + R[a_, i, 2] * om[f, 2]
            xb[i] = p[b_, i] + R[b_, i, 0] * im[f, 0] + R[b_, i, 1] * im[f, 1] + R[b_, i, 2] * im[f, 2]
            u[i] = xb[i] - xa[i]
        ln = math.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
        for e in range(2):
            if (a_ if e == 0 else b_) == PATELLA:
                xe = xa if e == 0 else xb
                k_load += abs(ws.ff[f]) * math.sqrt((xe[0] - pc[0]) ** 2 + (xe[1] - pc[1]) ** 2 + (xe[2] - pc[2]) ** 2)
        if ln < 1e-12:
            continue
        for i in range(3):
            u[i] /= ln
        _point_jacobians(bl, anc, jty, ws.Lax, ws.Lorg, a_, xa, pc, Jt, Jr)
        _point_jacobians(bl, anc, jty, ws.Lax, ws.Lorg, b_, xb, pc, Jt2, Jr2)
        if fibre_is_membrane[f]:
            kf = fk[f] * n_seg / fl0[f]
            for j in range(13):
                Je[0, j] = u[0] * Jt[0, j] + u[1] * Jt[1, j] + u[2] * Jt[2, j]
            _add_outer(madd, kf / wa2, Je, 1, cols)
            for j in range(13):
                Je[0, j] = u[0] * Jt2[0, j] + u[1] * Jt2[1, j] + u[2] * Jt2[2, j]
            _add_outer(madd, kf / wa2, Je, 1, cols)
        else:
            kf = fk[f] / fl0[f]
            for j in range(13):
                Je[0, j] = (u[0] * (Jt2[0, j] - Jt[0, j]) + u[1] * (Jt2[1, j] - Jt[1, j])
                            + u[2] * (Jt2[2, j] - Jt[2, j]))
            _add_outer(madd, kf / wa2, Je, 1, cols)
    for i in range(3):
        madd[10 + i, 10 + i] += ms[9] * k_load / wa2
    # rig coordinates: stops, servos, damping and friction regularization
    for j in range(7):
        kj = rig.stop_stiffness[j]
        cj = rig.damping[j] + rig.stop_damping[j] + rig.friction[j] / rig.friction_velocity[j]
        if prm.mode[j] == 2:
            kj += rig.servo_stiffness[j]
            cj += rig.servo_damping[j]
        madd[j, j] += kj / wa2 + cj * cfac
    # flexion hold: angular Jacobian of the tibia relative to the femur about e1
    if prm.hold[0] > 0.5:
        a = prm.hold_axis_femur
        for i in range(3):
            u[i] = R[FEMUR, i, 0] * a[0] + R[FEMUR, i, 1] * a[1] + R[FEMUR, i, 2] * a[2]
        _point_jacobians(bl, anc, jty, ws.Lax, ws.Lorg, TIBIA, p[TIBIA], pc, Jt, Jr)
        _point_jacobians(bl, anc, jty, ws.Lax, ws.Lorg, FEMUR, p[FEMUR], pc, Jt2, Jr2)
        for j in range(13):
            Je[0, j] = u[0] * (Jr[0, j] - Jr2[0, j]) + u[1] * (Jr[1, j] - Jr2[1, j]) + u[2] * (Jr[2, j] - Jr2[2, j])
        _add_outer(madd, prm.hold[2] / wa2 + prm.hold[3] * cfac, Je, 1, cols)


@noalloc
def _mass13(ws, prm, Iw, m_pat, madd, M13):
    """Full (13, 13) mass matrix: rig + fixed added mass, patella, selective added mass."""
    for a in range(13):
        for b in range(13):
            M13[a, b] = madd[a, b]
    for a in range(7):
        for b in range(7):
            M13[a, b] += ws.Mm[a, b]
        M13[a, a] += prm.added_mass[a]
    for i in range(3):
        M13[7 + i, 7 + i] += m_pat
        for j in range(3):
            M13[10 + i, 10 + j] += Iw[i, j]


@noalloc
def _quad_form(M13, u):
    acc = 0.0
    for a in range(13):
        for b in range(13):
            acc += u[a] * M13[a, b] * u[b]
    return 0.5 * acc


@noalloc
def _increments(rig, cargs, cact, cref, largs, prm, cmd, n_steps, q, qd, pc, pq, pv, pw, act, nx, nv,
                wc_pts, wc_body, wc_n, wc_arc, madd, clock, work, record_every,
                rec_t, rec_q, rec_pc, rec_pq, rec_load, ws, idx, nf, Ib, M13, Mf, bf, f13, a13, u13,
                madd_new, p_old, p_new, Iw, Iww):
    """The increment loop of :func:`_advance`, on the scratch arrays it allocated (``idx[:nf]``: the
    free coordinates of the 13). Compiled without the NRT (:mod:`knee_solver.core.jit`): nothing
    in it allocates, so its many array arguments cost no reference counting. Returns the number
    of records written."""
    dt = prm.dt_s[0]
    g = rig.gravity_m_per_s2
    m_phys = rig.patella_mass_kg[0]
    m_tot = m_phys + prm.added_mass[7]
    node_mass = prm.node_mass_kg
    n_nodes = nx.shape[0]
    selective = prm.mass_scaling[0] > 0.5
    every = max(prm.wrap_every[0], 1)
    mass_every = max(int(prm.mass_scaling[5]), 1)
    n_rec = 0
    for s in range(n_steps):
        cs = cmd[min(s, cmd.shape[0] - 1)]
        rg.actuator_update(rig, cs, act, dt)
        refresh = (int(clock[3]) % every) == 0
        clock[3] += 1.0
        _evaluate(rig, cargs, cact, cref, largs, prm, q, qd, pc, pq, pv, pw, act, nx, nv, wc_pts, wc_body, wc_n, wc_arc,
                  refresh, ws)
        _rotate_inertia(ws.R[PATELLA], Ib, Iw)
        for j in range(7):
            u13[j] = qd[j]
        for i in range(3):
            u13[7 + i] = pv[i]
            u13[10 + i] = pw[i]
        if selective:
            if (int(clock[3]) - 1) % mass_every == 0 or madd[0, 0] == 0.0:
                _selective_mass(rig, cargs, cact, largs, prm, ws, pc, madd_new)
            # kinetic energy added by changing the added mass at fixed rates (bookkeeping)
            dke = 0.0
            for a in range(13):
                for b in range(13):
                    dke += u13[a] * (madd_new[a, b] - madd[a, b]) * u13[b]
                    madd[a, b] = madd_new[a, b]
            work[W_MASS] += 0.5 * dke
        _mass13(ws, prm, Iw, m_tot, madd, M13)
        # generalized forces
        for j in range(7):
            f13[j] = ws.Qa[j] + ws.Qloss[j] + ws.Qc[j] + ws.Ql[j] + ws.Qe[j] + ws.Qh[j] - ws.h[j]
        for i in range(3):
            f13[7 + i] = ws.pat[0, i] + ws.pat[2, i] + ws.pat[4, i] + m_phys * g[i]
            Iww[i] = Iw[i, 0] * pw[0] + Iw[i, 1] * pw[1] + Iw[i, 2] * pw[2]
        f13[10] = ws.pat[1, 0] + ws.pat[3, 0] + ws.pat[5, 0] - (pw[1] * Iww[2] - pw[2] * Iww[1])
        f13[11] = ws.pat[1, 1] + ws.pat[3, 1] + ws.pat[5, 1] - (pw[2] * Iww[0] - pw[0] * Iww[2])
        f13[12] = ws.pat[1, 2] + ws.pat[3, 2] + ws.pat[5, 2] - (pw[0] * Iww[1] - pw[1] * Iww[0])
        for i in range(nf):
            bf[i] = f13[idx[i]]
            for k in range(nf):
                Mf[i, k] = M13[idx[i], idx[k]]
        _solve_spd(Mf, bf, nf)
        for j in range(13):
            a13[j] = 0.0
        for i in range(nf):
            a13[idx[i]] = bf[i]
        # viscous relaxation damping (mass proportional)
        rate = prm.relax[1]
        if rate > 0.0:
            for j in range(13):
                a13[j] -= rate * u13[j]
        # second-order work: W += F_n . h (v_old + v_new) / 2, h = (dt_old + dt) / 2
        hstep = 0.5 * (clock[1] + dt)
        _group_power(ws, qd, pv, pw, nv, p_old)
        ke_old = 0.0
        if rate > 0.0:
            ke_old = _quad_form(M13, u13) + _kinetic_nodes(node_mass, nv)
        # central difference (cd_velocity_update on the stacked rates)
        itg.cd_velocity_update(u13, a13, clock[1], dt)
        for j in range(7):
            qd[j] = u13[j] if prm.mode[j] != 3 else 0.0
            u13[j] = qd[j]
        for i in range(3):
            pv[i] = u13[7 + i]
            pw[i] = u13[10 + i]
        for n in range(n_nodes):
            hn = hstep / node_mass[n]
            for i in range(3):
                nv[n, i] += hn * ws.node_f[n, i]
        _group_power(ws, qd, pv, pw, nv, p_new)
        for k in range(N_WORK):
            work[k] += 0.5 * hstep * (p_old[k] + p_new[k])
        if rate > 0.0:
            # viscous relaxation: the rest of the kinetic-energy change (accounted, not conservative)
            ke_new = _quad_form(M13, u13) + _kinetic_nodes(node_mass, nv)
            pw_sum = 0.0
            for k in range(N_WORK):
                pw_sum += 0.5 * hstep * (p_old[k] + p_new[k])
            work[W_RELAX] += (ke_new - ke_old) - pw_sum
        clock[1] = dt
        if prm.relax[0] > 1.5:
            # quick-min per coordinate: stop each rate that opposes its acceleration
            ke_before = _quad_form(M13, u13) + _kinetic_nodes(node_mass, nv)
            for j in range(13):
                if u13[j] * a13[j] < 0.0:
                    u13[j] = 0.0
            for j in range(7):
                qd[j] = u13[j]
            for i in range(3):
                pv[i] = u13[7 + i]
                pw[i] = u13[10 + i]
            for n in range(n_nodes):
                for i in range(3):
                    if nv[n, i] * ws.node_f[n, i] < 0.0:
                        nv[n, i] = 0.0
            work[W_RELAX] += _quad_form(M13, u13) + _kinetic_nodes(node_mass, nv) - ke_before
        elif prm.relax[0] > 0.5:
            ke = _quad_form(M13, u13) + _kinetic_nodes(node_mass, nv)
            if ke < clock[2]:
                work[W_RELAX] -= ke
                qd[:] = 0.0
                pv[:] = 0.0
                pw[:] = 0.0
                nv[:, :] = 0.0
                ke = 0.0
                clock[1] = 0.0
            clock[2] = ke
        itg.cd_position_update(q, qd, dt)
        itg.cd_position_update(pc, pv, dt)
        quat_integrate_inplace(pq, pw, dt)
        for n in range(n_nodes):
            for i in range(3):
                nx[n, i] += dt * nv[n, i]
        clock[0] += dt
        if record_every > 0 and (s + 1) % record_every == 0 and n_rec < rec_t.shape[0]:
            rec_t[n_rec] = clock[0]
            for j in range(7):
                rec_q[n_rec, j] = q[j]
                rec_load[n_rec, j] = ws.load[j]
            for i in range(3):
                rec_pc[n_rec, i] = pc[i]
            for i in range(4):
                rec_pq[n_rec, i] = pq[i]
            n_rec += 1
    return n_rec


@njit(cache=True)
def _advance(rig, cargs, cact, cref, largs, prm, cmd, n_steps, q, qd, pc, pq, pv, pw, act, nx, nv,
             wc_pts, wc_body, wc_n, wc_arc, madd, clock, work, record_every,
             rec_t, rec_q, rec_pc, rec_pq, rec_load, residual):
    """Advance ``n_steps`` explicit increments; optional kinetic damping; record every k steps.

    All rigid degrees of freedom -- the free rig coordinates and the patella's
    six -- are solved together, ``M13 a = f`` (Cholesky), because the
    selective added mass ``madd`` (13, 13, in/out: the last one, for the
    mass-change bookkeeping) couples them; membrane nodes have their own
    lumped masses. ``cmd`` is (n_steps, 7) or (1, 7). ``clock`` (4,): time s,
    dt_old s, last kinetic energy J, increment counter. ``work`` (N_WORK,)
    accumulates J. ``residual`` (3,) out (or shape (0,) to skip): max force
    imbalance N (rig prismatic coordinates, patella, membrane nodes), max
    moment imbalance N m, kinetic energy J at the end. Returns the number of
    records written.
    """
    ws = _workspace(cargs[3].shape[0], largs[11].shape[0], largs[0].shape[0], nx.shape[0], largs[5].shape[0],
                    cact[9].shape[0])
    g = rig.gravity_m_per_s2
    m_phys = rig.patella_mass_kg[0]
    m_tot = m_phys + prm.added_mass[7]
    n_nodes = nx.shape[0]
    node_mass = prm.node_mass_kg
    idx = np.zeros(13, dtype=np.int64)
    nf = 0
    for j in range(7):
        if prm.mode[j] != 3:
            idx[nf] = j
            nf += 1
    for j in range(7, 13):
        idx[nf] = j
        nf += 1
    M13 = np.zeros((13, 13))
    Mf = np.zeros((13, 13))
    bf = np.zeros(13)
    f13 = np.zeros(13)
    a13 = np.zeros(13)
    u13 = np.zeros(13)
    madd_new = np.zeros((13, 13))
    Ib = rig.patella_inertia_kg_m2.copy()
    for k in range(3):
        Ib[k, k] += prm.added_mass[10 + k]
    p_old = np.zeros(N_WORK)
    p_new = np.zeros(N_WORK)
    Iw = np.zeros((3, 3))
    Iww = np.zeros(3)
    for a in range(13):
        for b in range(13):
            madd_new[a, b] = madd[a, b]
    n_rec = _increments(rig, cargs, cact, cref, largs, prm, cmd, n_steps, q, qd, pc, pq, pv, pw, act, nx, nv,
                        wc_pts, wc_body, wc_n, wc_arc, madd, clock, work, record_every,
                        rec_t, rec_q, rec_pc, rec_pq, rec_load, ws, idx, nf, Ib, M13, Mf, bf, f13, a13, u13,
                        madd_new, p_old, p_new, Iw, Iww)
    if residual.shape[0] > 0:
        # residuals at the end state (static imbalance: velocities treated as zero)
        zero7 = np.zeros(7)
        z3 = np.zeros(3)
        zn = np.zeros((n_nodes, 3))
        _evaluate(rig, cargs, cact, cref, largs, prm, q, zero7, pc, pq, z3, z3, act, nx, zn, wc_pts, wc_body, wc_n,
                  wc_arc, True, ws)
        rf = 0.0
        rm = 0.0
        for i in range(3):
            rf = max(rf, abs(ws.pat[0, i] + ws.pat[2, i] + ws.pat[4, i] + m_phys * g[i]))
            rm = max(rm, abs(ws.pat[1, i] + ws.pat[3, i] + ws.pat[5, i]))
        for n in range(n_nodes):
            for i in range(3):
                rf = max(rf, abs(ws.node_f[n, i]))
        for j in range(7):
            if prm.mode[j] != 3:
                r = ws.Qa[j] + ws.Qloss[j] + ws.Qc[j] + ws.Ql[j] + ws.Qe[j] + ws.Qh[j] - ws.h[j]
                if rig.jtype[j] == 1:
                    rf = max(rf, abs(r))
                else:
                    rm = max(rm, abs(r))
        residual[0] = rf
        residual[1] = rm
        _rotate_inertia(ws.R[PATELLA], Ib, Iw)
        _mass13(ws, prm, Iw, m_tot, madd, M13)
        for j in range(7):
            u13[j] = qd[j]
        for i in range(3):
            u13[7 + i] = pv[i]
            u13[10 + i] = pw[i]
        residual[2] = _quad_form(M13, u13) + _kinetic_nodes(node_mass, nv)
    return n_rec


@noalloc
def _kinetic_nodes(node_mass, nv):
    ke = 0.0
    for n in range(nv.shape[0]):
        for i in range(3):
            ke += 0.5 * node_mass[n] * nv[n, i] * nv[n, i]
    return ke


# ---------------------------------------------------------------- the static kernels (quasi-static Newton)

@njit(cache=True)
def _static_residual(rig, cargs, cact, cref, largs, prm, q, pc, pq, act, nx, wc_pts, wc_body, wc_n, wc_arc,
                     refresh, ws, idx, nf, out):
    """Out-of-balance generalized forces at rest (every rate zero), the free degrees of freedom only.

    ``out`` (nf + 3 n_nodes,) float64: ``f13[idx[:nf]]`` (the free rig coordinates, N or N m; the
    patella's force N and moment about its COM N m, world) then the membrane node forces (N). The
    same sums as ``_advance``'s residual, so a zero of this is its static equilibrium; velocity-
    dependent forces (damping, regularized friction, gyroscopic terms) vanish at rest.
    """
    n_nodes = nx.shape[0]
    zero7 = np.zeros(7)
    z3 = np.zeros(3)
    zn = np.zeros((n_nodes, 3))
    _evaluate(rig, cargs, cact, cref, largs, prm, q, zero7, pc, pq, z3, z3, act, nx, zn, wc_pts, wc_body, wc_n,
              wc_arc, refresh, ws)
    g = rig.gravity_m_per_s2
    m_phys = rig.patella_mass_kg[0]
    for i in range(nf):
        j = idx[i]
        if j < 7:
            out[i] = ws.Qa[j] + ws.Qloss[j] + ws.Qc[j] + ws.Ql[j] + ws.Qe[j] + ws.Qh[j] - ws.h[j]
        elif j < 10:
            k = j - 7
            out[i] = ws.pat[0, k] + ws.pat[2, k] + ws.pat[4, k] + m_phys * g[k]
        else:
            k = j - 10
            out[i] = ws.pat[1, k] + ws.pat[3, k] + ws.pat[5, k]
    for n in range(n_nodes):
        for i in range(3):
            out[nf + 3 * n + i] = ws.node_f[n, i]


@njit(cache=True)
def _static_perturb(q, pc, pq, nx, idx, nf, k, h):
    """Move free degree of freedom ``k`` (numbering of ``_static_residual``) by ``h`` (m or rad; a
    patella rotation about the world axis)."""
    if k < nf:
        j = idx[k]
        if j < 7:
            q[j] += h
        elif j < 10:
            pc[j - 7] += h
        else:
            w = np.zeros(3)
            w[j - 10] = h
            pq[:] = quat_integrate(pq, w, 1.0)
    else:
        n = (k - nf) // 3
        nx[n, (k - nf) % 3] += h


@njit(cache=True)
def _static_jacobian(rig, cargs, cact, cref, largs, prm, q, pc, pq, act, nx, wc_pts, wc_body, wc_n, wc_arc,
                     idx, nf, h, r0, J):
    """Residual ``r0`` (n,) at the current state (wrapped paths refreshed) and its forward-difference
    Jacobian ``J`` (n, n), ``J[:, k] = (r(x + h_k e_k) - r0) / h_k`` with the wrapped paths frozen
    (their tangent points are stationary points of the path length, so the first-order forces are
    those of the sliding path). ``h`` (n,) m or rad. State arrays are restored exactly."""
    n = r0.shape[0]
    ws = _workspace(cargs[3].shape[0], largs[11].shape[0], largs[0].shape[0], nx.shape[0], largs[5].shape[0],
                    cact[9].shape[0])
    _static_residual(rig, cargs, cact, cref, largs, prm, q, pc, pq, act, nx, wc_pts, wc_body, wc_n, wc_arc,
                     True, ws, idx, nf, r0)
    r = np.zeros(n)
    q0 = q.copy()
    pc0 = pc.copy()
    pq0 = pq.copy()
    for k in range(n):
        _static_perturb(q, pc, pq, nx, idx, nf, k, h[k])
        _static_residual(rig, cargs, cact, cref, largs, prm, q, pc, pq, act, nx, wc_pts, wc_body, wc_n, wc_arc,
                         False, ws, idx, nf, r)
        for i in range(n):
            J[i, k] = (r[i] - r0[i]) / h[k]
        if k < nf:
            q[:] = q0
            pc[:] = pc0
            pq[:] = pq0
        else:
            nx[(k - nf) // 3, (k - nf) % 3] -= h[k]


@njit(cache=True)
def _static_trial(rig, cargs, cact, cref, largs, prm, q, pc, pq, act, nx, wc_pts, wc_body, wc_n, wc_arc,
                  idx, nf, dx, r):
    """Apply the step ``dx`` (n,) to the state (patella rotation as a world rotation vector) and
    return the residual there in ``r`` (wrapped paths refreshed)."""
    ws = _workspace(cargs[3].shape[0], largs[11].shape[0], largs[0].shape[0], nx.shape[0], largs[5].shape[0],
                    cact[9].shape[0])
    w = np.zeros(3)
    for k in range(nf):
        j = idx[k]
        if j < 7:
            q[j] += dx[k]
        elif j < 10:
            pc[j - 7] += dx[k]
        else:
            w[j - 10] = dx[k]
    if w[0] != 0.0 or w[1] != 0.0 or w[2] != 0.0:
        pq[:] = quat_integrate(pq, w, 1.0)
    for k in range(nf, dx.shape[0]):
        nx[(k - nf) // 3, (k - nf) % 3] += dx[k]
    _static_residual(rig, cargs, cact, cref, largs, prm, q, pc, pq, act, nx, wc_pts, wc_body, wc_n, wc_arc,
                     True, ws, idx, nf, r)


def _loaded_coordinates(J: np.ndarray) -> np.ndarray:
    """(n,) bool: the coordinates whose Jacobian row or column is nonzero beyond roundoff of its
    largest entry (see :func:`_newton_direction`)."""
    tiny = 1e-12 * float(np.max(np.abs(J), initial=0.0))
    return (np.max(np.abs(J), axis=1) > tiny) | (np.max(np.abs(J), axis=0) > tiny)


def _newton_direction(J: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Newton step ``dx`` with ``J dx = -r`` over the coordinates something loads.

    A free coordinate whose Jacobian row and column are both zero (to roundoff of the largest
    entry) is unloaded: nothing acts on it and it acts on nothing, e.g. the quadriceps carriage
    while its tendon is slack. Kept in the system it leaves ``J`` singular to roundoff, and a
    direct solve returns a huge, meaningless step (the step limit then shrinks it to a crawl);
    it is left where it is. The rest is solved directly, by least squares if still singular.
    """
    live = _loaded_coordinates(J)
    dx = np.zeros_like(r)
    Jl = J[np.ix_(live, live)]
    try:
        dx[live] = np.linalg.solve(Jl, -r[live])
    except np.linalg.LinAlgError:
        dx[live] = np.linalg.lstsq(Jl, -r[live], rcond=None)[0]
    return dx


def _descent_direction(J: np.ndarray, r: np.ndarray) -> np.ndarray:
    """A step ``dx`` along which the potential energy decreases (``r . dx > 0``) where Newton's does not.

    ``K = -(J + J^T) / 2`` is the stiffness (the energy's Hessian); scaled to unit diagonal
    magnitude, ``D^-1 K D^-1``, its smallest eigenvalue ``lam`` is shifted to positive,
    ``mu = 1.5 max(0, -lam) + 1e-3 lam_max``, and ``(D^-1 K D^-1 + mu I) D dx = D^-1 r`` solved:
    the Levenberg-Marquardt step, Newton's where ``K`` is positive definite, a scaled
    steepest-descent step as ``mu`` grows. Unloaded coordinates as in :func:`_newton_direction`.
    """
    live = _loaded_coordinates(J)
    K = -0.5 * (J + J.T)[np.ix_(live, live)]
    d = np.sqrt(np.abs(np.diag(K)))
    d[d == 0.0] = 1.0
    Ks = K / d[:, None] / d[None, :]
    lam = np.linalg.eigvalsh(Ks)
    mu = 1.5 * max(0.0, -float(lam[0])) + 1e-3 * float(lam[-1])
    dx = np.zeros_like(r)
    dx[live] = np.linalg.solve(Ks + mu * np.eye(Ks.shape[0]), r[live] / d) / d
    return dx


# ---------------------------------------------------------------- Python API

@dataclass(frozen=True)
class ModelOptions:
    """Options of :class:`KneeModel`.

    Attributes
    ----------
    safety : float, fraction of the stable increment used
    dt_s : float or None, s, fixed increment (None: the mass-scaling target, or the
        automatic stable increment without mass scaling)
    mass_scaling_dt_s : float or None, s, target increment of mass scaling
        (None: no mass scaling, the automatic stable increment). Default 1e-3 s:
        on the ps_tka deep knee bend of ``benchmarks/bench_step.py`` (10 -> 105 -> 10 deg
        in 12 s), knee flexion differs from a run at 2.5e-4 s by 0.29 deg RMS (1.16 deg
        at most) at 1e-3 s and by 0.22 deg (0.91) at 5e-4 s, and the run is 1.7x faster
        than at 5e-4 s. See the module docstring.
    mass_scaling : str, ``'selective'`` (stiffness-proportional added mass, updated every
        increment from the contact state; the default) or ``'fixed'`` (a diagonal added
        mass computed once at the mounting pose by ``integrator.mass_scaling``)
    contact_area_factor, contact_area_floor_m2, contact_floor_radius_m, contact_near_m :
        selective scaling: each pair's stiffness is that of the slave samples within
        ``contact_near_m`` of the master (isotropic springs of ``dp/dd`` per area), area times
        ``contact_area_factor``, at least ``contact_area_floor_m2`` (and a rocking stiffness
        of that floor area as a disc of ``contact_floor_radius_m``), so a contact closing
        between updates is covered; ``contact_isotropic_share`` of that stiffness is added in
        every direction (normals vary over a patch and between updates)
    patella_load_stiffness_factor : float, selective scaling: multiple of the load (geometric)
        stiffness bound ``sum |r| |F|`` of the forces on the patella added to its rotation (see
        ``_selective_mass``; 0 leaves it out, which let the patella's rotation go unstable
        beyond ~75 deg flexion of the ps_tka deep knee bend). 8: with the ALC origin on the
        flexion axis the ps_tka deep knee bend needs more quadriceps load (peak 1979 N against
        1634 N before), and its 120 deg version carried a period-two oscillation of the patella
        of 7-12 um from 77 deg on at 2 (the value before), 4.5-5.4 um at 4, at most 2.4 um at 8
        (measured)
    mass_update_every : int, increments between updates of the selective added mass
    contact_area_m2 : float, m^2, loaded contact area per pair assumed by the stiffness estimate
    expected_normal_force_n : float, N, normal force per pair for the friction-damping estimate
    friction_velocity_scale_m_per_s : float, m/s, regularization of contact friction
        (below it friction is viscous). 5 mm/s: with mu = 0.04 the regularized
        friction force at 1 mm/s sliding is 0.8 % of the normal force instead of 4 %,
        a small absolute effect, while 0.1 mm/s would make friction a
        2e5 N s/m damper that no usable increment survives.
    contact_options : Mapping, further keywords of ``contact.build_contact_model``
    ligament_representation : None | 'spring' | 'fibre_reinforced' | mapping, override every
        bundle's representation (calibration phase I uses 'spring'), or, as a mapping from
        ligament or bundle names, those it names (phase II: ``{'LCL': 'fibre_reinforced', ...}``);
        None keeps each bundle's own
    membrane : MembraneParams or None, sheet parameters (None: defaults with node masses
        scaled for the increment)
    settle_dt_s : float or None, s, increment of ``settle`` (dynamic relaxation: the masses
        are fictitious, so the selective scaling is made for this larger increment and the
        membrane node masses scaled to match; None: ``dt_s``)
    settle_damping : str, ``'kinetic'`` (default: every rate zeroed at each peak of the total
        kinetic energy, Cundall) or ``'quick_min'`` (each generalized rate stopped when it
        opposes its acceleration; about 2x more increments on the laxity curve)
    wrap_update_every : int, increments between wrapped-path refreshes (1: every increment)
    contact_active_margin_m : float or None, m, contact active set: only slave samples whose
        (trilinear) distance to the master was below the kernel's screen plus this margin at
        the last selection are evaluated; the selection is redone as soon as the relative
        motion since could bring another sample within the screen, so results equal the full
        evaluation (tested). None: every sample every increment.
    hold_stiffness_n_m_per_rad, hold_damping_n_m_s_per_rad, hold_moment_limit_n_m : float,
        flexion-hold servo of ``settle`` (its moment saturates at the limit, like a hand)
    """

    safety: float = 0.8
    dt_s: float | None = None
    mass_scaling_dt_s: float | None = 1e-3
    mass_scaling: str = "selective"
    contact_area_factor: float = 1.5
    contact_area_floor_m2: float = 2e-4
    contact_floor_radius_m: float = 0.015
    contact_near_m: float = 5e-5
    contact_isotropic_share: float = 0.25
    patella_load_stiffness_factor: float = 8.0
    mass_update_every: int = 5
    contact_area_m2: float = 4e-4
    expected_normal_force_n: float = 1500.0
    friction_velocity_scale_m_per_s: float = 5e-3
    contact_options: Mapping = field(default_factory=dict)
    ligament_representation: str | Mapping | None = None
    membrane: MembraneParams | None = None
    settle_dt_s: float | None = 2e-3
    settle_damping: str = "kinetic"
    wrap_update_every: int = 50
    contact_active_margin_m: float | None = 1.5e-4
    hold_stiffness_n_m_per_rad: float = 2000.0
    hold_damping_n_m_s_per_rad: float = 2.0
    hold_moment_limit_n_m: float = 50.0

    def __post_init__(self):
        if not 0.0 < self.safety <= 1.0:
            raise ValueError(f"ModelOptions.safety: must be in (0, 1], got {self.safety}")
        for name in ("dt_s", "mass_scaling_dt_s"):
            value = getattr(self, name)
            if value is not None and not value > 0:
                raise ValueError(f"ModelOptions.{name}: must be > 0 or None, got {value}")
        rep = self.ligament_representation
        bad = ([r for r in rep.values() if r not in lg.REPRESENTATIONS] if isinstance(rep, Mapping)
               else [] if rep in (None, *lg.REPRESENTATIONS) else [rep])
        if bad:
            raise ValueError(f"ModelOptions.ligament_representation: {bad[0]!r} is not None or one of "
                             f"{lg.REPRESENTATIONS}")
        if int(self.wrap_update_every) < 1:
            raise ValueError(f"ModelOptions.wrap_update_every: must be >= 1, got {self.wrap_update_every}")
        if self.settle_damping not in ("quick_min", "kinetic"):
            raise ValueError(f"ModelOptions.settle_damping: {self.settle_damping!r} not 'quick_min' or 'kinetic'")
        if self.mass_scaling not in ("selective", "fixed"):
            raise ValueError(f"ModelOptions.mass_scaling: {self.mass_scaling!r} not 'selective' or 'fixed'")
        if not self.friction_velocity_scale_m_per_s > 0:
            raise ValueError("ModelOptions.friction_velocity_scale_m_per_s: must be > 0")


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
    specimen : Specimen (core/specimen.py), or None with the keyword parts given
    rig_config : RigConfig
    options : ModelOptions
    contact_model : ContactModel, optional (built from the specimen otherwise)
    ligaments : LigamentModel, optional (built from the specimen otherwise)
    rig_data : RigSpecimenData, optional (from the specimen otherwise)
    frames : AnatomicalFrames, optional (from the specimen otherwise)
    """

    def __init__(self, specimen, rig_config: rg.RigConfig, options: ModelOptions | None = None, *,
                 contact_model: ct.ContactModel | None = None, ligaments: lg.LigamentModel | None = None,
                 rig_data=None, frames=None):
        self.options = options or ModelOptions()
        opt = self.options
        self.notes: list[str] = []
        self.specimen = specimen
        self.rig_config = rig_config
        data = rig_data if rig_data is not None else rg.rig_specimen_data_from_specimen(specimen)
        self.side = data.side
        self.mounted = rg.build_rig(data, rig_config)
        self.rig = self.mounted.arrays
        self.frames = frames if frames is not None else kin.anatomical_frames_from_specimen(specimen)
        if contact_model is None:
            copts = {"friction_velocity_scale_m_per_s": opt.friction_velocity_scale_m_per_s,
                     **dict(opt.contact_options)}
            contact_model = ct.build_contact_model(specimen, **copts)
        self.contact = contact_model
        if ligaments is None:
            membrane = opt.membrane
            if membrane is None:
                membrane = MembraneParams(stable_time_step_s=opt.dt_s or opt.mass_scaling_dt_s or 1e-4)
            ligaments = lg.build_ligament_model(specimen, representation=opt.ligament_representation,
                                                membrane=membrane)
        elif opt.ligament_representation is not None:
            self.notes.append("ligament_representation ignored: a built LigamentModel was given")
        self.ligaments = ligaments
        self.fibre_names = tuple(f"{ligaments.bundle_names[b]}[{f - ligaments.bundle_fibre_start[b]}]"
                                 for f, b in enumerate(ligaments.fibre_bundle))
        self.bundle_names = tuple(ligaments.bundle_names)
        self._largs = ligaments.kernel_args
        full = self.contact.kernel_args
        self._cact = active_set_arrays(full)
        self._cref = np.full((self.contact.n_pairs, 12), np.nan)
        cm = self.contact
        self._pair_normal = np.zeros((cm.n_pairs, 3))
        for k in range(cm.n_pairs):
            s0, s1 = cm.pair_sample_start[k], cm.pair_sample_start[k + 1]
            nrm = np.sum(cm.sample_normal[s0:s1] * cm.sample_area_m2[s0:s1, None], axis=0)
            self._pair_normal[k] = nrm / max(np.linalg.norm(nrm), 1e-12)
        self.mode = self.rig.mode.copy()
        self._fixed_added = np.zeros(13)
        self._madd = np.zeros((13, 13))
        self._reset_state()
        self.increment = self.stable_increment()
        self.mass_scaling = None
        if opt.mass_scaling_dt_s is not None and opt.mass_scaling == "fixed":
            Mv, K, C = self._stiffness_estimate()
            ms = itg.mass_scaling(Mv, K, C, dt_target_s=opt.mass_scaling_dt_s, safety=opt.safety)
            added = ms.added_mass.copy()
            added[7:10] = added[7:10].max()     # isotropic, so it is frame independent
            added[10:13] = added[10:13].max()
            self._fixed_added = added
            self.mass_scaling = ms
            self.increment = self.stable_increment()
        dt_auto = float(opt.mass_scaling_dt_s) if opt.mass_scaling_dt_s is not None else float(self.increment.dt_s)
        self._dt = np.array([float(opt.dt_s) if opt.dt_s is not None else dt_auto])
        if self.ligaments.n_nodes and self.ligaments.stable_time_step_s < self._dt[0] * (1 - 1e-9):
            self.notes.append(f"membrane node masses are scaled for {self.ligaments.stable_time_step_s:.2e} s, "
                              f"below the increment {self._dt[0]:.2e} s: nodes may be unstable")
        self._energy0 = 0.0
        self._energy0 = self._mechanical_energy()

    # ---------------------------------------------------------- state

    @property
    def dt_s(self) -> float:
        """Increment of ``step``, s (settable; the solver node sets control period / substeps)."""
        return float(self._dt[0])

    @dt_s.setter
    def dt_s(self, value: float) -> None:
        if not value > 0:
            raise ValueError(f"dt_s: must be > 0, got {value}")
        self._dt[0] = float(value)

    def _reset_state(self) -> None:
        self.q = np.zeros(7)
        self.qd = np.zeros(7)
        self.patella_com_m = self.rig.R_world_patella0 @ self.rig.patella_com_m + self.rig.p_world_patella0_m
        self.patella_quat = matrix_to_quat(np.ascontiguousarray(self.rig.R_world_patella0))
        self.patella_v = np.zeros(3)
        self.patella_w = np.zeros(3)
        R, p, _, _ = self.body_states()
        # membrane nodes: relaxed positions at the reference pose, carried with the origin body
        L = self.ligaments
        self.node_x = np.zeros((L.n_nodes, 3))
        for n in range(L.n_nodes):
            self.node_x[n] = L.node_x_m[n]
        if L.n_nodes:
            # place nodes with the average of origin and insertion body motion: exact for identical
            # poses (mounting at 0 flexion), a start for the solver otherwise
            for bd in range(L.n_bundles):
                if L.bundle_representations[bd] != "fibre_reinforced":
                    continue
                f0 = L.bundle_fibre_start[bd]
                bo, bi = L.fibre_origin_body[f0], L.fibre_insertion_body[f0]
                start = L.bundle_point_start[bd]
                rows, cols = L.bundle_grid_rows[bd], L.bundle_grid_cols[bd]
                for r in range(rows):
                    t = r / (rows - 1)
                    for cidx in range(cols):
                        nd = L.point_node[start + r * cols + cidx]
                        if nd < 0:
                            continue
                        x0 = L.node_x_m[nd]
                        self.node_x[nd] = (1 - t) * (R[bo] @ x0 + p[bo]) + t * (R[bi] @ x0 + p[bi])
        self.node_v = np.zeros((L.n_nodes, 3))
        self.wrap_points_body_m = np.zeros((L.n_fibres, N_CHAIN, 3))
        self.wrap_point_body = np.zeros((L.n_fibres, N_CHAIN), dtype=np.int64)
        self.wrap_n_points = np.zeros(L.n_fibres, dtype=np.int64)
        self.wrap_arc_length_m = np.zeros(L.n_fibres)
        if hasattr(self, "_cref"):
            self._cref[:] = np.nan
        if hasattr(self, "_madd"):
            self._madd[:] = 0.0
        self.act = np.zeros((7, 2))
        self.clock = np.zeros(4)
        self.work = np.zeros(N_WORK)
        self.command = np.zeros(7)

    def reset(self) -> None:
        """Back to the mounting pose at t = 0, at rest, with zero commands."""
        self._reset_state()
        self._energy0 = 0.0
        self._energy0 = self._mechanical_energy()

    def reset_work(self) -> None:
        """Zero the work accumulators and re-reference the energy balance to the current state
        (e.g. after a ``settle``, whose relaxation book-keeping is not physical)."""
        self.work[:] = 0.0
        self._energy0 = 0.0
        self._energy0 = self._mechanical_energy()

    def state_vector(self) -> np.ndarray:
        """(34 + 6 n_nodes,) float64: q, qd, patella COM, quaternion, v, w, actuator states, nodes x, v."""
        return np.concatenate([self.q, self.qd, self.patella_com_m, self.patella_quat, self.patella_v,
                               self.patella_w, self.act.ravel(), self.node_x.ravel(), self.node_v.ravel()])

    def _params(self, *, mode=None, body_force=None, body_moment=None, hold=None, relax=(0.0, 0.0), dt_s=None):
        hold_arr = np.zeros(5)
        if hold is not None:
            hold_arr[:] = (1.0, hold, self.options.hold_stiffness_n_m_per_rad, self.options.hold_damping_n_m_s_per_rad,
                           self.options.hold_moment_limit_n_m)
        node_mass = self.ligaments.node_mass_kg
        if dt_s is not None and dt_s > self.ligaments.stable_time_step_s:
            node_mass = node_mass * (dt_s / self.ligaments.stable_time_step_s) ** 2
        return StepParams(
            dt_s=self._dt if dt_s is None else np.array([float(dt_s)]),
            mode=self.mode if mode is None else np.ascontiguousarray(mode, dtype=np.int64),
            added_mass=self._fixed_added,
            body_force_n=np.zeros((B.N_BODIES, 3)) if body_force is None else body_force,
            body_moment_nm=np.zeros((B.N_BODIES, 3)) if body_moment is None else body_moment,
            hold=hold_arr,
            hold_axis_femur=np.ascontiguousarray(self.frames.T_femur_anat[:3, 1]),
            relax=np.array(relax, dtype=np.float64),
            node_mass_kg=node_mass,
            wrap_every=np.array([int(self.options.wrap_update_every)], dtype=np.int64),
            contact_margin_m=np.array([float(self.options.contact_active_margin_m or 0.0)]),
            pair_normal=self._pair_normal,
            mass_scaling=np.array([1.0 if (self.options.mass_scaling == "selective"
                                           and self.options.mass_scaling_dt_s is not None) else 0.0,
                                   self.options.contact_area_factor, self.options.contact_area_floor_m2,
                                   float(self.ligaments.membrane.n_segments), self.options.safety,
                                   float(self.options.mass_update_every), self.options.contact_near_m,
                                   self.options.contact_floor_radius_m, self.options.contact_isotropic_share,
                                   self.options.patella_load_stiffness_factor]))

    # ---------------------------------------------------------- stable increment

    def _point_jacobian(self, body, x, n=13):
        J = np.zeros((3, n))
        if body == PATELLA:
            J[:, 7:10] = np.eye(3)
            r = x - self.patella_com_m
            J[:, 10:13] = -np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
        else:
            Jr = np.zeros((3, 7))
            rg.rig_point_jacobian(self.rig, self.q, body, np.ascontiguousarray(x), Jr)
            J[:, :7] = Jr
        return J

    def _stiffness_estimate(self):
        """Velocity-space M (13x13), K and C bounds from the stiffest elements at the current pose.

        Ligament fibres as straight springs ``k / l0`` along their chord (a
        membrane fibre's border segment ``n_segments k / l0``); each contact
        pair as an isotropic spring ``dp/dd * contact_area_m2`` at its sample
        centre (so the bound does not depend on the normal's direction in
        the pose) plus its regularized friction damper; servos, end stops,
        joint damping and the flexion hold on the rig coordinates.
        """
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
        L = self.ligaments
        for f in range(L.n_fibres):
            a, b = L.fibre_origin_body[f], L.fibre_insertion_body[f]
            xa = R[a] @ L.fibre_origin_m[f] + p[a]
            xb = R[b] @ L.fibre_insertion_m[f] + p[b]
            d = xb - xa
            nrm = d / max(np.linalg.norm(d), 1e-12)
            l0 = L.fibre_slack_length_m[f]
            if L.fibre_is_membrane[f]:
                l0 = l0 / L.membrane.n_segments
            kf = L.fibre_stiffness_n_per_strain[f] / l0
            cf = L.fibre_damping_n_s_per_strain[f] / l0
            for body, x, sign in ((a, xa, -1.0), (b, xb, 1.0)):
                # each end against a fixed node (membranes) or the other end (springs)
                if L.fibre_is_membrane[f]:
                    Je = nrm @ self._point_jacobian(body, x)
                    K += kf * np.outer(Je, Je)
                    C += cf * np.outer(Je, Je)
            if not L.fibre_is_membrane[f]:
                Je = nrm @ (self._point_jacobian(b, xb) - self._point_jacobian(a, xa))
                K += kf * np.outer(Je, Je)
                C += cf * np.outer(Je, Je)
        kc = ct.contact_stiffness_estimate(self.contact, contact_area_m2=self.options.contact_area_m2)
        cfr = ct.friction_damping_estimate(self.contact, self.options.expected_normal_force_n)
        cm = self.contact
        for k in range(cm.n_pairs):
            sb, mb = int(cm.pair_slave_body[k]), int(cm.pair_master_body[k])
            x = R[sb] @ cm.pair_centre_m[k] + p[sb]
            Jr = self._point_jacobian(sb, x) - self._point_jacobian(mb, x)
            K += kc[k] * Jr.T @ Jr
            C += cfr[k] * Jr.T @ Jr
        for j in range(7):
            if self.mode[j] == rg.MODE_POSITION:
                K[j, j] += self.rig.servo_stiffness[j]
                C[j, j] += self.rig.servo_damping[j]
            K[j, j] += self.rig.stop_stiffness[j]
            C[j, j] += self.rig.damping[j] + self.rig.stop_damping[j] + self.rig.friction[j] / self.rig.friction_velocity[j]
        # flexion hold used by settle: angular Jacobians by finite differences of the body rotations
        e1 = R[FEMUR] @ self.frames.T_femur_anat[:3, 1]
        Jh = np.zeros(n)
        for body, sign in ((TIBIA, 1.0), (FEMUR, -1.0)):
            Jw = np.zeros((3, 7))
            eps = 1e-7
            for j in range(7):
                dq = np.zeros(7)
                dq[j] = eps
                Rp_, _, _, _ = self.body_states(q=self.q + dq)
                Wd = (Rp_[body] - R[body]) / eps @ R[body].T
                Jw[:, j] = [Wd[2, 1], Wd[0, 2], Wd[1, 0]]
            Jh[:7] += sign * e1 @ Jw
        K += self.options.hold_stiffness_n_m_per_rad * np.outer(Jh, Jh)
        C += self.options.hold_damping_n_m_s_per_rad * np.outer(Jh, Jh)
        return Mv, K, C

    def stable_increment(self) -> itg.StableIncrement:
        """Stable increment at the current pose (with the current added mass)."""
        Mv, K, C = self._stiffness_estimate()
        Mv = Mv + np.diag(self._fixed_added) + self._madd
        return itg.stable_increment(Mv, K, C, safety=self.options.safety)

    @property
    def added_mass(self) -> np.ndarray:
        """(13,) float64, added mass now: rig coordinates (kg or kg m^2), patella translation (kg)
        and rotation (kg m^2, world axes): the fixed part plus the diagonal of the selective part."""
        return self._fixed_added + np.diag(self._madd)

    @property
    def added_mass_matrix(self) -> np.ndarray:
        """(13, 13) float64, the full added mass now (fixed diagonal + selective)."""
        return np.diag(self._fixed_added) + self._madd

    # ---------------------------------------------------------- body states

    def body_states(self, q=None):
        """World rotations (4,3,3), origins (4,3) m, velocities (4,3) m/s, angular velocities (4,3) rad/s."""
        q = self.q if q is None else np.ascontiguousarray(q, dtype=np.float64)
        R = np.zeros((B.N_BODIES, 3, 3))
        p = np.zeros((B.N_BODIES, 3))
        v = np.zeros((B.N_BODIES, 3))
        w = np.zeros((B.N_BODIES, 3))
        _body_states(self.rig, q, self.qd, self.patella_com_m, self.patella_quat, self.patella_v, self.patella_w,
                     R, p, v, w)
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
        """Advance the dynamic mode by ``n_steps`` increments of ``self.dt_s`` (one numba call).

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
        prm = self._step_params()
        return self._run(n_steps, cmd, prm, record_every)

    def _step_params(self):
        cached = getattr(self, "_prm_cache", None)
        if cached is None or cached.mode is not self.mode:
            cached = self._params()
            self._prm_cache = cached
        return cached

    _NO_RESIDUAL = np.zeros(0)

    # the record arrays of a call that records nothing (zero-length, so sharing them is safe)
    _NO_RECORD = (np.zeros(0), np.zeros((0, 7)), np.zeros((0, 3)), np.zeros((0, 4)), np.zeros((0, 7)))

    def _run(self, n_steps, cmd, prm, record_every, residual=None):
        n_rec = n_steps // record_every if record_every > 0 else 0
        rec = self._NO_RECORD if n_rec == 0 else (np.zeros(n_rec), np.zeros((n_rec, 7)), np.zeros((n_rec, 3)),
                                                  np.zeros((n_rec, 4)), np.zeros((n_rec, 7)))
        res = self._NO_RESIDUAL if residual is None else residual
        _advance(self.rig, self.contact.kernel_args, self._cact, self._cref, self._largs, prm, cmd, n_steps, self.q, self.qd,
                 self.patella_com_m, self.patella_quat, self.patella_v, self.patella_w, self.act,
                 self.node_x, self.node_v, self.wrap_points_body_m, self.wrap_point_body, self.wrap_n_points,
                 self.wrap_arc_length_m, self._madd, self.clock, self.work, record_every, *rec, res)
        return Trajectory(*rec)

    # ---------------------------------------------------------- quasi-static mode

    def settle(self, *, modes: Mapping[str, str] | None = None, loads: Mapping[str, float] | None = None,
               body_loads: Sequence[BodyLoad] = (), hold_flexion_rad: float | None = None,
               force_tol_n: float = 0.05, moment_tol_nm: float = 0.005, kinetic_energy_tol_j: float = 1e-7,
               max_iterations: int = 200_000, check_every: int = 200, viscous_rate_per_s: float = 0.0,
               method: str = "relaxation", max_newton_iterations: int = 30,
               newton_approach_force_n: float = 5.0, newton_approach_moment_nm: float = 0.5,
               stall_increments: int | None = None) -> SettleResult:
        """Quasi-static equilibrium by dynamic relaxation or by a static Newton solve.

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
            (largest out-of-balance generalized force on a free prismatic rig
            coordinate, on the patella or on a membrane node; moment on a free
            revolute coordinate or the patella; kinetic energy)
        max_iterations, check_every : int
        viscous_rate_per_s : float, extra mass-proportional damping
        method : ``'relaxation'`` (default: dynamic relaxation, the explicit loop with
            kinetic damping) or ``'newton'``: relaxation only until the residual is below
            ``newton_approach_force_n`` / ``newton_approach_moment_nm`` (the large motions
            are cheap for it; the slow tail, where soft modes creep under hundreds of kg of
            fictitious mass, is what Newton removes), then :meth:`_settle_newton`, a damped
            Newton solve of the same out-of-balance forces at rest with a finite-difference
            Jacobian; if Newton does not converge, relaxation continues from its last
            state (at most ``NEWTON_FALLBACK_ITERATIONS`` increments), and if that does not
            converge either, the settle starts again with relaxation alone. Both stop on the
            same force and moment tolerances; at rest the kinetic energy is zero.
        max_newton_iterations : int, Newton iterations before the fallback
        newton_approach_force_n, newton_approach_moment_nm : float, N, N m, residual below
            which ``'newton'`` starts Newton (at the start, or after relaxation chunks)
        stall_increments : int, optional
            Every relaxation of this settle gives up (not converged) once its residual has not
            fallen by 10 % over this many increments (``integrator.dynamic_relaxation``'s
            ``stall_checks``): a limit cycle that would otherwise run to ``max_iterations``.
            None (default): no early stop.

        Returns
        -------
        SettleResult (``iterations``: explicit increments; for ``'newton'`` Newton
        iterations plus the increments of the approach and of a fallback)
        """
        if method not in ("relaxation", "newton"):
            raise ValueError(f"method: {method!r} not 'relaxation' or 'newton'")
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
        dt_relax = self.options.settle_dt_s if self.options.settle_dt_s is not None else self.dt_s
        if self.options.mass_scaling != "selective" or self.options.mass_scaling_dt_s is None:
            dt_relax = self.dt_s     # only the selective scaling follows the increment
        prm = self._params(mode=mode, body_force=F, body_moment=M, hold=hold_flexion_rad,
                           relax=(2.0 if self.options.settle_damping == "quick_min" else 1.0, viscous_rate_per_s),
                           dt_s=dt_relax)
        self._zero_velocities()
        self.clock[1] = 0.0
        self.clock[2] = 0.0
        residual = np.zeros(3)
        saved = [a.copy() for a in self._state_arrays()]

        if stall_increments is not None and not stall_increments > 0:
            raise ValueError(f"stall_increments: must be positive, got {stall_increments}")
        stall_checks = None if stall_increments is None else max(1, math.ceil(stall_increments / check_every))

        def relax(prm_, ftol=force_tol_n, mtol=moment_tol_nm, ketol=kinetic_energy_tol_j, n_max=max_iterations):
            def chunk(n):
                self._run(n, cmd, prm_, 0, residual)
                return residual[2], residual[0], residual[1]
            return itg.dynamic_relaxation(chunk, force_tol_n=ftol, moment_tol_nm=mtol, kinetic_energy_tol_j=ketol,
                                          max_iterations=n_max, check_every=check_every, stall_checks=stall_checks)
        try:
            self.rig.bandwidth_rad_per_s[:] = 1e12  # demands held exactly during relaxation
            if method == "newton":
                extra = 0
                self._run(0, cmd, prm, 0, residual)
                if residual[0] > self.NEWTON_DIRECT_FACTOR * max(newton_approach_force_n, force_tol_n) or \
                        residual[1] > self.NEWTON_DIRECT_FACTOR * max(newton_approach_moment_nm, moment_tol_nm):
                    app = relax(prm, max(newton_approach_force_n, force_tol_n),
                                max(newton_approach_moment_nm, moment_tol_nm), math.inf)
                    extra = app.iterations
                    self._zero_velocities()
                    self.clock[1] = 0.0
                    self.clock[2] = 0.0
                if math.isfinite(residual[0]) and math.isfinite(residual[1]):
                    nres = self._settle_newton(prm, force_tol_n, moment_tol_nm, max_newton_iterations)
                    if nres.converged:
                        self._zero_velocities()
                        tf = self.tibiofemoral()
                        return SettleResult(True, nres.residual_force_n, nres.residual_moment_nm, 0.0,
                                            nres.iterations + extra, nres.message, float(tf.flexion_rad[0]))
                    self.notes.append(f"settle: {nres.message}; relaxation from its last state")
                    extra += nres.iterations
                    self._zero_velocities()
                    self.clock[1] = 0.0
                    self.clock[2] = 0.0
                res = relax(prm, n_max=max(min(max_iterations - extra, self.NEWTON_FALLBACK_ITERATIONS),
                                            check_every))
                if not res.converged:
                    # Newton's last iterate (or the approach) can be a state relaxation is slow to leave:
                    # start again from the settle's start state with relaxation alone, the reference
                    # method, so 'newton' fails only where 'relaxation' would
                    extra += res.iterations
                    for a, b in zip(self._state_arrays(), saved):
                        a[...] = b
                    self._cref[:] = np.nan      # the active set was selected at later states
                    self._zero_velocities()
                    self.clock[1] = 0.0
                    self.clock[2] = 0.0
                    self.notes.append("settle: relaxation after Newton did not converge; relaxation "
                                      "from the start")
                    res = relax(prm)
                res = dataclasses.replace(res, iterations=res.iterations + extra)
            else:
                res = relax(prm)
            if not np.isfinite(res.kinetic_energy_j) and dt_relax > self.dt_s:
                # the large relaxation increment failed for this system: start again at dt_s
                for a, b in zip(self._state_arrays(), saved):
                    a[...] = b
                self._cref[:] = np.nan  # the active set was selected at the diverged state: select afresh
                self._zero_velocities()
                self.clock[1] = 0.0
                self.clock[2] = 0.0
                self.notes.append(f"settle: relaxation increment {dt_relax:.1e} s diverged; used {self.dt_s:.1e} s")
                res = relax(self._params(mode=mode, body_force=F, body_moment=M, hold=hold_flexion_rad,
                                         relax=prm.relax.copy()))
        finally:
            self.rig.bandwidth_rad_per_s[:] = rig_bw
        self._zero_velocities()
        self.clock[1] = 0.0
        tf = self.tibiofemoral()
        return SettleResult(res.converged, res.residual_force_n, res.residual_moment_nm, res.kinetic_energy_j,
                            res.iterations, res.message, float(tf.flexion_rad[0]))

    #: increments of relaxation from a failed Newton solve's last state before the settle starts again
    #: from its start with relaxation alone
    NEWTON_FALLBACK_ITERATIONS = 10_000
    #: Newton step limits: largest change of a translational (m) and a rotational (rad) coordinate
    NEWTON_MAX_STEP_M = 2e-3
    NEWTON_MAX_STEP_RAD = 0.05
    #: finite-difference steps of the Newton Jacobian, m and rad
    NEWTON_FD_STEP_M = 1e-7
    NEWTON_FD_STEP_RAD = 1e-6
    #: line search: a step is accepted once the out-of-balance force projected on it, ``r . dx`` (the
    #: rate of decrease of the potential energy along the step), is within this fraction of its value
    #: at the start, in either sign: short of the energy minimum along the step, or past it by a little
    NEWTON_LINE_SEARCH_RATIO = 0.5
    #: line search: secant (Illinois) trials on ``r . dx`` after a full step that overshot
    NEWTON_LINE_SEARCH_TRIALS = 10
    #: Newton starts at once when the starting imbalance is below this multiple of the approach
    #: residual (a load step from an equilibrium); otherwise relaxation approaches first
    NEWTON_DIRECT_FACTOR = 20.0

    def _free_dofs(self, mode):
        """Free degrees of freedom of the static solve: (idx (13,) int64 with the first nf used, nf,
        is_force (n,) bool, fd step (n,) m or rad)."""
        idx = np.zeros(13, dtype=np.int64)
        nf = 0
        for j in range(7):
            if mode[j] != rg.MODE_FIXED:
                idx[nf] = j
                nf += 1
        for j in range(7, 13):
            idx[nf] = j
            nf += 1
        n = nf + 3 * self.ligaments.n_nodes
        is_force = np.ones(n, dtype=bool)
        for k in range(nf):
            j = idx[k]
            is_force[k] = (self.rig.jtype[j] == rg.JOINT_PRISMATIC) if j < 7 else j < 10
        h = np.where(is_force, self.NEWTON_FD_STEP_M, self.NEWTON_FD_STEP_RAD)
        return idx, nf, is_force, h

    def _settle_newton(self, prm: StepParams, force_tol_n: float, moment_tol_nm: float,
                       max_iterations: int) -> itg.RelaxationResult:
        """Static equilibrium of the settle's system by damped Newton iterations from the current state.

        Unknowns: the free rig coordinates, the patella's position and orientation (world rotation
        vector increments) and the membrane nodes; equations: ``_static_residual`` = 0, the
        out-of-balance forces at rest that ``_advance`` reports as the relaxation residual (so
        both methods stop on the same quantity). Each iteration builds the forward-difference
        Jacobian (n + 1 force evaluations) and solves ``J dx = -r`` (least squares if singular:
        a coordinate nothing loads, e.g. a free carriage, is left where it is).

        The residual is the negative gradient of the potential energy (ligaments, contact, the
        held flexion's servo and the applied loads; at rest nothing dissipates) in coordinates to
        which it is work-conjugate, so the equilibrium sought is an energy minimum and the step is
        globalized on the energy, which needs no energy value: along ``dx`` its rate of decrease
        is ``r . dx``. Where that is not positive (``J`` not negative definite: a state past a
        lift-off, a loose patella), ``dx`` is replaced by a shifted-Hessian descent step
        (:func:`_descent_direction`). The step is limited to ``NEWTON_MAX_STEP_M`` /
        ``NEWTON_MAX_STEP_RAD``; a step that overshoots the energy minimum along it (``r . dx``
        turned negative beyond ``NEWTON_LINE_SEARCH_RATIO`` of its start) is cut back by secant
        (Illinois) trials on ``r . dx``.

        Why not a line search on ``|r|``: a contact that engages within the step, or a rotation
        along curved contact, sends ``|r|`` up by orders of magnitude for a step that lowers the
        energy, and a merit on ``|r|`` either refuses it or, made non-monotone to accept it, lets
        iterates two-cycle about a kink. Measured on the calibration's phase I cost protocol at
        seven parameter sets (literature values and six uniform draws in the bounds, one process,
        the same day): with the ellipsoid wrap's spacing term in both runs, 17.4 s for the seven
        evaluations with the merit search it replaced and 9.0 s with this one; with the old wrap
        and the merit search 20.5 s and 2 of the 273 settles unconverged, now none.

        Returns
        -------
        RelaxationResult (iterations: Newton iterations; kinetic energy 0). The state is the
        last accepted iterate.
        """
        idx, nf, is_force, h = self._free_dofs(prm.mode)
        n = is_force.size
        cap = np.where(is_force, self.NEWTON_MAX_STEP_M, self.NEWTON_MAX_STEP_RAD)
        args = (self.rig, self.contact.kernel_args, self._cact, self._cref, self._largs, prm)
        r = np.zeros(n)
        rt = np.zeros(n)
        J = np.zeros((n, n))
        state = (self.q, self.patella_com_m, self.patella_quat, self.act, self.node_x,
                 self.wrap_points_body_m, self.wrap_point_body, self.wrap_n_points, self.wrap_arc_length_m)
        it = 0
        while True:
            _static_jacobian(*args, *state, idx, nf, h, r, J)
            rf = float(np.max(np.abs(r[is_force]), initial=0.0))
            rm = float(np.max(np.abs(r[~is_force]), initial=0.0))
            if not (math.isfinite(rf) and math.isfinite(rm)):
                return itg.RelaxationResult(False, rf, rm, 0.0, it, "newton: non-finite forces")
            if rf <= force_tol_n and rm <= moment_tol_nm:
                return itg.RelaxationResult(True, rf, rm, 0.0, it, f"newton: converged in {it} iterations")
            if it >= max_iterations:
                return itg.RelaxationResult(False, rf, rm, 0.0, it, f"newton: not converged in {it} iterations")
            it += 1
            dx = _newton_direction(J, r)
            if not float(r @ dx) > 0.0:
                dx = _descent_direction(J, r)
            big = float(np.max(np.abs(dx) / cap))
            if big > 1.0:
                dx /= big
            s0 = float(r @ dx)
            if not (s0 > 0.0 and self._energy_line_search(args, state, idx, nf, dx, s0, rt)):
                return itg.RelaxationResult(False, rf, rm, 0.0, it, "newton: line search failed")

    def _energy_line_search(self, args, state, idx, nf, dx, s0, rt) -> bool:
        """Step along ``dx`` from ``state`` (changed in place): the full step, or secant (Illinois)
        trials on the projected force ``s(a) = r(x + a dx) . dx`` (``s(0) = s0 > 0``) until
        ``|s| <= NEWTON_LINE_SEARCH_RATIO * s0``; the last trial short of the energy minimum
        otherwise. False if no trial gave finite forces short of it."""
        eta = self.NEWTON_LINE_SEARCH_RATIO
        saved = [x.copy() for x in state]

        def trial(a):
            for x, y in zip(state, saved):
                x[...] = y
            _static_trial(*args, *state, idx, nf, a * dx, rt)
            return float(rt @ dx) if np.all(np.isfinite(rt)) else -math.inf

        s1 = trial(1.0)
        if s1 >= -eta * s0:
            return True
        lo_a, lo_s, hi_a, hi_s = 0.0, s0, 1.0, s1
        side = 0
        for _ in range(self.NEWTON_LINE_SEARCH_TRIALS):
            if math.isfinite(hi_s):
                a = lo_a + (hi_a - lo_a) * lo_s / (lo_s - hi_s)
                a = min(max(a, lo_a + 1e-3 * (hi_a - lo_a)), hi_a - 1e-3 * (hi_a - lo_a))
            else:
                a = 0.5 * (lo_a + hi_a)
            sa = trial(a)
            if abs(sa) <= eta * s0:
                return True
            if sa > 0.0:
                lo_a, lo_s = a, sa
                if side == 1:
                    hi_s *= 0.5  # Illinois: the end kept twice in a row has its value halved
                side = 1
            else:
                hi_a, hi_s = a, sa
                if side == -1:
                    lo_s *= 0.5
                side = -1
        if lo_a > 0.0:
            trial(lo_a)
            return True
        for x, y in zip(state, saved):
            x[...] = y
        return False

    def _state_arrays(self):
        return (self.q, self.qd, self.patella_com_m, self.patella_quat, self.patella_v, self.patella_w, self.act,
                self.node_x, self.node_v, self.wrap_points_body_m, self.wrap_point_body, self.wrap_n_points,
                self.wrap_arc_length_m, self._madd, self._cref, self.clock, self.work)

    def _zero_velocities(self):
        self.qd[:] = 0.0
        self.patella_v[:] = 0.0
        self.patella_w[:] = 0.0
        self.node_v[:] = 0.0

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

    def ligament_state(self) -> lg.LigamentResult:
        """Ligament wrenches and fibre/bundle outputs at the current state (paths resolved afresh)."""
        R, p, v, w = self.body_states()
        return lg.ligament_wrenches(self.ligaments, R, p, v, w, self.node_x, self.node_v)

    def _contact_stats(self, R, p, v, w) -> ct.ContactStats:
        """Per-pair contact results at the body states ``R, p, v, w`` (those of :meth:`body_states`).

        The kernel runs as the next increment would (:func:`_contact_wrenches_at`): on the
        active set, when there is one, rather than on every sample."""
        cm = self.contact
        prm = self._step_params()
        stats = np.zeros((cm.n_pairs, ct.N_STATS))
        _contact_wrenches_at(cm.kernel_args, self._cact, self._cref, R, p, v, w, float(prm.contact_margin_m[0]),
                             float(prm.mass_scaling[6]), np.zeros((B.N_BODIES, 3)), np.zeros((B.N_BODIES, 3)), stats)
        return ct.ContactStats(cm.pair_names, cm.compartment_names, cm.pair_compartment, stats)

    def _energies(self) -> tuple[float, float]:
        """Kinetic energy (with the added mass) and gravity potential now, J."""
        return _energies(self.rig, self.q, self.qd, self.patella_com_m, self.patella_quat, self.patella_v,
                         self.patella_w, self._fixed_added, self._madd, self.ligaments.node_mass_kg, self.node_v)

    def _mechanical_energy(self, kinetic_j: float | None = None, gravity_potential_j: float | None = None) -> float:
        """Kinetic + gravity potential - all work - the value at the reference; the two energies
        are computed unless given (at the current state)."""
        if kinetic_j is None or gravity_potential_j is None:
            kinetic_now, gravity_now = self._energies()
            kinetic_j = kinetic_now if kinetic_j is None else kinetic_j
            gravity_potential_j = gravity_now if gravity_potential_j is None else gravity_potential_j
        return kinetic_j + gravity_potential_j - float(np.sum(self.work)) - self._energy0

    def actuator_outputs(self) -> dict:
        """Per channel (``rig.CHANNELS``): position, velocity, load (the actuator's force or
        torque), command and mode; the ``actuators`` entry of :meth:`outputs`, alone and cheap."""
        load = np.zeros(7)
        Q = np.zeros(7)
        rg.actuator_generalized_forces(self.rig, self.mode, self.q, self.qd, self.act, Q, load)
        return {name: {"position": float(self.q[j]), "velocity": float(self.qd[j]), "load": float(load[j]),
                       "command": float(self.command[j]), "mode": rg.MODES[int(self.mode[j])]}
                for j, name in enumerate(rg.CHANNELS)}

    def outputs(self, *, detail: bool = True) -> dict:
        """Everything reported at the current state (SI units, world frame, sides named).

        With ``detail=False`` only the cheap part (time, side, poses, kinematics,
        actuators) is computed; ``ligaments``, ``contact`` and ``energy_j`` are
        left out (they cost milliseconds: publish them less often).

        Keys: ``time_s``, ``side``, ``T_world_body`` (4, 4, 4) in ``bodies.BODY_NAMES``
        order, ``v_world_body`` and ``w_world_body`` (4, 3: origin velocity, m/s, and
        angular velocity, rad/s), ``tibiofemoral`` and ``patellofemoral`` (kinematics dataclasses),
        ``ligaments`` (per-fibre names, bundle index, length_m, strain, force_n;
        per-bundle names, force_n, strain, length_m), ``contact`` (per-compartment
        CompartmentStats), ``actuators`` (per channel: position, velocity, load,
        command, mode), ``energy_j`` (kinetic incl. added mass, gravity potential,
        ligament strain energy, the work of every group (``W_NAMES``) and
        ``balance_error`` = kinetic + gravity potential - all work - its value at reset).
        """
        R, p, v, w = self.body_states()
        T = _poses(R, p)
        out = {
            "time_s": float(self.clock[0]),
            "side": self.side,
            "T_world_body": T,
            "v_world_body": v,
            "w_world_body": w,
            "tibiofemoral": kin.tibiofemoral_kinematics(T[FEMUR], T[TIBIA], self.frames),
            "patellofemoral": kin.patellofemoral_kinematics(T[FEMUR], T[PATELLA], self.frames, T[TIBIA]),
            "actuators": self.actuator_outputs(),
        }
        if not detail:
            return out
        L = self.ligaments
        lr = lg.ligament_wrenches(L, R, p, v, w, self.node_x, self.node_v)
        stats = self._contact_stats(R, p, v, w)
        strain_energy = fibre_strain_energy_j(lr.fibre_strain, L.fibre_stiffness_n_per_strain,
                                              L.fibre_transition_strain, L.fibre_slack_length_m)
        kinetic, gravity = self._energies()
        energy = {"kinetic": kinetic, "gravity_potential": gravity, "ligament_strain": float(np.sum(strain_energy))}
        for k, name in enumerate(W_NAMES):
            energy[name] = float(self.work[k])
        energy["balance_error"] = self._mechanical_energy(kinetic, gravity)
        out["ligaments"] = {"fibre_names": self.fibre_names, "fibre_bundle": np.asarray(L.fibre_bundle).copy(),
                            "length_m": lr.fibre_length_m, "strain": lr.fibre_strain, "force_n": lr.fibre_force_n,
                            "bundle_names": self.bundle_names, "bundle_force_n": lr.bundle_force_n,
                            "bundle_strain": lr.bundle_strain, "bundle_length_m": lr.bundle_length_m}
        out["contact"] = stats.by_compartment()
        out["energy_j"] = energy
        return out


def _pose(R, p):
    """(4, 4) homogeneous pose of rotation ``R`` and origin ``p``."""
    return _poses(R[None], p[None])[0]


def _poses(R, p):
    """(n, 4, 4) homogeneous poses of rotations ``R`` (n, 3, 3) and origins ``p`` (n, 3)."""
    T = np.zeros((R.shape[0], 4, 4))
    T[:, :3, :3] = R
    T[:, :3, 3] = p
    T[:, 3, 3] = 1.0
    return T
