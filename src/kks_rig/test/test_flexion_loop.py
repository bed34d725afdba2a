"""Outer knee flexion loop of the quadriceps channel, on a knee plant with a known answer."""

import math

import numpy as np
import pytest

from kks_rig.core.activity import ActivityError, activities_dir, load_activity, parse_activity
from kks_rig.core.flexion_loop import (FlexionLoopConfigError, FlexionLoopGains, FlexionLoopState,
                                       flexion_loop_gains_from_mapping, flexion_loop_update,
                                       load_flexion_loop_gains, measured_knee_flexion_from_encoders,
                                       measured_knee_flexion_rad)
from kks_rig.core.pid import PidGains, PidState, pid_update
from kks_rig.core.setpoint import SetpointSchedule

DEG = math.pi / 180.0
DT_S = 0.005


def run_knee(gains, *, true_arm_m, feedforward_arm_m=0.034, closed=True, cycle_s=15.0, peak_rad=115 * DEG):
    """Quasi-static knee in the rig: flexion = -(travel) / true_arm from 0 travel at 0 rad.

    The quadriceps channel: the bundled PID (kp 0.5, ki 2, rate 0.05 m/s) on a
    first-order position servo of 8 Hz. The activity's feedforward assumes a
    ``feedforward_arm_m`` moment arm; the specimen's is ``true_arm_m``.
    Returns the largest |target - flexion| over a haversine 10 -> peak -> 10 deg.
    """
    pid = PidGains(kp=0.5, ki=2.0, output_min=-0.10, output_max=0.10, rate_limit_per_s=0.05, integral_limit=0.01)
    tau_s = 1.0 / (2.0 * math.pi * 8.0)
    low = 10 * DEG
    travel = -true_arm_m * low
    servo = travel
    pid_state, loop_state = PidState(), FlexionLoopState()
    worst = 0.0
    for k in range(int(cycle_s / DT_S)):
        t = k * DT_S
        target = low + (peak_rad - low) * 0.5 * (1.0 - math.cos(2.0 * math.pi * t / cycle_s))
        flexion = -travel / true_arm_m
        feedforward = -feedforward_arm_m * target + (feedforward_arm_m - true_arm_m) * low  # re-referenced at start
        setpoint = feedforward
        if closed:
            setpoint, loop_state = flexion_loop_update(gains, loop_state, target, flexion, feedforward, DT_S)
        command, pid_state = pid_update(pid, pid_state, setpoint, travel, DT_S)
        servo += (command - servo) * (1.0 - math.exp(-DT_S / tau_s))
        travel = servo
        worst = max(worst, abs(target - flexion))
    return worst


def test_closed_loop_tracks_a_specimen_whose_moment_arm_differs_from_the_feedforward():
    gains = load_flexion_loop_gains()
    for true_arm_m in (0.028, 0.045):
        open_loop = run_knee(gains, true_arm_m=true_arm_m, closed=False)
        closed_loop = run_knee(gains, true_arm_m=true_arm_m)
        assert open_loop > 15 * DEG      # the feedforward alone is 20-30 deg off at the peak
        assert closed_loop < 2.5 * DEG, math.degrees(closed_loop)


def test_sign_more_flexion_wanted_means_less_travel():
    gains = FlexionLoopGains(kp_m_per_rad=0.02, ki_m_per_rad_s=0.0)
    travel, _ = flexion_loop_update(gains, FlexionLoopState(), 1.0, 0.9, 0.0, DT_S)
    assert travel == pytest.approx(-0.002)
    travel, _ = flexion_loop_update(gains, FlexionLoopState(), 0.9, 1.0, 0.0, DT_S)
    assert travel == pytest.approx(0.002)


def test_travel_limit_holds_and_the_integral_does_not_wind_up():
    gains = FlexionLoopGains(kp_m_per_rad=0.02, ki_m_per_rad_s=0.5, integral_limit_m=1.0, travel_min_m=-0.05,
                             travel_max_m=0.05, rate_limit_m_per_s=math.inf)
    state = FlexionLoopState()
    for _ in range(2000):   # an unreachable target: the knee does not move
        travel, state = flexion_loop_update(gains, state, 3.0, 0.5, -0.04, DT_S)
        assert -0.05 <= travel <= 0.05
    assert travel == -0.05
    # conditional integration: the integral stopped once the output hit the limit
    assert state.integral_m < 0.5 * 2.5 * DT_S * 5
    # the target comes back within reach: the loop leaves the limit at once
    travel, state = flexion_loop_update(gains, state, 0.5, 0.5, -0.04, DT_S)
    assert travel > -0.05


