"""Feedback law of one rig actuator channel: PID with anti-windup, rate and travel limits.

Data form
---------
Scalars in the channel's SI quantity: a load channel tracks a load (N or N m)
and outputs a force demand in the same unit; the position channel tracks a
position (m or rad) and outputs a position demand. ``dt_s`` is simulation
time between control ticks.

The law, per tick (backward-Euler integral, filtered derivative on the
measurement so setpoint steps do not kick)::

    e      = r - y
    rate   = (y_prev - y) / dt                              # derivative of -y
    d      = (tau d_prev + dt rate) / (tau + dt)            # first-order filter
    u_raw  = ff r + kp e + I + kd d
    u      = clip(u_raw, u_min, u_max), then |u - u_prev| <= rate_limit dt
    I     += ki e dt, unless u is limited in the direction e pushes
            (conditional integration), and |I| <= integral_limit

``ff`` is the setpoint feedforward: 1 for load channels of a force-demand
actuator (the demand is the wanted load, feedback trims friction and lag),
1 for the position channel (the demand is the wanted position).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class PidGains:
    """Gains and limits of one channel's controller.

    Parameters
    ----------
    kp : float
        Proportional gain, command unit per tracked unit.
    ki : float
        Integral gain, command unit per (tracked unit s).
    kd : float
        Derivative gain, command unit s per tracked unit.
    feedforward : float
        Gain of the setpoint fed straight to the command (1 for demand-type actuators).
    output_min, output_max : float
        Command limits (load limits for a load channel, travel for a position channel).
    rate_limit_per_s : float
        Largest change of the command per second of simulation time (inf = none).
    integral_limit : float
        Bound on the magnitude of the integral term, command unit.
    derivative_filter_s : float
        Time constant of the first-order filter on the derivative, s.
    """

    kp: float = 0.0
    ki: float = 0.0
    kd: float = 0.0
    feedforward: float = 1.0
    output_min: float = -math.inf
    output_max: float = math.inf
    rate_limit_per_s: float = math.inf
    integral_limit: float = math.inf
    derivative_filter_s: float = 0.0

    def __post_init__(self) -> None:
        for name in ("kp", "ki", "kd", "rate_limit_per_s", "integral_limit", "derivative_filter_s"):
            value = getattr(self, name)
            if not (value >= 0.0):
                raise ValueError(f"PidGains.{name} must be >= 0, got {value!r}")
        if not self.output_min < self.output_max:
            raise ValueError(f"PidGains.output_min ({self.output_min}) must be below output_max ({self.output_max})")


@dataclass(frozen=True)
class PidState:
    """Memory of the controller between ticks."""

    integral: float = 0.0
    previous_measurement: float = math.nan
    filtered_derivative: float = 0.0
    previous_output: float = math.nan


def pid_update(gains: PidGains, state: PidState, setpoint: float, measurement: float,
               dt_s: float) -> tuple[float, PidState]:
    """Advance the controller by one tick.

    Parameters
    ----------
    gains : PidGains
    state : PidState
        State after the previous tick (``PidState()`` at start).
    setpoint, measurement : float
        Tracked quantity, channel unit.
    dt_s : float
        Simulation time since the previous tick, s (> 0).

    Returns
    -------
    command : float
        Actuator demand, channel command unit, within the gains' limits.
    state : PidState
        State to pass to the next call.

    Raises
    ------
    ValueError
        When ``dt_s`` is not positive or an input is not finite.
    """
    if not dt_s > 0.0:
        raise ValueError(f"dt_s must be > 0, got {dt_s!r}")
    if not (math.isfinite(setpoint) and math.isfinite(measurement)):
        raise ValueError(f"setpoint and measurement must be finite, got {setpoint!r}, {measurement!r}")
    error = setpoint - measurement
    previous = state.previous_measurement if math.isfinite(state.previous_measurement) else measurement
    raw_rate = (previous - measurement) / dt_s  # derivative of -y: no kick on setpoint steps
    tau = gains.derivative_filter_s
    derivative = raw_rate if tau == 0.0 else (tau * state.filtered_derivative + dt_s * raw_rate) / (tau + dt_s)

    unclipped = gains.feedforward * setpoint + gains.kp * error + state.integral + gains.kd * derivative
    command = min(max(unclipped, gains.output_min), gains.output_max)
    if math.isfinite(state.previous_output) and math.isfinite(gains.rate_limit_per_s):
        step = gains.rate_limit_per_s * dt_s
        command = min(max(command, state.previous_output - step), state.previous_output + step)

    # Conditional integration: integrate only if it does not push further into a limit.
    limited_high = command < unclipped
    limited_low = command > unclipped
    integral = state.integral
    if not ((limited_high and error > 0.0) or (limited_low and error < 0.0)):
        integral = integral + gains.ki * error * dt_s
        integral = min(max(integral, -gains.integral_limit), gains.integral_limit)

    # every field is new: construct rather than dataclasses.replace (5x slower, and this runs per channel per tick)
    return command, PidState(integral=integral, previous_measurement=measurement,
                             filtered_derivative=derivative, previous_output=command)
