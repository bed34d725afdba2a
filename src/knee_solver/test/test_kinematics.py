"""Grood-Suntay joint coordinates: constructed rotations, invariance, mirror symmetry."""

import numpy as np
import pytest

from knee_solver.core import kinematics as kin
from knee_solver.core import spatial as sp

MIRROR = np.diag([1.0, -1.0, 1.0])


def _right_landmarks():
    # specimen frame (x anterior, y left, z superior) of a right knee: medial is +y
    return {
        "femur": {"hip_centre": np.array([0.01, 0.02, 0.42]),
                  "medial_epicondyle": np.array([0.002, 0.042, 0.001]),
                  "lateral_epicondyle": np.array([-0.001, -0.040, -0.002])},
        "tibia": {"ankle_centre": np.array([-0.005, 0.01, -0.38]),
                  "medial_plateau": np.array([0.0, 0.022, -0.012]),
                  "lateral_plateau": np.array([-0.002, -0.024, -0.010])},
        "patella": {"superior_pole": np.array([0.045, 0.002, 0.035]),
                    "inferior_pole": np.array([0.042, 0.0, -0.005]),
                    "medial_border": np.array([0.038, 0.022, 0.016]),
                    "lateral_border": np.array([0.040, -0.020, 0.014])},
    }


def _mirror_landmarks(lm):
    return {b: {k: MIRROR @ v for k, v in d.items()} for b, d in lm.items()}


def _mirror_pose(T):
    P = np.eye(4)
    P[:3, :3] = MIRROR
    return P @ T @ P


def _random_pose(rng, scale_rad=0.4):
    return sp.make_transform(sp.rotvec_to_matrix(rng.normal(size=3) * scale_rad), rng.normal(size=3) * 0.05)


def test_frames_are_right_handed_rep103():
    f = kin.anatomical_frames(_right_landmarks(), "right")
    for T in (f.T_femur_anat, f.T_tibia_anat, f.T_patella_anat):
        R = T[:3, :3]
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)
        assert R[0, 0] > 0.9 and R[1, 1] > 0.9 and R[2, 2] > 0.9


def test_grood_suntay_recovers_constructed_cardan_angles_and_translations():
    rng = np.random.default_rng(5)
    n = 50
    angles = np.column_stack([rng.uniform(-0.3, 2.2, n), rng.uniform(-0.3, 0.3, n), rng.uniform(-0.6, 0.6, n)])
    S = rng.normal(size=(n, 3)) * 0.01
    R = kin.cardan_yxz_matrix(angles[:, 0], angles[:, 1], angles[:, 2])
    T_A = np.broadcast_to(np.eye(4), (n, 4, 4)).copy()
    T_B = np.broadcast_to(np.eye(4), (n, 4, 4)).copy()
    T_B[:, :3, :3] = R
    e1 = np.array([0.0, 1.0, 0.0])
    e3 = R[:, :, 2]
    e2 = np.cross(e1, e3)
    e2 /= np.linalg.norm(e2, axis=1, keepdims=True)
    T_B[:, :3, 3] = S[:, :1] * e1 + S[:, 1:2] * e2 + S[:, 2:] * e3
    c = kin.joint_coordinates(T_A, T_B)
    np.testing.assert_allclose(c[:, :3], angles, atol=1e-12)
    np.testing.assert_allclose(c[:, 3:], S, atol=1e-12)


def test_pure_flexion_moves_ankle_posterior_and_reads_positive():
    lm = _right_landmarks()
    frames = kin.anatomical_frames(lm, "right")
    T_tib = sp.make_transform(sp.axis_angle_matrix(frames.T_femur_anat[:3, 1], 0.5), np.zeros(3))
    tf = kin.tibiofemoral_kinematics(np.eye(4), T_tib, frames)
    assert tf.flexion_rad[0] == pytest.approx(0.5 + kin.joint_coordinates(frames.T_femur_anat,
                                                                          frames.T_tibia_anat)[0], abs=1e-12)
    ankle_world = T_tib[:3, :3] @ lm["tibia"]["ankle_centre"]
    assert ankle_world[0] < lm["tibia"]["ankle_centre"][0]  # posterior


