"""Message classes by type name and QoS conversion between rclpy and bags."""

from __future__ import annotations

import importlib
import signal
from typing import Sequence

import rclpy
import rclpy.executors

from rclpy.duration import Duration
from rclpy.signals import SignalHandlerOptions
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                       ReliabilityPolicy)

from knee_bags.core.bagio import QosProfile
from knee_bags.core.msgdefs import split_type_name

_INFINITE_NS = 9223372036854775807


class Terminated(Exception):
    """Raised in the main thread when SIGTERM arrives (see :func:`init_ros`)."""


def _raise_terminated(signum: int, frame: object) -> None:
    raise Terminated(f'signal {signum}')


def init_ros(args: Sequence[str] | None) -> None:
    """``rclpy.init`` with SIGINT handled by rclpy and SIGTERM raising :class:`Terminated`.

    rclpy's own SIGTERM handling ends the process before ``finally`` blocks
    run; the nodes need them to finish their bags.
    """
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.SIGINT)
    signal.signal(signal.SIGTERM, _raise_terminated)


def events_executor():
    """rclpy's C++ events executor (rclpy >= 7.1.4), else the single-threaded one.

    A recorder takes every message of the run: on the Python executor, rebuilding
    the wait set for each took half of its time and it fell behind a deep knee bend.
    """
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:
        return rclpy.executors.SingleThreadedExecutor()
    return EventsExecutor()


def split_ros_args(argv: Sequence[str]) -> tuple[list[str], list[str]]:
    """Split ``[ours..., --ros-args, ros...]``; ROS arguments keep their marker.

    Arguments before ``--ros-args`` are never given to rcl, so ``/a:=/b`` remaps
    of ``--remap`` are not mistaken for (deprecated) rcl remapping rules.
    """
    args = list(argv)
    if '--ros-args' not in args:
        return args, []
    index = args.index('--ros-args')
    return args[:index], args[index:]


def message_class(type_name: str) -> type:
    """The generated Python class of ``pkg/msg/Type`` (imports ``pkg.msg``).

    Raises
    ------
    LookupError
        If the interface package is not installed or lacks the type.
    """
    pkg, name = split_type_name(type_name)
    try:
        module = importlib.import_module(f'{pkg}.msg')
    except ImportError as exc:
        raise LookupError(f'message type {type_name}: Python package {pkg}.msg is not '
                          f'importable ({exc}); is the interface package built and sourced?'
                          ) from exc
    try:
        return getattr(module, name)
    except AttributeError:
        raise LookupError(f'message type {type_name}: {pkg}.msg has no {name}') from None


def _duration_pair(duration: Duration) -> tuple[int, int] | None:
    ns = duration.nanoseconds
    if ns == 0 or ns >= _INFINITE_NS:
        return None
    return divmod(ns, 1_000_000_000)


def bag_qos(profile: QoSProfile) -> QosProfile:
    """An rclpy QoS profile (an endpoint's offered QoS) as stored in bags."""
    return QosProfile(
        history=profile.history.name.lower(), depth=int(profile.depth),
        reliability=profile.reliability.name.lower(),
        durability=profile.durability.name.lower(), deadline=_duration_pair(profile.deadline),
        lifespan=_duration_pair(profile.lifespan), liveliness=profile.liveliness.name.lower(),
        liveliness_lease_duration=_duration_pair(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions))


def subscription_qos(offered: Sequence[QosProfile], *, depth: int = 1000) -> QoSProfile:
    """QoS that matches every offered profile without losing messages it can keep.

    Reliable only if every publisher is reliable, transient-local only if every
    publisher is (a reliable subscriber cannot match a best-effort publisher,
    nor a transient-local one a volatile publisher).
    """
    reliable = bool(offered) and all(q.reliability == 'reliable' for q in offered)
    latched = bool(offered) and all(q.durability == 'transient_local' for q in offered)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def publisher_qos(offered: Sequence[QosProfile], *, depth: int = 100) -> QoSProfile:
    """QoS to replay a topic with: the recorded publisher's policies."""
    first = offered[0] if offered else QosProfile()
    reliability = (ReliabilityPolicy.BEST_EFFORT if first.reliability == 'best_effort'
                   else ReliabilityPolicy.RELIABLE)
    durability = (DurabilityPolicy.TRANSIENT_LOCAL if first.durability == 'transient_local'
                  else DurabilityPolicy.VOLATILE)
    liveliness = (LivelinessPolicy.MANUAL_BY_TOPIC if first.liveliness == 'manual_by_topic'
                  else LivelinessPolicy.AUTOMATIC)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST,
                      depth=max(depth, first.depth if first.history == 'keep_last' else 0),
                      reliability=reliability, durability=durability, liveliness=liveliness)
