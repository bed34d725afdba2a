"""Activity profiles of the virtual KKS: per-channel setpoint waveforms, phases and schedules.

A profile (``activities/*.yaml``, format ``kneesim-activity/1``, or a user
CSV) gives one cycle of every channel's setpoint as a waveform, plus target
waveforms (``flexion_rad``) that no actuator tracks directly: the quadriceps
is position controlled while knee flexion is the goal, so the profile
carries the flexion target and an open-loop quadriceps travel derived from
it (``flexion_feedforward``). A channel marked ``flexion_loop: true`` closes
the loop: the experiment node sends the target's schedule
(:meth:`ActivityProfile.target_schedule`) and the quadriceps controller adds
the correction of ``kks_rig.core.flexion_loop`` on the measured flexion to
the feedforward travel.

Timeline (profile time ``t_s``, 0 = start; all phases may be 0 long)::

    home     every channel ramps from wherever it is to its home value
    preload  every channel ramps to its cycle start value, waveform(0)
    settle   hold waveform(0)
    run      ``cycles`` repetitions of the cycle (``cycle_s`` each)
    return   every channel ramps back to its home value

Home values default to 0 for load channels and waveform(0) for position
channels. Targets hold their cycle start value before the run and their
cycle end value after it.

Units are SI in files and code: load channels in N or N m, position channels
in m or rad, the setpoint quantity being the channel's mode (see
``kks_rig.core.channels``). Signs are the rig's raw channel signs for a
**right** knee; :meth:`ActivityProfile.for_side` mirrors ``ankle_ml``,
``ankle_ie`` and ``ankle_vv`` (force along y, rotations about x and z) for a
left knee.

Schedules: :meth:`ActivityProfile.setpoint_schedules` turns the timeline into
per-channel lists of :class:`SetpointChange` ``(t_start_s, value, ramp_time_s)``
with the semantics of ``kks_rig.core.setpoint.SetpointSchedule`` and of
``knee_msgs/ActuatorSetpoint``: the waveform is sampled every
``sample_period_s`` and linked by ramps, so the scheduled setpoint equals the
waveform at every sample and interpolates it linearly in between.
"""

from __future__ import annotations

import csv
import io
import math
import os
import pathlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import NamedTuple

import numpy as np
import yaml

from .channels import CHANNELS

__all__ = [
    "FORMAT",
    "PHASES",
    "TARGETS",
    "MIRRORED_CHANNELS",
    "ActivityError",
    "activity_path_problem",
    "Waveform",
    "Constant",
    "Haversine",
    "Table",
    "FlexionFeedforward",
    "ChannelProfile",
    "PhaseDurations",
    "PhaseState",
    "SetpointChange",
    "ActivityProfile",
    "activities_dir",
    "bundled_activity_path",
    "load_activity",
    "parse_activity",
    "load_activity_csv",
    "write_activity_csv",
]

FORMAT = "kneesim-activity/1"
PHASES = ("home", "preload", "settle", "run", "return")
TARGETS = ("flexion_rad",)
MIRRORED_CHANNELS = frozenset({"ankle_ml", "ankle_ie", "ankle_vv"})
SI_UNITS = {"length": "m", "force": "N", "angle": "rad", "time": "s"}
DEFAULT_MODES = {name: ("position" if name == "quadriceps" else "load") for name in CHANNELS}
_MODES = ("load", "position")
_TIME_TOLERANCE_S = 1e-9


class ActivityError(ValueError):
    """An activity profile with a bad field; the message names the file and the field."""


# ------------------------------------------------------------------ waveforms


