"""The actuator channels of the Kansas Knee Simulator and the controller configuration file.

Five load-controlled axes at hip and ankle plus the quadriceps actuator in
position control (METHODS section 6, Appendix A6). Which axis is "the fifth"
(hip flexion torque or ankle varus-valgus torque) and every gain and limit
come from ``config/controllers.yaml``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import yaml

from .pid import PidGains

LINEAR, ROTARY = 0, 1
MODE_FREE, MODE_LOAD, MODE_POSITION, MODE_SAFE = 0, 1, 2, 3  # = knee_msgs/ActuatorState.MODE_*

#: channel -> (kind, unit of position, unit of load)
CHANNELS: Mapping[str, tuple[int, str, str]] = {
    "hip_is": (LINEAR, "m", "N"),
    "hip_flexion": (ROTARY, "rad", "N m"),
    "ankle_flexion": (ROTARY, "rad", "N m"),
    "ankle_ie": (ROTARY, "rad", "N m"),
    "ankle_ml": (LINEAR, "m", "N"),
    "ankle_vv": (ROTARY, "rad", "N m"),
    "quadriceps": (LINEAR, "m", "N"),
}

_MODES = {"load": MODE_LOAD, "position": MODE_POSITION}


class ControllerConfigError(ValueError):
    """A controller configuration that names a bad field; the message says which."""


@dataclass(frozen=True)
class ChannelControllerConfig:
    """Resolved configuration of one channel's controller.

    Attributes
    ----------
    channel : str
    mode : int
        MODE_LOAD or MODE_POSITION.
    gains : PidGains
    initial_setpoint : float
        Setpoint before any profile or operator change, channel unit.
    setpoint_min, setpoint_max : float
        Travel limits (position mode) or load limits (load mode); setpoints are clamped to them.
    """

    channel: str
    mode: int
    gains: PidGains
    initial_setpoint: float
    setpoint_min: float
    setpoint_max: float

    @property
    def kind(self) -> int:
        return CHANNELS[self.channel][0]


def default_config_path() -> Path:
    return Path(__file__).resolve().parents[1] / "config" / "controllers.yaml"


def load_controller_config(channel: str, path: str | Path | None = None) -> ChannelControllerConfig:
    """Read one channel's controller configuration from the YAML file.

    Raises
    ------
    ControllerConfigError
        Naming the file and the field for any missing, unknown or invalid value.
    """
    path = Path(path) if path else default_config_path()
    if channel not in CHANNELS:
        raise ControllerConfigError(f"unknown channel '{channel}'; expected one of {', '.join(CHANNELS)}")
    try:
        document = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ControllerConfigError(f"{path}: cannot read controller configuration: {exc}") from exc
    where = f"{path}: channels.{channel}"
    try:
        entry = dict(document["channels"][channel])
    except (KeyError, TypeError) as exc:
        raise ControllerConfigError(f"{where}: missing") from exc
    known = {"mode", "kp", "ki", "kd", "feedforward", "command_min", "command_max", "rate_limit_per_s",
             "integral_limit", "derivative_filter_s", "initial_setpoint", "setpoint_min", "setpoint_max"}
    unknown = sorted(set(entry) - known)
    if unknown:
        raise ControllerConfigError(f"{where}: unknown field(s) {', '.join(unknown)}")
    if entry.get("mode") not in _MODES:
        raise ControllerConfigError(f"{where}.mode: must be 'load' or 'position', got {entry.get('mode')!r}")

    def number(name: str, default: float) -> float:
        value = entry.get(name, default)
        try:
            value = float(value)
        except (TypeError, ValueError) as exc:
            raise ControllerConfigError(f"{where}.{name}: not a number: {value!r}") from exc
        if math.isnan(value):
            raise ControllerConfigError(f"{where}.{name}: NaN")
        return value

    try:
        gains = PidGains(kp=number("kp", 0.0), ki=number("ki", 0.0), kd=number("kd", 0.0),
                         feedforward=number("feedforward", 1.0),
                         output_min=number("command_min", -math.inf), output_max=number("command_max", math.inf),
                         rate_limit_per_s=number("rate_limit_per_s", math.inf),
                         integral_limit=number("integral_limit", math.inf),
                         derivative_filter_s=number("derivative_filter_s", 0.0))
    except ValueError as exc:
        raise ControllerConfigError(f"{where}: {exc}") from exc
    low, high = number("setpoint_min", -math.inf), number("setpoint_max", math.inf)
    if not low < high:
        raise ControllerConfigError(f"{where}: setpoint_min must be below setpoint_max")
    initial = number("initial_setpoint", 0.0)
    return ChannelControllerConfig(channel=channel, mode=_MODES[entry["mode"]], gains=gains,
                                   initial_setpoint=min(max(initial, low), high),
                                   setpoint_min=low, setpoint_max=high)
