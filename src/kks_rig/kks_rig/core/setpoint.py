"""Setpoint of a channel over simulation time: scheduled changes with linear ramps.

A change ``(t_start_s, value, ramp_time_s)`` moves the setpoint from wherever
it is at ``t_start_s`` linearly to ``value`` over ``ramp_time_s``. Changes are
applied in order of their start time, so an activity profile sent ahead of
time gives the same setpoint history however fast the graph runs; a change
stamped at or before "now" (a live `ros2 topic pub`) starts at the next tick.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, field


@dataclass
class SetpointSchedule:
    """Mutable schedule of one channel's setpoint (simulation time, s)."""

    initial: float
    low: float = float("-inf")
    high: float = float("inf")
    _changes: list[tuple[float, int, float, float]] = field(default_factory=list)
    _counter: int = 0
    _anchor_t_s: float = 0.0
    _anchor_value: float = float("nan")
    _target: float = float("nan")
    _ramp_end_s: float = 0.0

    def __post_init__(self) -> None:
        self._anchor_value = self._target = self._clamp(self.initial)

    def _clamp(self, value: float) -> float:
        return min(max(value, self.low), self.high)

    def schedule(self, t_start_s: float, value: float, ramp_time_s: float = 0.0) -> None:
        """Add a change; ties keep arrival order."""
        if ramp_time_s < 0.0:
            raise ValueError(f"ramp_time_s must be >= 0, got {ramp_time_s}")
        bisect.insort(self._changes, (float(t_start_s), self._counter, float(value), float(ramp_time_s)))
        self._counter += 1

    def _value_of_current_ramp(self, t_s: float) -> float:
        if t_s >= self._ramp_end_s or self._ramp_end_s <= self._anchor_t_s:
            return self._target
        fraction = (t_s - self._anchor_t_s) / (self._ramp_end_s - self._anchor_t_s)
        return self._anchor_value + fraction * (self._target - self._anchor_value)

    def value(self, t_s: float) -> float:
        """Setpoint at simulation time ``t_s`` (call with non-decreasing times)."""
        while self._changes and self._changes[0][0] <= t_s:
            start, _, target, ramp = self._changes.pop(0)
            start = max(start, self._anchor_t_s)
            current = self._value_of_current_ramp(start)
            self._anchor_t_s, self._anchor_value = start, current
            self._target, self._ramp_end_s = self._clamp(target), start + ramp
        return self._value_of_current_ramp(t_s)

    @property
    def pending(self) -> int:
        return len(self._changes)
