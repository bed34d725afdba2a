"""Grood & Suntay (1983) joint coordinate system for the knee.

Anatomical frames
-----------------
Every anatomical frame is built from digitized landmarks (body coordinates,
m) with REP 103 axes for *both* sides: x anterior, y to the subject's left,
z superior, right handed. Side enters only through which landmark lies on
the left: for a right knee the medial landmark is on the left (+y), for a
left knee the lateral one is.

- femur: origin at the midpoint of the epicondyles; y along the
  epicondylar axis (toward the subject's left); z toward the hip centre,
  made orthogonal to y; x = y x z.
- tibia: origin at the midpoint of the plateau points; z from the ankle
  centre to that midpoint; y along the plateau axis (toward the left),
  made orthogonal to z; x = y x z.
- patella: origin at the centroid of its four landmarks; z from the
  inferior to the superior pole; y along the border axis (toward the left),
  made orthogonal to z; x = y x z.

Joint coordinates
-----------------
For a reference body A (femur) and a moving body B (tibia or patella):
``e1`` = y axis of A (fixed in A, pointing left), ``e3`` = z axis of B (fixed
in B, superior), ``e2 = e1 x e3 / |e1 x e3|`` (floating, anterior). The
relative rotation ``R_A_B`` equals the body-fixed Cardan sequence
``Ry(alpha) Rx(beta) Rz(gamma)``: ``alpha`` about e1, ``beta`` about e2,
``gamma`` about e3. The translation ``H`` from the origin of A to the origin
of B is split along the three (non-orthogonal) joint axes as in a chain of
three cylindrical joints, ``H = S1 e1 + S2 e2 + S3 e3``.

Sign conventions (identical reading for right and left knees)
-------------------------------------------------------------
With ``s = +1`` for a right knee and ``-1`` for a left knee:

Tibiofemoral (tibia relative to femur):

- ``flexion_rad = alpha``: positive in flexion (ankle moves posterior).
- ``varus_rad = s * beta``: positive varus (distal tibia toward the midline).
- ``internal_rad = s * gamma``: positive internal rotation of the tibia.
- ``medial_m = s * S1``: tibia origin medial of the femoral origin.
- ``anterior_m = S2``: anterior drawer of the tibia.
- ``superior_m = S3``: tibia toward the femur (compression) positive.

Patellofemoral (patella relative to femur), named as in the seed's ch. 5:

- ``flexion_rad = alpha``: positive with knee flexion.
- ``tilt_lateral_rad = -s * gamma``: about the patellar I-S axis, anterior
  face turning lateral positive.
- ``spin_lateral_rad = -s * beta``: about the floating A-P axis, distal
  pole moving lateral positive.
- ``shift_lateral_m = -s * S1``, ``anterior_m = S2``, ``superior_m = S3``.
- ``flexion_to_tibia_rad``: patellar flexion measured against the tibia
  (the same decomposition with the tibia as reference body; its e1 is the
  tibial M-L axis, so this is the sagittal angle between the patellar and
  tibial long axes).

All functions batch over a leading time axis.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numba import njit

__all__ = [
    "AnatomicalFrames",
    "TibiofemoralKinematics",
    "PatellofemoralKinematics",
    "side_sign",
    "femur_frame",
    "tibia_frame",
    "patella_frame",
    "anatomical_frames",
    "anatomical_frames_from_specimen",
    "joint_coordinates",
    "cardan_yxz_matrix",
    "tibiofemoral_kinematics",
    "patellofemoral_kinematics",
]

FEMUR_LANDMARKS = ("hip_centre", "medial_epicondyle", "lateral_epicondyle")
TIBIA_LANDMARKS = ("ankle_centre", "medial_plateau", "lateral_plateau")
PATELLA_LANDMARKS = ("superior_pole", "inferior_pole", "medial_border", "lateral_border")

_DEGENERATE_M = 1e-9


def side_sign(side: str) -> float:
    """+1.0 for ``'right'``, -1.0 for ``'left'``; anything else is an error."""
    if side == "right":
        return 1.0
    if side == "left":
        return -1.0
    raise ValueError(f"side: expected 'right' or 'left', got {side!r}")


def _unit(v: np.ndarray, what: str) -> np.ndarray:
    n = float(np.linalg.norm(v))
    if n < _DEGENERATE_M:
        raise ValueError(f"{what}: landmarks are coincident (axis length {n:.3g} m)")
    return v / n


def _point(landmarks: Mapping[str, np.ndarray], name: str, body: str) -> np.ndarray:
    if name not in landmarks:
        raise ValueError(f"landmarks_m.{name}: missing on body {body!r}")
    p = np.asarray(landmarks[name], dtype=np.float64)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise ValueError(f"landmarks_m.{name} of {body!r}: expected 3 finite numbers, got {p!r}")
    return p


def _frame(origin: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    x = np.cross(y, z)
    T = np.eye(4)
    T[:3, 0] = x
    T[:3, 1] = y
    T[:3, 2] = z
    T[:3, 3] = origin
    return T


def femur_frame(landmarks_m: Mapping[str, np.ndarray], side: str) -> np.ndarray:
    """Femoral anatomical frame in femur body coordinates.

    Parameters
    ----------
    landmarks_m : mapping name -> (3,) float64, m
        ``hip_centre``, ``medial_epicondyle``, ``lateral_epicondyle``.
    side : {'right', 'left'}

    Returns
    -------
    T_femur_anat : (4, 4) float64
    """
    s = side_sign(side)
    hip = _point(landmarks_m, "hip_centre", "femur")
    med = _point(landmarks_m, "medial_epicondyle", "femur")
    lat = _point(landmarks_m, "lateral_epicondyle", "femur")
    origin = 0.5 * (med + lat)
    y = _unit(s * (med - lat), "femur epicondylar axis")
    long = hip - origin
    z = _unit(long - np.dot(long, y) * y, "femur long axis")
    return _frame(origin, y, z)


def tibia_frame(landmarks_m: Mapping[str, np.ndarray], side: str) -> np.ndarray:
    """Tibial anatomical frame in tibia body coordinates.

    Parameters
    ----------
    landmarks_m : mapping name -> (3,) float64, m
        ``ankle_centre``, ``medial_plateau``, ``lateral_plateau``.
    side : {'right', 'left'}

    Returns
    -------
    T_tibia_anat : (4, 4) float64
    """
    s = side_sign(side)
    ankle = _point(landmarks_m, "ankle_centre", "tibia")
    med = _point(landmarks_m, "medial_plateau", "tibia")
    lat = _point(landmarks_m, "lateral_plateau", "tibia")
    origin = 0.5 * (med + lat)
    z = _unit(origin - ankle, "tibia long axis")
    ml = s * (med - lat)
    y = _unit(ml - np.dot(ml, z) * z, "tibia plateau axis")
    return _frame(origin, y, z)


def patella_frame(landmarks_m: Mapping[str, np.ndarray], side: str) -> np.ndarray:
    """Patellar anatomical frame in patella body coordinates.

    Parameters
    ----------
    landmarks_m : mapping name -> (3,) float64, m
        ``superior_pole``, ``inferior_pole``, ``medial_border``, ``lateral_border``.
    side : {'right', 'left'}

    Returns
    -------
    T_patella_anat : (4, 4) float64
    """
    s = side_sign(side)
    sup = _point(landmarks_m, "superior_pole", "patella")
    inf = _point(landmarks_m, "inferior_pole", "patella")
    med = _point(landmarks_m, "medial_border", "patella")
    lat = _point(landmarks_m, "lateral_border", "patella")
    origin = 0.25 * (sup + inf + med + lat)
    z = _unit(sup - inf, "patella I-S axis")
    ml = s * (med - lat)
    y = _unit(ml - np.dot(ml, z) * z, "patella M-L axis")
    return _frame(origin, y, z)


@dataclass(frozen=True)
class AnatomicalFrames:
    """Anatomical frames of the three bones, each in its own body frame.

    Attributes
    ----------
    side : str
        ``'right'`` or ``'left'``.
    T_femur_anat, T_tibia_anat, T_patella_anat : (4, 4) float64
    """

    side: str
    T_femur_anat: np.ndarray
    T_tibia_anat: np.ndarray
    T_patella_anat: np.ndarray


def anatomical_frames(landmarks_by_body: Mapping[str, Mapping[str, np.ndarray]], side: str) -> AnatomicalFrames:
    """Build all three anatomical frames.

    Parameters
    ----------
    landmarks_by_body : mapping body name -> (mapping landmark -> (3,) float64, m)
    side : {'right', 'left'}
    """
    for body in ("femur", "tibia", "patella"):
        if body not in landmarks_by_body:
            raise ValueError(f"bodies.{body}.landmarks_m: missing")
    return AnatomicalFrames(
        side=side,
        T_femur_anat=femur_frame(landmarks_by_body["femur"], side),
        T_tibia_anat=tibia_frame(landmarks_by_body["tibia"], side),
        T_patella_anat=patella_frame(landmarks_by_body["patella"], side),
    )


def anatomical_frames_from_specimen(specimen) -> AnatomicalFrames:
    """Anatomical frames of a loaded ``Specimen`` (see core/specimen.py)."""
    return anatomical_frames({name: specimen.bodies[name].landmarks_m for name in ("femur", "tibia", "patella")},
                             specimen.side)


def cardan_yxz_matrix(alpha_rad, beta_rad, gamma_rad) -> np.ndarray:
    """``Ry(alpha) Rx(beta) Rz(gamma)``, batched.

    Parameters
    ----------
    alpha_rad, beta_rad, gamma_rad : (n,) or scalar float64, rad

    Returns
    -------
    (n, 3, 3) float64 (or (3, 3) for scalars)
    """
    a, b, g = np.broadcast_arrays(*(np.asarray(x, dtype=np.float64) for x in (alpha_rad, beta_rad, gamma_rad)))
    ca, sa, cb, sb, cg, sg = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(g), np.sin(g)
    R = np.empty(a.shape + (3, 3))
    R[..., 0, 0] = ca * cg + sa * sb * sg
    R[..., 0, 1] = -ca * sg + sa * sb * cg
    R[..., 0, 2] = sa * cb
    R[..., 1, 0] = cb * sg
    R[..., 1, 1] = cb * cg
    R[..., 1, 2] = -sb
    R[..., 2, 0] = -sa * cg + ca * sb * sg
    R[..., 2, 1] = sa * sg + ca * sb * cg
    R[..., 2, 2] = ca * cb
    return R


def _as_pose_batch(name: str, T) -> tuple[np.ndarray, bool]:
    T = np.ascontiguousarray(T, dtype=np.float64)
    single = T.ndim == 2
    if single:
        T = T[None]
    if T.ndim != 3 or T.shape[1:] != (4, 4):
        raise ValueError(f"{name}: expected shape (n, 4, 4) or (4, 4), got {T.shape}")
    return T, single


def joint_coordinates(T_world_A_anat, T_world_B_anat) -> np.ndarray:
    """Raw (side-free) Grood-Suntay coordinates of B relative to A.

    Parameters
    ----------
    T_world_A_anat, T_world_B_anat : (n, 4, 4) or (4, 4) float64
        World poses of the anatomical frames of reference body A and moving
        body B (REP 103 axes as in the module docstring).

    Returns
    -------
    (n, 6) float64 (or (6,))
        ``alpha, beta, gamma`` (rad, about e1, e2, e3) and ``S1, S2, S3`` (m,
        along e1, e2, e3).
    """
    TA, single_a = _as_pose_batch("T_world_A_anat", T_world_A_anat)
    TB, single_b = _as_pose_batch("T_world_B_anat", T_world_B_anat)
    if TA.shape[0] != TB.shape[0]:
        raise ValueError(f"T_world_B_anat: batch {TB.shape[0]} does not match T_world_A_anat batch {TA.shape[0]}")
    out = np.empty((TA.shape[0], 6))
    _joint_coordinates_kernel(TA, TB, out)
    return out[0] if (single_a and single_b) else out


@njit(cache=True)
def _det3(a, b, c) -> float:
    """a . (b x c) of three 3-vectors."""
    return (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
            + a[2] * (b[0] * c[1] - b[1] * c[0]))


@njit(cache=True)
def _joint_coordinates_kernel(TA, TB, out) -> None:
    """Grood-Suntay coordinates of each pose pair (see ``joint_coordinates``), into ``out`` (n, 6).

    Compiled: the solver node reports the kinematics every control tick, where
    the batched numpy form of these few 3x3 products cost about 0.3 ms a call.
    """
    R = np.empty((3, 3))
    H = np.empty(3)
    e1 = np.array([0.0, 1.0, 0.0])
    e2 = np.empty(3)
    e3 = np.empty(3)
    col = np.empty(3)
    for n in range(TA.shape[0]):
        for i in range(3):
            for k in range(3):
                acc = 0.0
                for j in range(3):
                    acc += TA[n, j, i] * TB[n, j, k]
                R[i, k] = acc   # R_A_B = R_A^T R_B
            acc = 0.0
            for j in range(3):
                acc += TA[n, j, i] * (TB[n, j, 3] - TA[n, j, 3])
            H[i] = acc         # B's origin from A's, in A's frame
        out[n, 0] = np.arctan2(R[0, 2], R[2, 2])
        out[n, 1] = np.arctan2(-R[1, 2], np.hypot(R[1, 0], R[1, 1]))
        out[n, 2] = np.arctan2(R[1, 0], R[1, 1])
        # translations along the joint axes e1 (A's y), e3 (B's z) and the floating e2 = e1 x e3
        for i in range(3):
            e3[i] = R[i, 2]
        e2[0] = e3[2]
        e2[1] = 0.0
        e2[2] = -e3[0]
        norm = np.sqrt(e2[0] * e2[0] + e2[2] * e2[2])
        e2[0] /= norm
        e2[2] /= norm
        det = _det3(e1, e2, e3)   # H = S1 e1 + S2 e2 + S3 e3, by Cramer's rule
        out[n, 3] = _det3(H, e2, e3) / det
        out[n, 4] = _det3(e1, H, e3) / det
        out[n, 5] = _det3(e1, e2, H) / det


@dataclass(frozen=True)
class TibiofemoralKinematics:
    """Tibia relative to femur, Grood-Suntay; arrays (n,) float64.

    Attributes
    ----------
    side : str
    flexion_rad, varus_rad, internal_rad : (n,) float64, rad
    medial_m, anterior_m, superior_m : (n,) float64, m
    """

    side: str
    flexion_rad: np.ndarray
    varus_rad: np.ndarray
    internal_rad: np.ndarray
    medial_m: np.ndarray
    anterior_m: np.ndarray
    superior_m: np.ndarray


@dataclass(frozen=True)
class PatellofemoralKinematics:
    """Patella relative to femur (and tibia), Grood-Suntay; arrays (n,) float64.

    Attributes
    ----------
    side : str
    flexion_rad, tilt_lateral_rad, spin_lateral_rad : (n,) float64, rad
    shift_lateral_m, anterior_m, superior_m : (n,) float64, m
    flexion_to_tibia_rad : (n,) float64, rad
    """

    side: str
    flexion_rad: np.ndarray
    tilt_lateral_rad: np.ndarray
    spin_lateral_rad: np.ndarray
    shift_lateral_m: np.ndarray
    anterior_m: np.ndarray
    superior_m: np.ndarray
    flexion_to_tibia_rad: np.ndarray


def _anat_world(name: str, T_world_body, T_body_anat: np.ndarray) -> np.ndarray:
    T, single = _as_pose_batch(name, T_world_body)
    return T @ T_body_anat


def tibiofemoral_kinematics(T_world_femur, T_world_tibia, frames: AnatomicalFrames) -> TibiofemoralKinematics:
    """Tibiofemoral Grood-Suntay kinematics over time.

    Parameters
    ----------
    T_world_femur, T_world_tibia : (n, 4, 4) or (4, 4) float64
        Body-frame poses (not anatomical) in any common frame.
    frames : AnatomicalFrames
    """
    s = side_sign(frames.side)
    c = joint_coordinates(_anat_world("T_world_femur", T_world_femur, frames.T_femur_anat),
                          _anat_world("T_world_tibia", T_world_tibia, frames.T_tibia_anat))
    c = np.atleast_2d(c)
    return TibiofemoralKinematics(
        side=frames.side,
        flexion_rad=c[:, 0].copy(),
        varus_rad=s * c[:, 1],
        internal_rad=s * c[:, 2],
        medial_m=s * c[:, 3],
        anterior_m=c[:, 4].copy(),
        superior_m=c[:, 5].copy(),
    )


def patellofemoral_kinematics(T_world_femur, T_world_patella, frames: AnatomicalFrames,
                              T_world_tibia=None) -> PatellofemoralKinematics:
    """Patellofemoral Grood-Suntay kinematics over time.

    Parameters
    ----------
    T_world_femur, T_world_patella : (n, 4, 4) or (4, 4) float64
    frames : AnatomicalFrames
    T_world_tibia : (n, 4, 4) or (4, 4) float64, optional
        Needed for ``flexion_to_tibia_rad`` (NaN when omitted).
    """
    s = side_sign(frames.side)
    Tp = _anat_world("T_world_patella", T_world_patella, frames.T_patella_anat)
    c = np.atleast_2d(joint_coordinates(_anat_world("T_world_femur", T_world_femur, frames.T_femur_anat), Tp))
    if T_world_tibia is None:
        flex_tib = np.full(c.shape[0], np.nan)
    else:
        ct = np.atleast_2d(joint_coordinates(_anat_world("T_world_tibia", T_world_tibia, frames.T_tibia_anat), Tp))
        flex_tib = ct[:, 0].copy()
    return PatellofemoralKinematics(
        side=frames.side,
        flexion_rad=c[:, 0].copy(),
        tilt_lateral_rad=-s * c[:, 2],
        spin_lateral_rad=-s * c[:, 1],
        shift_lateral_m=-s * c[:, 3],
        anterior_m=c[:, 4].copy(),
        superior_m=c[:, 5].copy(),
        flexion_to_tibia_rad=flex_tib,
    )