def test_integral_bound_and_rate_limit():
    gains = FlexionLoopGains(kp_m_per_rad=0.0, ki_m_per_rad_s=1.0, integral_limit_m=0.003,
                             rate_limit_m_per_s=0.05, travel_min_m=-1.0, travel_max_m=1.0)
    state = FlexionLoopState()
    travels = []
    for _ in range(400):
        travel, state = flexion_loop_update(gains, state, 1.0, 0.0, 0.0, DT_S)
        travels.append(travel)
    assert abs(state.integral_m) == pytest.approx(0.003)
    assert max(abs(b - a) for a, b in zip(travels[:-1], travels[1:])) <= 0.05 * DT_S + 1e-15
    # a feedforward step is rate limited too
    travel, _ = flexion_loop_update(gains, state, 1.0, 1.0, 0.5, DT_S)
    assert travel == pytest.approx(travels[-1] + 0.05 * DT_S)


def test_measured_flexion_is_the_ankle_minus_hip_encoder_rotation():
    assert measured_knee_flexion_rad(0.0, 0.3) == pytest.approx(0.3)
    assert measured_knee_flexion_rad(-0.5, 0.5, 0.1) == pytest.approx(1.1)
    assert measured_knee_flexion_rad(0.3, 0.0) == pytest.approx(-0.3)


def test_measured_flexion_from_encoders_needs_both_flexion_channels():
    positions = {"hip_is": -0.2, "hip_flexion": -0.5, "ankle_flexion": 0.5, "quadriceps": 0.01}
    assert measured_knee_flexion_from_encoders(positions, 0.1) == pytest.approx(1.1)
    assert measured_knee_flexion_from_encoders({"ankle_flexion": 0.5}) is None
    assert measured_knee_flexion_from_encoders({"hip_flexion": 0.5}) is None


def test_bad_inputs_and_config_fields_are_named():
    gains = FlexionLoopGains()
    with pytest.raises(ValueError, match="dt_s"):
        flexion_loop_update(gains, FlexionLoopState(), 0.0, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="finite"):
        flexion_loop_update(gains, FlexionLoopState(), math.nan, 0.0, 0.0, DT_S)
    with pytest.raises(FlexionLoopConfigError, match="flexion_loop.kp"):
        flexion_loop_gains_from_mapping({"kp": 1.0}, source="f.yaml")
    with pytest.raises(FlexionLoopConfigError, match="kp_m_per_rad"):
        flexion_loop_gains_from_mapping({"kp_m_per_rad": -1.0}, source="f.yaml")
    with pytest.raises(FlexionLoopConfigError, match="travel_min_m"):
        flexion_loop_gains_from_mapping({"travel_min_m": 0.1, "travel_max_m": 0.0}, source="f.yaml")
    bundled = load_flexion_loop_gains()
    assert bundled.travel_min_m < 0.0 < bundled.travel_max_m and bundled.kp_m_per_rad > 0.0


def test_deep_knee_bend_target_schedule_starts_at_settle_and_replays_the_target():
    profile = load_activity("deep_knee_bend")
    assert profile.flexion_loop_channels == ("quadriceps",)
    t0 = 50.0
    schedule = SetpointSchedule(math.nan)
    for change in profile.target_schedule("flexion_rad", t_start_s=t0):
        schedule.schedule(*change)
    settle0 = profile.phase_bounds()["settle"][0]
    return0 = profile.phase_bounds()["return"][0]
    t = np.arange(0.0, profile.duration_s + 1.0, 0.01)
    replayed = np.array([schedule.value(t0 + x) for x in t])
    # the loop is open before the settle phase and from the return phase on
    assert np.all(np.isnan(replayed[t < settle0 - 1e-9]))
    assert np.all(np.isnan(replayed[t >= return0 + 1e-9]))
    on = (t >= settle0 + 1e-9) & (t < return0 - 1e-9)
    # linear between the 0.05 s samples: |error| <= max|f''| h^2 / 8 = 0.153 rad/s^2 * 0.05^2 / 8 s^2
    wave = profile.targets["flexion_rad"]
    bound = (wave.peak - wave.start) * 0.5 * (2 * math.pi / profile.cycle_s) ** 2 * profile.sample_period_s ** 2 / 8
    np.testing.assert_allclose(replayed[on], profile.target("flexion_rad", t[on]), atol=bound + 1e-9)


def test_flexion_loop_only_on_the_quadriceps_in_position_with_a_target():
    import yaml
    doc = yaml.safe_load((activities_dir() / "deep_knee_bend.yaml").read_text())
    doc["channels"]["hip_is"]["flexion_loop"] = True
    with pytest.raises(ActivityError, match="channels.hip_is.flexion_loop"):
        parse_activity(doc, source="x.yaml")
    doc = yaml.safe_load((activities_dir() / "deep_knee_bend.yaml").read_text())
    doc["channels"]["quadriceps"]["flexion_loop"] = "yes"
    with pytest.raises(ActivityError, match="channels.quadriceps.flexion_loop"):
        parse_activity(doc, source="x.yaml")
