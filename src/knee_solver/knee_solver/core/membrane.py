"""Fibre-reinforced ligament sheets: Blankevoort fibres in a low-modulus membrane.

After the dissertation's chapter 3 representation (tension-only springs
embedded along element edges of a low-modulus hyperelastic ground substance
that wraps by contact), a bundle of ``C`` fibres becomes a structured sheet of
``S`` rows of segments between an origin border (row 0, fixed to the origin
body) and an insertion border (row S, fixed to the insertion body). Columns
are the fibres, ordered across the sheet by their attachment points'
projection on the sheet's widest transverse direction. Interior grid points
are particle nodes with small (mass-scaled) masses, integrated by the
solver's explicit integrator (or relaxed quasi-statically by
:func:`relax_membrane`).

Mechanics (all forces balanced internally or against the bodies):

- Fibres: each longitudinal edge is a Blankevoort 1991 spring with the
  fibre's stiffness per unit strain (springs in series share the force and
  the strain) and slack length ``l0_fibre / S``; computed by the ligament
  kernel in :mod:`knee_solver.core.ligament`.
- Ground substance: constant-strain triangles of an incompressible
  neo-Hookean membrane in plane stress, ``W = mu / 2 (tr C + 1 / det C - 3)``
  per unit reference volume, ``mu = E / 3``, default ``E = 2 MPa``,
  thickness 1 mm (low modulus: an LCL-sized sheet, 4 mm wide, adds about
  8 N per unit strain against the fibres' 2000).
- Pre-tension: the sheet's stress-free shape is the fibres' slack geometry,
  i.e. the insertion border translated back along each fibre to the slack
  length; at the reference pose the sheet is stretched by the reference
  strain, as if that border had been translated (chapter 3 and 6).
- Contact: each interior node against each wrapping surface of the bundle
  (sphere, cylinder, ellipsoid), linear penalty ``contact_stiffness_n_per_m``
  along the outward normal; the reaction goes to the surface's body.
- Numerical damping: a dashpot on the relative velocity (full vector, so
  out-of-plane flutter of the taut sheet is damped too) of the two ends of
  every longitudinal and transverse edge, ``c = 2 zeta sqrt(k_segment
  m_node)``, capped at ``m_node / (16 stable_time_step_s)`` so the damping
  term stays explicit-stable. The pair forces are equal and opposite, so force balance holds
  and translation is not resisted; a rigid rotation of the sheet at omega is
  resisted by couples of order ``c omega l_edge`` per edge (about 0.05 N at
  1 rad/s for a 3000 N/strain bundle), negligible next to the fibre forces.
- Mass scaling (chapter 2.4): ``m_node = max(tissue mass share,
  k_node * stable_time_step_s**2)``, with ``k_node`` the sum of the node's
  segment, contact and membrane stiffnesses; by Gershgorin this keeps the
  node's explicit stability limit above ``sqrt(2) * stable_time_step_s``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from .wrapping import SURFACE_KINDS, check_surface, surface_penetration

#: Tissue density used for the physical part of node masses, kg/m^3.
LIGAMENT_DENSITY_KG_PER_M3 = 1100.0


@dataclass(frozen=True)
class MembraneParams:
    """Parameters of the fibre-reinforced sheets.

    Attributes
    ----------
    n_segments : int, rows of fibre segments between the borders (>= 2)
    elastic_modulus_pa : float, Pa, ground-substance small-strain modulus
    thickness_m : float, m
    contact_stiffness_n_per_m : float, N/m, node-vs-surface penalty
    stable_time_step_s : float, s, time step the node masses are scaled for
    node_damping_ratio : float, edge dashpot damping ratio
    """

    n_segments: int = 6
    elastic_modulus_pa: float = 2.0e6
    thickness_m: float = 1.0e-3
    contact_stiffness_n_per_m: float = 5.0e5
    stable_time_step_s: float = 1.0e-4
    node_damping_ratio: float = 0.1

    def __post_init__(self):
        checks = (("n_segments", self.n_segments >= 2),
                  ("elastic_modulus_pa", self.elastic_modulus_pa > 0),
                  ("thickness_m", self.thickness_m > 0),
                  ("contact_stiffness_n_per_m", self.contact_stiffness_n_per_m > 0),
                  ("stable_time_step_s", self.stable_time_step_s > 0),
                  ("node_damping_ratio", self.node_damping_ratio >= 0))
        for name, ok in checks:
            if not ok:
                raise ValueError(f"MembraneParams.{name}: invalid value {getattr(self, name)!r}")


@dataclass(frozen=True)
class SheetGeometry:
    """One bundle's sheet, before being merged into a ligament model.

    Grid point ``(r, c)`` has local index ``r * n_cols + c``.

    Attributes
    ----------
    n_rows, n_cols : int, S + 1 rows and C fibre columns
    column_fibre : (C,) int64, fibre (row of the bundle's attachment arrays) of each column
    point_is_node : (n_points,) bool
    point_body_m : (n_points, 3) float64, m, body-frame position of border points
    point_on_origin : (n_points,) bool, border point on the origin body
    node_x0_m : (n_points, 3) float64, m, straight-line start positions at the reference pose
    triangles : (n_tri, 3) int64, local point indices
    dm_inv : (n_tri, 2, 2) float64, 1/m, inverse reference edge matrices
    area_m2 : (n_tri,) float64, m^2, stress-free areas
    segments : (n_seg, 2) int64, longitudinal edges
    segment_column : (n_seg,) int64
    segment_slack_m : (n_seg,) float64, m
    dashpots : (n_dash, 2) int64, longitudinal and transverse edges
    """

    n_rows: int
    n_cols: int
    column_fibre: np.ndarray
    point_is_node: np.ndarray
    point_body_m: np.ndarray
    point_on_origin: np.ndarray
    node_x0_m: np.ndarray
    triangles: np.ndarray
    dm_inv: np.ndarray
    area_m2: np.ndarray
    segments: np.ndarray
    segment_column: np.ndarray
    segment_slack_m: np.ndarray
    dashpots: np.ndarray


def build_sheet(name: str, origin_m: np.ndarray, insertion_m: np.ndarray,
                slack_length_m: np.ndarray, params: MembraneParams) -> SheetGeometry:
    """Grid, triangles and fibre segments of one fibre-reinforced bundle.

    Parameters
    ----------
    name : str, bundle name (for errors)
    origin_m, insertion_m : (C, 3) float64, m, attachment points (reference pose)
    slack_length_m : (C,) float64, m, fibre slack lengths
    params : MembraneParams

    Returns
    -------
    SheetGeometry
    """
    O = np.asarray(origin_m, dtype=np.float64)
    I = np.asarray(insertion_m, dtype=np.float64)
    C = O.shape[0]
    if C < 2:
        raise ValueError(f"ligament {name!r}: representation fibre_reinforced needs at least "
                         f"2 fibres (got {C}); set fibres >= 2, or follow it with more one-fibre "
                         "fibre_reinforced entries of its bundle to share one sheet")
    S = int(params.n_segments)
    direction = (I - O).mean(axis=0)
    direction /= np.linalg.norm(direction)
    mid = 0.5 * (O + I)
    transverse = mid - mid.mean(axis=0)
    transverse -= np.outer(transverse @ direction, direction)
    _, _, vt = np.linalg.svd(transverse)
    order = np.argsort(transverse @ vt[0], kind="stable")
    O, I, l0 = O[order], I[order], np.asarray(slack_length_m, dtype=np.float64)[order]
    n_rows = S + 1
    n_points = n_rows * C
    idx = np.arange(n_points).reshape(n_rows, C)
    frac = np.arange(n_rows) / S
    chord = I - O
    unit = chord / np.linalg.norm(chord, axis=1)[:, None]
    x_stress_free = O[None, :, :] + frac[:, None, None] * (l0[:, None] * unit)[None, :, :]
    x_start = O[None, :, :] + frac[:, None, None] * chord[None, :, :]
    point_is_node = np.ones((n_rows, C), dtype=bool)
    point_is_node[0] = point_is_node[-1] = False
    point_on_origin = np.zeros((n_rows, C), dtype=bool)
    point_on_origin[0] = True
    point_body = np.zeros((n_rows, C, 3))
    point_body[0] = O
    point_body[-1] = I
    tris = []
    for r in range(S):
        for c in range(C - 1):
            a, b, cc, d = idx[r, c], idx[r + 1, c], idx[r + 1, c + 1], idx[r, c + 1]
            tris.append((a, b, cc))
            tris.append((a, cc, d))
    tris = np.array(tris, dtype=np.int64)
    X = x_stress_free.reshape(-1, 3)
    e_a = X[tris[:, 1]] - X[tris[:, 0]]
    e_b = X[tris[:, 2]] - X[tris[:, 0]]
    normal = np.cross(e_a, e_b)
    area2 = np.linalg.norm(normal, axis=1)
    if np.any(area2 < 1e-12):
        raise ValueError(f"ligament {name!r}: fibre attachments are collinear with the fibre "
                         "direction, so the fibre_reinforced sheet has no width")
    t1 = e_a / np.linalg.norm(e_a, axis=1)[:, None]
    t2 = np.cross(normal / area2[:, None], t1)
    dm = np.empty((len(tris), 2, 2))
    dm[:, 0, 0] = np.einsum("ij,ij->i", t1, e_a)
    dm[:, 0, 1] = np.einsum("ij,ij->i", t1, e_b)
    dm[:, 1, 0] = np.einsum("ij,ij->i", t2, e_a)
    dm[:, 1, 1] = np.einsum("ij,ij->i", t2, e_b)
    segments = np.array([(idx[r, c], idx[r + 1, c]) for r in range(S) for c in range(C)],
                        dtype=np.int64)
    segment_column = np.array([c for r in range(S) for c in range(C)], dtype=np.int64)
    dashpots = np.concatenate([segments, np.array(
        [(idx[r, c], idx[r, c + 1]) for r in range(1, S) for c in range(C - 1)],
        dtype=np.int64).reshape(-1, 2)])
    return SheetGeometry(
        n_rows=n_rows, n_cols=C, column_fibre=order.astype(np.int64),
        point_is_node=point_is_node.ravel(), point_body_m=point_body.reshape(-1, 3),
        point_on_origin=point_on_origin.ravel(), node_x0_m=x_start.reshape(-1, 3),
        triangles=tris, dm_inv=np.ascontiguousarray(np.linalg.inv(dm)), area_m2=0.5 * area2,
        segments=segments, segment_column=segment_column,
        segment_slack_m=(l0 / S)[segment_column], dashpots=dashpots)


def check_membrane_surface(surface, *, owner: str) -> None:
    """Validate a wrapping surface used as a membrane contact obstacle."""
    check_surface(surface, owner=owner)
    if surface.kind not in SURFACE_KINDS:
        raise ValueError(f"{owner}: unknown surface kind {surface.kind!r}")


@njit(cache=True)
def accumulate_membrane_forces(gp_x, gp_v, gp_f, tri_points, tri_dm_inv, tri_area, tri_mu,
                               tri_thickness, dash_points, dash_c, contact_point,
                               contact_surface, contact_k, s_kind, s_centre, s_axis, s_axes,
                               s_radius, s_radii, s_body, p, body_force, body_moment):
    """Ground-substance, dashpot and contact forces of all sheets.

    Parameters
    ----------
    gp_x, gp_v : (n_points, 3) float64, m and m/s, grid points, world
    gp_f : (n_points, 3) float64, N, accumulated (not zeroed here)
    tri_points : (n_tri, 3) int64; tri_dm_inv : (n_tri, 2, 2) 1/m;
    tri_area : (n_tri,) m^2; tri_mu : (n_tri,) Pa; tri_thickness : (n_tri,) m
    dash_points : (n_dash, 2) int64; dash_c : (n_dash,) N s/m
    contact_point, contact_surface : (n_contact,) int64; contact_k : (n_contact,) N/m
    s_kind ... s_radii : world surface arrays (see wrapping); s_body : (n_s,) int64
    p : (n_bodies, 3) float64, m, body origins (reaction moments are about them)
    body_force, body_moment : (n_bodies, 3) float64, N and N m, accumulated
    """
    F = np.empty((3, 2))
    for t in range(tri_points.shape[0]):
        i0, i1, i2 = tri_points[t, 0], tri_points[t, 1], tri_points[t, 2]
        for k in range(3):
            a = gp_x[i1, k] - gp_x[i0, k]
            b = gp_x[i2, k] - gp_x[i0, k]
            F[k, 0] = a * tri_dm_inv[t, 0, 0] + b * tri_dm_inv[t, 1, 0]
            F[k, 1] = a * tri_dm_inv[t, 0, 1] + b * tri_dm_inv[t, 1, 1]
        c00 = F[0, 0] * F[0, 0] + F[1, 0] * F[1, 0] + F[2, 0] * F[2, 0]
        c11 = F[0, 1] * F[0, 1] + F[1, 1] * F[1, 1] + F[2, 1] * F[2, 1]
        c01 = F[0, 0] * F[0, 1] + F[1, 0] * F[1, 1] + F[2, 0] * F[2, 1]
        det = max(c00 * c11 - c01 * c01, 1e-12)
        # S = mu (I - C^-1 / det C), C^-1 = adj(C) / det C
        mu = tri_mu[t]
        s00 = mu * (1.0 - c11 / (det * det))
        s11 = mu * (1.0 - c00 / (det * det))
        s01 = mu * (c01 / (det * det))
        vol = tri_area[t] * tri_thickness[t]
        for k in range(3):
            p0 = F[k, 0] * s00 + F[k, 1] * s01
            p1 = F[k, 0] * s01 + F[k, 1] * s11
            # H = -V P Dm^-T: forces on vertices 1 and 2
            h1 = -vol * (p0 * tri_dm_inv[t, 0, 0] + p1 * tri_dm_inv[t, 0, 1])
            h2 = -vol * (p0 * tri_dm_inv[t, 1, 0] + p1 * tri_dm_inv[t, 1, 1])
            gp_f[i1, k] += h1
            gp_f[i2, k] += h2
            gp_f[i0, k] -= h1 + h2
    for d in range(dash_points.shape[0]):
        a, b = dash_points[d, 0], dash_points[d, 1]
        c = dash_c[d]
        for k in range(3):
            f = c * (gp_v[b, k] - gp_v[a, k])
            gp_f[a, k] += f
            gp_f[b, k] -= f
    normal = np.empty(3)
    for q in range(contact_point.shape[0]):
        g = contact_point[q]
        s = contact_surface[q]
        depth = surface_penetration(s_kind[s], gp_x[g], s_centre[s], s_axis[s], s_axes[s],
                                    s_radius[s], s_radii[s], normal)
        if depth <= 0.0:
            continue
        fmag = contact_k[q] * depth
        b = s_body[s]
        for k in range(3):
            gp_f[g, k] += fmag * normal[k]
            body_force[b, k] -= fmag * normal[k]
        rx = gp_x[g, 0] - p[b, 0]
        ry = gp_x[g, 1] - p[b, 1]
        rz = gp_x[g, 2] - p[b, 2]
        fx, fy, fz = -fmag * normal[0], -fmag * normal[1], -fmag * normal[2]
        body_moment[b, 0] += ry * fz - rz * fy
        body_moment[b, 1] += rz * fx - rx * fz
        body_moment[b, 2] += rx * fy - ry * fx


@dataclass(frozen=True)
class MembraneRelaxation:
    """Result of :func:`relax_membrane`.

    Attributes
    ----------
    node_x_m : (n_nodes, 3) float64, m, relaxed node positions
    iterations : int
    max_residual_n : float, N, largest node force at the end
    converged : bool
    """

    node_x_m: np.ndarray
    iterations: int
    max_residual_n: float
    converged: bool


def relax_membrane(model, R_world_body: np.ndarray, p_world_body_m: np.ndarray, *,
                   node_x_m: np.ndarray | None = None, max_iterations: int = 20000,
                   force_tolerance_n: float = 1e-3) -> MembraneRelaxation:
    """Quasi-static equilibrium of the membrane nodes for fixed body poses.

    Dynamic relaxation: explicit central-difference steps of
    ``model.stable_time_step_s`` with the model's (mass-scaled) node masses
    and kinetic damping (all node velocities are zeroed whenever the total
    kinetic energy drops), until the largest node force is below
    ``force_tolerance_n``.

    Parameters
    ----------
    model : LigamentModel
    R_world_body : (n_bodies, 3, 3) float64
    p_world_body_m : (n_bodies, 3) float64, m
    node_x_m : (n_nodes, 3) float64, m, start (default ``model.node_x_m``)
    max_iterations : int
    force_tolerance_n : float, N

    Returns
    -------
    MembraneRelaxation
    """
    from .ligament import _check_pose, relax_nodes_kernel

    R, p = _check_pose(model, R_world_body, p_world_body_m)
    x = np.array(model.node_x_m if node_x_m is None else node_x_m, dtype=np.float64, order="C")
    if x.shape != (model.n_nodes, 3):
        raise ValueError(f"node_x_m: expected shape {(model.n_nodes, 3)}, got {x.shape}")
    if model.n_nodes == 0:
        return MembraneRelaxation(x, 0, 0.0, True)
    iterations, residual = relax_nodes_kernel(*model.kernel_args, R, p, x, model.node_mass_kg,
                                              float(model.stable_time_step_s),
                                              int(max_iterations), float(force_tolerance_n))
    return MembraneRelaxation(x, int(iterations), float(residual),
                              bool(residual < force_tolerance_n))
