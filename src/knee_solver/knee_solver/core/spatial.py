"""Rotations, unit quaternions, rotation vectors and rigid transforms.

Data form
---------
- Rotation matrix ``R``: (3, 3) float64, proper orthogonal; ``x_a = R_a_b @ x_b``.
- Unit quaternion ``q``: (4,) float64, scalar first ``(w, x, y, z)``; the
  quaternion and the matrix describe the same rotation (``q`` and ``-q`` are
  equal rotations; functions here return ``w >= 0`` where they choose).
- Rotation vector ``r``: (3,) float64, axis times angle in rad.
- Transform ``T_a_b``: (4, 4) float64, pose of frame b in frame a, so
  ``x_a = T_a_b @ [x_b, 1]``; composition ``T_a_c = T_a_b @ T_b_c``.

Every single-item function is a numba ``@njit(cache=True)`` kernel usable from
other kernels; it does no shape checking. Public batch helpers (``*_batch``)
validate shapes and loop over a leading axis.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .jit import noalloc

__all__ = [
    "skew",
    "axis_angle_matrix",
    "rotvec_to_matrix",
    "matrix_to_rotvec",
    "quat_to_matrix",
    "quat_to_matrix_into",
    "matrix_to_quat",
    "quat_multiply",
    "quat_conjugate",
    "quat_normalize",
    "rotvec_to_quat",
    "quat_to_rotvec",
    "quat_integrate",
    "quat_integrate_inplace",
    "make_transform",
    "invert_transform",
    "compose_transforms",
    "transform_points",
    "quat_to_matrix_batch",
    "matrix_to_quat_batch",
    "orthonormalize",
]

_SMALL_ANGLE_RAD = 1e-8


@njit(cache=True)
def skew(v):
    """Cross-product matrix: ``skew(v) @ u == cross(v, u)``.

    Parameters
    ----------
    v : (3,) float64

    Returns
    -------
    (3, 3) float64
    """
    out = np.zeros((3, 3))
    out[0, 1] = -v[2]
    out[0, 2] = v[1]
    out[1, 0] = v[2]
    out[1, 2] = -v[0]
    out[2, 0] = -v[1]
    out[2, 1] = v[0]
    return out


@njit(cache=True)
def axis_angle_matrix(axis, angle_rad):
    """Rotation by ``angle_rad`` about the unit vector ``axis`` (right hand).

    Parameters
    ----------
    axis : (3,) float64, unit
    angle_rad : float, rad

    Returns
    -------
    (3, 3) float64
    """
    c = np.cos(angle_rad)
    s = np.sin(angle_rad)
    x, y, z = axis[0], axis[1], axis[2]
    C = 1.0 - c
    R = np.empty((3, 3))
    R[0, 0] = c + x * x * C
    R[0, 1] = x * y * C - z * s
    R[0, 2] = x * z * C + y * s
    R[1, 0] = y * x * C + z * s
    R[1, 1] = c + y * y * C
    R[1, 2] = y * z * C - x * s
    R[2, 0] = z * x * C - y * s
    R[2, 1] = z * y * C + x * s
    R[2, 2] = c + z * z * C
    return R


@njit(cache=True)
def rotvec_to_matrix(r):
    """Rodrigues' formula: rotation vector (rad) to matrix.

    Parameters
    ----------
    r : (3,) float64, rad

    Returns
    -------
    (3, 3) float64
    """
    theta = np.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    if theta < _SMALL_ANGLE_RAD:
        K = skew(r)
        return np.eye(3) + K + 0.5 * (K @ K)
    axis = r / theta
    return axis_angle_matrix(axis, theta)


@njit(cache=True)
def matrix_to_quat(R):
    """Rotation matrix to unit quaternion ``(w, x, y, z)`` with ``w >= 0``.

    Shepperd's method (largest diagonal pivot), accurate at every angle.

    Parameters
    ----------
    R : (3, 3) float64

    Returns
    -------
    (4,) float64
    """
    q = np.empty(4)
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr >= R[0, 0] and tr >= R[1, 1] and tr >= R[2, 2]:
        s = np.sqrt(1.0 + tr) * 2.0
        q[0] = 0.25 * s
        q[1] = (R[2, 1] - R[1, 2]) / s
        q[2] = (R[0, 2] - R[2, 0]) / s
        q[3] = (R[1, 0] - R[0, 1]) / s
    elif R[0, 0] >= R[1, 1] and R[0, 0] >= R[2, 2]:
        s = np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2]) * 2.0
        q[0] = (R[2, 1] - R[1, 2]) / s
        q[1] = 0.25 * s
        q[2] = (R[0, 1] + R[1, 0]) / s
        q[3] = (R[0, 2] + R[2, 0]) / s
    elif R[1, 1] >= R[2, 2]:
        s = np.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2]) * 2.0
        q[0] = (R[0, 2] - R[2, 0]) / s
        q[1] = (R[0, 1] + R[1, 0]) / s
        q[2] = 0.25 * s
        q[3] = (R[1, 2] + R[2, 1]) / s
    else:
        s = np.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1]) * 2.0
        q[0] = (R[1, 0] - R[0, 1]) / s
        q[1] = (R[0, 2] + R[2, 0]) / s
        q[2] = (R[1, 2] + R[2, 1]) / s
        q[3] = 0.25 * s
    if q[0] < 0.0:
        q = -q
    return q / np.sqrt(np.sum(q * q))


@njit(cache=True)
def quat_to_matrix(q):
    """Unit quaternion ``(w, x, y, z)`` to rotation matrix.

    Parameters
    ----------
    q : (4,) float64, unit (not renormalized here)

    Returns
    -------
    (3, 3) float64
    """
    R = np.empty((3, 3))
    quat_to_matrix_into(q, R)
    return R


@noalloc
def quat_to_matrix_into(q, R):
    """:func:`quat_to_matrix` written into ``R`` (3, 3), no allocation."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    R[0, 0] = 1.0 - 2.0 * (y * y + z * z)
    R[0, 1] = 2.0 * (x * y - z * w)
    R[0, 2] = 2.0 * (x * z + y * w)
    R[1, 0] = 2.0 * (x * y + z * w)
    R[1, 1] = 1.0 - 2.0 * (x * x + z * z)
    R[1, 2] = 2.0 * (y * z - x * w)
    R[2, 0] = 2.0 * (x * z - y * w)
    R[2, 1] = 2.0 * (y * z + x * w)
    R[2, 2] = 1.0 - 2.0 * (x * x + y * y)


