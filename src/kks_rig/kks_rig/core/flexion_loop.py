"""Outer knee-flexion loop of the quadriceps channel, as a KKS operator runs it.

The quadriceps actuator stays in position control (its own PID in
``kks_rig.core.pid`` tracks a travel setpoint). This loop makes that travel
setpoint from the knee flexion the rig measures and the activity's flexion
target:

    flexion_measured = flexion_at_mounting + (ankle_flexion - hip_flexion)

from the hip and ankle flexion encoders (both rotate about the rig's +y axis,
so their difference is the femur-tibia rotation in the sagittal plane; this is
what the rig can measure, not the solver's Grood-Suntay ground truth), and

    e      = flexion_target - flexion_measured                    rad
    u_raw  = travel_feedforward - (kp e + I)                      m
    u      = clip(u_raw, travel_min, travel_max), then |u - u_prev| <= rate_limit dt
    I     += ki e dt, unless u is limited in the direction e pushes
            (conditional integration), and |I| <= integral_limit

The sign: quadriceps travel is + toward the hip (extends the knee), so more
flexion wanted (e > 0) means less travel. ``travel_feedforward`` is the
activity's open-loop travel (``flexion_feedforward``: one tendon moment arm
per radian), so the loop only corrects what the moment arm gets wrong.

Scalars in SI (rad, m, s); plain Python, no ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Mapping

import yaml

__all__ = ["FlexionLoopGains", "FlexionLoopState", "FlexionLoopConfigError", "measured_knee_flexion_rad",
           "measured_knee_flexion_from_encoders",
           "flexion_loop_update", "load_flexion_loop_gains", "TARGET_NAME"]

#: Name of the flexion target on /kks/setpoint (knee_msgs/ActuatorSetpoint.name).
TARGET_NAME = "knee_flexion"


class FlexionLoopConfigError(ValueError):
    """A bad ``flexion_loop`` section; the message names the file and field."""


@dataclass(frozen=True)
class FlexionLoopGains:
    """Gains and limits of the flexion loop.

    Parameters
    ----------
    kp_m_per_rad : float, m/rad
        Travel correction per radian of flexion error.
    ki_m_per_rad_s : float, m/(rad s)
        Integral gain.
    integral_limit_m : float, m
        Bound on the magnitude of the integral correction (anti-windup).
    rate_limit_m_per_s : float, m/s
        Largest change of the travel setpoint per second of simulation time.
    travel_min_m, travel_max_m : float, m
        Travel setpoint limits.
    flexion_at_mounting_rad : float, rad
        Knee flexion at the rig's mounting pose (all encoders zero); the
        specimen file's ``mounting.flexion_at_mounting_rad``.
    """

    kp_m_per_rad: float = 0.02
    ki_m_per_rad_s: float = 0.1
    integral_limit_m: float = 0.02
    rate_limit_m_per_s: float = 0.05
    travel_min_m: float = -0.11
    travel_max_m: float = 0.05
    flexion_at_mounting_rad: float = 0.0

    def __post_init__(self) -> None:
        for name in ("kp_m_per_rad", "ki_m_per_rad_s", "integral_limit_m", "rate_limit_m_per_s"):
            value = getattr(self, name)
            if not (value >= 0.0):
                raise ValueError(f"FlexionLoopGains.{name} must be >= 0, got {value!r}")
        if not self.travel_min_m < self.travel_max_m:
            raise ValueError(f"FlexionLoopGains.travel_min_m ({self.travel_min_m}) must be below "
                             f"travel_max_m ({self.travel_max_m})")
        if not math.isfinite(self.flexion_at_mounting_rad):
            raise ValueError(f"FlexionLoopGains.flexion_at_mounting_rad must be finite, "
                             f"got {self.flexion_at_mounting_rad!r}")


@dataclass(frozen=True)
class FlexionLoopState:
    """Memory of the loop between ticks."""

    integral_m: float = 0.0
    previous_travel_m: float = math.nan


def measured_knee_flexion_rad(hip_flexion_rad: float, ankle_flexion_rad: float,
                              flexion_at_mounting_rad: float = 0.0) -> float:
    """Knee flexion from the rig's hip and ankle flexion encoders, rad.

    Both joints rotate about the rig's +y axis; the knee flexes by the tibia's
    rotation relative to the femur, ``ankle - hip``, from its flexion at
    mounting. Exact for a knee moving in the sagittal plane; the knee's own
    varus-valgus and internal-external rotations make it differ from the
    Grood-Suntay flexion by a fraction of a degree.
    """
    return flexion_at_mounting_rad + (ankle_flexion_rad - hip_flexion_rad)


def measured_knee_flexion_from_encoders(positions: Mapping[str, float],
                                        flexion_at_mounting_rad: float = 0.0) -> float | None:
    """:func:`measured_knee_flexion_rad` from a channel -> encoder position map, rad.

    ``positions`` maps actuator channel names (``RigState.actuators[].name``)
    to their measured positions; None when the hip or ankle flexion encoder is
    missing from it.
    """
    hip = positions.get("hip_flexion")
    ankle = positions.get("ankle_flexion")
    if hip is None or ankle is None:
        return None
    return measured_knee_flexion_rad(hip, ankle, flexion_at_mounting_rad)


def flexion_loop_update(gains: FlexionLoopGains, state: FlexionLoopState, flexion_target_rad: float,
                        flexion_measured_rad: float, travel_feedforward_m: float,
                        dt_s: float) -> tuple[float, FlexionLoopState]:
    """Advance the loop by one tick.

    Parameters
    ----------
    gains : FlexionLoopGains
    state : FlexionLoopState
        State after the previous tick (``FlexionLoopState()`` at engagement).
    flexion_target_rad, flexion_measured_rad : float, rad
    travel_feedforward_m : float, m
        The activity's open-loop travel at this tick.
    dt_s : float, s, > 0

    Returns
    -------
    travel_setpoint_m : float, m
        Setpoint for the quadriceps position controller, within the travel and rate limits.
    state : FlexionLoopState

    Raises
    ------
    ValueError
        When ``dt_s`` is not positive or an input is not finite.
    """
    if not dt_s > 0.0:
        raise ValueError(f"dt_s must be > 0, got {dt_s!r}")
    if not (math.isfinite(flexion_target_rad) and math.isfinite(flexion_measured_rad)
            and math.isfinite(travel_feedforward_m)):
        raise ValueError(f"inputs must be finite, got target {flexion_target_rad!r}, measured "
                         f"{flexion_measured_rad!r}, feedforward {travel_feedforward_m!r}")
    error_rad = flexion_target_rad - flexion_measured_rad
    unclipped = travel_feedforward_m - (gains.kp_m_per_rad * error_rad + state.integral_m)
    travel = min(max(unclipped, gains.travel_min_m), gains.travel_max_m)
    previous = state.previous_travel_m
    if math.isfinite(previous) and math.isfinite(gains.rate_limit_m_per_s):
        step = gains.rate_limit_m_per_s * dt_s
        travel = min(max(travel, previous - step), previous + step)
    # a positive error asks for less travel: limited low blocks integrating e > 0
    limited_low = travel > unclipped
    limited_high = travel < unclipped
    integral = state.integral_m
    if not ((limited_low and error_rad > 0.0) or (limited_high and error_rad < 0.0)):
        integral = integral + gains.ki_m_per_rad_s * error_rad * dt_s
        integral = min(max(integral, -gains.integral_limit_m), gains.integral_limit_m)
    return travel, replace(state, integral_m=integral, previous_travel_m=travel)


_FIELDS = {"kp_m_per_rad", "ki_m_per_rad_s", "integral_limit_m", "rate_limit_m_per_s", "travel_min_m",
           "travel_max_m", "flexion_at_mounting_rad"}


def flexion_loop_gains_from_mapping(raw: Mapping, *, source: str = "<mapping>") -> FlexionLoopGains:
    """Gains from a ``flexion_loop`` mapping; unknown fields are errors."""
    if not isinstance(raw, Mapping):
        raise FlexionLoopConfigError(f"{source}: flexion_loop: expected a mapping, got {raw!r}")
    unknown = sorted(set(raw) - _FIELDS)
    if unknown:
        raise FlexionLoopConfigError(f"{source}: flexion_loop.{unknown[0]}: unknown field")
    values = {}
    for name, value in raw.items():
        if isinstance(value, bool):
            raise FlexionLoopConfigError(f"{source}: flexion_loop.{name}: not a number: {value!r}")
        try:
            values[name] = float(value)
        except (TypeError, ValueError):
            raise FlexionLoopConfigError(f"{source}: flexion_loop.{name}: not a number: {value!r}") from None
    try:
        return FlexionLoopGains(**values)
    except ValueError as exc:
        raise FlexionLoopConfigError(f"{source}: flexion_loop: {exc}") from None


def load_flexion_loop_gains(path: str | Path | None = None) -> FlexionLoopGains:
    """The ``flexion_loop`` section of the controller file (default ``config/controllers.yaml``)."""
    from .channels import default_config_path
    path = Path(path) if path else default_config_path()
    try:
        document = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise FlexionLoopConfigError(f"{path}: cannot read controller configuration: {exc}") from exc
    if not isinstance(document, Mapping) or "flexion_loop" not in document:
        raise FlexionLoopConfigError(f"{path}: flexion_loop: missing")
    return flexion_loop_gains_from_mapping(document["flexion_loop"], source=str(path))
