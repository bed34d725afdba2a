"""PID law of the rig controllers, on plants with known answers."""

import math

import pytest

from kks_rig.core.pid import PidGains, PidState, pid_update
from kks_rig.core.setpoint import SetpointSchedule
from kks_rig.core.channels import ControllerConfigError, load_controller_config, CHANNELS


def simulate_first_order_plant(gains, setpoint, *, tau_s=0.05, gain=1.0, disturbance=0.0, dt_s=0.005, n=2000):
    """y' = (gain * u - y) / tau + disturbance, explicit Euler at the control tick."""
    y, state, ys, us = 0.0, PidState(), [], []
    for _ in range(n):
        u, state = pid_update(gains, state, setpoint, y, dt_s)
        y += dt_s * ((gain * u - y) / tau_s + disturbance)
        ys.append(y)
        us.append(u)
    return ys, us, state


def test_integral_action_removes_steady_state_error_of_a_lossy_actuator():
    # Actuator delivers 80 % of its demand (friction-like loss): feedforward alone leaves 20 % error.
    ff_only, _, _ = simulate_first_order_plant(PidGains(), 100.0, gain=0.8)
    assert ff_only[-1] == pytest.approx(80.0, rel=1e-3)
    pid, _, _ = simulate_first_order_plant(PidGains(kp=0.3, ki=8.0), 100.0, gain=0.8)
    assert pid[-1] == pytest.approx(100.0, abs=1e-3)


def test_output_limits_hold_and_integral_does_not_wind_up():
    gains = PidGains(kp=1.0, ki=50.0, output_min=-10.0, output_max=10.0)
    ys, us, state = simulate_first_order_plant(gains, 100.0, n=400)  # unreachable setpoint
    assert max(us) <= 10.0 and min(us) >= -10.0
    # Conditional integration: the integral stopped growing once the output saturated.
    assert abs(state.integral) < 50.0 * 100.0 * 0.005 * 10  # bounded by ~10 ticks of windup
    # After the setpoint drops into range, the output leaves saturation within a few ticks.
    u, s = pid_update(gains, state, 1.0, ys[-1], 0.005)
    steps = 0
    while u >= 10.0 and steps < 50:
        u, s = pid_update(gains, s, 1.0, ys[-1], 0.005)
        steps += 1
    assert steps < 5


def test_rate_limit_bounds_every_change_of_the_command():
    gains = PidGains(kp=10.0, rate_limit_per_s=100.0)
    _, us, _ = simulate_first_order_plant(gains, 50.0, n=200)
    steps = [abs(b - a) for a, b in zip(us[:-1], us[1:])]
    assert max(steps) <= 100.0 * 0.005 + 1e-12


def test_derivative_acts_on_measurement_so_setpoint_steps_do_not_kick():
    gains = PidGains(kd=1.0, feedforward=0.0)
    u0, state = pid_update(gains, PidState(), 0.0, 0.0, 0.01)
    u1, _ = pid_update(gains, state, 1000.0, 0.0, 0.01)
    assert u0 == 0.0 and u1 == 0.0


def test_bad_inputs_are_rejected_by_name():
    with pytest.raises(ValueError, match="dt_s"):
        pid_update(PidGains(), PidState(), 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="finite"):
        pid_update(PidGains(), PidState(), math.nan, 0.0, 0.01)
    with pytest.raises(ValueError, match="kp"):
        PidGains(kp=-1.0)


def test_setpoint_ramps_linearly_and_live_changes_start_from_the_current_value():
    s = SetpointSchedule(0.0)
    s.schedule(1.0, 10.0, ramp_time_s=2.0)
    assert s.value(0.5) == 0.0
    assert s.value(2.0) == pytest.approx(5.0)
    s.schedule(0.0, -4.0)  # live change stamped in the past: applies now, as a step
    assert s.value(2.5) == -4.0
    assert s.value(10.0) == -4.0


def test_setpoints_are_clamped_to_the_channel_limits():
    s = SetpointSchedule(0.0, low=-1.0, high=2.0)
    s.schedule(0.0, 5.0)
    assert s.value(0.1) == 2.0


def test_bundled_controller_config_loads_for_every_channel():
    for channel in CHANNELS:
        config = load_controller_config(channel)
        assert config.channel == channel


def test_controller_config_errors_name_file_and_field(tmp_path):
    bad = tmp_path / "c.yaml"
    bad.write_text("channels:\n  hip_is:\n    mode: load\n    kp: fast\n")
    with pytest.raises(ControllerConfigError, match=r"c.yaml: channels.hip_is.kp: not a number"):
        load_controller_config("hip_is", bad)
    bad.write_text("channels:\n  hip_is:\n    mode: load\n    kpp: 1\n")
    with pytest.raises(ControllerConfigError, match=r"unknown field\(s\) kpp"):
        load_controller_config("hip_is", bad)
    with pytest.raises(ControllerConfigError, match="unknown channel"):
        load_controller_config("knee", bad)
