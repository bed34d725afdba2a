"""Book-keeping of the solver's lockstep protocol with its controllers.

Each control tick the solver publishes the rig's sensor state stamped with a
tick number; it integrates to the next tick only when every registered
controller has answered that tick. A run is then a deterministic function of
configuration and seed, however fast or slow the processes are.

The watchdog is the one place that reads a clock other than simulation time:
it measures how long (wall time) a controller has kept the solver waiting,
because that is a property of the process, not of the physics. A controller
over its timeout is reported; the solver then puts its actuator in the safe
state and the run into the fault state.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Command:
    """A controller's answer for one tick (channel units, see knee_msgs/ActuatorCommand)."""

    channel: str
    tick: int
    mode: int
    command: float
    setpoint: float


@dataclass
class LockstepBook:
    """Who must answer, who has answered the current tick, and who is overdue.

    Parameters
    ----------
    channels : tuple of str
        Channels that may register (the rig's actuated channels).
    watchdog_timeout_s : float
        Wall time a controller may keep a tick waiting before it is reported.
    """

    channels: tuple[str, ...]
    watchdog_timeout_s: float = 1.0
    controllers: dict[str, str] = field(default_factory=dict)  # channel -> controller node name
    tick: int = -1
    tick_started_wall_s: float = 0.0
    answers: dict[str, Command] = field(default_factory=dict)
    latest: dict[str, Command] = field(default_factory=dict)   # last accepted answer per channel

    def __post_init__(self) -> None:
        if not self.watchdog_timeout_s > 0.0:
            raise ValueError(f"watchdog_timeout_s must be > 0, got {self.watchdog_timeout_s}")

    def register(self, channel: str, controller_name: str) -> tuple[bool, str]:
        """Admit a controller for ``channel``; a channel has at most one controller."""
        if channel not in self.channels:
            return False, f"unknown channel '{channel}'; this rig has {', '.join(self.channels)}"
        holder = self.controllers.get(channel)
        if holder is not None and holder != controller_name:
            return False, f"channel '{channel}' is already driven by {holder}"
        self.controllers[channel] = controller_name
        return True, f"{controller_name} drives '{channel}'"

    def unregister(self, channel: str) -> None:
        self.controllers.pop(channel, None)
        self.answers.pop(channel, None)

    def begin_tick(self, tick: int, wall_time_s: float) -> None:
        """Start waiting for answers to ``tick``."""
        if tick <= self.tick:
            raise ValueError(f"tick {tick} is not after the current tick {self.tick}")
        self.tick = tick
        self.tick_started_wall_s = wall_time_s
        self.answers = {}

    def offer(self, command: Command) -> bool:
        """Record an answer; answers for other ticks or from unregistered channels are ignored."""
        if command.tick != self.tick or command.channel not in self.controllers:
            return False
        self.answers[command.channel] = command
        self.latest[command.channel] = command
        return True

    def missing(self) -> list[str]:
        """Registered channels that have not answered the current tick."""
        return sorted(c for c in self.controllers if c not in self.answers)

    def complete(self) -> bool:
        return not self.missing()

    def overdue(self, wall_time_s: float) -> list[str]:
        """Missing channels whose wait exceeded the watchdog timeout."""
        if wall_time_s - self.tick_started_wall_s <= self.watchdog_timeout_s:
            return []
        return self.missing()

    def waited_s(self, wall_time_s: float) -> float:
        return wall_time_s - self.tick_started_wall_s
