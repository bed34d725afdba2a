"""Blankevoort 1991 ligaments: fibre law, bundles, wrapping and one force kernel.

Law (per fibre, METHODS 3; names after OpenSim-JAM's Blankevoort1991Ligament):

    eps   = (l - l0) / l0,  eps_l = transition_strain / 2
    f_s   = 0                          eps < 0
          = 0.25 k eps**2 / eps_l      0 <= eps <= 2 eps_l
          = k (eps - eps_l)            eps > 2 eps_l
    f_d   = c * d(eps)/dt * step(eps / 0.01)   only if eps > 0 and d(eps)/dt > 0
    f     = max(f_s + f_d, 0)

Damping follows OpenSim's Blankevoort1991Ligament exactly: it acts only on a
fibre in tension that is lengthening, and it is faded in over the first 1 %
strain by a quintic smooth step so the force stays continuous at slack;
``c`` (``damping_coefficient``) is in N s per unit strain rate. With these
rules ``f_d >= 0``, so the total is never compressive.

Slack length: ``l0 = l_ref / (1 + eps_r)`` with ``l_ref`` the fibre's path
length (wrapping included) with every body at identity, the reference pose;
or the file's ``slack_length_m`` for every fibre of the bundle.

Bundles: a specimen ligament entry is a bundle of parallel fibres sharing its
linear stiffness and damping coefficient, ``k / n_fibres`` and
``c / n_fibres`` each, so coincident fibres add up to the single spring. ``representation='spring'`` bundles
wrap geometrically (:mod:`knee_solver.core.wrapping`); ``'fibre_reinforced'``
bundles are membrane sheets with particle nodes
(:mod:`knee_solver.core.membrane`). The ``via_nodes`` of a spring bundle are
not used: geometric wrapping needs no mid-nodes.

Sheets: a fibre-reinforced entry with several fibres is one sheet over them.
Consecutive fibre-reinforced entries of one anatomical structure (``bundle``)
with one fibre each, such as a collateral's anterior, middle and posterior
fibres, are one sheet together (the 2D collaterals of the seed's figure 7.2c);
each keeps its own stiffness, slack length and outputs.

Data form
---------
Body poses as in :mod:`knee_solver.core.bodies`; node state ``node_x`` and
``node_v``, (n_nodes, 3) float64 (m, m/s, world). Outputs: world forces (N)
and moments about each body origin (N m), node forces (n_nodes, 3) N,
per-fibre ``length_m``, ``strain``, ``force_n`` and per-bundle length (mean of
fibre lengths), strain (mean) and force (sum).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, NamedTuple, Sequence

import numpy as np
from numba import njit

from .bodies import BODY_INDEX, BODY_NAMES, N_BODIES
from .jit import allocates, noalloc
from .membrane import (LIGAMENT_DENSITY_KG_PER_M3, MembraneParams, accumulate_membrane_forces,
                       build_sheet, check_membrane_surface)
from .wrapping import (MAX_SURFACES_PER_PATH, SURFACE_KINDS, WORK_NODES, check_path_surfaces,
                       surface_penetration, wrap_path, wrapped_path)

#: Strain over which the damping force is faded in (OpenSim uses 0.01).
DAMPING_RAMP_STRAIN = 0.01
REPRESENTATIONS = ("spring", "fibre_reinforced")


# ---------------------------------------------------------------- the law

@noalloc
def blankevoort_spring_force_n(strain, stiffness_n_per_strain, transition_strain):
    """Elastic part of the Blankevoort 1991 fibre force.

    Parameters
    ----------
    strain : float
    stiffness_n_per_strain : float, N per unit strain
    transition_strain : float, strain where the toe region ends (2 eps_l)

    Returns
    -------
    float, N
    """
    if strain <= 0.0:
        return 0.0
    if strain <= transition_strain:
        return 0.5 * stiffness_n_per_strain * strain * strain / transition_strain
    return stiffness_n_per_strain * (strain - 0.5 * transition_strain)


@noalloc
def blankevoort_force_n(strain, strain_rate_per_s, stiffness_n_per_strain, transition_strain,
                        damping_n_s_per_strain):
    """Total Blankevoort 1991 fibre force with OpenSim's damping rule (module docstring).

    Parameters
    ----------
    strain : float
    strain_rate_per_s : float, 1/s
    stiffness_n_per_strain : float, N per unit strain
    transition_strain : float
    damping_n_s_per_strain : float, N s per unit strain

    Returns
    -------
    float, N, >= 0
    """
    force = blankevoort_spring_force_n(strain, stiffness_n_per_strain, transition_strain)
    if strain > 0.0 and strain_rate_per_s > 0.0:
        t = min(strain / DAMPING_RAMP_STRAIN, 1.0)
        step = t * t * t * (10.0 + t * (6.0 * t - 15.0))
        force += damping_n_s_per_strain * strain_rate_per_s * step
    return max(force, 0.0)


def blankevoort_force_reference(strain, strain_rate_per_s, stiffness_n_per_strain,
                                transition_strain, damping_n_s_per_strain=0.0) -> np.ndarray:
    """Vectorised NumPy reference of :func:`blankevoort_force_n` (broadcasting).

    Returns
    -------
    ndarray float64, N
    """
    eps = np.asarray(strain, dtype=np.float64)
    rate = np.asarray(strain_rate_per_s, dtype=np.float64)
    k = np.asarray(stiffness_n_per_strain, dtype=np.float64)
    et = np.asarray(transition_strain, dtype=np.float64)
    eps_l = 0.5 * et
    spring = np.where(eps <= 0.0, 0.0,
                      np.where(eps <= et, 0.25 * k * eps ** 2 / eps_l, k * (eps - eps_l)))
    t = np.clip(eps / DAMPING_RAMP_STRAIN, 0.0, 1.0)
    step = 10 * t ** 3 - 15 * t ** 4 + 6 * t ** 5
    damp = np.where((eps > 0.0) & (rate > 0.0),
                    np.asarray(damping_n_s_per_strain) * rate * step, 0.0)
    return np.maximum(spring + damp, 0.0)


def resolve_representations(bundles: Sequence, representation) -> list[str]:
    """Each bundle's representation under an override.

    Parameters
    ----------
    bundles : sequence with ``name``, ``bundle`` (structure) and ``representation``
    representation : None (each bundle's own), a str in ``REPRESENTATIONS`` (every
        bundle), or a mapping from ligament or structure names to one (those named; a
        ligament's own name wins over its structure's; the rest keep their own)

    :raises ValueError: naming an unknown representation or a name that matches no ligament.
    """
    if representation is None or isinstance(representation, str):
        if representation is not None and representation not in REPRESENTATIONS:
            raise ValueError(f"representation: {representation!r} is not None or one of "
                             f"{REPRESENTATIONS}")
        return [representation or getattr(b, "representation", "spring") or "spring"
                for b in bundles]
    if not isinstance(representation, Mapping):
        raise ValueError(f"representation: {representation!r} is not None, a str or a mapping")
    known = {b.name for b in bundles} | {getattr(b, "bundle", "") for b in bundles}
    for name, rep in representation.items():
        if name not in known:
            raise ValueError(f"representation.{name}: no ligament or bundle of that name")
        if rep not in REPRESENTATIONS:
            raise ValueError(f"representation.{name}: {rep!r} is not one of {REPRESENTATIONS}")
    out = []
    for b in bundles:
        own = getattr(b, "representation", "spring") or "spring"
        out.append(representation.get(b.name, representation.get(getattr(b, "bundle", ""), own)))
    return out


def sheet_groups(bundles: Sequence, representations: Sequence[str]) -> list[list[int]]:
    """Indices of the bundles that make up each fibre-reinforced sheet (see the module docstring).

    :raises ValueError: naming the entries of a would-be sheet whose bodies or wrapping differ.
    """
    groups: list[list[int]] = []
    for i, (b, rep) in enumerate(zip(bundles, representations)):
        if rep != "fibre_reinforced":
            continue
        structure = getattr(b, "bundle", "") or ""
        single = np.asarray(b.origin_m).shape[0] == 1
        if groups and single and structure:
            j = groups[-1][-1]
            prev = bundles[j]
            if (j == i - 1 and (getattr(prev, "bundle", "") or "") == structure
                    and np.asarray(prev.origin_m).shape[0] == 1):
                for field in ("origin_body", "insertion_body", "wrap"):
                    if tuple(np.atleast_1d(getattr(prev, field))) != tuple(np.atleast_1d(getattr(b, field))):
                        raise ValueError(f"ligaments {prev.name!r} and {b.name!r}: one fibre-reinforced "
                                         f"sheet of bundle {structure!r} needs the same {field}, got "
                                         f"{getattr(prev, field)!r} and {getattr(b, field)!r}")
                groups[-1].append(i)
                continue
        groups.append([i])
    return groups


# ------------------------------------------------------------ input specs

@dataclass(frozen=True)
class BundleSpec:
    """One ligament bundle from plain data (the fields of the specimen's ``Ligament``).

    Attributes
    ----------
    name, bundle : str, entry name and anatomical structure
    representation : str, 'spring' | 'fibre_reinforced'
    origin_body, insertion_body : str, names in ``BODY_NAMES``
    origin_m, insertion_m : (n_fibres, 3) float64, m, specimen (= body) frame
    linear_stiffness_n_per_strain : float, whole bundle
    reference_strain : float or None; slack_length_m : float or None (exactly one)
    recruitment_length_m : (n_fibres,) float64 or None, m: the fibres' lengths at which they have
        ``reference_strain`` (default: their lengths at the reference pose)
    transition_strain : float
    damping_coefficient_n_s_per_strain : float
    wrap : tuple of surface names, in path order
    via_nodes : int (unused, kept for the file format)
    """

    name: str
    origin_body: str
    origin_m: np.ndarray
    insertion_body: str
    insertion_m: np.ndarray
    linear_stiffness_n_per_strain: float
    reference_strain: float | None = None
    slack_length_m: float | None = None
    transition_strain: float = 0.06
    damping_coefficient_n_s_per_strain: float = 0.003
    wrap: tuple[str, ...] = ()
    via_nodes: int = 0
    bundle: str = ""
    representation: str = "spring"
    recruitment_length_m: np.ndarray | None = None


@dataclass(frozen=True)
class LigamentModel:
    """All ligaments of a specimen as flat arrays for :func:`ligament_kernel`.

    Fibres are numbered bundle by bundle. Grid points of the membrane sheets
    are either body-fixed border points or particle nodes.

    Attributes
    ----------
    bundle_names, bundle_structures, bundle_representations : tuple of str, (n_bundles,)
    bundle_fibre_start, bundle_fibre_count : (n_bundles,) int64
    bundle_wrap_start, bundle_wrap_count : (n_bundles,) int64, into ``wrap_surface_index``
    wrap_surface_index : (n_wrap_refs,) int64, surface rows in path order
    surface_names : tuple of str, (n_surfaces,)
    surface_kind, surface_body : (n_surfaces,) int64
    surface_centre_m, surface_axis, surface_radii_m : (n_surfaces, 3) float64, body frame
    surface_radius_m : (n_surfaces,) float64, m
    surface_axes : (n_surfaces, 3, 3) float64, body frame: columns are an ellipsoid's
        semi-axis directions (identity for other kinds)
    fibre_bundle, fibre_origin_body, fibre_insertion_body : (n_fibres,) int64
    fibre_is_membrane : (n_fibres,) bool
    fibre_origin_m, fibre_insertion_m : (n_fibres, 3) float64, m, body frames
    fibre_stiffness_n_per_strain, fibre_transition_strain, fibre_damping_n_s_per_strain,
    fibre_slack_length_m, fibre_reference_length_m : (n_fibres,) float64
    n_nodes : int
    node_mass_kg : (n_nodes,) float64, kg (mass-scaled, see membrane)
    node_x_m : (n_nodes, 3) float64, m, initial node positions (relaxed at the reference pose)
    point_body : (n_points,) int64, body of a border point, -1 for a node
    point_body_m : (n_points, 3) float64, m, body-frame position of border points
    point_node : (n_points,) int64, node of a point, -1 for a border point
    triangle_points : (n_tri, 3) int64; triangle_dm_inv : (n_tri, 2, 2) 1/m
    triangle_area_m2, triangle_shear_modulus_pa, triangle_thickness_m : (n_tri,) float64
    segment_points : (n_seg, 2) int64; segment_fibre : (n_seg,) int64
    segment_slack_length_m : (n_seg,) float64, m
    dashpot_points : (n_dash, 2) int64; dashpot_n_s_per_m : (n_dash,) float64
    contact_point, contact_surface : (n_contact,) int64
    contact_stiffness_n_per_m : (n_contact,) float64
    bundle_point_start, bundle_grid_rows, bundle_grid_cols : (n_bundles,) int64 (0 for springs)
    stable_time_step_s : float, s, step the node masses were scaled for
    membrane : MembraneParams
    """

    bundle_names: tuple
    bundle_structures: tuple
    bundle_representations: tuple
    bundle_fibre_start: np.ndarray
    bundle_fibre_count: np.ndarray
    bundle_wrap_start: np.ndarray
    bundle_wrap_count: np.ndarray
    wrap_surface_index: np.ndarray
    surface_names: tuple
    surface_kind: np.ndarray
    surface_body: np.ndarray
    surface_centre_m: np.ndarray
    surface_axis: np.ndarray
    surface_radius_m: np.ndarray
    surface_radii_m: np.ndarray
    surface_axes: np.ndarray
    fibre_bundle: np.ndarray
    fibre_is_membrane: np.ndarray
    fibre_origin_body: np.ndarray
    fibre_origin_m: np.ndarray
    fibre_insertion_body: np.ndarray
    fibre_insertion_m: np.ndarray
    fibre_stiffness_n_per_strain: np.ndarray
    fibre_transition_strain: np.ndarray
    fibre_damping_n_s_per_strain: np.ndarray
    fibre_slack_length_m: np.ndarray
    fibre_reference_length_m: np.ndarray
    n_nodes: int
    node_mass_kg: np.ndarray
    node_x_m: np.ndarray
    point_body: np.ndarray
    point_body_m: np.ndarray
    point_node: np.ndarray
    triangle_points: np.ndarray
    triangle_dm_inv: np.ndarray
    triangle_area_m2: np.ndarray
    triangle_shear_modulus_pa: np.ndarray
    triangle_thickness_m: np.ndarray
    segment_points: np.ndarray
    segment_fibre: np.ndarray
    segment_slack_length_m: np.ndarray
    dashpot_points: np.ndarray
    dashpot_n_s_per_m: np.ndarray
    contact_point: np.ndarray
    contact_surface: np.ndarray
    contact_stiffness_n_per_m: np.ndarray
    bundle_point_start: np.ndarray
    bundle_grid_rows: np.ndarray
    bundle_grid_cols: np.ndarray
    stable_time_step_s: float
    membrane: MembraneParams

    @property
    def n_bundles(self) -> int:
        return len(self.bundle_names)

    @property
    def n_fibres(self) -> int:
        return int(self.fibre_bundle.shape[0])

    @property
    def kernel_args(self) -> tuple:
        """Model arrays in the order :func:`ligament_kernel` takes them."""
        return (self.bundle_fibre_start, self.bundle_fibre_count, self.bundle_wrap_start,
                self.bundle_wrap_count, self.wrap_surface_index, self.surface_kind,
                self.surface_body, self.surface_centre_m, self.surface_axis,
                self.surface_radius_m, self.surface_radii_m, self.fibre_bundle,
                self.fibre_is_membrane, self.fibre_origin_body, self.fibre_origin_m,
                self.fibre_insertion_body, self.fibre_insertion_m,
                self.fibre_stiffness_n_per_strain, self.fibre_transition_strain,
                self.fibre_damping_n_s_per_strain, self.fibre_slack_length_m,
                self.point_body, self.point_body_m, self.point_node, self.triangle_points,
                self.triangle_dm_inv, self.triangle_area_m2, self.triangle_shear_modulus_pa,
                self.triangle_thickness_m, self.segment_points, self.segment_fibre,
                self.segment_slack_length_m, self.dashpot_points, self.dashpot_n_s_per_m,
                self.contact_point, self.contact_surface, self.contact_stiffness_n_per_m,
                self.surface_axes)

    def index(self, bundle_name: str) -> int:
        """Row of a bundle by name."""
        try:
            return self.bundle_names.index(bundle_name)
        except ValueError:
            raise KeyError(f"no ligament bundle {bundle_name!r}; known: "
                           f"{list(self.bundle_names)}") from None


@dataclass(frozen=True)
class LigamentResult:
    """Output of :func:`ligament_wrenches`.

    Attributes
    ----------
    body_force_n, body_moment_n_m : (n_bodies, 3) float64, world, moments about body origins
    node_force_n : (n_nodes, 3) float64, N
    fibre_length_m, fibre_strain, fibre_force_n : (n_fibres,) float64
    bundle_length_m, bundle_strain, bundle_force_n : (n_bundles,) float64
    """

    body_force_n: np.ndarray
    body_moment_n_m: np.ndarray
    node_force_n: np.ndarray
    fibre_length_m: np.ndarray
    fibre_strain: np.ndarray
    fibre_force_n: np.ndarray
    bundle_length_m: np.ndarray
    bundle_strain: np.ndarray
    bundle_force_n: np.ndarray


# ------------------------------------------------------------------ kernel

@noalloc
def _is_identity3(A):
    for i in range(3):
        for j in range(3):
            if A[i, j] != (1.0 if i == j else 0.0):
                return False
    return True


@noalloc
def _point_velocity(v, w, p, b, x, out):
    rx, ry, rz = x[0] - p[b, 0], x[1] - p[b, 1], x[2] - p[b, 2]
    out[0] = v[b, 0] + w[b, 1] * rz - w[b, 2] * ry
    out[1] = v[b, 1] + w[b, 2] * rx - w[b, 0] * rz
    out[2] = v[b, 2] + w[b, 0] * ry - w[b, 1] * rx


@noalloc
def _apply(body_force, body_moment, p, b, x, f0, f1, f2):
    body_force[b, 0] += f0
    body_force[b, 1] += f1
    body_force[b, 2] += f2
    rx, ry, rz = x[0] - p[b, 0], x[1] - p[b, 1], x[2] - p[b, 2]
    body_moment[b, 0] += ry * f2 - rz * f1
    body_moment[b, 1] += rz * f0 - rx * f2
    body_moment[b, 2] += rx * f1 - ry * f0


@njit(cache=True)
def ligament_kernel(bundle_fibre_start, bundle_fibre_count, bundle_wrap_start, bundle_wrap_count,
                    wrap_surface_index, surface_kind, surface_body, surface_centre_m,
                    surface_axis, surface_radius_m, surface_radii_m, fibre_bundle,
                    fibre_is_membrane, fibre_origin_body, fibre_origin_m, fibre_insertion_body,
                    fibre_insertion_m, fibre_k, fibre_transition, fibre_damping, fibre_slack,
                    point_body, point_body_m, point_node, triangle_points, triangle_dm_inv,
                    triangle_area, triangle_mu, triangle_thickness, segment_points,
                    segment_fibre, segment_slack, dashpot_points, dashpot_c, contact_point,
                    contact_surface, contact_k, surface_axes,
                    R, p, v, w, node_x, node_v,
                    body_force, body_moment, node_force, fibre_length, fibre_strain,
                    fibre_force, bundle_length, bundle_strain, bundle_force):
    """Accumulate ligament wrenches and fill fibre and bundle outputs.

    Model arrays: see :class:`LigamentModel` (``LigamentModel.kernel_args``).
    ``R, p, v, w``: body poses and velocities (bodies.py). ``node_x, node_v``:
    (n_nodes, 3) float64. ``body_force``, ``body_moment`` (n_bodies, 3) and
    ``node_force`` (n_nodes, 3) are accumulated into (not zeroed); the fibre
    (n_fibres,) and bundle (n_bundles,) outputs are overwritten. Every wrapped
    path is resolved afresh (see :func:`ligament_kernel_frozen` for the cached form).
    """
    n_f = fibre_bundle.shape[0]
    n_chain = 2 + 2 * MAX_SURFACES_PER_PATH
    ligament_kernel_frozen(bundle_fibre_start, bundle_fibre_count, bundle_wrap_start,
                           bundle_wrap_count, wrap_surface_index, surface_kind, surface_body,
                           surface_centre_m, surface_axis, surface_radius_m, surface_radii_m,
                           fibre_bundle, fibre_is_membrane, fibre_origin_body, fibre_origin_m,
                           fibre_insertion_body, fibre_insertion_m, fibre_k, fibre_transition,
                           fibre_damping, fibre_slack, point_body, point_body_m, point_node,
                           triangle_points, triangle_dm_inv, triangle_area, triangle_mu,
                           triangle_thickness, segment_points, segment_fibre, segment_slack,
                           dashpot_points, dashpot_c, contact_point, contact_surface, contact_k, surface_axes,
                           R, p, v, w, node_x, node_v, body_force, body_moment, node_force,
                           fibre_length, fibre_strain, fibre_force, bundle_length, bundle_strain,
                           bundle_force, np.empty((n_f, n_chain, 3)),
                           np.empty((n_f, n_chain), dtype=np.int64), np.zeros(n_f, dtype=np.int64),
                           np.zeros(n_f), True, frozen_scratch(surface_kind.shape[0]))


class FrozenScratch(NamedTuple):
    """Temporaries of :func:`ligament_kernel_frozen` (:func:`frozen_scratch` allocates them)."""

    s_centre: np.ndarray          # (n_surfaces, 3) wrapping surfaces in the world
    s_axis: np.ndarray            # (n_surfaces, 3)
    s_axes: np.ndarray            # (n_surfaces, 3, 3)
    w_kind: np.ndarray            # (MAX_SURFACES_PER_PATH,) int64: the surfaces of one fibre's path
    w_centre: np.ndarray
    w_axis: np.ndarray
    w_axes: np.ndarray
    w_radius: np.ndarray
    w_radii: np.ndarray
    w_body: np.ndarray            # int64
    points: np.ndarray            # (2 + 2 MAX_SURFACES_PER_PATH, 3) the path's chain points
    point_surface: np.ndarray     # int64
    segment_is_arc: np.ndarray    # bool
    arc_length: np.ndarray
    active: np.ndarray            # bool
    t_in: np.ndarray
    t_out: np.ndarray
    nodes: np.ndarray             # (WORK_NODES, 3)
    P: np.ndarray                 # (3,) origin, insertion, and their velocities
    Q: np.ndarray
    va: np.ndarray
    vb: np.ndarray
    body_of: np.ndarray           # int64, the body of each chain point


@njit(cache=True)
def frozen_scratch(n_surfaces):
    """The temporaries of :func:`ligament_kernel_frozen` for a model with ``n_surfaces`` wrapping surfaces."""
    mw = MAX_SURFACES_PER_PATH
    return FrozenScratch(np.empty((n_surfaces, 3)), np.empty((n_surfaces, 3)), np.empty((n_surfaces, 3, 3)),
                         np.empty(mw, dtype=np.int64), np.empty((mw, 3)), np.empty((mw, 3)), np.empty((mw, 3, 3)),
                         np.empty(mw), np.empty((mw, 3)), np.empty(mw, dtype=np.int64), np.empty((2 + 2 * mw, 3)),
                         np.empty(2 + 2 * mw, dtype=np.int64), np.empty(1 + 2 * mw, dtype=np.bool_), np.empty(mw),
                         np.empty(mw, dtype=np.bool_), np.empty((mw, 3)), np.empty((mw, 3)),
                         np.empty((WORK_NODES, 3)), np.empty(3), np.empty(3), np.empty(3), np.empty(3),
                         np.empty(2 + 2 * mw, dtype=np.int64))


@noalloc
def ligament_kernel_frozen(bundle_fibre_start, bundle_fibre_count, bundle_wrap_start,
                           bundle_wrap_count, wrap_surface_index, surface_kind, surface_body,
                           surface_centre_m, surface_axis, surface_radius_m, surface_radii_m,
                           fibre_bundle, fibre_is_membrane, fibre_origin_body, fibre_origin_m,
                           fibre_insertion_body, fibre_insertion_m, fibre_k, fibre_transition,
                           fibre_damping, fibre_slack, point_body, point_body_m, point_node,
                           triangle_points, triangle_dm_inv, triangle_area, triangle_mu,
                           triangle_thickness, segment_points, segment_fibre, segment_slack,
                           dashpot_points, dashpot_c, contact_point, contact_surface, contact_k, surface_axes,
                           R, p, v, w, node_x, node_v,
                           body_force, body_moment, node_force, fibre_length, fibre_strain,
                           fibre_force, bundle_length, bundle_strain, bundle_force,
                           wrap_points_body_m, wrap_point_body, wrap_n_points, wrap_arc_length_m,
                           refresh, scratch):
    """:func:`ligament_kernel` with wrapped-path geometry frozen between refreshes.

    Extra arguments (the path cache, in/out): ``wrap_points_body_m``
    (n_fibres, 2 + 2 MAX_SURFACES_PER_PATH, 3) float64, m, the chain points
    P, t_in, t_out, ..., Q of each wrapped spring fibre in the frame of the
    body carrying each point; ``wrap_point_body`` (n_fibres, same) int64;
    ``wrap_n_points`` (n_fibres,) int64, 0 = not cached; ``wrap_arc_length_m``
    (n_fibres,) float64, m, total surface-arc length; ``refresh`` bool; ``scratch`` the
    temporaries (:func:`frozen_scratch`).

    With ``refresh`` (or for a fibre not yet cached) the shortest path is
    resolved and stored. Otherwise the stored tangent points, fixed to their
    surface's body, and the stored arc lengths are reused: straight spans are
    re-evaluated between the moved points, so the length and the force
    directions follow the bodies exactly except for the tangent points'
    sliding on the surface. Because the converged path is stationary in
    the tangent-point positions, the length error is second order in that
    sliding (tested in ``test_ligament``/``test_model``). Unwrapped fibres
    are straight lines and never cached.

    Nothing here allocates (:mod:`knee_solver.core.jit`): the path refresh
    (:func:`wrapping.wrapped_path`, one increment in ``wrap_update_every``) and the
    membrane sheets keep the NRT.
    """
    n_s = surface_kind.shape[0]
    # surfaces in the world
    s_centre = scratch.s_centre
    s_axis = scratch.s_axis
    s_axes = scratch.s_axes
    for s in range(n_s):
        b = surface_body[s]
        for i in range(3):
            s_centre[s, i] = p[b, i]
            s_axis[s, i] = 0.0
            for j in range(3):
                s_centre[s, i] += R[b, i, j] * surface_centre_m[s, j]
                s_axis[s, i] += R[b, i, j] * surface_axis[s, j]
                s_axes[s, i, j] = R[b, i, j]
        if not _is_identity3(surface_axes[s]):
            for i in range(3):
                for j in range(3):
                    s_axes[s, i, j] = (R[b, i, 0] * surface_axes[s, 0, j]
                                       + R[b, i, 1] * surface_axes[s, 1, j]
                                       + R[b, i, 2] * surface_axes[s, 2, j])
    w_kind = scratch.w_kind
    w_centre = scratch.w_centre
    w_axis = scratch.w_axis
    w_axes = scratch.w_axes
    w_radius = scratch.w_radius
    w_radii = scratch.w_radii
    w_body = scratch.w_body
    points = scratch.points
    point_surface = scratch.point_surface
    segment_is_arc = scratch.segment_is_arc
    arc_length = scratch.arc_length
    active = scratch.active
    t_in = scratch.t_in
    t_out = scratch.t_out
    nodes = scratch.nodes
    P = scratch.P
    Q = scratch.Q
    va = scratch.va
    vb = scratch.vb
    body_of = scratch.body_of
    n_f = fibre_bundle.shape[0]
    # ---- spring fibres, geometric wrapping
    for f in range(n_f):
        if fibre_is_membrane[f]:
            continue
        bo = fibre_origin_body[f]
        bi = fibre_insertion_body[f]
        for i in range(3):
            P[i] = p[bo, i]
            Q[i] = p[bi, i]
            for j in range(3):
                P[i] += R[bo, i, j] * fibre_origin_m[f, j]
                Q[i] += R[bi, i, j] * fibre_insertion_m[f, j]
        bd = fibre_bundle[f]
        nw = bundle_wrap_count[bd]
        for j in range(nw):
            s = wrap_surface_index[bundle_wrap_start[bd] + j]
            w_kind[j] = surface_kind[s]
            w_radius[j] = surface_radius_m[s]
            w_body[j] = surface_body[s]
            for i in range(3):
                w_centre[j, i] = s_centre[s, i]
                w_axis[j, i] = s_axis[s, i]
                w_radii[j, i] = surface_radii_m[s, i]
                for k in range(3):
                    w_axes[j, i, k] = s_axes[s, i, k]
        if nw == 0:
            n_pts = 2
            for i in range(3):
                points[0, i] = P[i]
                points[1, i] = Q[i]
            segment_is_arc[0] = False
            body_of[0] = bo
            body_of[1] = bi
            length = math.sqrt((Q[0] - P[0]) ** 2 + (Q[1] - P[1]) ** 2 + (Q[2] - P[2]) ** 2)
        elif refresh or wrap_n_points[f] == 0:
            n_pts, length = wrapped_path(P, Q, nw, w_kind, w_centre, w_axis, w_axes, w_radius,
                                         w_radii, points, point_surface, segment_is_arc,
                                         arc_length, active, t_in, t_out, nodes)
            arcs = 0.0
            for j in range(nw):
                if active[j]:
                    arcs += arc_length[j]
            wrap_arc_length_m[f] = arcs
            wrap_n_points[f] = n_pts
            for k in range(n_pts):
                ps = point_surface[k]
                b = bo if ps == -1 else (bi if ps == -2 else w_body[ps])
                body_of[k] = b
                wrap_point_body[f, k] = b
                for i in range(3):
                    wrap_points_body_m[f, k, i] = ((points[k, 0] - p[b, 0]) * R[b, 0, i]
                                                   + (points[k, 1] - p[b, 1]) * R[b, 1, i]
                                                   + (points[k, 2] - p[b, 2]) * R[b, 2, i])
        else:
            n_pts = wrap_n_points[f]
            length = wrap_arc_length_m[f]
            for k in range(n_pts):
                b = wrap_point_body[f, k]
                body_of[k] = b
                for i in range(3):
                    points[k, i] = (p[b, i] + R[b, i, 0] * wrap_points_body_m[f, k, 0]
                                    + R[b, i, 1] * wrap_points_body_m[f, k, 1]
                                    + R[b, i, 2] * wrap_points_body_m[f, k, 2])
            for k in range(n_pts - 1):
                is_arc = (k % 2) == 1
                segment_is_arc[k] = is_arc
                if not is_arc:
                    length += math.sqrt((points[k + 1, 0] - points[k, 0]) ** 2
                                        + (points[k + 1, 1] - points[k, 1]) ** 2
                                        + (points[k + 1, 2] - points[k, 2]) ** 2)
        rate = 0.0
        for k in range(n_pts - 1):
            if segment_is_arc[k]:
                continue
            d0 = points[k + 1, 0] - points[k, 0]
            d1 = points[k + 1, 1] - points[k, 1]
            d2 = points[k + 1, 2] - points[k, 2]
            ln = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            if ln < 1e-15:
                continue
            _point_velocity(v, w, p, body_of[k], points[k], va)
            _point_velocity(v, w, p, body_of[k + 1], points[k + 1], vb)
            rate += (d0 * (vb[0] - va[0]) + d1 * (vb[1] - va[1]) + d2 * (vb[2] - va[2])) / ln
        l0 = fibre_slack[f]
        strain = (length - l0) / l0
        tension = blankevoort_force_n(strain, rate / l0, fibre_k[f], fibre_transition[f],
                                      fibre_damping[f])
        fibre_length[f] = length
        fibre_strain[f] = strain
        fibre_force[f] = tension
        if tension == 0.0:
            continue
        for k in range(n_pts - 1):
            if segment_is_arc[k]:
                continue
            d0 = points[k + 1, 0] - points[k, 0]
            d1 = points[k + 1, 1] - points[k, 1]
            d2 = points[k + 1, 2] - points[k, 2]
            ln = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            if ln < 1e-15:
                continue
            f0, f1, f2 = tension * d0 / ln, tension * d1 / ln, tension * d2 / ln
            _apply(body_force, body_moment, p, body_of[k], points[k], f0, f1, f2)
            _apply(body_force, body_moment, p, body_of[k + 1], points[k + 1], -f0, -f1, -f2)
    # ---- membrane sheets
    if point_body.shape[0] > 0:
        _membrane_sheet_forces(fibre_is_membrane, fibre_k, fibre_transition, fibre_damping, fibre_slack,
                               point_body, point_body_m, point_node, triangle_points, triangle_dm_inv,
                               triangle_area, triangle_mu, triangle_thickness, segment_points, segment_fibre,
                               segment_slack, dashpot_points, dashpot_c, contact_point, contact_surface,
                               contact_k, surface_kind, surface_body, surface_radius_m, surface_radii_m,
                               s_centre, s_axis, s_axes, R, p, v, w, node_x, node_v,
                               body_force, body_moment, node_force, fibre_length, fibre_strain, fibre_force)
    # ---- bundles
    for bd in range(bundle_fibre_start.shape[0]):
        s0 = bundle_fibre_start[bd]
        n = bundle_fibre_count[bd]
        total_l = 0.0
        total_e = 0.0
        total_f = 0.0
        for f in range(s0, s0 + n):
            total_l += fibre_length[f]
            total_e += fibre_strain[f]
            total_f += fibre_force[f]
        bundle_length[bd] = total_l / n
        bundle_strain[bd] = total_e / n
        bundle_force[bd] = total_f


@allocates
def _membrane_sheet_forces(fibre_is_membrane, fibre_k, fibre_transition, fibre_damping, fibre_slack,
                           point_body, point_body_m, point_node, triangle_points, triangle_dm_inv,
                           triangle_area, triangle_mu, triangle_thickness, segment_points, segment_fibre,
                           segment_slack, dashpot_points, dashpot_c, contact_point, contact_surface,
                           contact_k, surface_kind, surface_body, surface_radius_m, surface_radii_m,
                           s_centre, s_axis, s_axes, R, p, v, w, node_x, node_v,
                           body_force, body_moment, node_force, fibre_length, fibre_strain, fibre_force):
    """The membrane sheets' part of :func:`ligament_kernel_frozen` (``s_centre``, ``s_axis``, ``s_axes``:
    the wrapping surfaces in the world). It allocates its point arrays."""
    n_p = point_body.shape[0]
    n_f = fibre_is_membrane.shape[0]
    gp_x = np.empty((n_p, 3))
    gp_v = np.empty((n_p, 3))
    gp_f = np.zeros((n_p, 3))
    for g in range(n_p):
        nd = point_node[g]
        if nd >= 0:
            for i in range(3):
                gp_x[g, i] = node_x[nd, i]
                gp_v[g, i] = node_v[nd, i]
        else:
            b = point_body[g]
            for i in range(3):
                gp_x[g, i] = p[b, i]
                for j in range(3):
                    gp_x[g, i] += R[b, i, j] * point_body_m[g, j]
            _point_velocity(v, w, p, b, gp_x[g], gp_v[g])
    for f in range(n_f):
        if fibre_is_membrane[f]:
            fibre_length[f] = 0.0
            fibre_force[f] = 0.0
    counts = np.zeros(n_f)
    for sg in range(segment_points.shape[0]):
        a, b = segment_points[sg, 0], segment_points[sg, 1]
        f = segment_fibre[sg]
        d0 = gp_x[b, 0] - gp_x[a, 0]
        d1 = gp_x[b, 1] - gp_x[a, 1]
        d2 = gp_x[b, 2] - gp_x[a, 2]
        ln = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        fibre_length[f] += ln
        counts[f] += 1.0
        if ln < 1e-15:
            continue
        u0, u1, u2 = d0 / ln, d1 / ln, d2 / ln
        l0 = segment_slack[sg]
        rate = (u0 * (gp_v[b, 0] - gp_v[a, 0]) + u1 * (gp_v[b, 1] - gp_v[a, 1])
                + u2 * (gp_v[b, 2] - gp_v[a, 2])) / l0
        tension = blankevoort_force_n((ln - l0) / l0, rate, fibre_k[f], fibre_transition[f],
                                      fibre_damping[f])
        fibre_force[f] += tension
        gp_f[a, 0] += tension * u0
        gp_f[a, 1] += tension * u1
        gp_f[a, 2] += tension * u2
        gp_f[b, 0] -= tension * u0
        gp_f[b, 1] -= tension * u1
        gp_f[b, 2] -= tension * u2
    for f in range(n_f):
        if fibre_is_membrane[f]:
            fibre_strain[f] = (fibre_length[f] - fibre_slack[f]) / fibre_slack[f]
            if counts[f] > 0.0:
                fibre_force[f] /= counts[f]
    accumulate_membrane_forces(gp_x, gp_v, gp_f, triangle_points, triangle_dm_inv,
                               triangle_area, triangle_mu, triangle_thickness,
                               dashpot_points, dashpot_c, contact_point, contact_surface,
                               contact_k, surface_kind, s_centre, s_axis, s_axes,
                               surface_radius_m, surface_radii_m, surface_body, p,
                               body_force, body_moment)
    for g in range(n_p):
        nd = point_node[g]
        if nd >= 0:
            for i in range(3):
                node_force[nd, i] += gp_f[g, i]
        else:
            _apply(body_force, body_moment, p, point_body[g], gp_x[g],
                   gp_f[g, 0], gp_f[g, 1], gp_f[g, 2])


@njit(cache=True)
def relax_nodes_kernel(bundle_fibre_start, bundle_fibre_count, bundle_wrap_start,
                       bundle_wrap_count, wrap_surface_index, surface_kind, surface_body,
                       surface_centre_m, surface_axis, surface_radius_m, surface_radii_m,
                       fibre_bundle, fibre_is_membrane, fibre_origin_body, fibre_origin_m,
                       fibre_insertion_body, fibre_insertion_m, fibre_k, fibre_transition,
                       fibre_damping, fibre_slack, point_body, point_body_m, point_node,
                       triangle_points, triangle_dm_inv, triangle_area, triangle_mu,
                       triangle_thickness, segment_points, segment_fibre, segment_slack,
                       dashpot_points, dashpot_c, contact_point, contact_surface, contact_k, surface_axes,
                       R, p, node_x, node_mass, dt, max_iterations, tolerance_n):
    """Dynamic relaxation of the nodes (kinetic damping) for fixed bodies; updates ``node_x``.

    Returns
    -------
    iterations : int
    max_residual_n : float, N
    """
    n_b = R.shape[0]
    n_nodes = node_x.shape[0]
    n_f = fibre_bundle.shape[0]
    n_bd = bundle_fibre_start.shape[0]
    zeros_b = np.zeros((n_b, 3))
    zeros_n = np.zeros((n_nodes, 3))       # dashpots off: equilibrium residual is elastic
    node_v = np.zeros((n_nodes, 3))
    node_f = np.zeros((n_nodes, 3))
    bf = np.zeros((n_b, 3))
    bm = np.zeros((n_b, 3))
    fl = np.zeros(n_f)
    fs = np.zeros(n_f)
    ff = np.zeros(n_f)
    bl = np.zeros(n_bd)
    bs = np.zeros(n_bd)
    bfo = np.zeros(n_bd)
    previous_ke = 0.0
    residual = np.inf
    it = 0
    for it in range(max_iterations):
        node_f[:] = 0.0
        ligament_kernel(bundle_fibre_start, bundle_fibre_count, bundle_wrap_start,
                        bundle_wrap_count, wrap_surface_index, surface_kind, surface_body,
                        surface_centre_m, surface_axis, surface_radius_m, surface_radii_m,
                        fibre_bundle, fibre_is_membrane, fibre_origin_body, fibre_origin_m,
                        fibre_insertion_body, fibre_insertion_m, fibre_k, fibre_transition,
                        fibre_damping, fibre_slack, point_body, point_body_m, point_node,
                        triangle_points, triangle_dm_inv, triangle_area, triangle_mu,
                        triangle_thickness, segment_points, segment_fibre, segment_slack,
                        dashpot_points, dashpot_c, contact_point, contact_surface, contact_k, surface_axes,
                        R, p, zeros_b, zeros_b, node_x, zeros_n, bf, bm, node_f, fl, fs, ff,
                        bl, bs, bfo)
        residual = 0.0
        for n in range(n_nodes):
            fn = math.sqrt(node_f[n, 0] ** 2 + node_f[n, 1] ** 2 + node_f[n, 2] ** 2)
            residual = max(residual, fn)
        if residual < tolerance_n:
            break
        ke = 0.0
        for n in range(n_nodes):
            for i in range(3):
                node_v[n, i] += dt * node_f[n, i] / node_mass[n]
                ke += node_mass[n] * node_v[n, i] ** 2
        if ke < previous_ke:
            node_v[:] = 0.0
            previous_ke = 0.0
        else:
            previous_ke = ke
        for n in range(n_nodes):
            for i in range(3):
                node_x[n, i] += dt * node_v[n, i]
    return it, residual


# ---------------------------------------------------------------- adapters

def _as_array(value, shape, name):
    a = np.ascontiguousarray(value, dtype=np.float64)
    if a.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, got {a.shape}")
    return a


def _check_pose(model: LigamentModel, R_world_body, p_world_body_m):
    n_b = N_BODIES
    return (_as_array(R_world_body, (n_b, 3, 3), "R_world_body"),
            _as_array(p_world_body_m, (n_b, 3), "p_world_body_m"))


def ligament_wrenches(model: LigamentModel, R_world_body: np.ndarray, p_world_body_m: np.ndarray,
                      v_world_body_m_per_s: np.ndarray, w_world_body_rad_per_s: np.ndarray,
                      node_x_m: np.ndarray | None = None,
                      node_v_m_per_s: np.ndarray | None = None) -> LigamentResult:
    """Ligament wrenches on the bodies, node forces and fibre/bundle outputs.

    Parameters
    ----------
    model : LigamentModel
    R_world_body : (n_bodies, 3, 3) float64
    p_world_body_m : (n_bodies, 3) float64, m
    v_world_body_m_per_s : (n_bodies, 3) float64, m/s
    w_world_body_rad_per_s : (n_bodies, 3) float64, rad/s
    node_x_m : (n_nodes, 3) float64, m, default ``model.node_x_m``
    node_v_m_per_s : (n_nodes, 3) float64, m/s, default zeros

    Returns
    -------
    LigamentResult
    """
    R, p = _check_pose(model, R_world_body, p_world_body_m)
    v = _as_array(v_world_body_m_per_s, (N_BODIES, 3), "v_world_body_m_per_s")
    w = _as_array(w_world_body_rad_per_s, (N_BODIES, 3), "w_world_body_rad_per_s")
    nn = model.n_nodes
    x = model.node_x_m if node_x_m is None else _as_array(node_x_m, (nn, 3), "node_x_m")
    xv = np.zeros((nn, 3)) if node_v_m_per_s is None else _as_array(node_v_m_per_s, (nn, 3),
                                                                    "node_v_m_per_s")
    out = LigamentResult(np.zeros((N_BODIES, 3)), np.zeros((N_BODIES, 3)), np.zeros((nn, 3)),
                         np.zeros(model.n_fibres), np.zeros(model.n_fibres),
                         np.zeros(model.n_fibres), np.zeros(model.n_bundles),
                         np.zeros(model.n_bundles), np.zeros(model.n_bundles))
    ligament_kernel(*model.kernel_args, R, p, v, w, x, xv, out.body_force_n, out.body_moment_n_m,
                    out.node_force_n, out.fibre_length_m, out.fibre_strain, out.fibre_force_n,
                    out.bundle_length_m, out.bundle_strain, out.bundle_force_n)
    return out


# ----------------------------------------------------------------- builders

def _surface_lookup(surfaces) -> dict:
    if isinstance(surfaces, Mapping):
        return dict(surfaces)
    return {s.name: s for s in surfaces}


def build_ligament_model_from_bundles(bundles: Sequence, surfaces=(), *,
                                      representation: str | Mapping | None = None,
                                      membrane: MembraneParams = MembraneParams(),
                                      relax: bool = True) -> LigamentModel:
    """Build a :class:`LigamentModel` from plain bundle and surface records.

    Parameters
    ----------
    bundles : sequence of :class:`BundleSpec` or the specimen's ``Ligament``
    surfaces : mapping name -> surface, or sequence of surfaces
        (:class:`~knee_solver.core.wrapping.WrapSurfaceSpec` or the specimen's
        ``WrapSurface``)
    representation : None | 'spring' | 'fibre_reinforced' | mapping
        Override every bundle's representation (calibration phase I uses
        'spring'), or those of the ligaments and structures a mapping names
        (see :func:`resolve_representations`); None keeps each bundle's own.
    membrane : MembraneParams
    relax : bool, relax membrane nodes to equilibrium at the reference pose

    Returns
    -------
    LigamentModel

    :raises ValueError: naming the bundle and field of any invalid input.
    """
    resolved = resolve_representations(bundles, representation)
    table = _surface_lookup(surfaces)
    used: list[str] = []
    for b in bundles:
        for name in b.wrap:
            if name not in table:
                raise ValueError(f"ligament {b.name!r}: wrap: unknown wrapping surface {name!r}")
            if name not in used:
                used.append(name)
    n_s = len(used)
    s_kind = np.zeros(n_s, dtype=np.int64)
    s_body = np.zeros(n_s, dtype=np.int64)
    s_centre = np.zeros((n_s, 3))
    s_axis = np.zeros((n_s, 3))
    s_radius = np.zeros(n_s)
    s_radii = np.ones((n_s, 3))
    s_axes = np.zeros((n_s, 3, 3))
    for j, name in enumerate(used):
        s = table[name]
        check_membrane_surface(s, owner=f"wrapping surface {name!r}")
        if s.body not in BODY_INDEX:
            raise ValueError(f"wrapping surface {name!r}: body {s.body!r} not in {BODY_NAMES}")
        s_kind[j] = SURFACE_KINDS[s.kind]
        s_body[j] = BODY_INDEX[s.body]
        s_centre[j] = np.asarray(s.centre_m, dtype=np.float64)
        if s.kind == "cylinder":
            s_axis[j] = np.asarray(s.axis, dtype=np.float64) / np.linalg.norm(s.axis)
        if s.kind in ("sphere", "cylinder"):
            s_radius[j] = float(s.radius_m)
        else:
            s_radii[j] = np.asarray(s.radii_m, dtype=np.float64)
        s_axes[j] = _surface_axes(s)
    names = [b.name for b in bundles]
    if len(set(names)) != len(names):
        raise ValueError(f"ligament names must be unique, got {names}")

    rep_list, fib = [], {k: [] for k in ("bundle", "membrane", "ob", "om", "ib", "im", "k",
                                         "t", "c", "l0", "lref")}
    b_start, b_count, w_start, w_count, wrap_index = [], [], [], [], []
    for bi_, b in enumerate(bundles):
        who = f"ligament {b.name!r}"
        rep = resolved[bi_]
        if rep not in REPRESENTATIONS:
            raise ValueError(f"{who}: representation {rep!r} not in {REPRESENTATIONS}")
        rep_list.append(rep)
        for field in ("origin_body", "insertion_body"):
            if getattr(b, field) not in BODY_INDEX:
                raise ValueError(f"{who}: {field} {getattr(b, field)!r} not in {BODY_NAMES}")
        O = np.asarray(b.origin_m, dtype=np.float64)
        I = np.asarray(b.insertion_m, dtype=np.float64)
        if O.ndim != 2 or O.shape[1] != 3 or O.shape != I.shape or O.shape[0] < 1:
            raise ValueError(f"{who}: origin_m and insertion_m must both have shape "
                             f"(n_fibres >= 1, 3), got {O.shape} and {I.shape}")
        if not np.all(np.isfinite(O)) or not np.all(np.isfinite(I)):
            raise ValueError(f"{who}: attachment points must be finite")
        checks = (("linear_stiffness_n_per_strain", b.linear_stiffness_n_per_strain > 0),
                  ("transition_strain", b.transition_strain > 0),
                  ("damping_coefficient_n_s_per_strain",
                   b.damping_coefficient_n_s_per_strain >= 0))
        for field, ok in checks:
            if not ok:
                raise ValueError(f"{who}: {field} {getattr(b, field)!r} is out of range")
        if (b.reference_strain is None) == (b.slack_length_m is None):
            raise ValueError(f"{who}: exactly one of reference_strain and slack_length_m "
                             "must be set")
        if b.reference_strain is not None and not b.reference_strain > -1.0:
            raise ValueError(f"{who}: reference_strain must be > -1")
        if b.slack_length_m is not None and not b.slack_length_m > 0:
            raise ValueError(f"{who}: slack_length_m must be > 0")
        wraps = [table[name] for name in b.wrap]
        if rep == "spring":
            check_path_surfaces(wraps, owner=who)
        n = O.shape[0]
        b_start.append(len(fib["bundle"]))
        b_count.append(n)
        w_start.append(len(wrap_index))
        w_count.append(len(b.wrap))
        wrap_index.extend(used.index(name) for name in b.wrap)
        for f in range(n):
            for s in wraps:
                for label, x in (("origin", O[f]), ("insertion", I[f])):
                    if _inside(s, x):
                        raise ValueError(f"{who}: fibre {f} {label} point lies inside "
                                         f"wrapping surface {s.name!r} at the reference pose")
            if rep == "spring" or all(s.kind != "ellipsoid" for s in wraps):
                l_ref = wrap_path(O[f], I[f], wraps).length_m
            else:   # sheet over an ellipsoid (any aspect): the straight chord
                l_ref = float(np.linalg.norm(I[f] - O[f]))
            fib["bundle"].append(bi_)
            fib["membrane"].append(rep == "fibre_reinforced")
            fib["ob"].append(BODY_INDEX[b.origin_body])
            fib["ib"].append(BODY_INDEX[b.insertion_body])
            fib["om"].append(O[f])
            fib["im"].append(I[f])
            fib["k"].append(b.linear_stiffness_n_per_strain / n)
            fib["t"].append(b.transition_strain)
            fib["c"].append(b.damping_coefficient_n_s_per_strain / n)
            fib["lref"].append(l_ref)
            recruitment = getattr(b, "recruitment_length_m", None)
            l_strain_ref = l_ref if recruitment is None else float(recruitment[f])
            fib["l0"].append(b.slack_length_m if b.slack_length_m is not None
                             else l_strain_ref / (1.0 + b.reference_strain))
    n_f = len(fib["bundle"])
    i64 = lambda x: np.ascontiguousarray(np.array(x, dtype=np.int64).reshape(-1))  # noqa: E731
    f64 = lambda x, shape=(-1,): np.ascontiguousarray(  # noqa: E731
        np.array(x, dtype=np.float64).reshape(shape))

    # ---- membrane sheets
    # One sheet per group, held by its first bundle; the group's other bundles have no grid.
    mem = _MembraneBuilder(membrane)
    sheet_of = {g[0]: g for g in sheet_groups(bundles, rep_list)}
    for bi_, b in enumerate(bundles):
        group = sheet_of.get(bi_)
        if group is None:
            mem.skip()
            continue
        s0 = b_start[bi_]
        n = sum(b_count[j] for j in group)
        sheet = b.name if len(group) == 1 else f"{b.bundle} ({', '.join(bundles[j].name for j in group)})"
        contacts = [used.index(name) for name in b.wrap]
        mem.add(sheet, s0, BODY_INDEX[b.origin_body], BODY_INDEX[b.insertion_body],
                np.concatenate([np.asarray(bundles[j].origin_m, dtype=np.float64) for j in group]),
                np.concatenate([np.asarray(bundles[j].insertion_m, dtype=np.float64) for j in group]),
                np.array(fib["l0"][s0:s0 + n]), np.array(fib["k"][s0:s0 + n]), contacts,
                [table[name] for name in b.wrap])
    arrays = mem.finish()
    model = LigamentModel(
        bundle_names=tuple(names), bundle_structures=tuple(getattr(b, "bundle", "") or b.name
                                                           for b in bundles),
        bundle_representations=tuple(rep_list),
        bundle_fibre_start=i64(b_start), bundle_fibre_count=i64(b_count),
        bundle_wrap_start=i64(w_start), bundle_wrap_count=i64(w_count),
        wrap_surface_index=i64(wrap_index), surface_names=tuple(used), surface_kind=s_kind,
        surface_body=s_body, surface_centre_m=s_centre, surface_axis=s_axis,
        surface_radius_m=s_radius, surface_radii_m=s_radii, surface_axes=s_axes,
        fibre_bundle=i64(fib["bundle"]),
        fibre_is_membrane=np.ascontiguousarray(np.array(fib["membrane"], dtype=np.bool_)),
        fibre_origin_body=i64(fib["ob"]), fibre_origin_m=f64(fib["om"], (n_f, 3)),
        fibre_insertion_body=i64(fib["ib"]), fibre_insertion_m=f64(fib["im"], (n_f, 3)),
        fibre_stiffness_n_per_strain=f64(fib["k"]), fibre_transition_strain=f64(fib["t"]),
        fibre_damping_n_s_per_strain=f64(fib["c"]), fibre_slack_length_m=f64(fib["l0"]),
        fibre_reference_length_m=f64(fib["lref"]), stable_time_step_s=membrane.stable_time_step_s,
        membrane=membrane, **arrays)
    if relax and model.n_nodes:
        from .membrane import relax_membrane
        eye = np.ascontiguousarray(np.broadcast_to(np.eye(3), (N_BODIES, 3, 3)))
        result = relax_membrane(model, eye, np.zeros((N_BODIES, 3)))
        model.node_x_m[:] = result.node_x_m
    return model


def _surface_axes(surface) -> np.ndarray:
    """(3, 3) body-frame semi-axis directions of a surface (identity unless an ellipsoid states them)."""
    axes = getattr(surface, "axes", None)
    if surface.kind != "ellipsoid" or axes is None:
        return np.eye(3)
    return np.ascontiguousarray(axes, dtype=np.float64)


def _inside(surface, x) -> bool:
    kind = SURFACE_KINDS[surface.kind]
    normal = np.empty(3)
    axis = np.zeros(3) if surface.axis is None else np.asarray(surface.axis, dtype=np.float64)
    if np.linalg.norm(axis) > 0:
        axis = axis / np.linalg.norm(axis)
    radii = np.ones(3) if surface.radii_m is None else np.asarray(surface.radii_m, np.float64)
    radius = 0.0 if surface.radius_m is None else float(surface.radius_m)
    depth = surface_penetration(kind, np.asarray(x, dtype=np.float64),
                                np.asarray(surface.centre_m, dtype=np.float64), axis, _surface_axes(surface),
                                radius, radii, normal)
    return depth >= 0.0


class _MembraneBuilder:
    """Merges the sheets of all fibre-reinforced bundles into flat arrays."""

    def __init__(self, params: MembraneParams):
        self.params = params
        self.n_nodes = 0
        self.n_points = 0
        self.lists = {k: [] for k in ("point_body", "point_body_m", "point_node", "node_x",
                                      "tri", "dm_inv", "area", "seg", "seg_fibre", "seg_l0",
                                      "seg_k", "dash", "c_node", "c_surf", "node_k",
                                      "node_m", "dash_seg")}
        self.point_start, self.rows, self.cols = [], [], []
        self.surfaces = []

    def skip(self):
        self.point_start.append(self.n_points)
        self.rows.append(0)
        self.cols.append(0)

    def add(self, name, fibre_start, body_o, body_i, O, I, l0, k_fibre, contacts, surfaces):
        p = self.params
        sheet = build_sheet(name, O, I, l0, p)
        L = self.lists
        base = self.n_points
        self.point_start.append(base)
        self.rows.append(sheet.n_rows)
        self.cols.append(sheet.n_cols)
        n_pts = sheet.point_is_node.shape[0]
        node_of = -np.ones(n_pts, dtype=np.int64)
        node_ids = np.flatnonzero(sheet.point_is_node)
        node_of[node_ids] = self.n_nodes + np.arange(node_ids.size)
        x0 = sheet.node_x0_m.copy()
        # push start positions out of the contact surfaces
        for s in surfaces:
            for g in node_ids:
                x0[g] = _push_out(s, x0[g])
        for g in range(n_pts):
            L["point_node"].append(node_of[g])
            L["point_body"].append(-1 if sheet.point_is_node[g]
                                   else (body_o if sheet.point_on_origin[g] else body_i))
            L["point_body_m"].append(sheet.point_body_m[g])
        L["node_x"].extend(x0[node_ids])
        L["tri"].extend(sheet.triangles + base)
        L["dm_inv"].extend(sheet.dm_inv)
        L["area"].extend(sheet.area_m2)
        fibre_of_col = fibre_start + sheet.column_fibre
        L["seg"].extend(sheet.segments + base)
        L["seg_fibre"].extend(fibre_of_col[sheet.segment_column])
        L["seg_l0"].extend(sheet.segment_slack_m)
        seg_k = k_fibre[sheet.column_fibre][sheet.segment_column] / sheet.segment_slack_m
        # node stiffness (N/m) and tissue mass for mass scaling
        k_node = np.zeros(n_pts)
        np.add.at(k_node, sheet.segments[:, 0], seg_k)
        np.add.at(k_node, sheet.segments[:, 1], seg_k)
        mu_h = p.elastic_modulus_pa / 3.0 * p.thickness_m
        k_node += 8.0 * mu_h + len(surfaces) * p.contact_stiffness_n_per_m
        mass = np.zeros(n_pts)
        share = LIGAMENT_DENSITY_KG_PER_M3 * p.thickness_m * sheet.area_m2 / 3.0
        for j in range(3):
            np.add.at(mass, sheet.triangles[:, j], share)
        node_mass = np.maximum(mass, k_node * p.stable_time_step_s ** 2)[node_ids]
        L["node_m"].extend(node_mass)
        m_pt = np.zeros(n_pts)
        m_pt[node_ids] = node_mass
        # dashpots: longitudinal edges use their segment stiffness; transverse
        # edges the stiffer neighbouring row's segment stiffness
        n_long = sheet.segments.shape[0]
        k_edge = np.concatenate([seg_k, np.full(sheet.dashpots.shape[0] - n_long, seg_k.max())])
        m_edge = np.maximum(m_pt[sheet.dashpots[:, 0]], m_pt[sheet.dashpots[:, 1]])
        L["dash"].extend(sheet.dashpots + base)
        # capped so the damping term stays explicit-stable at the step:
        # Gershgorin on 4 edges per node gives 8 c dt / m <= 0.5
        c_edge = np.minimum(2.0 * p.node_damping_ratio * np.sqrt(k_edge * m_edge),
                            m_edge / (16.0 * p.stable_time_step_s))
        L["dash_seg"].extend(c_edge)
        for s_row in contacts:
            for g in node_ids:
                L["c_node"].append(base + g)
                L["c_surf"].append(s_row)
        self.n_points += n_pts
        self.n_nodes += node_ids.size

    def finish(self) -> dict:
        L = self.lists
        p = self.params
        n_t = len(L["tri"])
        c64 = np.ascontiguousarray
        return dict(
            n_nodes=self.n_nodes,
            node_mass_kg=c64(np.array(L["node_m"], dtype=np.float64).reshape(-1)),
            node_x_m=c64(np.array(L["node_x"], dtype=np.float64).reshape(-1, 3)),
            point_body=c64(np.array(L["point_body"], dtype=np.int64).reshape(-1)),
            point_body_m=c64(np.array(L["point_body_m"], dtype=np.float64).reshape(-1, 3)),
            point_node=c64(np.array(L["point_node"], dtype=np.int64).reshape(-1)),
            triangle_points=c64(np.array(L["tri"], dtype=np.int64).reshape(-1, 3)),
            triangle_dm_inv=c64(np.array(L["dm_inv"], dtype=np.float64).reshape(-1, 2, 2)),
            triangle_area_m2=c64(np.array(L["area"], dtype=np.float64).reshape(-1)),
            triangle_shear_modulus_pa=np.full(n_t, p.elastic_modulus_pa / 3.0),
            triangle_thickness_m=np.full(n_t, p.thickness_m),
            segment_points=c64(np.array(L["seg"], dtype=np.int64).reshape(-1, 2)),
            segment_fibre=c64(np.array(L["seg_fibre"], dtype=np.int64).reshape(-1)),
            segment_slack_length_m=c64(np.array(L["seg_l0"], dtype=np.float64).reshape(-1)),
            dashpot_points=c64(np.array(L["dash"], dtype=np.int64).reshape(-1, 2)),
            dashpot_n_s_per_m=c64(np.array(L["dash_seg"], dtype=np.float64).reshape(-1)),
            contact_point=c64(np.array(L["c_node"], dtype=np.int64).reshape(-1)),
            contact_surface=c64(np.array(L["c_surf"], dtype=np.int64).reshape(-1)),
            contact_stiffness_n_per_m=np.full(len(L["c_node"]), p.contact_stiffness_n_per_m),
            bundle_point_start=c64(np.array(self.point_start, dtype=np.int64)),
            bundle_grid_rows=c64(np.array(self.rows, dtype=np.int64)),
            bundle_grid_cols=c64(np.array(self.cols, dtype=np.int64)))


def _push_out(surface, x, clearance_m: float = 1e-4):
    kind = SURFACE_KINDS[surface.kind]
    normal = np.empty(3)
    axis = np.zeros(3) if surface.axis is None else np.asarray(surface.axis, dtype=np.float64)
    if np.linalg.norm(axis) > 0:
        axis = axis / np.linalg.norm(axis)
    radii = np.ones(3) if surface.radii_m is None else np.asarray(surface.radii_m, np.float64)
    radius = 0.0 if surface.radius_m is None else float(surface.radius_m)
    centre = np.asarray(surface.centre_m, dtype=np.float64)
    for _ in range(20):
        depth = surface_penetration(kind, x, centre, axis, _surface_axes(surface), radius, radii,
                                    normal)
        if depth < -clearance_m / 2:
            break
        x = x + (depth + clearance_m) * normal
    return x


def build_ligament_model(specimen, *, representation: str | Mapping | None = None,
                         membrane: MembraneParams = MembraneParams(),
                         relax: bool = True) -> LigamentModel:
    """Ligament model of a loaded specimen (``knee_solver.core.specimen.Specimen``).

    Delegates to :func:`build_ligament_model_from_bundles` with the specimen's
    ligaments and wrapping surfaces; see there for ``representation``.
    """
    return build_ligament_model_from_bundles(specimen.ligaments, specimen.wrapping_surfaces,
                                             representation=representation, membrane=membrane,
                                             relax=relax)


# ---------------------------------------------------------- NumPy reference

def ligament_wrenches_reference(model: LigamentModel, R, p, v, w, node_x=None,
                                node_v=None) -> LigamentResult:
    """Plain NumPy evaluation of :func:`ligament_wrenches`, for tests.

    Spring fibres use :func:`~knee_solver.core.wrapping.wrap_path` for their
    geometry (straight line when unwrapped); everything else (law, strain
    rate, membrane, dashpots, contact, bundle sums) is written independently
    of the kernel with vectorised NumPy.
    """
    R = np.asarray(R, dtype=np.float64)
    p = np.asarray(p, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    w = np.asarray(w, dtype=np.float64)
    nn = model.n_nodes
    node_x = model.node_x_m if node_x is None else np.asarray(node_x, dtype=np.float64)
    node_v = np.zeros((nn, 3)) if node_v is None else np.asarray(node_v, dtype=np.float64)
    bf = np.zeros((N_BODIES, 3))
    bm = np.zeros((N_BODIES, 3))
    nf = np.zeros((nn, 3))
    n_f = model.n_fibres
    fl, fs, ff = np.zeros(n_f), np.zeros(n_f), np.zeros(n_f)

    def world(b, x):
        return R[b] @ x + p[b]

    def vel(b, x):
        return v[b] + np.cross(w[b], x - p[b])

    def apply(b, x, f):
        bf[b] += f
        bm[b] += np.cross(x - p[b], f)

    class _S:  # world-placed surface record for wrap_path
        pass

    for f in np.flatnonzero(~model.fibre_is_membrane):
        bo, bi = model.fibre_origin_body[f], model.fibre_insertion_body[f]
        P, Q = world(bo, model.fibre_origin_m[f]), world(bi, model.fibre_insertion_m[f])
        bd = model.fibre_bundle[f]
        rows = model.wrap_surface_index[model.bundle_wrap_start[bd]:
                                         model.bundle_wrap_start[bd] + model.bundle_wrap_count[bd]]
        surfs = []
        for s in rows:
            rec = _S()
            rec.name = model.surface_names[s]
            rec.kind = [k for k, val in SURFACE_KINDS.items() if val == model.surface_kind[s]][0]
            b = model.surface_body[s]
            rec.centre_m = world(b, model.surface_centre_m[s])
            rec.axis = R[b] @ model.surface_axis[s]
            rec.radius_m = model.surface_radius_m[s]
            rec.radii_m = model.surface_radii_m[s]
            rec.axes = R[b] @ model.surface_axes[s]
            surfs.append(rec)
        path = wrap_path(P, Q, surfs)
        bodies = [bo if s == -1 else bi if s == -2 else model.surface_body[rows[s]]
                  for s in path.point_surface]
        straight = [k for k in range(len(bodies) - 1) if not path.segment_is_arc[k]]
        rate = 0.0
        units = {}
        for k in straight:
            d = path.points_m[k + 1] - path.points_m[k]
            u = d / np.linalg.norm(d)
            units[k] = u
            rate += u @ (vel(bodies[k + 1], path.points_m[k + 1]) - vel(bodies[k], path.points_m[k]))
        l0 = model.fibre_slack_length_m[f]
        eps = (path.length_m - l0) / l0
        t = float(blankevoort_force_reference(eps, rate / l0, model.fibre_stiffness_n_per_strain[f],
                                              model.fibre_transition_strain[f],
                                              model.fibre_damping_n_s_per_strain[f]))
        fl[f], fs[f], ff[f] = path.length_m, eps, t
        for k in straight:
            apply(bodies[k], path.points_m[k], t * units[k])
            apply(bodies[k + 1], path.points_m[k + 1], -t * units[k])

    if model.point_body.shape[0]:
        is_node = model.point_node >= 0
        gx = np.zeros((model.point_body.shape[0], 3))
        gv = np.zeros_like(gx)
        gx[is_node] = node_x[model.point_node[is_node]]
        gv[is_node] = node_v[model.point_node[is_node]]
        for g in np.flatnonzero(~is_node):
            gx[g] = world(model.point_body[g], model.point_body_m[g])
            gv[g] = vel(model.point_body[g], gx[g])
        gf = np.zeros_like(gx)
        a, b = model.segment_points[:, 0], model.segment_points[:, 1]
        d = gx[b] - gx[a]
        ln = np.linalg.norm(d, axis=1)
        u = d / ln[:, None]
        l0 = model.segment_slack_length_m
        sf = model.segment_fibre
        rate = np.einsum("ij,ij->i", u, gv[b] - gv[a]) / l0
        t = blankevoort_force_reference((ln - l0) / l0, rate, model.fibre_stiffness_n_per_strain[sf],
                                        model.fibre_transition_strain[sf],
                                        model.fibre_damping_n_s_per_strain[sf])
        np.add.at(gf, a, t[:, None] * u)
        np.add.at(gf, b, -t[:, None] * u)
        mem = model.fibre_is_membrane
        fl[mem] = 0.0
        np.add.at(fl, sf, ln)
        counts = np.bincount(sf, minlength=n_f).astype(float)
        sums = np.bincount(sf, weights=t, minlength=n_f)
        ff[mem] = sums[mem] / counts[mem]
        fs[mem] = (fl[mem] - model.fibre_slack_length_m[mem]) / model.fibre_slack_length_m[mem]
        # neo-Hookean membrane
        tp = model.triangle_points
        Ds = np.stack([gx[tp[:, 1]] - gx[tp[:, 0]], gx[tp[:, 2]] - gx[tp[:, 0]]], axis=2)
        F = Ds @ model.triangle_dm_inv
        C = np.swapaxes(F, 1, 2) @ F
        det = np.linalg.det(C)
        S = model.triangle_shear_modulus_pa[:, None, None] * (
            np.eye(2)[None] - np.linalg.inv(C) / det[:, None, None])
        H = -(model.triangle_area_m2 * model.triangle_thickness_m)[:, None, None] * (
            F @ S @ np.swapaxes(model.triangle_dm_inv, 1, 2))
        np.add.at(gf, tp[:, 1], H[:, :, 0])
        np.add.at(gf, tp[:, 2], H[:, :, 1])
        np.add.at(gf, tp[:, 0], -H[:, :, 0] - H[:, :, 1])
        # dashpots
        a, b = model.dashpot_points[:, 0], model.dashpot_points[:, 1]
        fd = model.dashpot_n_s_per_m[:, None] * (gv[b] - gv[a])
        np.add.at(gf, a, fd)
        np.add.at(gf, b, -fd)
        # contact
        for g, s, k in zip(model.contact_point, model.contact_surface,
                           model.contact_stiffness_n_per_m):
            sb = model.surface_body[s]
            c = world(sb, model.surface_centre_m[s])
            x = gx[g]
            kind = model.surface_kind[s]
            if kind == SURFACE_KINDS["ellipsoid"]:
                A = R[sb] @ model.surface_axes[s]
                uu = A.T @ (x - c) / model.surface_radii_m[s]
                grad = A @ (uu / model.surface_radii_m[s]) / np.linalg.norm(uu)
                depth = (1 - np.linalg.norm(uu)) / np.linalg.norm(grad)
                n = grad / np.linalg.norm(grad)
            else:
                r = x - c
                if kind == SURFACE_KINDS["cylinder"]:
                    ax = R[sb] @ model.surface_axis[s]
                    r = r - (r @ ax) * ax
                depth = model.surface_radius_m[s] - np.linalg.norm(r)
                n = r / np.linalg.norm(r)
            if depth > 0:
                gf[g] += k * depth * n
                apply(sb, x, -k * depth * n)
        for g in range(gx.shape[0]):
            if is_node[g]:
                nf[model.point_node[g]] += gf[g]
            else:
                apply(model.point_body[g], gx[g], gf[g])
    starts, counts_b = model.bundle_fibre_start, model.bundle_fibre_count
    bl = np.array([fl[s:s + c].mean() for s, c in zip(starts, counts_b)])
    bs = np.array([fs[s:s + c].mean() for s, c in zip(starts, counts_b)])
    bfo = np.array([ff[s:s + c].sum() for s, c in zip(starts, counts_b)])
    return LigamentResult(bf, bm, nf, fl, fs, ff, bl, bs, bfo)
