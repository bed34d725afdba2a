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

    Call :meth:`on_change` from the subscription's ``SubscriptionEventCallbacks(liveliness=...)``.
    A topic never seen alive is not lost: ``lost`` is true only after the live-writer count
    went from one or more to none, and false again once a writer is back.
    """

    def __init__(self):
        self._lock = threading.Lock()
        self._alive_count = 0
        self._ever_alive = False

    def _lost(self) -> bool:
        return self._ever_alive and self._alive_count == 0

    def on_change(self, info) -> str | None:
        """Take one liveliness event; returns ``'lost'`` or ``'back'`` when it changed ``lost``, else None."""
        with self._lock:
            was_lost = self._lost()
            self._alive_count = int(info.alive_count)
            self._ever_alive = self._ever_alive or self._alive_count > 0
            now_lost = self._lost()
        if now_lost != was_lost:
            return "lost" if now_lost else "back"
        return None

    @property
    def lost(self) -> bool:
        with self._lock:
            return self._lost()
