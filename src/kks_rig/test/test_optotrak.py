"""Optotrak-style camera core: exactness without noise, noise budget, occlusion, fits, determinism, timing."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from knee_solver.core.kinematics import (anatomical_frames, cardan_yxz_matrix, patellofemoral_kinematics,
                                         tibiofemoral_kinematics)
from kks_rig.core.optotrak import (OptotrakCamera, OptotrakConfigError, OptotrakStepper, TRACKED_BODIES,
                                   exposure_times, fit_rigid_body, hold_last_valid, interpolate_pose,
                                   load_optotrak_config, observe_markers, parse_optotrak_config)

import yaml

# A right knee with round-number landmarks (specimen frame, m).
LANDMARKS = {
    "femur": {"hip_centre": [0.01, 0.0, 0.42], "medial_epicondyle": [0.0, 0.04, 0.0],
              "lateral_epicondyle": [0.0, -0.04, 0.0]},
    "tibia": {"ankle_centre": [0.0, 0.0, -0.38], "medial_plateau": [0.0, 0.025, -0.005],
              "lateral_plateau": [0.0, -0.025, -0.005]},
    "patella": {"superior_pole": [0.04, 0.0, 0.045], "inferior_pole": [0.04, 0.0, 0.005],
                "medial_border": [0.035, 0.02, 0.025], "lateral_border": [0.035, -0.02, 0.025]},
}
LANDMARKS = {b: {k: np.array(v, dtype=float) for k, v in d.items()} for b, d in LANDMARKS.items()}
LEFT_LANDMARKS = {b: {k: v * np.array([1.0, -1.0, 1.0]) for k, v in d.items()} for b, d in LANDMARKS.items()}
TF_FIELDS = ("flexion_rad", "varus_rad", "internal_rad", "medial_m", "anterior_m", "superior_m")
PF_FIELDS = ("flexion_rad", "tilt_lateral_rad", "spin_lateral_rad", "shift_lateral_m", "anterior_m",
             "superior_m", "flexion_to_tibia_rad")


def _transforms(R, p):
    T = np.tile(np.eye(4), (R.shape[0], 1, 1))
    T[:, :3, :3] = R
    T[:, :3, 3] = p
    return T


def deep_knee_bend_poses(t_s, *, side: str = "right", cycle_s: float = 10.0):
    """Plausible rig motion: flexion 10-120-10 deg (haversine), coupled varus, I-E, translations, patellar tracking."""
    t = np.atleast_1d(np.asarray(t_s, dtype=float))
    zero = np.zeros_like(t)
    flex = np.deg2rad(10.0 + 110.0 * 0.5 * (1.0 - np.cos(2.0 * np.pi * t / cycle_s)))
    s = 1.0 if side == "right" else -1.0
    Tf = _transforms(cardan_yxz_matrix(-0.5 * flex, zero, zero),
                     np.column_stack([0.1 * np.sin(0.5 * flex), zero, 0.42 - 0.2 * (1 - np.cos(0.5 * flex))]))
    Tft = _transforms(cardan_yxz_matrix(flex, s * 0.02 * np.sin(flex), s * 0.1 * np.sin(flex)),
                      np.column_stack([-0.005 * flex, s * 0.001 * flex, -0.002 * np.sin(flex)]))
    Tfp = _transforms(cardan_yxz_matrix(0.7 * flex, s * 0.03 * flex, -s * 0.05 * flex),
                      np.column_stack([-0.03 * np.sin(0.7 * flex), s * 0.002 * flex,
                                       -0.03 * (1.0 - np.cos(0.7 * flex))]))
    return {"femur": Tf, "tibia": Tf @ Tft, "patella": Tf @ Tfp}


def truth(poses, landmarks=LANDMARKS, side="right"):
    frames = anatomical_frames(landmarks, side)
    return (tibiofemoral_kinematics(poses["femur"], poses["tibia"], frames),
            patellofemoral_kinematics(poses["femur"], poses["patella"], frames, poses["tibia"]))


def rms_errors(rec, poses, landmarks=LANDMARKS, side="right"):
    tf, pf = truth(poses, landmarks, side)
    out = {}
    for kind, measured, true, fields in (("tf", rec.tibiofemoral, tf, TF_FIELDS),
                                         ("pf", rec.patellofemoral, pf, PF_FIELDS)):
        for f in fields:
            out[f"{kind}.{f}"] = float(np.sqrt(np.mean((getattr(measured, f) - getattr(true, f)) ** 2)))
    return out


@pytest.fixture(scope="module")
def config():
    return load_optotrak_config()


@pytest.fixture(scope="module")
def noise_free(config):
    return dataclasses.replace(config, marker_noise_rms_m=0.0, digitization_noise_rms_m=0.0)


# ------------------------------------------------------------------ exactness


@pytest.mark.parametrize("side", ["right", "left"])
def test_noise_free_camera_reproduces_poses_and_ground_truth_kinematics(noise_free, side):
    landmarks = LANDMARKS if side == "right" else LEFT_LANDMARKS
    camera = OptotrakCamera(noise_free, landmarks, side)
    rec = camera.record(0.0, 10.0, lambda t: deep_knee_bend_poses(t, side=side))
    assert rec.n_frames == 1001 and rec.kinematics_valid.all() and rec.marker_visible.all()
    poses = deep_knee_bend_poses(rec.exposure_time_s, side=side)
    T_camera_world = np.linalg.inv(camera.config.T_world_camera)
    for body in TRACKED_BODIES:
        expected = T_camera_world @ poses[body] @ camera.config.plate(body).T_body_marker
        np.testing.assert_allclose(rec.bodies[body].T_camera_marker, expected, atol=1e-12)
        assert np.all(rec.bodies[body].fit_rms_m < 1e-12)
        assert np.all(rec.bodies[body].markers_used == 4)
    tf, pf = truth(poses, landmarks, side)
    for f in TF_FIELDS:
        np.testing.assert_allclose(getattr(rec.tibiofemoral, f), getattr(tf, f), atol=1e-11, err_msg=f)
    for f in PF_FIELDS:
        np.testing.assert_allclose(getattr(rec.patellofemoral, f), getattr(pf, f), atol=1e-11, err_msg=f)
    # the motion really flexes the knee 10 -> 120 deg
    assert np.rad2deg(rec.tibiofemoral.flexion_rad.max()) == pytest.approx(120.0, abs=2.0)


# ------------------------------------------------------------------ noise budget


def test_default_noise_keeps_kinematics_error_sub_degree_and_sub_millimetre(config):
    camera = OptotrakCamera(config, LANDMARKS, "right")
    rec = camera.record(0.0, 10.0, deep_knee_bend_poses)
    err = rms_errors(rec, deep_knee_bend_poses(rec.exposure_time_s))
    # Measured with seed 14243 (deg / mm): TF flexion 0.09, varus 0.57, internal 0.41, ML 0.31, AP 0.32, IS 0.32;
    # PF flexion 0.23, tilt 0.61, spin 0.27, shift 0.43, AP 0.17, IS 0.21.
    for name, value in err.items():
        limit = math.radians(1.0) if name.endswith("_rad") else 1e-3
        assert value < limit, f"{name}: RMS error {value:.3g} over {limit:.3g}"


def test_marker_noise_alone_gives_small_kinematic_error(config):
    cfg = dataclasses.replace(config, digitization_noise_rms_m=0.0)
    rec = OptotrakCamera(cfg, LANDMARKS, "right").record(0.0, 10.0, deep_knee_bend_poses)
    err = rms_errors(rec, deep_knee_bend_poses(rec.exposure_time_s))
    # Measured over 20 seeds: rotations 0.08-0.14 deg, translations 0.17-0.33 mm (the 0.17 m lever arm from the
    # fixture plates to the knee centre turns plate rotation noise into translation noise).
    for name, value in err.items():
        limit = math.radians(0.2) if name.endswith("_rad") else 0.4e-3
        assert value < limit, f"{name}: RMS error {value:.3g} over {limit:.3g}"


def test_marker_noise_has_the_configured_rms_and_kabsch_residual_statistics(config):
    camera = OptotrakCamera(config, LANDMARKS, "right")
    n = 4000
    poses = deep_knee_bend_poses(np.linspace(0.0, 10.0, n))
    clean, _ = observe_markers(camera.config, poses)
    noisy, _ = observe_markers(camera.config, poses, camera.draw_noise(n))
    e = (noisy - clean).reshape(-1, 3)
    sd = config.marker_noise_rms_m / math.sqrt(3.0)
    np.testing.assert_allclose(e.std(axis=0), sd, rtol=0.02)          # per axis: 57.7 um
    assert np.sqrt(np.mean(np.sum(e ** 2, axis=1))) == pytest.approx(config.marker_noise_rms_m, rel=0.02)
    # Linear least squares: E[sum of squared residuals] = sd^2 (3k - 6) for k markers and 6 pose parameters.
    k = 4
    rec = camera.reconstruct(np.arange(n), np.zeros(n), noisy, np.ones(noisy.shape[:2], bool))
    for body in TRACKED_BODIES:
        mean_rss = np.mean(k * rec.bodies[body].fit_rms_m ** 2)
        assert mean_rss == pytest.approx(sd ** 2 * (3 * k - 6), rel=0.05)


def test_digitization_noise_moves_landmarks_by_the_configured_rms(config):
    errors = []
    for seed in range(200):
        camera = OptotrakCamera(dataclasses.replace(config, seed=seed), LANDMARKS, "right")
        for body in TRACKED_BODIES:
            T = camera.config.plate(body).T_body_marker
            for name, x in camera.digitized_landmarks_m[body].items():
                errors.append(T[:3, :3] @ x + T[:3, 3] - LANDMARKS[body][name])
    errors = np.array(errors)
    assert np.sqrt(np.mean(np.sum(errors ** 2, axis=1))) == pytest.approx(config.digitization_noise_rms_m, rel=0.05)


# ------------------------------------------------------------------ occlusion


def _rotate_about_knee(poses, body, R):
    T = poses[body].copy()
    T[:, :3, :3] = R @ T[:, :3, :3]
    return {**poses, body: T}


def test_marker_plate_facing_away_drops_out_and_invalidates_its_body(config):
    camera = OptotrakCamera(config, LANDMARKS, "right")
    poses = deep_knee_bend_poses(np.array([0.0, 1.0]))
    turned = _rotate_about_knee(poses, "tibia", cardan_yxz_matrix(0.0, 0.0, math.pi))  # 180 deg about z
    rec = camera.measure([0, 1], [0.0, 0.01], turned)
    tibia = [i for i, b in enumerate(rec.marker_body) if b == "tibia"]
    others = [i for i, b in enumerate(rec.marker_body) if b != "tibia"]
    assert not rec.marker_visible[:, tibia].any() and np.isnan(rec.marker_position_camera_m[:, tibia]).all()
    assert rec.marker_visible[:, others].all()
    assert not rec.bodies["tibia"].valid.any() and rec.bodies["femur"].valid.all()
    assert np.isnan(rec.bodies["tibia"].T_camera_marker).all()
    assert np.all(rec.bodies["tibia"].markers_used == 0)
    assert not rec.kinematics_valid.any()
    assert np.isnan(rec.tibiofemoral.flexion_rad).all()
    # the patella is still tracked against the femur; only its angle to the tibia needs the tibia
    assert np.isfinite(rec.patellofemoral.flexion_rad).all()
    assert np.isnan(rec.patellofemoral.flexion_to_tibia_rad).all()


@pytest.mark.parametrize("margin_deg, seen", [(-2.0, True), (2.0, False)])
def test_visibility_cone_edge(noise_free, margin_deg, seen):
    """Turn the femoral plate so its normal is (cone +/- 2 deg) from the line to the camera."""
    camera = OptotrakCamera(noise_free, LANDMARKS, "right")
    poses = deep_knee_bend_poses(np.array([0.0]))
    plate = camera.config.plate("femur")
    T = poses["femur"][0]
    centre = T[:3, :3] @ plate.centre_m + T[:3, 3]
    normal = T[:3, :3] @ plate.normal_body
    to_camera = camera.config.camera_position_m - centre
    to_camera /= np.linalg.norm(to_camera)
    axis = np.cross(normal, to_camera)
    axis /= np.linalg.norm(axis)
    current = math.acos(np.clip(np.dot(normal, to_camera), -1, 1))
    turn = -(noise_free.visibility_cone_rad + math.radians(margin_deg) - current)  # rotate normal away from camera
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    R = np.eye(3) + math.sin(turn) * K + (1 - math.cos(turn)) * K @ K
    Tn = T.copy()
    Tn[:3, :3] = R @ T[:3, :3]
    Tn[:3, 3] = R @ (T[:3, 3] - centre) + centre
    _, visible = observe_markers(camera.config, {**poses, "femur": Tn[None]})
    femur_cols = [i for i, b in enumerate(camera.marker_body) if b == "femur"]
    # the plate's markers span ~1.4 deg of view direction, well inside the 2 deg margin
    assert visible[0, femur_cols].all() == seen and visible[0, femur_cols].any() == seen


def test_fewer_than_three_or_collinear_markers_make_a_body_invalid():
    ref = np.array([[0.03, 0, 0], [0, 0.025, 0], [-0.03, 0, 0], [0, -0.035, 0]])
    meas = np.repeat(ref[None], 4, axis=0) + np.array([0.0, 0.0, 2.0])
    visible = np.array([[1, 1, 1, 1], [1, 1, 1, 0], [1, 0, 1, 0], [1, 0, 1, 0]], bool)
    fit = fit_rigid_body(ref, meas, visible)
    assert fit.valid.tolist() == [True, True, False, False]
    assert fit.markers_used.tolist() == [4, 3, 2, 2]
    np.testing.assert_allclose(fit.T_camera_marker[1, :3, 3], [0, 0, 2.0], atol=1e-14)
    collinear = np.array([[0.0, 0, 0], [0.01, 0, 0], [0.02, 0, 0], [0.0, 0.03, 0]])
    fit = fit_rigid_body(collinear, np.repeat(collinear[None], 2, axis=0), np.array([[1, 1, 1, 0], [1, 1, 1, 1]], bool))
    assert fit.valid.tolist() == [False, True]
    assert np.isnan(fit.fit_rms_m[0]) and np.isnan(fit.T_camera_marker[0]).all()


# ------------------------------------------------------------------ Kabsch fit


def _random_rotations(rng, n):
    q = rng.standard_normal((n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
                     np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
                     np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)], 1)


def horn_quaternion_fit(a, b):
    """Horn (1987) closed form: rotation from the top eigenvector of the 4x4 N matrix (independent of SVD)."""
    a0, b0 = a - a.mean(0), b - b.mean(0)
    S = a0.T @ b0
    Sxx, Sxy, Sxz, Syx, Syy, Syz, Szx, Szy, Szz = S.ravel()
    N = np.array([[Sxx + Syy + Szz, Syz - Szy, Szx - Sxz, Sxy - Syx],
                  [Syz - Szy, Sxx - Syy - Szz, Sxy + Syx, Szx + Sxz],
                  [Szx - Sxz, Sxy + Syx, -Sxx + Syy - Szz, Syz + Szy],
                  [Sxy - Syx, Szx + Sxz, Syz + Szy, -Sxx - Syy + Szz]])
    w, x, y, z = np.linalg.eigh(N)[1][:, -1]
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    return R, b.mean(0) - R @ a.mean(0)


def test_kabsch_recovers_random_rigid_motions_exactly():
    rng = np.random.default_rng(1987)
    n, k = 200, 5
    ref = rng.uniform(-0.05, 0.05, (k, 3))
    R = _random_rotations(rng, n)
    p = rng.uniform(-1.0, 1.0, (n, 3))
    meas = np.einsum("nij,kj->nki", R, ref) + p[:, None]
    fit = fit_rigid_body(ref, meas)
    assert fit.valid.all()
    np.testing.assert_allclose(fit.T_camera_marker[:, :3, :3], R, atol=1e-12)
    np.testing.assert_allclose(fit.T_camera_marker[:, :3, 3], p, atol=1e-12)
    assert np.all(fit.fit_rms_m < 1e-12)


def test_kabsch_matches_horn_under_noise_and_never_reflects():
    rng = np.random.default_rng(14243)
    n = 300
    ref = np.array([[0.03, 0, 0], [0, 0.025, 0], [-0.03, 0, 0], [0, -0.035, 0]])  # planar: the reflection-prone case
    R = _random_rotations(rng, n)
    meas = np.einsum("nij,kj->nki", R, ref) + rng.uniform(-1, 1, (n, 1, 3)) + rng.normal(0, 2e-3, (n, 4, 3))
    fit = fit_rigid_body(ref, meas)
    np.testing.assert_allclose(np.linalg.det(fit.T_camera_marker[:, :3, :3]), 1.0, atol=1e-12)
    for i in range(n):
        Rh, ph = horn_quaternion_fit(ref, meas[i])
        np.testing.assert_allclose(fit.T_camera_marker[i, :3, :3], Rh, atol=1e-9)
        np.testing.assert_allclose(fit.T_camera_marker[i, :3, 3], ph, atol=1e-9)


# ------------------------------------------------------------------ determinism


def test_same_seed_same_run_other_seed_other_run(config):
    def run(seed):
        cam = OptotrakCamera(dataclasses.replace(config, seed=seed), LANDMARKS, "right")
        return cam.record(0.0, 2.0, deep_knee_bend_poses)
    a, b, c = run(5), run(5), run(6)
    np.testing.assert_array_equal(a.marker_position_camera_m, b.marker_position_camera_m)
    np.testing.assert_array_equal(a.tibiofemoral.internal_rad, b.tibiofemoral.internal_rad)
    assert not np.array_equal(a.marker_position_camera_m, c.marker_position_camera_m)
    assert not np.array_equal(a.tibiofemoral.internal_rad, c.tibiofemoral.internal_rad)


def test_stepper_reproduces_the_batch_run(config):
    batch = OptotrakCamera(config, LANDMARKS, "right").record(0.0, 1.0, deep_knee_bend_poses)
    stepper = OptotrakStepper(OptotrakCamera(config, LANDMARKS, "right"))
    released = []
    for t in np.arange(0, 1001) / 1000.0:   # 1 kHz ground truth; frames at 10 ms hit samples exactly
        out = stepper.push(float(t), {b: T[0] for b, T in deep_knee_bend_poses(t).items()})
        if out is not None:
            released.append(out)
    frames = np.concatenate([r.frame_number for r in released])
    n = frames.size
    np.testing.assert_array_equal(frames, batch.frame_number[:n])
    stepped = np.concatenate([r.marker_position_camera_m for r in released])
    np.testing.assert_allclose(stepped, batch.marker_position_camera_m[:n], atol=1e-15)
    np.testing.assert_allclose(np.concatenate([r.tibiofemoral.flexion_rad for r in released]),
                               batch.tibiofemoral.flexion_rad[:n], atol=1e-13)


# ------------------------------------------------------------------ timing on simulation time


def test_frames_follow_the_frame_rate_and_are_released_after_the_latency(config):
    cfg = dataclasses.replace(config, frame_rate_hz=100.0, latency_s=0.025)
    stepper = OptotrakStepper(OptotrakCamera(cfg, LANDMARKS, "right"))
    released = []                                  # (sample time, exposure times released)
    t_samples = 0.3 + np.arange(0, 1000) / 333.0   # 333 Hz, not aligned with the 10 ms frame grid
    for t in t_samples:
        out = stepper.push(float(t), {b: T[0] for b, T in deep_knee_bend_poses(t).items()})
        if out is not None:
            released.append((t, out.exposure_time_s))
    exposures = np.concatenate([e for _, e in released])
    np.testing.assert_allclose(np.diff(exposures), 0.01, atol=1e-12)
    assert exposures[0] == pytest.approx(0.30, abs=1e-12)               # first frame at/after the first sample
    for t, e in released:
        assert np.all(e + 0.025 <= t + 1e-9)                            # never before its latency
        assert np.all(e + 0.025 > t - 1.0 / 333.0 - 1e-9)               # released at the first sample after it
    expected = exposure_times(0.3, t_samples[-1] - 0.025, cfg)[1]
    np.testing.assert_allclose(exposures, expected, atol=1e-12)
    assert stepper.pending == exposure_times(t_samples[-1] - 0.025 + 1e-6, t_samples[-1], cfg)[0].size


def test_exposures_between_samples_see_interpolated_poses(noise_free):
    """Ground truth moving linearly between samples: interpolation recovers the exact pose at the exposure."""
    camera = OptotrakCamera(noise_free, LANDMARKS, "right")
    stepper = OptotrakStepper(camera)
    base = deep_knee_bend_poses(np.array([2.0]))

    def at(t):
        poses = {b: T[0].copy() for b, T in base.items()}
        poses["tibia"][:3, 3] += np.array([0.01, 0.0, 0.0]) * t          # uniform translation
        poses["tibia"][:3, :3] = poses["tibia"][:3, :3] @ cardan_yxz_matrix(0.5 * t, 0.0, 0.0)  # uniform rotation
        return poses

    out = [stepper.push(t, at(t)) for t in (0.0, 0.037, 0.074)]
    rec = [r for r in out if r is not None]
    times = np.concatenate([r.exposure_time_s for r in rec])
    T_cam = np.concatenate([r.bodies["tibia"].T_camera_marker for r in rec])
    T_camera_world = np.linalg.inv(camera.config.T_world_camera)
    for t, T in zip(times, T_cam):
        expected = T_camera_world @ at(t)["tibia"] @ camera.config.plate("tibia").T_body_marker
        np.testing.assert_allclose(T, expected, atol=1e-12)
    np.testing.assert_allclose(interpolate_pose(at(0.0)["tibia"], at(1.0)["tibia"], 0.25), at(0.25)["tibia"],
                               atol=1e-14)


def test_stepper_holds_last_valid_kinematics_through_occlusion(config):
    stepper = OptotrakStepper(OptotrakCamera(dataclasses.replace(config, latency_s=0.0), LANDMARKS, "right"))
    flexions, valid = [], []
    for i, t in enumerate(np.arange(0, 30) / 100.0):
        poses = {b: T[0] for b, T in deep_knee_bend_poses(t).items()}
        if 10 <= i < 20:
            poses = {b: T[0] for b, T in _rotate_about_knee({b: T[None] for b, T in poses.items()}, "tibia",
                                                             cardan_yxz_matrix(0.0, 0.0, math.pi)).items()}
        out = stepper.push(float(t), poses)
        flexions.append(out.tibiofemoral.flexion_rad[0])
        valid.append(out.kinematics_valid[0])
    assert valid == [True] * 10 + [False] * 10 + [True] * 10
    assert all(f == flexions[9] for f in flexions[10:20])
    assert flexions[20] != flexions[9]


def test_hold_last_valid():
    held, last = hold_last_valid(np.array([np.nan, 1.0, 2.0, 9.0, 3.0]), np.array([0, 1, 1, 0, 1], bool))
    np.testing.assert_array_equal(held[1:], [1.0, 2.0, 2.0, 3.0])
    assert np.isnan(held[0]) and last == 3.0


def test_stepper_rejects_time_going_backwards(config):
    stepper = OptotrakStepper(OptotrakCamera(config, LANDMARKS, "right"))
    poses = {b: T[0] for b, T in deep_knee_bend_poses(0.0).items()}
    stepper.push(1.0, poses)
    with pytest.raises(ValueError, match="before the previous sample"):
        stepper.push(0.5, poses)
    stepper.reset()
    stepper.push(0.5, poses)


# ------------------------------------------------------------------ configuration


def _document():
    from kks_rig.core.optotrak import default_config_path
    return yaml.safe_load(default_config_path().read_text())


@pytest.mark.parametrize("edit, field", [
    (lambda d: d.update(frame_rate_hz=-5.0), "frame_rate_hz"),
    (lambda d: d.update(latency_s="soon"), "latency_s"),
    (lambda d: d.update(visibility_cone_rad=4.0), "visibility_cone_rad"),
    (lambda d: d.update(seed=1.5), "seed"),
    (lambda d: d.update(min_markers=2), "min_markers"),
    (lambda d: d.update(shutter_s=0.001), "shutter_s"),
    (lambda d: d.pop("latency_s"), "latency_s"),
    (lambda d: d["marker_bodies"].pop("patella"), "marker_bodies.patella"),
    (lambda d: d["marker_bodies"]["tibia"].update(layout_m=[[0, 0], [0.01, 0], [0.02, 0]]),
     "marker_bodies.tibia.layout_m"),
    (lambda d: d["marker_bodies"]["femur"].update(normal=[0, 0, 0]), "marker_bodies.femur.normal"),
    (lambda d: d["marker_bodies"]["femur"].update(u_axis=[0.3, -1.0, 0.0]), "marker_bodies.femur.u_axis"),
    (lambda d: d["camera"].update(look_at_m=d["camera"]["position_m"]), "camera.look_at_m"),
    (lambda d: d.update(format="kneesim-optotrak/0"), "format"),
])
def test_bad_configuration_names_the_field(edit, field):
    doc = _document()
    edit(doc)
    with pytest.raises(OptotrakConfigError, match=field.replace(".", r"\.")) as info:
        parse_optotrak_config(doc, source="optotrak.yaml")
    assert str(info.value).startswith("optotrak.yaml: ")


def test_bad_file_and_overrides_name_the_file(tmp_path):
    path = tmp_path / "camera.yaml"
    path.write_text("format: [unclosed\n")
    with pytest.raises(OptotrakConfigError, match="camera.yaml"):
        load_optotrak_config(path)
    with pytest.raises(OptotrakConfigError, match="latency_s"):
        load_optotrak_config(None, latency_s=-1.0)
    assert load_optotrak_config(None, seed=7).seed == 7
