"""Replay timing, topic selection and remapping (graph-free part of the player).

Timing
------
Playback starts at bag time ``t0 = bag_start_ns + start_offset_ns``; a
message logged at ``t`` (``t >= t0``) is due ``(t - t0) / rate`` wall-clock
nanoseconds after playback (re)starts. Messages before ``t0`` are skipped.
With ``loop`` the bag is played again from ``t0`` after its last message.
When ``clock_hz > 0`` the player publishes ``/clock`` at that rate with the
bag time ``t0 + elapsed_wall * rate`` (and drops a recorded ``/clock`` topic so
there is one time source).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Sequence

CLOCK_TOPIC = '/clock'


class PlaybackError(ValueError):
    """Bad playback options; names the option."""


@dataclass(frozen=True)
class PlayOptions:
    """Options of one replay (mirrors ``ros2 bag play``).

    Attributes
    ----------
    bag : str
        Bag directory.
    rate : float
        Playback speed factor (> 0).
    start_offset_s : float
        Skip this much bag time from the start, s (>= 0).
    loop : bool
        Play again after the end.
    topics : tuple of str
        Topics to play (empty: all).
    remap : dict of str to str
        Old topic name to new name.
    clock_hz : float
        Publish ``/clock`` at this rate (0: do not).
    delay_s : float
        Wall time to wait before playing, s.
    wait_for_subscribers_s : float
        Wait up to this long until every publisher is matched (0: do not).
    """

    bag: str
    rate: float = 1.0
    start_offset_s: float = 0.0
    loop: bool = False
    topics: tuple[str, ...] = ()
    remap: Mapping[str, str] = field(default_factory=dict)
    clock_hz: float = 0.0
    delay_s: float = 0.0
    wait_for_subscribers_s: float = 0.0

    def __post_init__(self) -> None:
        if not self.rate > 0:
            raise PlaybackError(f'rate must be > 0, got {self.rate}')
        if self.start_offset_s < 0:
            raise PlaybackError(f'start offset must be >= 0 s, got {self.start_offset_s}')
        if self.clock_hz < 0:
            raise PlaybackError(f'clock rate must be >= 0 Hz, got {self.clock_hz}')
        if self.delay_s < 0 or self.wait_for_subscribers_s < 0:
            raise PlaybackError('delay and wait-for-subscribers must be >= 0 s')

    @property
    def start_offset_ns(self) -> int:
        """Start offset, ns."""
        return round(self.start_offset_s * 1e9)


def parse_remaps(items: Sequence[str]) -> dict[str, str]:
    """``['/a:=/b', ...]`` to ``{'/a': '/b'}``.

    Raises
    ------
    PlaybackError
        For an item without ``:=`` or with a non-absolute name.
    """
    out = {}
    for item in items:
        old, sep, new = item.partition(':=')
        if not sep or not old or not new:
            raise PlaybackError(f'remap {item!r} is not of the form /old:=/new')
        for name in (old, new):
            if not name.startswith('/'):
                raise PlaybackError(f'remap {item!r}: topic {name!r} is not absolute')
        out[old] = new
    return out


def select_topics(available: Sequence[str], requested: Sequence[str], *,
                  clock_hz: float = 0.0) -> list[str]:
    """Topics to replay, in sorted order.

    Raises
    ------
    PlaybackError
        If a requested topic is not in the bag.
    """
    missing = sorted(set(requested) - set(available))
    if missing:
        raise PlaybackError(f'topic(s) {", ".join(missing)} not in bag '
                            f'(has {", ".join(sorted(available))})')
    chosen = sorted(requested) if requested else sorted(available)
    if clock_hz > 0:
        chosen = [t for t in chosen if t != CLOCK_TOPIC]
    return chosen


def due_wall_ns(log_time_ns: int, *, playback_start_ns: int, rate: float) -> int:
    """Wall-clock ns after (re)start at which a message is due."""
    return round((log_time_ns - playback_start_ns) / rate)


def bag_time_ns(elapsed_wall_ns: int, *, playback_start_ns: int, rate: float) -> int:
    """Bag time reached after ``elapsed_wall_ns`` of playback."""
    return playback_start_ns + round(elapsed_wall_ns * rate)