@njit(cache=True)
def quat_multiply(a, b):
    """Hamilton product ``a * b`` (rotation b first, then a).

    Parameters
    ----------
    a, b : (4,) float64

    Returns
    -------
    (4,) float64
    """
    out = np.empty(4)
    out[0] = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3]
    out[1] = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2]
    out[2] = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1]
    out[3] = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]
    return out


@njit(cache=True)
def quat_conjugate(q):
    """Conjugate (inverse of a unit quaternion).

    Parameters
    ----------
    q : (4,) float64

    Returns
    -------
    (4,) float64
    """
    out = np.empty(4)
    out[0] = q[0]
    out[1] = -q[1]
    out[2] = -q[2]
    out[3] = -q[3]
    return out


@njit(cache=True)
def quat_normalize(q):
    """Scale to unit norm.

    Parameters
    ----------
    q : (4,) float64, nonzero

    Returns
    -------
    (4,) float64
    """
    return q / np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])


@njit(cache=True)
def rotvec_to_quat(r):
    """Rotation vector (rad) to unit quaternion, exact (exponential map).

    Parameters
    ----------
    r : (3,) float64, rad

    Returns
    -------
    (4,) float64
    """
    theta = np.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    q = np.empty(4)
    half = 0.5 * theta
    if theta < _SMALL_ANGLE_RAD:
        # sin(t/2)/t = 1/2 - t^2/48 + ...
        k = 0.5 - theta * theta / 48.0
        q[0] = np.cos(half)
    else:
        k = np.sin(half) / theta
        q[0] = np.cos(half)
    q[1] = k * r[0]
    q[2] = k * r[1]
    q[3] = k * r[2]
    return q


@njit(cache=True)
def quat_to_rotvec(q):
    """Unit quaternion to rotation vector with angle in [0, pi] (rad).

    Parameters
    ----------
    q : (4,) float64, unit

    Returns
    -------
    (3,) float64, rad
    """
    w = q[0]
    v = q[1:].copy()
    if w < 0.0:
        w = -w
        v = -v
    s = np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if s < _SMALL_ANGLE_RAD:
        return 2.0 * v / max(w, 1e-300)
    angle = 2.0 * np.arctan2(s, w)
    return v * (angle / s)


@njit(cache=True)
def matrix_to_rotvec(R):
    """Matrix logarithm: rotation matrix to rotation vector (rad).

    Parameters
    ----------
    R : (3, 3) float64

    Returns
    -------
    (3,) float64, rad
    """
    return quat_to_rotvec(matrix_to_quat(R))


@njit(cache=True)
def quat_integrate(q, w_world_rad_per_s, dt_s):
    """Advance an orientation by a constant world-frame angular velocity.

    ``q_new = exp(dt w) * q``, renormalized; exact for constant ``w``.

    Parameters
    ----------
    q : (4,) float64, unit, body-to-world orientation
    w_world_rad_per_s : (3,) float64, rad/s, world frame
    dt_s : float, s

    Returns
    -------
    (4,) float64, unit
    """
    out = np.empty(4)
    for i in range(4):
        out[i] = q[i]
    quat_integrate_inplace(out, w_world_rad_per_s, dt_s)
    return out


