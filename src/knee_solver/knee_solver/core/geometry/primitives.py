"""Watertight solids built from structured point grids.

Data form
---------
- grids: (n_u, n_v, 3) float64, m, two surfaces sampled on the same
  (u, v) parameter grid;
- rings: (n_rings, n_around, 3) float64, m, closed loops along a path.

Every builder returns ``(vertices, faces)``: (n, 3) float64 and (m, 3) int64,
faces counter-clockwise seen from outside (positive enclosed volume). The
meshes are closed two-manifolds by construction (each edge is shared by
exactly two faces) provided the two surfaces of a sheet do not touch.
"""

from __future__ import annotations

import numpy as np


def _grid_faces(n_u: int, n_v: int, offset: int) -> np.ndarray:
    idx = np.arange(n_u * n_v).reshape(n_u, n_v) + offset
    p00 = idx[:-1, :-1].ravel()
    p10 = idx[1:, :-1].ravel()
    p11 = idx[1:, 1:].ravel()
    p01 = idx[:-1, 1:].ravel()
    return np.concatenate([np.stack([p00, p10, p11], 1), np.stack([p00, p11, p01], 1)])


def _boundary_loop(n_u: int, n_v: int) -> np.ndarray:
    """Grid indices of the boundary in the direction the grid faces traverse it."""
    idx = np.arange(n_u * n_v).reshape(n_u, n_v)
    return np.concatenate([idx[:, 0], idx[-1, 1:], idx[-2::-1, -1], idx[0, -2:0:-1]])


def signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Enclosed volume, m^3, positive when faces wind counter-clockwise outside."""
    tri = vertices[faces]
    return float(np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6.0)


def _oriented(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    vertices = np.ascontiguousarray(vertices, dtype=np.float64)
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    if signed_volume(vertices, faces) < 0:
        faces = np.ascontiguousarray(faces[:, ::-1])
    return vertices, faces


def sheet_solid(outer: np.ndarray, inner: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Closed solid between two grid surfaces joined by side walls.

    Parameters
    ----------
    outer, inner : (n_u, n_v, 3) float64, m
        The two faces of the sheet on one parameter grid; the walls join
        their four boundary curves.

    Returns
    -------
    vertices : (2 n_u n_v, 3) float64, m
    faces : (m, 3) int64
    """
    n_u, n_v, _ = outer.shape
    if inner.shape != outer.shape:
        raise ValueError("outer and inner grids must have the same shape")
    n = n_u * n_v
    vertices = np.concatenate([outer.reshape(-1, 3), inner.reshape(-1, 3)])
    top = _grid_faces(n_u, n_v, 0)
    bottom = _grid_faces(n_u, n_v, n)[:, ::-1]
    loop = _boundary_loop(n_u, n_v)
    a = loop
    b = np.roll(loop, -1)
    walls = np.concatenate([np.stack([b, a, a + n], 1), np.stack([b, a + n, b + n], 1)])
    return _oriented(vertices, np.concatenate([top, bottom, walls]))


def tube_solid(rings: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Closed solid through a sequence of closed rings, capped by fans.

    Parameters
    ----------
    rings : (n_rings, n_around, 3) float64, m
        Each ring a closed loop (first point not repeated); the caps are fans
        to the centroids of the first and last rings.

    Returns
    -------
    vertices : (n_rings n_around + 2, 3) float64, m
    faces : (m, 3) int64
    """
    n_r, n_a, _ = rings.shape
    vertices = np.concatenate([rings.reshape(-1, 3), rings[0].mean(0, keepdims=True),
                               rings[-1].mean(0, keepdims=True)])
    idx = np.arange(n_r * n_a).reshape(n_r, n_a)
    nxt = np.roll(idx, -1, axis=1)
    p00, p01 = idx[:-1].ravel(), nxt[:-1].ravel()
    p10, p11 = idx[1:].ravel(), nxt[1:].ravel()
    side = np.concatenate([np.stack([p00, p01, p11], 1), np.stack([p00, p11, p10], 1)])
    c0, c1 = n_r * n_a, n_r * n_a + 1
    cap0 = np.stack([np.full(n_a, c0), idx[0, (np.arange(n_a) + 1) % n_a], idx[0]], 1)
    cap1 = np.stack([np.full(n_a, c1), idx[-1], idx[-1, (np.arange(n_a) + 1) % n_a]], 1)
    return _oriented(vertices, np.concatenate([side, cap0, cap1]))


def square_to_disc(u: np.ndarray, v: np.ndarray, squareness: float = 0.0):
    """Map the square [-1, 1]^2 onto a rounded outline.

    ``squareness = 0`` gives the unit disc (elliptical grid mapping),
    ``squareness = 1`` leaves the square; values between give rounded
    rectangles. Returns the mapped (u, v).
    """
    k = 0.5 * (1.0 - squareness)
    return u * np.sqrt(1.0 - k * v * v), v * np.sqrt(1.0 - k * u * u)


def superellipse_ring(centre_xy, half_sizes, exponent: float, n_around: int,
                      z: float) -> np.ndarray:
    """Closed superellipse loop at height z.

    Parameters
    ----------
    centre_xy : (2,) float64, m
    half_sizes : (4,) float64, m, half extents towards +x, -x, +y, -y
    exponent : float, 2 = ellipse, larger = boxier
    n_around : int
    z : float, m

    Returns
    -------
    (n_around, 3) float64, m, counter-clockwise seen from +z
    """
    t = 2.0 * np.pi * np.arange(n_around) / n_around
    c, s = np.cos(t), np.sin(t)
    ax = np.where(c >= 0, half_sizes[0], half_sizes[1])
    ay = np.where(s >= 0, half_sizes[2], half_sizes[3])
    e = 2.0 / exponent
    x = centre_xy[0] + ax * np.sign(c) * np.abs(c) ** e
    y = centre_xy[1] + ay * np.sign(s) * np.abs(s) ** e
    return np.stack([x, y, np.full(n_around, z)], 1)


def ellipsoid_solid(centre, radii, n_lat: int = 16, n_lon: int = 24) -> tuple[np.ndarray, np.ndarray]:
    """Closed ellipsoid with axes along x, y, z (rings along z, polar caps)."""
    theta = np.linspace(0.0, np.pi, n_lat + 2)[1:-1]
    rings = []
    for th in theta[::-1]:
        phi = 2.0 * np.pi * np.arange(n_lon) / n_lon
        rings.append(np.stack([centre[0] + radii[0] * np.sin(th) * np.cos(phi),
                               centre[1] + radii[1] * np.sin(th) * np.sin(phi),
                               np.full(n_lon, centre[2] + radii[2] * np.cos(th))], 1))
    vertices, faces = tube_solid(np.array(rings))
    # Move the fan centres onto the poles so the caps close the ellipsoid.
    vertices[-2] = [centre[0], centre[1], centre[2] - radii[2]]
    vertices[-1] = [centre[0], centre[1], centre[2] + radii[2]]
    return _oriented(vertices, faces)


def merge(*parts: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Concatenate closed shells into one mesh (shells may overlap).

    Inside the result means winding number > 0.5, i.e. inside any shell.
    """
    vertices, faces, offset = [], [], 0
    for v, f in parts:
        vertices.append(v)
        faces.append(f + offset)
        offset += len(v)
    return np.concatenate(vertices), np.concatenate(faces)


def mirror_y(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mirror a mesh through the x-z plane, reversing winding to stay outward."""
    mirrored = np.array(vertices, dtype=np.float64)
    mirrored[:, 1] *= -1.0
    return mirrored, np.ascontiguousarray(np.asarray(faces)[:, ::-1])
