"""Summary statistics of a rig run, accumulated tick by tick (no ROS).

Tracking error of a channel is setpoint minus measured value (load for load
channels, position for the position channel), sampled at every control tick
of the run phase; its RMS is what the summary reports, in the channel's
unit. Flexion range and the flexion tracking error (target minus flexion)
come from the ground-truth kinematics: they evaluate the run, they are not
what the rig's controllers see.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass
class RunMonitor:
    """Accumulates what the end-of-run summary reports."""

    _sq_error: dict[str, float] = field(default_factory=dict)
    _samples: dict[str, int] = field(default_factory=dict)
    _units: dict[str, str] = field(default_factory=dict)
    flexion_min_rad: float = math.inf
    flexion_max_rad: float = -math.inf
    peak_quadriceps_load_n: float = 0.0
    flexion_samples: int = 0
    _flexion_sq_error: float = 0.0
    flexion_error_max_rad: float = 0.0
    sim_start_s: float = math.nan
    sim_end_s: float = math.nan
    wall_start_s: float = math.nan
    wall_end_s: float = math.nan

    def add_tracking(self, channel: str, setpoint: float, measured: float, unit: str) -> None:
        error = setpoint - measured
        self._sq_error[channel] = self._sq_error.get(channel, 0.0) + error * error
        self._samples[channel] = self._samples.get(channel, 0) + 1
        self._units[channel] = unit

    def add_quadriceps_load(self, load_n: float) -> None:
        self.peak_quadriceps_load_n = max(self.peak_quadriceps_load_n, abs(load_n))

    def add_flexion(self, flexion_rad: float) -> None:
        if math.isfinite(flexion_rad):
            self.flexion_min_rad = min(self.flexion_min_rad, flexion_rad)
            self.flexion_max_rad = max(self.flexion_max_rad, flexion_rad)

    def add_flexion_tracking(self, target_rad: float, flexion_rad: float) -> None:
        """One sample of the knee flexion error, target minus reached, rad."""
        if math.isfinite(target_rad) and math.isfinite(flexion_rad):
            error = target_rad - flexion_rad
            self._flexion_sq_error += error * error
            self.flexion_samples += 1
            self.flexion_error_max_rad = max(self.flexion_error_max_rad, abs(error))

    @property
    def flexion_error_rms_rad(self) -> float:
        return math.sqrt(self._flexion_sq_error / self.flexion_samples) if self.flexion_samples else math.nan

    def mark(self, sim_time_s: float, wall_time_s: float) -> None:
        """Record the time of a sample; the first call starts the run's clocks."""
        if math.isnan(self.sim_start_s):
            self.sim_start_s, self.wall_start_s = sim_time_s, wall_time_s
        self.sim_end_s, self.wall_end_s = sim_time_s, wall_time_s

    def tracking_rms(self) -> dict[str, tuple[float, str]]:
        """Channel -> (RMS tracking error, unit)."""
        return {c: (math.sqrt(self._sq_error[c] / self._samples[c]), self._units[c]) for c in sorted(self._samples)}

    @property
    def real_time_factor(self) -> float:
        wall = self.wall_end_s - self.wall_start_s
        return (self.sim_end_s - self.sim_start_s) / wall if wall > 0 else math.nan
