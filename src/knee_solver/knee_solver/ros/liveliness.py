"""DDS liveliness on the rig's heartbeat topics: knowing within a second that a node is gone.

A node that is killed (SIGKILL, a crash, a lost machine) sends nothing more, and a reader
that only waits for data waits forever: the rig's clock stands still with it. The solver's
``/kks/rig_state`` writer therefore offers AUTOMATIC liveliness with a lease of
``LEASE_S``: DDS asserts it for the process while the process lives, and a reader that
requests the same lease is told (a liveliness-changed event) when no live writer is left,
one lease after the process died, whether the rig is running or idle.

QoS compatibility: a reader matches a writer whose offered lease is no longer than the
reader's requested one. Readers that request nothing (the default, an infinite lease: the
recorder, ``ros2 topic echo``, a Cyclone DDS client) match as before.
"""

from __future__ import annotations

import copy
import threading
import time
from collections.abc import Callable

from rclpy.duration import Duration
from rclpy.qos import LivelinessPolicy, QoSProfile

#: Liveliness lease of the heartbeat writers, s. A killed node is known to be gone this long
#: after it died (measured here: 0.66 s after a SIGKILL for a 1 s lease).
LEASE_S = 1.0


def with_liveliness(qos: QoSProfile, lease_s: float = LEASE_S) -> QoSProfile:
    """A copy of ``qos`` with AUTOMATIC liveliness and a lease of ``lease_s`` (offer or request)."""
    out = copy.copy(qos)
    out.liveliness = LivelinessPolicy.AUTOMATIC
    out.liveliness_lease_duration = Duration(seconds=float(lease_s))
    return out


class LivelinessWatch:
    """Whether a topic still has a live writer, from a subscription's liveliness events.

    ``on_change(info)`` as the subscription's ``SubscriptionEventCallbacks(liveliness=...)``.
    A topic never seen alive is not reported lost: ``lost`` is true only after the writer
    count went from one or more to none. ``notify`` (optional) is called on every change,
    e.g. to wake a waiting loop.
    """

    def __init__(self, topic: str, notify: Callable[[], None] | None = None):
        self.topic = topic
        self._notify = notify
        self._lock = threading.Lock()
        self.alive_count = 0
        self.ever_alive = False
        self.lost_at_monotonic_s: float | None = None

    def on_change(self, info) -> None:
        with self._lock:
            self.alive_count = int(info.alive_count)
            if self.alive_count > 0:
                self.ever_alive = True
                self.lost_at_monotonic_s = None
            elif self.ever_alive and self.lost_at_monotonic_s is None:
                self.lost_at_monotonic_s = time.monotonic()
        if self._notify is not None:
            self._notify()

    @property
    def lost(self) -> bool:
        with self._lock:
            return self.ever_alive and self.alive_count == 0
