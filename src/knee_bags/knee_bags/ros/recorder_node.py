"""Recorder: subscribe to topics as raw CDR and write them into an MCAP bag.

Topics are discovered continuously (all, listed, or matching a regex); each
is subscribed with a QoS compatible with all its publishers, and the
publishers' offered QoS is stored for replay. Every message is stamped with
the node clock at reception — simulation time from ``/clock`` with
``--use-sim-time``; as with rosbag2 that is the latest clock the executor has
processed, which can lead or lag the message by the clock ticks handled in
the same batch, and messages that arrive before the first clock tick get its
time — or, with ``--stamp-source header``, with its own
``header.stamp`` where the type has one; it is then written through :class:`knee_bags.core.bagio.BagWriter`,
which sanitizes the payload and writes full chunks at once. A steady-clock
timer also writes the open chunk every ``flush_period_s``, so a SIGKILL loses
at most that much. SIGINT and SIGTERM finish the bag (summary and
metadata.yaml).

Usage: ``ros2 run knee_bags recorder -o run1 --use-sim-time /knee/kinematics /rig/state``
(same options as ``ros2 bag record``).
"""

from __future__ import annotations

import re
import sys
from functools import partial
from typing import Sequence

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter

from knee_bags.core.bagio import BagWriter
from knee_bags.core.cdr import header_stamp_ns
from knee_bags.core.cli import RecordOptions, build_parser, load_provenance_file, record_options
from knee_bags.core.msgdefs import MessageDefinitions

from .graph import Terminated, events_executor, init_ros, bag_qos, message_class, subscription_qos, split_ros_args