class Waveform:
    """One cycle of a setpoint: ``value(t_cycle_s, cycle_s)`` for ``0 <= t_cycle_s <= cycle_s``."""

    def value(self, t_cycle_s, cycle_s: float) -> np.ndarray:
        """Waveform value at times within the cycle.

        Parameters
        ----------
        t_cycle_s : (n,) float64 or float, s, in [0, cycle_s]
        cycle_s : float, s

        Returns
        -------
        (n,) float64 (or float), channel unit
        """
        t = np.asarray(t_cycle_s, dtype=np.float64)
        out = self._value(np.clip(t, 0.0, cycle_s) / cycle_s)
        return float(out) if out.ndim == 0 else out

    def _value(self, fraction: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def scaled(self, factor: float) -> "Waveform":
        return Scaled(self, factor)


@dataclass(frozen=True)
class Scaled(Waveform):
    """``factor * inner`` (used to mirror channels for a left knee)."""

    inner: Waveform
    factor: float

    def _value(self, fraction):
        return self.factor * self.inner._value(fraction)


@dataclass(frozen=True)
class Constant(Waveform):
    """``value`` throughout the cycle."""

    level: float

    def _value(self, fraction):
        return np.full(np.shape(fraction), self.level)


@dataclass(frozen=True)
class Haversine(Waveform):
    """``start + (peak - start) (1 - cos(2 pi f)) / 2``: start -> peak at mid-cycle -> start, zero slope at the ends."""

    start: float
    peak: float

    def _value(self, fraction):
        return self.start + (self.peak - self.start) * 0.5 * (1.0 - np.cos(2.0 * np.pi * fraction))


@dataclass(frozen=True)
class Table(Waveform):
    """Piecewise linear through ``(time_fraction, values)``, then ``offset + scale * v``.

    ``time_fraction`` (k,) strictly increasing from 0 to 1; ``values`` (k,).
    """

    time_fraction: np.ndarray
    values: np.ndarray
    scale: float = 1.0
    offset: float = 0.0

    def __post_init__(self) -> None:
        for name in ("time_fraction", "values"):
            a = np.ascontiguousarray(getattr(self, name), dtype=np.float64).copy()
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        if self.time_fraction.ndim != 1 or self.time_fraction.shape != self.values.shape:
            raise ActivityError(f"table: time_fraction {self.time_fraction.shape} and values {self.values.shape} "
                                "must be 1-D of the same length")

    def _value(self, fraction):
        return self.offset + self.scale * np.interp(fraction, self.time_fraction, self.values)


@dataclass(frozen=True)
class FlexionFeedforward(Waveform):
    """Open-loop quadriceps travel for a flexion target.

    ``travel_m = -moment_arm_m * (flexion(t) - flexion_at_zero_travel_rad)``: the
    rig's quadriceps travel is + toward the hip (extends the knee), and the
    tendon moves about one moment arm per radian of flexion. The experiment
    node corrects the remaining error in closed loop.
    """

    flexion: Waveform
    moment_arm_m: float
    flexion_at_zero_travel_rad: float

    def _value(self, fraction):
        return -self.moment_arm_m * (self.flexion._value(fraction) - self.flexion_at_zero_travel_rad)


# ------------------------------------------------------------------ profile


@dataclass(frozen=True)
class ChannelProfile:
    """One channel's part of a profile.

    Attributes
    ----------
    name : str
        Channel (``kks_rig.core.channels.CHANNELS``).
    mode : {'load', 'position'}
        Quantity of the values (N or N m; m or rad).
    waveform : Waveform
    home : float or None
        Value of the home and return phases, channel unit; None = the default
        (0 for a load channel, waveform(0) for a position channel), see
        :meth:`home_value`.
    flexion_loop : bool
        The channel's setpoint comes from the outer knee flexion loop on the
        profile's ``flexion_rad`` target, with ``waveform`` as its feedforward
        (quadriceps only, position mode; ``kks_rig.core.flexion_loop``).
    """

    name: str
    mode: str
    waveform: Waveform
    home: float | None = None
    flexion_loop: bool = False

    def home_value(self, cycle_s: float) -> float:
        """The home value, with the default rule applied."""
        if self.home is not None:
            return float(self.home)
        return 0.0 if self.mode == "load" else float(self.waveform.value(0.0, cycle_s))


@dataclass(frozen=True)
class PhaseDurations:
    """Durations of the phases around the run, s (each >= 0)."""

    home_s: float = 2.0
    preload_s: float = 2.0
    settle_s: float = 1.0
    return_s: float = 2.0

    def __post_init__(self) -> None:
        for name in ("home_s", "preload_s", "settle_s", "return_s"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (0.0 <= value < math.inf):
                raise ActivityError(f"phases.{name}: must be a number >= 0, got {value!r}")
            object.__setattr__(self, name, float(value))


class PhaseState(NamedTuple):
    """Where profile time ``t_s`` falls.

    ``name`` is one of :data:`PHASES`, or ``'pending'`` (t < 0) / ``'done'``
    (after the return phase). ``cycle`` is the 0-based cycle in the run phase
    (-1 elsewhere); ``cycle_time_s`` the time into that cycle (NaN elsewhere).
    """

    name: str
    start_s: float
    end_s: float
    cycle: int
    cycle_time_s: float


class SetpointChange(NamedTuple):
    """A scheduled setpoint change: ramp linearly to ``value`` over ``ramp_time_s`` from ``t_start_s``."""

    t_start_s: float
    value: float
    ramp_time_s: float


@dataclass(frozen=True)
class ActivityProfile:
    """A loaded activity profile.

    Attributes
    ----------
    name, description : str
    source : str
        File it came from (for messages).
    cycle_s : float, s, > 0
    cycles : int, >= 1
    sample_period_s : float, s, > 0
        Spacing of the samples linked by ramps in the schedules.
    phases : PhaseDurations
    channels : mapping channel -> ChannelProfile
    targets : mapping target -> Waveform (``flexion_rad``)
    side : {'right', 'left'}
        Knee side the channel signs are for (files are for a right knee).
    """

    name: str
    description: str
    source: str
    cycle_s: float
    cycles: int
    sample_period_s: float
    phases: PhaseDurations
    channels: Mapping[str, ChannelProfile]
    targets: Mapping[str, Waveform] = field(default_factory=dict)
    side: str = "right"

    # -------------------------------------------------------------- timeline
    def phase_bounds(self) -> dict[str, tuple[float, float]]:
        """``{phase: (start_s, end_s)}`` in profile time."""
        p = self.phases
        bounds, t = {}, 0.0
        for name, length in (("home", p.home_s), ("preload", p.preload_s), ("settle", p.settle_s),
                             ("run", self.cycles * self.cycle_s), ("return", p.return_s)):
            bounds[name] = (t, t + length)
            t += length
        return bounds

    @property
    def duration_s(self) -> float:
        return self.phase_bounds()["return"][1]

    @property
    def run_start_s(self) -> float:
        return self.phase_bounds()["run"][0]

    def phase_at(self, t_s: float) -> PhaseState:
        """The phase (and cycle) at profile time ``t_s``; a boundary belongs to the later phase."""
        bounds = self.phase_bounds()
        if t_s < 0.0:
            return PhaseState("pending", -math.inf, 0.0, -1, math.nan)
        for name in PHASES:
            start, end = bounds[name]
            if start <= t_s < end:
                if name != "run":
                    return PhaseState(name, start, end, -1, math.nan)
                cycle = min(int((t_s - start) // self.cycle_s), self.cycles - 1)
                return PhaseState(name, start, end, cycle, t_s - start - cycle * self.cycle_s)
        end = bounds["return"][1]
        return PhaseState("done", end, math.inf, -1, math.nan)

    # -------------------------------------------------------------- values
    def _check_channel(self, channel: str) -> ChannelProfile:
        if channel not in self.channels:
            raise KeyError(f"{self.source}: profile has no channel {channel!r} "
                           f"(has {', '.join(self.channels)})")
        return self.channels[channel]

    def cycle_value(self, channel: str, t_cycle_s) -> np.ndarray:
        """The channel's waveform within one cycle (channel unit)."""
        return self._check_channel(channel).waveform.value(t_cycle_s, self.cycle_s)

    def start_value(self, channel: str) -> float:
        return float(self.cycle_value(channel, 0.0))

    def end_value(self, channel: str) -> float:
        return float(self.cycle_value(channel, self.cycle_s))

    def setpoint(self, channel: str, t_s, *, initial: float | None = None) -> np.ndarray:
        """The channel's setpoint over profile time (what the schedules produce, with exact waveforms).

        Parameters
        ----------
        channel : str
        t_s : (n,) float64 or float, s, profile time
        initial : float, optional
            Setpoint when the profile starts (default: the home value).

        Returns
        -------
        (n,) float64 (or float), channel unit
        """
        ch = self._check_channel(channel)
        t = np.asarray(t_s, dtype=np.float64)
        b = self.phase_bounds()
        home = ch.home_value(self.cycle_s)
        start, end = self.start_value(channel), self.end_value(channel)
        initial = home if initial is None else float(initial)
        out = np.empty(t.shape)

        def ramp(t_, t0, t1, v0, v1):
            if t1 <= t0:
                return np.full(t_.shape, v1)
            return v0 + (v1 - v0) * np.clip((t_ - t0) / (t1 - t0), 0.0, 1.0)

        run0, run1 = b["run"]
        pre = t < b["preload"][0]
        out[pre] = ramp(t[pre], b["home"][0], b["home"][1], initial, home)
        m = (t >= b["preload"][0]) & (t < run0)
        out[m] = ramp(t[m], b["preload"][0], b["preload"][1], home, start)
        m = (t >= run0) & (t < run1)
        if m.any():
            tau = t[m] - run0
            cycle = np.minimum(np.floor(tau / self.cycle_s), self.cycles - 1)
            out[m] = ch.waveform.value(tau - cycle * self.cycle_s, self.cycle_s)
        m = t >= run1
        out[m] = ramp(t[m], b["return"][0], b["return"][1], end, home)
        return float(out) if out.ndim == 0 else out

    def target(self, name: str, t_s) -> np.ndarray:
        """A target (``flexion_rad``) over profile time: held at its start before the run and its end after."""
        if name not in self.targets:
            raise KeyError(f"{self.source}: profile has no target {name!r}")
        wave = self.targets[name]
        t = np.asarray(t_s, dtype=np.float64)
        run0, run1 = self.phase_bounds()["run"]
        tau = np.clip(t - run0, 0.0, run1 - run0)
        cycle = np.minimum(np.floor(tau / self.cycle_s), self.cycles - 1)
        out = wave.value(tau - cycle * self.cycle_s, self.cycle_s)
        return float(out) if np.ndim(out) == 0 else out

    # -------------------------------------------------------------- schedules
    def sample_times(self) -> np.ndarray:
        """Sample times within one cycle, (k + 1,) float64, s, from 0 to ``cycle_s`` inclusive."""
        k = max(1, math.ceil(self.cycle_s / self.sample_period_s - 1e-9))
        return np.linspace(0.0, self.cycle_s, k + 1)

    def setpoint_schedule(self, channel: str, *, t_start_s: float = 0.0) -> list[SetpointChange]:
        """One channel's schedule, times in simulation time with the profile starting at ``t_start_s``.

        Consecutive changes to an unchanged value are left out (they are no-ops).
        """
        ch = self._check_channel(channel)
        b = self.phase_bounds()
        samples = self.sample_times()
        values = ch.waveform.value(samples, self.cycle_s)
        # the home ramp starts from whatever the setpoint is: always sent
        home = ch.home_value(self.cycle_s)
        changes = [SetpointChange(t_start_s + b["home"][0], home, self.phases.home_s)]
        last = home

        def add(t0: float, value: float, ramp: float) -> None:
            nonlocal last
            value = float(value)
            if value != last:  # every earlier ramp has ended by t0, so an unchanged value is a no-op
                changes.append(SetpointChange(t_start_s + t0, value, max(0.0, ramp)))
                last = value

        add(b["preload"][0], values[0], self.phases.preload_s)
        run0 = b["run"][0]
        for c in range(self.cycles):
            base = run0 + c * self.cycle_s
            if c > 0:
                add(base, values[0], 0.0)  # a cycle ending away from its start steps back, as setpoint() does
            for j in range(1, samples.size):
                add(base + samples[j - 1], values[j], samples[j] - samples[j - 1])
        add(b["return"][0], home, self.phases.return_s)
        return changes

    def target_schedule(self, name: str, *, t_start_s: float = 0.0) -> list[SetpointChange]:
        """A target's schedule (``flexion_rad``), times in simulation time from ``t_start_s``.

        A loop on the target is closed only from the settle phase to the end
        of the run: the schedule has no value (NaN) before the settle phase
        and again from the return phase on. While the rig homes, the preload
        comes on or the hip load comes off, the knee cannot flex under it and
        a flexion loop would only slacken the quadriceps (the patella then
        leaves the trochlea); the quadriceps follows its feedforward. From
        the settle phase to the end of the run the schedule is
        :meth:`target`: the cycle start value through settle, then the
        waveform samples. Consecutive unchanged values are left out.
        """
        if name not in self.targets:
            raise KeyError(f"{self.source}: profile has no target {name!r}")
        wave = self.targets[name]
        b = self.phase_bounds()
        samples = self.sample_times()
        values = wave.value(samples, self.cycle_s)
        changes = [SetpointChange(t_start_s + b["settle"][0], float(values[0]), 0.0)]
        last = float(values[0])
        run0 = b["run"][0]
        for c in range(self.cycles):
            base = run0 + c * self.cycle_s
            for j in (range(samples.size) if c > 0 else range(1, samples.size)):
                value = float(values[j])
                if value != last:
                    ramp = samples[j] - samples[j - 1] if j > 0 else 0.0
                    changes.append(SetpointChange(t_start_s + base + (samples[j - 1] if j > 0 else 0.0), value,
                                                  float(ramp)))
                    last = value
        changes.append(SetpointChange(t_start_s + b["return"][0], math.nan, 0.0))
        return changes

    @property
    def flexion_loop_channels(self) -> tuple[str, ...]:
        """Channels that close the loop on the ``flexion_rad`` target (``flexion_loop: true``)."""
        return tuple(name for name, ch in self.channels.items() if ch.flexion_loop)

    def setpoint_schedules(self, *, t_start_s: float = 0.0) -> dict[str, list[SetpointChange]]:
        """Schedules of every channel of the profile (see :meth:`setpoint_schedule`)."""
        return {name: self.setpoint_schedule(name, t_start_s=t_start_s) for name in self.channels}

    # -------------------------------------------------------------- variants
    def with_cycles(self, cycles: int) -> "ActivityProfile":
        if isinstance(cycles, bool) or not isinstance(cycles, int) or cycles < 1:
            raise ActivityError(f"{self.source}: cycles: must be an integer >= 1, got {cycles!r}")
        return replace(self, cycles=cycles)

    def for_side(self, side: str) -> "ActivityProfile":
        """The profile for a ``side`` knee (channel signs of ``MIRRORED_CHANNELS`` flipped for the other side)."""
        if side not in ("right", "left"):
            raise ActivityError(f"side: expected 'right' or 'left', got {side!r}")
        if side == self.side:
            return self
        channels = {name: (replace(ch, waveform=ch.waveform.scaled(-1.0),
                                   home=None if ch.home is None else -ch.home)
                           if name in MIRRORED_CHANNELS else ch) for name, ch in self.channels.items()}
        return replace(self, channels=channels, side=side)

    def with_flexion_at_zero_travel(self, flexion_at_zero_travel_rad: float) -> "ActivityProfile":
        """Re-reference every ``flexion_feedforward`` channel (e.g. to the specimen's mounting flexion, rad)."""
        if not math.isfinite(flexion_at_zero_travel_rad):
            raise ActivityError(f"flexion_at_zero_travel_rad: must be finite, got {flexion_at_zero_travel_rad!r}")

        def swap(wave: Waveform) -> Waveform:
            if isinstance(wave, FlexionFeedforward):
                return replace(wave, flexion_at_zero_travel_rad=float(flexion_at_zero_travel_rad))
            if isinstance(wave, Scaled):
                return replace(wave, inner=swap(wave.inner))
            return wave

        return replace(self, channels={n: replace(c, waveform=swap(c.waveform)) for n, c in self.channels.items()})


# ------------------------------------------------------------------ files


def activities_dir() -> pathlib.Path:
    """The bundled ``kks_rig/activities`` directory."""
    return pathlib.Path(__file__).resolve().parents[1] / "activities"


def bundled_activity_path(name: str) -> pathlib.Path:
    """Path of a bundled profile (``deep_knee_bend``, ``gait``, ...).

    :raises FileNotFoundError: no bundled profile of that name.
    """
    root = activities_dir()
    for suffix in (".yaml", ".csv"):
        path = root / f"{name}{suffix}"
        if path.is_file():
            return path
    known = sorted(p.stem for p in root.iterdir() if p.suffix in (".yaml", ".csv")) if root.is_dir() else []
    raise FileNotFoundError(f"no bundled activity {name!r} in {root}; known: {known}")


def activity_path_problem(name: str, allowed_dirs: Sequence[str | pathlib.Path]) -> str | None:
    """Why a goal may not run ``name``, or None: a bundled activity name, or a ``.yaml`` / ``.csv``
    profile inside one of ``allowed_dirs`` (the operator's activity path).

    The operator services take names from any node of the graph; a path outside the activity
    path (``/etc/passwd``) is refused before it is opened, so no file's contents reach a result.
    """
    path = pathlib.Path(name)
    if not name:
        return "activity: empty name"
    if not path.suffix and len(path.parts) == 1 and not path.exists():
        return None   # a bundled name: load_activity resolves it or names the known ones
    if path.suffix.lower() not in (".yaml", ".yml", ".csv"):
        return (f"activity '{name}': not a bundled activity name, and not a .yaml or .csv profile")
    resolved = path.resolve()
    roots = [pathlib.Path(d).resolve() for d in allowed_dirs]
    if not any(resolved.is_relative_to(root) for root in roots):
        return (f"activity '{name}': {resolved} is outside the activity path "
                f"({os.pathsep.join(str(r) for r in roots)}); put the profile there or set the "
                f"experiment node's activity_path parameter")
    return None


def load_activity(path_or_name: str | pathlib.Path, **csv_options) -> ActivityProfile:
    """Load a profile: a bundled name, a ``.yaml`` or a ``.csv`` file.

    ``csv_options`` are passed to :func:`load_activity_csv` for CSV files.

    Raises
    ------
    ActivityError
        Naming the file and the field.
    """
    path = pathlib.Path(path_or_name)
    if not path.suffix and not path.exists():
        try:
            path = bundled_activity_path(str(path_or_name))
        except FileNotFoundError as exc:
            raise ActivityError(str(exc)) from None
    if path.suffix.lower() == ".csv":
        return load_activity_csv(path, **csv_options)
    if csv_options:
        raise ActivityError(f"{path}: options {sorted(csv_options)} only apply to CSV profiles")
    try:
        document = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise ActivityError(f"{path}: cannot read activity profile: {exc}") from None
    return parse_activity(document, source=str(path))


class _Where:
    def __init__(self, source: str):
        self.source = source

    def fail(self, field_name: str, reason: str):
        raise ActivityError(f"{self.source}: {field_name}: {reason}")

    def number(self, value, field_name: str, *, positive=False, nonnegative=False) -> float:
        if isinstance(value, bool):
            self.fail(field_name, f"not a number: {value!r}")
        try:
            x = float(value)
        except (TypeError, ValueError):
            self.fail(field_name, f"not a number: {value!r}")
        if not math.isfinite(x):
            self.fail(field_name, f"must be finite, got {x}")
        if positive and not x > 0.0:
            self.fail(field_name, f"must be > 0, got {x}")
        if nonnegative and not x >= 0.0:
            self.fail(field_name, f"must be >= 0, got {x}")
        return x

    def mapping(self, value, field_name: str, required: set, optional: set = frozenset()) -> Mapping:
        if not isinstance(value, Mapping):
            self.fail(field_name, f"expected a mapping, got {value!r}")
        unknown = sorted(set(value) - required - optional)
        if unknown:
            self.fail(f"{field_name}.{unknown[0]}" if field_name != "<top>" else unknown[0], "unknown field")
        missing = sorted(required - set(value))
        if missing:
            self.fail(f"{field_name}.{missing[0]}" if field_name != "<top>" else missing[0], "missing")
        return value


_WAVE_FIELDS = {
    "constant": ({"type", "value"}, set()),
    "haversine": ({"type", "start", "peak"}, set()),
    "table": ({"type", "time_fraction", "values"}, {"scale", "offset"}),
    "flexion_feedforward": ({"type", "moment_arm_m", "flexion_at_zero_travel_rad"}, set()),
}


def _table(where: _Where, times, values, field_name: str, *, time_name: str) -> tuple[np.ndarray, np.ndarray]:
    if not isinstance(times, (list, tuple)) or not isinstance(values, (list, tuple)):
        where.fail(field_name, f"{time_name} and values must be lists")
    t = np.array([where.number(x, f"{field_name}.{time_name}") for x in times])
    v = np.array([where.number(x, f"{field_name}.values") for x in values])
    if t.size < 2 or t.size != v.size:
        where.fail(field_name, f"{time_name} and values need the same length >= 2, got {t.size} and {v.size}")
    if not np.all(np.diff(t) > 0.0):
        where.fail(f"{field_name}.{time_name}", "must be strictly increasing")
    return t, v


def _waveform(where: _Where, raw, field_name: str, flexion: Waveform | None) -> Waveform:
    if not isinstance(raw, Mapping) or raw.get("type") not in _WAVE_FIELDS:
        kind = raw.get("type") if isinstance(raw, Mapping) else raw
        where.fail(f"{field_name}.type", f"unknown waveform {kind!r}; expected one of {', '.join(_WAVE_FIELDS)}")
    required, optional = _WAVE_FIELDS[raw["type"]]
    where.mapping(raw, field_name, required, optional)
    kind = raw["type"]
    if kind == "constant":
        return Constant(where.number(raw["value"], f"{field_name}.value"))
    if kind == "haversine":
        return Haversine(where.number(raw["start"], f"{field_name}.start"),
                         where.number(raw["peak"], f"{field_name}.peak"))
    if kind == "table":
        t, v = _table(where, raw["time_fraction"], raw["values"], field_name, time_name="time_fraction")
        if t[0] != 0.0 or t[-1] != 1.0:
            where.fail(f"{field_name}.time_fraction", f"must run from 0 to 1, got {t[0]} to {t[-1]}")
        return Table(t, v, where.number(raw.get("scale", 1.0), f"{field_name}.scale"),
                     where.number(raw.get("offset", 0.0), f"{field_name}.offset"))
    if flexion is None:
        where.fail(f"{field_name}.type", "flexion_feedforward needs targets.flexion_rad")
    return FlexionFeedforward(flexion, where.number(raw["moment_arm_m"], f"{field_name}.moment_arm_m", positive=True),
                              where.number(raw["flexion_at_zero_travel_rad"],
                                           f"{field_name}.flexion_at_zero_travel_rad"))


def _phases(where: _Where, raw) -> PhaseDurations:
    keys = {"home_s", "preload_s", "settle_s", "return_s"}
    where.mapping(raw, "phases", keys)
    return PhaseDurations(**{k: where.number(raw[k], f"phases.{k}", nonnegative=True) for k in keys})


def _cycles(where: _Where, value, field_name: str = "cycles") -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        where.fail(field_name, f"must be an integer >= 1, got {value!r}")
    return value


def parse_activity(document, *, source: str = "<activity>") -> ActivityProfile:
    """Build an :class:`ActivityProfile` from a parsed YAML document.

    Raises
    ------
    ActivityError
        Naming ``source`` and the field.
    """
    where = _Where(source)
    top = where.mapping(document, "<top>",
                        {"format", "name", "units", "cycle_s", "cycles", "sample_period_s", "phases", "channels"},
                        {"description", "targets"})
    if top["format"] != FORMAT:
        where.fail("format", f"must be {FORMAT!r}, got {top['format']!r}")
    if not isinstance(top["name"], str) or not top["name"]:
        where.fail("name", f"must be a non-empty string, got {top['name']!r}")
    if not isinstance(top["units"], Mapping) or dict(top["units"]) != SI_UNITS:
        where.fail("units", f"unknown units {top['units']!r}; must be exactly {SI_UNITS}")
    cycle_s = where.number(top["cycle_s"], "cycle_s", positive=True)
    sample_period_s = where.number(top["sample_period_s"], "sample_period_s", positive=True)
    if sample_period_s > cycle_s:
        where.fail("sample_period_s", f"{sample_period_s} s is longer than cycle_s = {cycle_s} s")

    targets: dict[str, Waveform] = {}
    raw_targets = top.get("targets") or {}
    if not isinstance(raw_targets, Mapping):
        where.fail("targets", "expected a mapping of target name to waveform")
    for name, raw in raw_targets.items():
        if name not in TARGETS:
            where.fail(f"targets.{name}", f"unknown target; expected one of {', '.join(TARGETS)}")
        targets[name] = _waveform(where, raw, f"targets.{name}", None)

    raw_channels = top["channels"]
    if not isinstance(raw_channels, Mapping) or not raw_channels:
        where.fail("channels", "expected a non-empty mapping of channel name to its profile")
    channels: dict[str, ChannelProfile] = {}
    for name, raw in raw_channels.items():
        field_name = f"channels.{name}"
        if name not in CHANNELS:
            where.fail(field_name, f"unknown channel; expected one of {', '.join(CHANNELS)}")
        where.mapping(raw, field_name, {"mode", "waveform"}, {"home", "flexion_loop"})
        if raw["mode"] not in _MODES:
            where.fail(f"{field_name}.mode", f"must be 'load' or 'position', got {raw['mode']!r}")
        wave = _waveform(where, raw["waveform"], f"{field_name}.waveform", targets.get("flexion_rad"))
        home = where.number(raw["home"], f"{field_name}.home") if "home" in raw else None
        loop = raw.get("flexion_loop", False)
        if not isinstance(loop, bool):
            where.fail(f"{field_name}.flexion_loop", f"must be true or false, got {loop!r}")
        if loop and (name != "quadriceps" or raw["mode"] != "position" or "flexion_rad" not in targets):
            where.fail(f"{field_name}.flexion_loop", "only the quadriceps channel in position mode closes the "
                                                     "flexion loop, and it needs targets.flexion_rad")
        channels[name] = ChannelProfile(name=name, mode=raw["mode"], waveform=wave, home=home, flexion_loop=loop)

    description = top.get("description", "")
    if not isinstance(description, str):
        where.fail("description", "must be text")
    return ActivityProfile(name=top["name"], description=description, source=source, cycle_s=cycle_s,
                           cycles=_cycles(where, top["cycles"]), sample_period_s=sample_period_s,
                           phases=_phases(where, top["phases"]), channels=channels, targets=targets)


# ------------------------------------------------------------------ CSV


def load_activity_csv(path: str | pathlib.Path, *, name: str | None = None, cycles: int = 1,
                      phases: PhaseDurations | None = None, modes: Mapping[str, str] | None = None,
                      home: Mapping[str, float] | None = None,
                      sample_period_s: float | None = None) -> ActivityProfile:
    """A user profile from CSV: ``time_s`` then one column per channel (or target), SI.

    One cycle, from ``time_s = 0`` to its last row; values piecewise linear
    between rows. Lines starting with ``#`` are comments. The header names the
    channels (``kks_rig.core.channels.CHANNELS``) and targets (``flexion_rad``).

    Parameters
    ----------
    path : path-like
    name : str, optional
        Default: the file stem.
    cycles : int
    phases : PhaseDurations, optional
    modes : mapping channel -> 'load' | 'position', optional
        Default: quadriceps in position, the rest in load (the KKS standard).
    home : mapping channel -> float, optional
        Home values (defaults as in YAML profiles).
    sample_period_s : float, optional
        Default: the smallest row spacing (every row becomes a ramp end).

    Raises
    ------
    ActivityError
        Naming the file, line and column.
    """
    path = pathlib.Path(path)
    where = _Where(str(path))
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ActivityError(f"{path}: cannot read activity profile: {exc}") from None
    rows = [(number, line) for number, line in enumerate(text.splitlines(), start=1)
            if line.strip() and not line.lstrip().startswith("#")]
    if len(rows) < 3:
        where.fail("<file>", "expected a header and at least two rows")
    header_line, header = rows[0][0], [h.strip() for h in next(csv.reader([rows[0][1]]))]
    if header[0] != "time_s":
        where.fail(f"line {header_line}", f"first column must be 'time_s', got {header[0]!r}")
    columns = header[1:]
    if not columns:
        where.fail(f"line {header_line}", "no channel columns")
    for column in columns:
        if column not in CHANNELS and column not in TARGETS:
            where.fail(f"column {column!r}", f"unknown channel; expected channels {', '.join(CHANNELS)} "
                                             f"or targets {', '.join(TARGETS)}")
    if len(set(columns)) != len(columns):
        where.fail(f"line {header_line}", "a column appears twice")
    data = []
    for number, line in rows[1:]:
        cells = [c.strip() for c in next(csv.reader([line]))]
        if len(cells) != len(header):
            where.fail(f"line {number}", f"expected {len(header)} values, got {len(cells)}")
        data.append([where.number(c, f"line {number}, column {header[i]!r}") for i, c in enumerate(cells)])
    data = np.array(data)
    t = data[:, 0]
    if t[0] != 0.0:
        where.fail(f"line {rows[1][0]}, column 'time_s'", f"must start at 0, got {t[0]}")
    bad = np.flatnonzero(np.diff(t) <= 0.0)
    if bad.size:
        where.fail(f"line {rows[bad[0] + 2][0]}, column 'time_s'", "must be strictly increasing")
    cycle_s = float(t[-1])
    fraction = t / cycle_s
    fraction[-1] = 1.0
    modes = dict(modes or {})
    home = dict(home or {})
    for label, table in (("modes", modes), ("home", home)):
        extra = sorted(set(table) - set(c for c in columns if c in CHANNELS))
        if extra:
            where.fail(f"{label}.{extra[0]}", "not a channel column of this file")
    channels, targets = {}, {}
    for i, column in enumerate(columns, start=1):
        wave = Table(fraction, data[:, i].copy())
        if column in TARGETS:
            targets[column] = wave
            continue
        mode = modes.get(column, DEFAULT_MODES[column])
        if mode not in _MODES:
            where.fail(f"modes.{column}", f"must be 'load' or 'position', got {mode!r}")
        value = home.get(column)
        channels[column] = ChannelProfile(column, mode, wave,
                                          None if value is None else where.number(value, f"home.{column}"))
    if not channels:
        where.fail(f"line {header_line}", "no channel columns (targets alone drive nothing)")
    period = float(np.min(np.diff(t))) if sample_period_s is None else where.number(
        sample_period_s, "sample_period_s", positive=True)
    return ActivityProfile(name=name or path.stem, description=f"user profile {path.name}", source=str(path),
                           cycle_s=cycle_s, cycles=_cycles(where, cycles), sample_period_s=period,
                           phases=phases or PhaseDurations(), channels=channels, targets=targets)


def write_activity_csv(profile: ActivityProfile, path: str | pathlib.Path, *,
                       sample_period_s: float | None = None) -> pathlib.Path:
    """Write one cycle of a profile's channels and targets as a user CSV (values exact to ``repr``).

    Parameters
    ----------
    profile : ActivityProfile
    path : path-like
    sample_period_s : float, optional
        Row spacing (default: the profile's).
    """
    p = replace(profile, sample_period_s=sample_period_s) if sample_period_s else profile
    t = p.sample_times()
    names = list(p.channels) + list(p.targets)
    columns = [p.cycle_value(n, t) for n in p.channels] + [p.targets[n].value(t, p.cycle_s) for n in p.targets]
    out = io.StringIO()
    out.write(f"# {p.name}: one cycle of {p.cycle_s!r} s, SI units (N, N m, m, rad); "
              f"modes: {', '.join(f'{n}={c.mode}' for n, c in p.channels.items())}\n")
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["time_s", *names])
    for i in range(t.size):
        writer.writerow([repr(float(t[i]))] + [repr(float(c[i])) for c in columns])
    path = pathlib.Path(path)
    path.write_text(out.getvalue(), encoding="utf-8")
    return path