def test_frame_independence_under_global_rigid_motion():
    rng = np.random.default_rng(6)
    frames = kin.anatomical_frames(_right_landmarks(), "right")
    Tf = np.stack([_random_pose(rng) for _ in range(10)])
    Tt = np.stack([_random_pose(rng) for _ in range(10)])
    Tp = np.stack([_random_pose(rng) for _ in range(10)])
    G = _random_pose(rng, 2.0)
    a = kin.tibiofemoral_kinematics(Tf, Tt, frames)
    b = kin.tibiofemoral_kinematics(G @ Tf, G @ Tt, frames)
    pa = kin.patellofemoral_kinematics(Tf, Tp, frames, Tt)
    pb = kin.patellofemoral_kinematics(G @ Tf, G @ Tp, frames, G @ Tt)
    for name in ("flexion_rad", "varus_rad", "internal_rad", "medial_m", "anterior_m", "superior_m"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), atol=1e-12)
    for name in ("flexion_rad", "tilt_lateral_rad", "spin_lateral_rad", "shift_lateral_m", "anterior_m",
                 "superior_m", "flexion_to_tibia_rad"):
        np.testing.assert_allclose(getattr(pa, name), getattr(pb, name), atol=1e-12)


def test_left_right_mirror_symmetry():
    rng = np.random.default_rng(7)
    lm_r = _right_landmarks()
    fr = kin.anatomical_frames(lm_r, "right")
    fl = kin.anatomical_frames(_mirror_landmarks(lm_r), "left")
    Tf = np.stack([_random_pose(rng) for _ in range(8)])
    Tt = np.stack([_random_pose(rng) for _ in range(8)])
    Tp = np.stack([_random_pose(rng) for _ in range(8)])
    mirror = lambda T: np.stack([_mirror_pose(x) for x in T])  # noqa: E731
    r = kin.tibiofemoral_kinematics(Tf, Tt, fr)
    left = kin.tibiofemoral_kinematics(mirror(Tf), mirror(Tt), fl)
    assert r.side == "right" and left.side == "left"
    for name in ("flexion_rad", "varus_rad", "internal_rad", "medial_m", "anterior_m", "superior_m"):
        np.testing.assert_allclose(getattr(r, name), getattr(left, name), atol=1e-12)
    pr = kin.patellofemoral_kinematics(Tf, Tp, fr, Tt)
    pl = kin.patellofemoral_kinematics(mirror(Tf), mirror(Tp), fl, mirror(Tt))
    for name in ("flexion_rad", "tilt_lateral_rad", "spin_lateral_rad", "shift_lateral_m", "anterior_m",
                 "superior_m", "flexion_to_tibia_rad"):
        np.testing.assert_allclose(getattr(pr, name), getattr(pl, name), atol=1e-12)


def test_internal_rotation_and_medial_shift_signs_right_knee():
    frames = kin.anatomical_frames(_right_landmarks(), "right")
    F = np.eye(4)
    F[:3, :3] = frames.T_femur_anat[:3, :3].T  # femur anatomical axes = world axes
    base = F @ frames.T_femur_anat  # femoral anatomical frame pose
    # tibia anatomical frame: rotated about superior (+z) by +0.2 -> anterior toward left = medial on a right knee
    target = base.copy()
    target[:3, :3] = base[:3, :3] @ sp.axis_angle_matrix(np.array([0.0, 0, 1]), 0.2)
    target[:3, 3] = base[:3, 3] + np.array([0.0, 0.003, 0.0])  # toward left = medial
    T_world_tibia = target @ sp.invert_transform(frames.T_tibia_anat)
    tf = kin.tibiofemoral_kinematics(F, T_world_tibia, frames)
    assert tf.internal_rad[0] == pytest.approx(0.2, abs=1e-12)
    assert tf.medial_m[0] == pytest.approx(0.003, abs=1e-12)


def test_bad_landmarks_name_the_field():
    lm = _right_landmarks()
    del lm["femur"]["hip_centre"]
    with pytest.raises(ValueError, match="hip_centre"):
        kin.anatomical_frames(lm, "right")
    lm = _right_landmarks()
    lm["tibia"]["medial_plateau"] = lm["tibia"]["lateral_plateau"]
    with pytest.raises(ValueError, match="tibia plateau axis"):
        kin.anatomical_frames(lm, "right")
    with pytest.raises(ValueError, match="side"):
        kin.anatomical_frames(_right_landmarks(), "up")