class RecorderNode(Node):
    """Records the selected topics into one bag.

    Parameters
    ----------
    options : RecordOptions
        What to record and where (see :mod:`knee_bags.core.cli`).
    """

    def __init__(self, options: RecordOptions) -> None:
        super().__init__('knee_bags_recorder', parameter_overrides=[
            Parameter('use_sim_time', Parameter.Type.BOOL, options.use_sim_time)])
        self.options = options
        self._include = re.compile(options.regex) if options.regex else None
        self._exclude = re.compile(options.exclude_regex) if options.exclude_regex else None
        self.writer = BagWriter(options.output, chunk_size_bytes=options.chunk_size_bytes,
                                compression=options.chunk_compression,
                                definitions=MessageDefinitions(options.source_dirs))
        if options.provenance_file:
            self.writer.write_provenance(load_provenance_file(options.provenance_file))
        self._recorded: dict[str, object] = {}
        self._skipped: set[str] = set()
        self._pending = 0
        self._before_clock: list[tuple[str, bytes]] = []
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(options.discovery_period_s, self.discovery_callback, clock=steady)
        if options.flush_period_s > 0:
            self.create_timer(options.flush_period_s, self.flush_callback, clock=steady)
        self.discovery_callback()
        self.get_logger().info(f'recording to {options.output}')

    def wanted(self, topic: str) -> bool:
        """Whether a discovered topic is selected by the options."""
        if self._exclude is not None and self._exclude.search(topic):
            return False
        if topic in self.options.topics:
            return True
        hidden = any(part.startswith('_') for part in topic.split('/'))
        if hidden and not self.options.include_hidden_topics:
            return False
        if self._include is not None and self._include.search(topic):
            return True
        return self.options.all_topics

    def discovery_callback(self) -> None:
        """Subscribe to selected topics that appeared since the last call."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self._recorded or topic in self._skipped or not self.wanted(topic):
                continue
            if len(types) != 1:
                self.get_logger().warning(f'{topic}: several types {types}; not recorded')
                self._skipped.add(topic)
                continue
            type_name = types[0]
            try:
                msg_type = message_class(type_name)
                offered = [bag_qos(info.qos_profile)
                           for info in self.get_publishers_info_by_topic(topic)]
                if not offered:
                    # Known only from its subscribers so far: wait for a publisher, whose QoS
                    # the subscription must match. Subscribed now it would be best effort and
                    # volatile, and miss a reliable transient-local publisher's messages (a
                    # main-command bag lost its one /kks/setpoint_schedule message that way).
                    continue
                self.writer.add_topic(topic, type_name, qos=offered)
            except LookupError as exc:
                self.get_logger().error(f'{topic}: not recorded: {exc}')
                self._skipped.add(topic)
                continue
            use_header = (self.options.stamp_source == 'header'
                          and self.writer.registry.has_header(type_name))
            self._recorded[topic] = self.create_subscription(
                msg_type, topic, partial(self.message_callback, topic, use_header),
                subscription_qos(offered), raw=True)
            self.get_logger().info(f'subscribed to {topic} [{type_name}]')

    def message_callback(self, topic: str, use_header: bool, data: bytes) -> None:
        """Stamp a raw message (header stamp or node clock) and write it.

        With ``--use-sim-time``, a message that arrives before the first ``/clock``
        has been processed (the events executor hands over callbacks in arrival
        order, and the clock's reader is not the message's) would be stamped 0;
        it is held and written with the first simulation time the clock shows.
        """
        stamp_ns = header_stamp_ns(data) if use_header else 0
        if stamp_ns <= 0:
            stamp_ns = self.get_clock().now().nanoseconds
            if stamp_ns == 0 and self.options.use_sim_time:
                self._before_clock.append((topic, data))
                return
        self._write_held()
        self.writer.write(topic, stamp_ns, data)
        self._pending += 1

    def _write_held(self, *, at_close: bool = False) -> None:
        """Write the messages held for the first clock time (stamp 0 if none came by the close)."""
        if not self._before_clock:
            return
        stamp_ns = self.get_clock().now().nanoseconds
        if stamp_ns == 0 and not at_close:
            return
        if stamp_ns == 0:
            self.get_logger().warning(f'{len(self._before_clock)} messages arrived and no /clock ever did; '
                                      'written with log time 0')
        for topic, data in self._before_clock:
            self.writer.write(topic, stamp_ns, data)
        self._pending += len(self._before_clock)
        self._before_clock.clear()

    def flush_callback(self) -> None:
        """Write the open chunk out (bounded loss on SIGKILL)."""
        self._write_held()
        if self._pending:
            self.writer.flush()
            self._pending = 0

    @property
    def recorded_topics(self) -> list[str]:
        """Topics subscribed so far."""
        return sorted(self._recorded)

    def drain(self) -> int:
        """Write what the subscriptions hold but the executor has not handed over yet.

        A message can reach the recorder's DDS reader (and be acknowledged to its
        publisher) just before a SIGINT stops the executor; it is taken here so
        that stopping the recorder never loses a delivered message. Works after
        the context was shut down: the readers live until the node is destroyed.
        """
        n = 0
        for topic, subscription in self._recorded.items():
            while True:
                try:
                    with subscription.handle:
                        taken = subscription.handle.take_message(subscription.msg_type, subscription.raw)
                except Exception as exc:  # noqa: BLE001 - a reader that cannot be read is reported, not fatal
                    self.get_logger().warning(f'{topic}: could not drain: {exc}')
                    break
                if taken is None:
                    break
                try:
                    subscription.callback(taken[0])
                except Exception as exc:  # noqa: BLE001 - the bag must still be finished
                    self.get_logger().error(f'{topic}: a message taken at stop was not written: {exc}')
                    continue
                n += 1
        return n

    def close(self) -> None:
        """Stop recording (after draining the readers) and finish the bag."""
        drained = self.drain()
        self._write_held(at_close=True)
        if drained:
            self.get_logger().info(f'{drained} messages taken from the readers at stop')
        for subscription in self._recorded.values():
            self.destroy_subscription(subscription)
        self._recorded.clear()
        summary = self.writer.close()
        self.get_logger().info(f'bag {summary.path}: {summary.message_count} messages')


def run(options: RecordOptions, *, args: Sequence[str] | None = None) -> int:
    """Record until SIGINT/SIGTERM; return the exit code."""
    init_ros(args)
    node = executor = None
    try:
        node = RecorderNode(options)
        executor = events_executor()
        executor.add_node(node)
        while rclpy.ok():
            # spin_once in a loop: the events executor's spin() ran no timers here (rclpy 7.1.6)
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException, Terminated):
        pass
    finally:
        if executor is not None:
            executor.remove_node(node)
            executor.shutdown()
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def main(args: Sequence[str] | None = None) -> int:
    """``ros2 run knee_bags recorder [ros2 bag record options]``."""
    argv = list(sys.argv[1:] if args is None else args)
    ours, ros_args = split_ros_args(argv)
    parsed = build_parser().parse_args(['record'] + ours)
    return run(record_options(parsed), args=['recorder'] + ros_args)

if __name__ == '__main__':
    sys.exit(main())
