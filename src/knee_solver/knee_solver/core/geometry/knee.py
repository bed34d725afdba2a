"""Implant, cartilage and bone meshes generated from :class:`KneeDimensions`.

Data form
---------
Meshes are ``(vertices, faces)``: (n, 3) float64 in metres (specimen frame,
right knee: x anterior, y medial, z superior) and (m, 3) int64 wound
counter-clockwise seen from outside. Every mesh is a closed two-manifold;
bone meshes may be several overlapping closed shells (inside = winding
number > 0.5).

Construction
------------
- Femoral articular solids (implant components and the natural femoral
  cartilage surface) are *radial sheets*: on a grid of sagittal ray angles
  ``phi`` (about an axis parallel to y through ``POLAR_CENTRE_XZ_M``,
  ``phi = 0`` pointing distal, positive anterior) and ML positions ``y``, the
  outer radius is the last exit of the ray from an implicit solid (J-curve
  condyles, trochlear flange and groove, intercondylar box or notch, cam),
  the inner radius the bone cuts. Where a ray crosses the box roof and the
  cam, the space between them is filled, so the cam becomes a ridge whose
  anterior face runs from the roof to the cam (the face the post meets).
- Tibial inserts, cartilage layers, menisci and patellar components are
  sheets over a parameter grid: an articular surface above a backing
  surface. Their articular faces are those whose outward normal points at
  the femur (+z for the tibial side, -x for the patellar side), which is how
  contact pairs select slave faces (``normal_z_min`` / ``normal_x_max``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .dimensions import KneeDimensions
from .primitives import (ellipsoid_solid, merge, sheet_solid, square_to_disc,
                         superellipse_ring, tube_solid)

POLAR_CENTRE_XZ_M = (-0.004, 0.007)
_R_SAMPLES_M = np.arange(0.0, 0.075, 0.00015)
_CUT_MIN_THICKNESS_M = 0.002
Mesh = tuple[np.ndarray, np.ndarray]


def _smoothstep(t):
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


# ---------------------------------------------------------------- radial sheets

@dataclass(frozen=True)
class RadialSheet:
    """Solid between two radii on a (phi, y) grid about a sagittal axis.

    Attributes
    ----------
    centre_xz_m : (2,) float, m, axis position (parallel to y)
    phi_rad : (n_phi,) float64, rad, ray angle from distal towards anterior
    y_m : (n_y,) float64, m
    r_out_m, r_in_m : (n_phi, n_y) float64, m
    """

    centre_xz_m: tuple[float, float]
    phi_rad: np.ndarray
    y_m: np.ndarray
    r_out_m: np.ndarray
    r_in_m: np.ndarray

    def _grid(self, r: np.ndarray) -> np.ndarray:
        p = self.phi_rad[:, None]
        x = self.centre_xz_m[0] + r * np.sin(p)
        z = self.centre_xz_m[1] - r * np.cos(p)
        y = np.broadcast_to(self.y_m[None, :], r.shape)
        return np.stack([x, y, z], axis=-1)

    def mesh(self) -> Mesh:
        return sheet_solid(self._grid(self.r_out_m), self._grid(self.r_in_m))

    def outer_points(self) -> np.ndarray:
        """(n_phi, n_y, 3) float64, m: the outer surface grid."""
        return self._grid(self.r_out_m)

    def contains(self, points_m: np.ndarray) -> np.ndarray:
        """(n,) bool: inside the sheet, with radii interpolated bilinearly."""
        p = np.asarray(points_m, dtype=np.float64)
        dx = p[:, 0] - self.centre_xz_m[0]
        dz = p[:, 2] - self.centre_xz_m[1]
        phi = np.arctan2(dx, -dz)
        r = np.hypot(dx, dz)
        ok = ((phi >= self.phi_rad[0]) & (phi <= self.phi_rad[-1])
              & (p[:, 1] >= self.y_m[0]) & (p[:, 1] <= self.y_m[-1]))
        r_out = _bilinear(self.phi_rad, self.y_m, self.r_out_m, phi, p[:, 1])
        r_in = _bilinear(self.phi_rad, self.y_m, self.r_in_m, phi, p[:, 1])
        return ok & (r <= r_out) & (r >= r_in)

    def front_x(self, y: float, z: float, x_from: float = 0.0, x_to: float = 0.08,
                step_m: float = 5e-5) -> float:
        """Largest x inside the sheet along the anterior line through (y, z), m."""
        xs = np.arange(x_from, x_to, step_m)
        pts = np.stack([xs, np.full_like(xs, y), np.full_like(xs, z)], 1)
        inside = np.flatnonzero(self.contains(pts))
        if len(inside) == 0:
            raise ValueError(f"no part of the sheet on the line y={y}, z={z}")
        return float(xs[inside[-1]])

    def lowest_z(self, x: np.ndarray, y: np.ndarray, z_from: float, z_to: float,
                 step_m: float = 5e-5) -> np.ndarray:
        """Height where a vertical line through (x, y) first enters the sheet from below."""
        zs = np.arange(z_from, z_to, step_m)
        out = np.full(x.shape, np.nan)
        flat_x, flat_y = x.ravel(), y.ravel()
        result = out.ravel()
        for i, z in enumerate(zs):
            pending = np.isnan(result)
            if not pending.any():
                break
            pts = np.stack([flat_x[pending], flat_y[pending], np.full(pending.sum(), z)], 1)
            hit = self.contains(pts)
            idx = np.flatnonzero(pending)[hit]
            result[idx] = z
        return result.reshape(x.shape)


def _bilinear(xs, ys, values, x, y):
    i = np.clip(np.searchsorted(xs, x) - 1, 0, len(xs) - 2)
    j = np.clip(np.searchsorted(ys, y) - 1, 0, len(ys) - 2)
    tx = np.clip((x - xs[i]) / (xs[i + 1] - xs[i]), 0.0, 1.0)
    ty = np.clip((y - ys[j]) / (ys[j + 1] - ys[j]), 0.0, 1.0)
    return ((1 - tx) * (1 - ty) * values[i, j] + tx * (1 - ty) * values[i + 1, j]
            + (1 - tx) * ty * values[i, j + 1] + tx * ty * values[i + 1, j + 1])


def _last_exit(field, centre, phi, y, r_samples):
    """Radius of the last inside-to-outside crossing of each ray (n_phi, n_y)."""
    P, Yg, R = np.meshgrid(phi, y, r_samples, indexing="ij")
    X = centre[0] + R * np.sin(P)
    Z = centre[1] - R * np.cos(P)
    F = field(X, Yg, Z)
    inside = F < 0.0
    crossing = inside[..., :-1] & ~inside[..., 1:]
    found = crossing.any(axis=-1)
    k = crossing.shape[-1] - 1 - np.argmax(crossing[..., ::-1], axis=-1)
    f0 = np.take_along_axis(F, k[..., None], -1)[..., 0]
    f1 = np.take_along_axis(F, k[..., None] + 1, -1)[..., 0]
    dr = r_samples[1] - r_samples[0]
    return np.where(found, r_samples[k] + dr * f0 / (f0 - f1), np.nan)


def _ray_polyline(centre, phi, polyline):
    """Distance along each ray to the first crossing of a 2D polyline (n_phi,)."""
    d = np.stack([np.sin(phi), -np.cos(phi)], 1)
    best = np.full(len(phi), np.inf)
    c = np.asarray(centre)
    for a, b in zip(polyline[:-1], polyline[1:]):
        e = np.asarray(b) - np.asarray(a)
        # Solve c + t d = a + s e.
        den = d[:, 0] * (-e[1]) - d[:, 1] * (-e[0])
        rhs = np.asarray(a) - c
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (rhs[0] * (-e[1]) - rhs[1] * (-e[0])) / den
            s = (d[:, 0] * rhs[1] - d[:, 1] * rhs[0]) / den
        ok = (np.abs(den) > 1e-12) & (s >= 0) & (s <= 1) & (t > 0)
        best = np.where(ok & (t < best), t, best)
    return best


def femoral_field(dims: KneeDimensions, design: str, offset_m: float = 0.0):
    """Implicit function (negative inside) of a femoral articular solid.

    Parameters
    ----------
    dims : KneeDimensions
    design : 'ps' | 'cr' | 'natural'
    offset_m : float, m, moves the surface inwards (bone under cartilage)

    Returns
    -------
    callable (x, y, z) -> array, m (approximate signed distance)
    """
    cp = np.array(dims.posterior_centre_xz_m)
    cd = np.array(dims.distal_centre_xz_m)
    rp, rd = dims.posterior_radius_m, dims.distal_radius_m
    t = dims.jcurve_transition_rad
    n_line = np.array([math.cos(t), math.sin(t)])      # anterior side of the arc split
    tan_tilt = math.tan(dims.flange_tilt_rad)
    ys = (dims.condyle_y_m, -dims.condyle_y_m)
    x_pc = (dims.posterior_centre_xz_m[0] - dims.posterior_radius_m
            + dims.femoral_thickness_posterior_m)
    rc = dims.condyle_coronal_radius_m if design != "natural" else 0.025
    if design == "ps":
        notch = (dims.box_width_m, dims.box_roof_z_m, dims.box_front_x_m)
    elif design == "cr":
        notch = (dims.cr_notch_width_m, dims.cr_notch_roof_z_m, dims.cr_notch_front_x_m)
    elif design == "natural":
        notch = (dims.natural_notch_width_m, dims.natural_notch_roof_z_m,
                 dims.natural_notch_front_x_m)
    else:
        raise ValueError(f"unknown femoral design {design!r}")

    def field(x, y, z):
        sd_p = np.hypot(x - cp[0], z - cp[1]) - rp
        sd_d = np.maximum(np.hypot(x - cd[0], z - cd[1]) - rd,
                          -((x - cp[0]) * n_line[0] + (z - cp[1]) * n_line[1]))
        x_f = cd[0] + rd - tan_tilt * (z - cd[1])
        sd_f = np.maximum.reduce([x - x_f, cd[1] - z, cd[0] - x])
        sd_j = np.minimum.reduce([sd_p, sd_d, sd_f])
        coronal = np.minimum((y - ys[0]) ** 2, (y - ys[1]) ** 2) / (2.0 * rc)
        groove = (dims.trochlear_groove_depth_m
                  * np.exp(-0.5 * ((y - dims.trochlear_groove_y_m)
                                   / dims.trochlear_groove_sigma_m) ** 2)
                  - dims.lateral_facet_lift_m * 0.5
                  * (1.0 + np.tanh((dims.trochlear_groove_y_m - y) / 0.004))
                  + np.maximum(0.0, np.abs(y) - 0.028) ** 2 / (2.0 * 0.006))
        psi = np.degrees(np.arctan2(x - cd[0], -(z - cd[1])))
        w = _smoothstep((psi - 20.0) / 40.0)
        f = sd_j + (1.0 - w) * coronal + w * groove + offset_m
        width, roof, front = notch
        sd_notch = np.maximum.reduce([z - roof, x - front, np.abs(y) - 0.5 * width])
        f = np.maximum(f, -(sd_notch - offset_m))
        # Bone (or box) above the notch roof between the posterior cut and the
        # notch front, so rays in the notch leave the solid at the roof.
        core = np.maximum.reduce([roof + offset_m - z, x_pc + offset_m - x,
                                  x - front - offset_m,
                                  np.abs(y) - 0.5 * width - offset_m - 0.001])
        f = np.minimum(f, core)
        if design == "ps":
            cam = np.maximum(np.hypot(x - dims.cam_centre_xz_m[0], z - dims.cam_centre_xz_m[1])
                             - dims.cam_radius_m, np.abs(y) - 0.5 * width - 0.001)
            f = np.minimum(f, cam)
        return f

    return field


def _femoral_cut_polyline(dims: KneeDimensions):
    """Bone-side cuts of a femoral component: anterior, chamfers, distal, posterior."""
    cd = dims.distal_centre_xz_m
    x_front = cd[0] + dims.distal_radius_m
    tan_tilt = math.tan(dims.flange_tilt_rad)

    def x_ac(z):
        return x_front - tan_tilt * (z - cd[1]) - dims.femoral_thickness_anterior_m

    z_dc = dims.joint_line_z_m + dims.femoral_thickness_distal_m
    x_pc = (dims.posterior_centre_xz_m[0] - dims.posterior_radius_m
            + dims.femoral_thickness_posterior_m)
    return [(x_ac(0.08), 0.08), (x_ac(0.002), 0.002), (0.018, z_dc), (-0.006, z_dc),
            (x_pc, 0.0), (x_pc, 0.08)]


def femoral_sheet(dims: KneeDimensions, design: str, *, offset_m: float = 0.0,
                  n_phi: int = 72, n_y: int = 45,
                  depth_m: float | None = None) -> RadialSheet:
    """Radial sheet of a femoral component ('ps', 'cr') or natural surface.

    For implants the inner surface follows the bone cuts; for the natural
    knee (``depth_m`` given) it lies ``depth_m`` inside the outer surface.
    """
    centre = POLAR_CENTRE_XZ_M
    field = femoral_field(dims, design, offset_m)
    # Angular range: from the posterior condyle tip to the flange top.
    cd = dims.distal_centre_xz_m
    x_top = cd[0] + dims.distal_radius_m - math.tan(dims.flange_tilt_rad) * (
        dims.flange_top_z_m - cd[1]) - offset_m
    phi_max = math.atan2(x_top - centre[0], -(dims.flange_top_z_m - centre[1]))
    cut = _femoral_cut_polyline(dims)
    probe = np.radians(np.arange(-120.0, 0.0, 0.25))
    r_probe = _last_exit(field, centre, probe, np.array([dims.condyle_y_m]), _R_SAMPLES_M)[:, 0]
    thick = r_probe - _ray_polyline(centre, probe, cut)
    thin = np.flatnonzero(~(thick >= 0.003))
    phi_min = probe[thin[-1] + 1] if len(thin) else probe[0]
    phi = np.linspace(phi_min, phi_max, n_phi)
    half = 0.5 * dims.femoral_width_m
    y = np.linspace(-half, half, n_y)
    r_out = _last_exit(field, centre, phi, y, _R_SAMPLES_M)
    if not np.all(np.isfinite(r_out)):
        raise ValueError("a femoral ray never leaves the solid; check the dimensions")
    if depth_m is None:
        r_cut = _ray_polyline(centre, phi, cut)[:, None]
        r_in = np.minimum(r_cut, r_out - _CUT_MIN_THICKNESS_M)
    else:
        r_in = np.maximum(r_out - depth_m, 0.3 * r_out)
    return RadialSheet(centre, phi, y, r_out, r_in)


# ---------------------------------------------------------------- tibial side

def _insert_outline(dims: KneeDimensions, u, v, *, pcl_notch: bool):
    a = 0.5 * dims.insert_ap_depth_m
    b = 0.5 * dims.insert_ml_width_m
    su, sv = square_to_disc(u, v, squareness=0.55)
    x = dims.insert_centre_x_m + a * su
    if pcl_notch:
        # Posterior cut-out for the retained PCL, 8 mm deep and ~16 mm wide.
        x = x + np.where(u < 0, -u, 0.0) * 0.008 * np.exp(-0.5 * (b * sv / 0.006) ** 2)
    return x, b * sv


def insert_top_z(dims: KneeDimensions, design: str, x, y):
    """Articular height of a tibial insert (before seating), m."""
    z0 = dims.joint_line_z_m
    xd = dims.distal_centre_xz_m[0]
    rs = dims.insert_sagittal_radius_m if design == "ps" else dims.cr_insert_sagittal_radius_m
    rcor = dims.insert_coronal_radius_m
    dish = np.minimum(
        (y - dims.condyle_y_m) ** 2, (y + dims.condyle_y_m) ** 2) / (2.0 * rcor)
    z = z0 + np.minimum((x - xd) ** 2 / (2.0 * rs) + dish, dims.insert_rim_height_m)
    if design == "ps":
        hx, hy, rr = 0.5 * dims.post_length_m, 0.5 * dims.post_width_m, 0.003
        qx = np.abs(x - dims.post_centre_x_m) - (hx - rr)
        qy = np.abs(y) - (hy - rr)
        sdf = np.hypot(np.maximum(qx, 0), np.maximum(qy, 0)) + np.minimum(
            np.maximum(qx, qy), 0) - rr
        s = np.clip(0.5 - sdf / 0.0015, 0.0, 1.0)
        z = np.maximum(z, z0 + dims.post_height_m * s)
    return z


def tibial_insert(dims: KneeDimensions, design: str, n_u: int = 40, n_v: int = 56) -> Mesh:
    """Tibial insert: dished medial and lateral surfaces (PS: central post)."""
    u, v = np.meshgrid(np.linspace(-1, 1, n_u), np.linspace(-1, 1, n_v), indexing="ij")
    x, y = _insert_outline(dims, u, v, pcl_notch=(design == "cr"))
    top = insert_top_z(dims, design, x, y)
    bottom = np.full_like(top, dims.joint_line_z_m - dims.insert_thickness_m)
    return sheet_solid(np.stack([x, y, top], -1), np.stack([x, y, bottom], -1))


def tibial_cartilage(dims: KneeDimensions, n_u: int = 40, n_v: int = 56) -> Mesh:
    """Natural tibial plateau cartilage: concave medial, flatter lateral, eminence."""
    u, v = np.meshgrid(np.linspace(-1, 1, n_u), np.linspace(-1, 1, n_v), indexing="ij")
    x, y = _insert_outline(dims, u, v, pcl_notch=False)
    top = natural_plateau_z(dims, x, y)
    return sheet_solid(np.stack([x, y, top], -1),
                       np.stack([x, y, top - dims.cartilage_thickness_m - 0.0005], -1))


def natural_plateau_z(dims: KneeDimensions, x, y):
    """Natural tibial articular (cartilage) surface height, m."""
    z0 = dims.joint_line_z_m
    xd = dims.distal_centre_xz_m[0]
    yc = dims.condyle_y_m
    medial = (x - xd) ** 2 / (2 * 0.080) + (y - yc) ** 2 / (2 * 0.035)
    lateral = (y + yc) ** 2 / (2 * 0.045) - (x - xd) ** 2 / (2 * 0.200)
    z = z0 + np.minimum(medial, lateral)
    eminence = 0.005 * np.exp(-0.5 * (y / 0.004) ** 2) * np.exp(-0.5 * (x / 0.010) ** 2)
    return np.maximum(z, z0 + eminence)


def meniscus(dims: KneeDimensions, side: str, femur: RadialSheet,
             n_s: int = 36, n_t: int = 8) -> Mesh:
    """C-shaped meniscal wedge on the plateau periphery, its top 0.3 mm below the femur.

    ``side`` is 'medial' (+y) or 'lateral' (-y).
    """
    sign = 1.0 if side == "medial" else -1.0
    yc = sign * dims.condyle_y_m
    xc = dims.distal_centre_xz_m[0] - 0.002
    ax, ay = (0.022, 0.015) if side == "medial" else (0.019, 0.015)
    opening = math.radians(70.0 if side == "medial" else 40.0)
    # Arc around the compartment centre, open towards the intercondylar region.
    open_angle = -sign * math.pi / 2
    s = np.linspace(open_angle + opening / 2, open_angle + 2 * math.pi - opening / 2, n_s)
    t = np.linspace(0.0, 1.0, n_t)
    S, T = np.meshgrid(s, t, indexing="ij")
    rim = 0.60 + 0.40 * T                       # inner rim at 60% of the outer size
    x = xc + ax * rim * np.cos(S)
    y = yc + ay * rim * np.sin(S)
    bottom = natural_plateau_z(dims, x, y) - 0.0002
    # Lowest femoral surface over a 1 mm neighbourhood, so facets between grid
    # points cannot cut into steep parts of the femur (notch walls, edges).
    femoral = np.full(x.shape, np.inf)
    for ox, oy in ((0, 0), (0.001, 0), (-0.001, 0), (0, 0.001), (0, -0.001)):
        z = femur.lowest_z(x + ox, y + oy, dims.joint_line_z_m - 0.004,
                           dims.joint_line_z_m + 0.02)
        femoral = np.minimum(femoral, np.where(np.isnan(z), np.inf, z))
    height = 0.0006 + (dims.meniscus_height_m - 0.0006) * _smoothstep(T)
    top = np.minimum(bottom + height, femoral - 0.0003)
    top = np.maximum(top, bottom + 0.0004)
    return sheet_solid(np.stack([x, y, top], -1), np.stack([x, y, bottom], -1))


# ---------------------------------------------------------------- patellar side

def _disc_grid(n: int, half_y: float, half_z: float, squareness: float = 0.0):
    u, v = np.meshgrid(np.linspace(-1, 1, n), np.linspace(-1, 1, n), indexing="ij")
    su, sv = square_to_disc(u, v, squareness)
    return su * half_y, sv * half_z, np.sqrt(np.clip(su * su + sv * sv, 0.0, 1.0))


def domed_button(dims: KneeDimensions, centre_y: float, centre_z: float, base_x: float,
                 n: int = 30) -> Mesh:
    """Domed (spherical cap) patellar button; base plane at x = base_x, dome towards -x."""
    a = 0.5 * dims.button_diameter_m
    rim = 0.001
    h = dims.button_dome_height_m - rim
    rs = (a * a + h * h) / (2.0 * h)
    dy, dz, _ = _disc_grid(n, a, a)
    rho2 = dy * dy + dz * dz
    cap = np.sqrt(np.maximum(rs * rs - rho2, 0.0)) - (rs - h)
    art = np.stack([base_x - rim - np.maximum(cap, 0.0), centre_y + dy, centre_z + dz], -1)
    back = np.stack([np.full_like(dy, base_x), centre_y + dy, centre_z + dz], -1)
    return sheet_solid(art, back)


def anatomic_facets_height(dims: KneeDimensions, dy, dz, *, ridge_y, lateral_rad, medial_rad,
                           is_radius_m):
    """Height above the base plane of a two-facet (ridge) patellar surface."""
    d = dy - ridge_y
    soft = np.sqrt(d * d + 0.0015 ** 2)
    slope = np.where(d < 0, math.tan(lateral_rad), math.tan(medial_rad))
    return -slope * soft - dz * dz / (2.0 * is_radius_m)


def anatomic_button(dims: KneeDimensions, centre_y: float, centre_z: float, base_x: float,
                    n: int = 32) -> Mesh:
    """Asymmetric anatomic patellar component: medialised ridge, long lateral facet."""
    hy, hz = 0.5 * dims.anatomic_ml_m, 0.5 * dims.anatomic_is_m
    dy, dz, _ = _disc_grid(n, hy, hz)
    rim = 0.001
    shape = anatomic_facets_height(dims, dy, dz, ridge_y=dims.anatomic_ridge_y_m,
                                   lateral_rad=dims.anatomic_lateral_facet_rad,
                                   medial_rad=dims.anatomic_medial_facet_rad,
                                   is_radius_m=0.040)
    shape = shape - shape.min()
    height = rim + np.minimum(shape, dims.button_dome_height_m - rim)
    art = np.stack([base_x - height, centre_y + dy, centre_z + dz], -1)
    back = np.stack([np.full_like(dy, base_x), centre_y + dy, centre_z + dz], -1)
    return sheet_solid(art, back)


def patella_bone(dims: KneeDimensions, centre_y: float, centre_z: float, base_x: float,
                 *, natural: bool, n: int = 28) -> Mesh:
    """Patella bone. Resected: flat cut at base_x; natural: facets under the cartilage."""
    hy, hz = 0.5 * dims.patella_ml_m, 0.5 * dims.patella_is_m
    dy, dz, rho = _disc_grid(n, hy, hz)
    if natural:
        thickness = dims.patella_natural_thickness_m
        back_shape = natural_patella_surface(dims, dy, dz) + dims.cartilage_thickness_m
        back_x = base_x + back_shape
        front_x = base_x + thickness * (0.35 + 0.65 * np.sqrt(1.0 - 0.9 * rho ** 2))
    else:
        thickness = dims.patella_resected_thickness_m
        back_x = np.full_like(dy, base_x)
        front_x = base_x + np.maximum(thickness * np.sqrt(1.0 - 0.85 * rho ** 2), 0.003)
    front = np.stack([front_x, centre_y + dy, centre_z + dz], -1)
    back = np.stack([back_x, centre_y + dy, centre_z + dz], -1)
    return sheet_solid(front, back)


def natural_patella_surface(dims: KneeDimensions, dy, dz):
    """x offset (<= 0, towards the femur) of the natural patellar cartilage surface."""
    kw = dict(ridge_y=0.002, lateral_rad=math.radians(22.0), medial_rad=math.radians(28.0),
              is_radius_m=0.045)
    shape = anatomic_facets_height(dims, dy, dz, **kw)
    # the height is measured from its lowest point on the whole patellar outline, so the
    # cartilage and the bone under it (different grids) agree on the surface
    ry, rz, _ = _disc_grid(41, 0.5 * dims.patella_ml_m, 0.5 * dims.patella_is_m)
    low = float(anatomic_facets_height(dims, ry, rz, **kw).min())
    return -(shape - low) * 0.9 - 0.0005


def patellar_cartilage(dims: KneeDimensions, centre_y: float, centre_z: float,
                       base_x: float, n: int = 28) -> Mesh:
    """Natural patellar cartilage layer on the posterior patella.

    It covers the articular part of the patella (``patella_articular_*``): nearly its whole
    width and the proximal part of its height, up to ``patella_articular_top_rim_m`` below the
    superior pole; the distal apex, where the patellar tendon arises, is left bare.
    """
    hy = 0.5 * dims.patella_ml_m * dims.patella_articular_ml_fraction
    hz = 0.5 * dims.patella_is_m * dims.patella_articular_is_fraction
    dy, dz, _ = _disc_grid(n, hy, hz)
    dz = dz + (0.5 * dims.patella_is_m - dims.patella_articular_top_rim_m - hz)
    art_x = base_x + natural_patella_surface(dims, dy, dz)
    art = np.stack([art_x, centre_y + dy, centre_z + dz], -1)
    back = np.stack([art_x + dims.cartilage_thickness_m + 0.0005, centre_y + dy,
                     centre_z + dz], -1)
    return sheet_solid(art, back)


# ---------------------------------------------------------------- bones

def _loft(table, n_around: int = 48, n_per_segment: int = 4) -> Mesh:
    """Tube through superellipse rings interpolated from a control table.

    table rows: (z, cx, ant, post, med, lat, exponent), z increasing.
    """
    table = np.asarray(table, dtype=np.float64)
    zs = []
    for z0, z1 in zip(table[:-1, 0], table[1:, 0]):
        zs.extend(np.linspace(z0, z1, n_per_segment, endpoint=False))
    zs.append(table[-1, 0])
    rings = []
    for z in zs:
        row = [np.interp(z, table[:, 0], table[:, k]) for k in range(7)]
        rings.append(superellipse_ring((row[1], 0.0), row[2:6], row[6], n_around, z))
    return tube_solid(np.array(rings))


def femur_bone(dims: KneeDimensions, *, natural: bool, condyles: RadialSheet | None) -> Mesh:
    """Distal femur to ``fixture_offset_m`` above the joint line.

    Implanted: the metaphysis fills the component's bone cuts. Natural: the
    condylar bone (``condyles``, a sheet under the cartilage) is added as an
    overlapping shell.
    """
    j = dims.joint_line_z_m
    top = j + dims.fixture_offset_m
    e = dims.epicondylar_half_width_m
    r = dims.femur_shaft_radius_m
    z_dc = j + dims.femoral_thickness_distal_m
    table = [
        (z_dc + 0.001, 0.008, 0.022, 0.021, 0.031, 0.031, 4.0),
        (-0.002, 0.008, 0.024, 0.023, e, e, 3.0),
        (0.016, 0.008, 0.024, 0.023, e, e, 3.0),
        (0.035, 0.006, 0.026, 0.020, 0.032, 0.030, 2.6),
        (0.070, 0.002, r + 0.002, r + 0.002, r + 0.004, r + 0.003, 2.2),
        (0.100, 0.0, r, r, r, r, 2.0),
        (top, 0.0, r, r, r, r, 2.0),
    ]
    if natural:
        # Start above the notch roof, inside the condylar bone shell.
        table[:3] = [(dims.natural_notch_roof_z_m + 0.003, 0.006, 0.022, 0.016, 0.030, 0.030,
                      3.0),
                     (0.016, 0.008, 0.024, 0.021, e, e, 3.0)]
    shaft = _loft(table)
    if condyles is None:
        return shaft
    return merge(shaft, condyles.mesh())


def tibia_bone(dims: KneeDimensions, *, top_z: float, natural: bool) -> Mesh:
    """Proximal tibia (with a fibular head and shaft) to ``fixture_offset_m`` below the joint line."""
    j = dims.joint_line_z_m
    bottom = j - dims.fixture_offset_m
    a = 0.5 * dims.insert_ap_depth_m - 0.001
    b = 0.5 * dims.insert_ml_width_m - 0.001
    cx = dims.insert_centre_x_m
    ml, ap = dims.tibia_shaft_half_ml_m, dims.tibia_shaft_half_ap_m
    table = [
        (bottom, 0.002, ap, ap, ml, ml, 2.0),
        (j - 0.090, 0.002, ap, ap, ml, ml, 2.0),
        (j - 0.050, 0.003, ap + 0.018, ap + 0.002, ml + 0.006, ml + 0.006, 2.2),
        (j - 0.028, cx + 0.002, a + 0.008, a - 0.002, b - 0.002, b - 0.002, 2.6),
        (top_z, cx, a, a, b, b, 3.2),
    ]
    tibia = _loft(table)
    head = ellipsoid_solid((-0.016, -0.036, j - 0.030), (0.010, 0.010, 0.012))
    shaft_rings = np.array([superellipse_ring((-0.017, -0.037), (0.007, 0.007, 0.007, 0.007),
                                              2.0, 16, z)
                            for z in np.linspace(bottom, j - 0.032, 6)])
    fibula_shaft = tube_solid(shaft_rings)
    return merge(tibia, head, fibula_shaft)


def tibia_plateau_bone(dims: KneeDimensions, n_u: int = 30, n_v: int = 40) -> Mesh:
    """Natural proximal tibial bone block whose top follows the plateau under the cartilage."""
    u, v = np.meshgrid(np.linspace(-1, 1, n_u), np.linspace(-1, 1, n_v), indexing="ij")
    x, y = _insert_outline(dims, u, v, pcl_notch=False)
    top = natural_plateau_z(dims, x, y) - dims.cartilage_thickness_m
    bottom = np.full_like(top, dims.joint_line_z_m - 0.020)
    return sheet_solid(np.stack([x, y, top], -1), np.stack([x, y, bottom], -1))


# ---------------------------------------------------------------- seating

def seat_offset(contains, points: np.ndarray, direction: np.ndarray, *,
                search_m: float = 0.01, tol_m: float = 1e-6) -> float:
    """Translation along ``direction`` that makes ``points`` just touch a solid.

    Returns the smallest shift ``s`` in [-search_m, search_m] such that
    ``points + s * direction`` lie outside (``contains`` false), found by
    bisection; i.e. the position of first contact when moving against
    ``direction``.
    """
    d = np.asarray(direction, dtype=np.float64)
    lo, hi = -search_m, search_m
    if contains(points + hi * d).any():
        raise ValueError("points still inside the solid at the end of the search range")
    if not contains(points + lo * d).any():
        raise ValueError("points never overlap the solid within the search range")
    while hi - lo > tol_m:
        mid = 0.5 * (lo + hi)
        if contains(points + mid * d).any():
            lo = mid
        else:
            hi = mid
    return hi