@noalloc(error_model="numpy")
def quat_integrate_inplace(q, w_world_rad_per_s, dt_s):
    """:func:`quat_integrate` overwriting ``q``, no allocation.

    The same arithmetic in the same order as ``quat_normalize(quat_multiply(rotvec_to_quat(w dt), q))``,
    so both give bitwise the same quaternion (and NaN for a zero ``q``, as array division does).
    """
    r0 = w_world_rad_per_s[0] * dt_s
    r1 = w_world_rad_per_s[1] * dt_s
    r2 = w_world_rad_per_s[2] * dt_s
    theta = np.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
    half = 0.5 * theta
    if theta < _SMALL_ANGLE_RAD:
        k = 0.5 - theta * theta / 48.0
    else:
        k = np.sin(half) / theta
    a0 = np.cos(half)
    a1 = k * r0
    a2 = k * r1
    a3 = k * r2
    b0, b1, b2, b3 = q[0], q[1], q[2], q[3]
    o0 = a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3
    o1 = a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2
    o2 = a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1
    o3 = a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0
    norm = np.sqrt(o0 * o0 + o1 * o1 + o2 * o2 + o3 * o3)
    q[0] = o0 / norm
    q[1] = o1 / norm
    q[2] = o2 / norm
    q[3] = o3 / norm


@njit(cache=True)
def make_transform(R, p):
    """Homogeneous transform from rotation and translation.

    Parameters
    ----------
    R : (3, 3) float64
    p : (3,) float64, m

    Returns
    -------
    (4, 4) float64
    """
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


@njit(cache=True)
def invert_transform(T_a_b):
    """``T_b_a`` from ``T_a_b`` (uses the rotation transpose).

    Parameters
    ----------
    T_a_b : (4, 4) float64

    Returns
    -------
    (4, 4) float64
    """
    p = T_a_b[:3, 3].copy()
    T = np.eye(4)
    Rt = T_a_b[:3, :3].T.copy()
    T[:3, :3] = Rt
    T[:3, 3] = -(Rt @ p)
    return T


@njit(cache=True)
def compose_transforms(T_a_b, T_b_c):
    """``T_a_c = T_a_b @ T_b_c``.

    Parameters
    ----------
    T_a_b, T_b_c : (4, 4) float64

    Returns
    -------
    (4, 4) float64
    """
    return T_a_b @ T_b_c


@njit(cache=True)
def transform_points(T_a_b, x_b):
    """Map points from frame b to frame a.

    Parameters
    ----------
    T_a_b : (4, 4) float64
    x_b : (n, 3) float64, m

    Returns
    -------
    (n, 3) float64, m
    """
    R = T_a_b[:3, :3]
    p = T_a_b[:3, 3]
    out = np.empty_like(x_b)
    for i in range(x_b.shape[0]):
        for j in range(3):
            out[i, j] = p[j] + R[j, 0] * x_b[i, 0] + R[j, 1] * x_b[i, 1] + R[j, 2] * x_b[i, 2]
    return out


def orthonormalize(R: np.ndarray) -> np.ndarray:
    """Nearest rotation matrix (polar decomposition by SVD).

    Parameters
    ----------
    R : (..., 3, 3) float64

    Returns
    -------
    (..., 3, 3) float64, proper orthogonal
    """
    R = np.asarray(R, dtype=np.float64)
    u, _, vt = np.linalg.svd(R)
    d = np.sign(np.linalg.det(u @ vt))
    u = u.copy()
    u[..., :, 2] *= d[..., None]
    return np.ascontiguousarray(u @ vt)


def _check_batch(name: str, array, tail: tuple[int, ...]) -> np.ndarray:
    out = np.ascontiguousarray(array, dtype=np.float64)
    if out.ndim != len(tail) + 1 or out.shape[1:] != tail:
        raise ValueError(f"{name}: expected shape (n, {', '.join(map(str, tail))}), got {out.shape}")
    return out


@njit(cache=True)
def _quat_to_matrix_loop(q, out):
    for i in range(q.shape[0]):
        out[i] = quat_to_matrix(q[i])


@njit(cache=True)
def _matrix_to_quat_loop(R, out):
    for i in range(R.shape[0]):
        out[i] = matrix_to_quat(R[i])


def quat_to_matrix_batch(q: np.ndarray) -> np.ndarray:
    """Batch of quaternions to matrices.

    Parameters
    ----------
    q : (n, 4) float64, unit, ``(w, x, y, z)``

    Returns
    -------
    (n, 3, 3) float64
    """
    q = _check_batch("q", q, (4,))
    out = np.empty((q.shape[0], 3, 3))
    _quat_to_matrix_loop(q, out)
    return out


def matrix_to_quat_batch(R: np.ndarray) -> np.ndarray:
    """Batch of matrices to quaternions (``w >= 0``).

    Parameters
    ----------
    R : (n, 3, 3) float64

    Returns
    -------
    (n, 4) float64
    """
    R = _check_batch("R", R, (3, 3))
    out = np.empty((R.shape[0], 4))
    _matrix_to_quat_loop(R, out)
    return out
