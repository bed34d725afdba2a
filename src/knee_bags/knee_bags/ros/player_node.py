"""Player: republish a bag's raw messages with their original timing.

Timing, rate, start offset, loop and ``/clock`` follow
:mod:`knee_bags.core.playback`; each topic is republished (optionally
remapped) with the QoS its recorded publisher offered. Waiting uses the
monotonic wall clock: the player is the source of time when it publishes
``/clock``.

Usage: ``ros2 run knee_bags player run1 --clock 100 -r 2 --topics /knee/kinematics``
(same options as ``ros2 bag play``).
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from typing import Sequence

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from knee_bags.core.bagio import BagReader
from knee_bags.core.cli import build_parser, play_options
from knee_bags.core.playback import (CLOCK_TOPIC, PlayOptions, bag_time_ns, due_wall_ns,
                                     select_topics)

from .graph import Terminated, init_ros, message_class, publisher_qos, split_ros_args

_MAX_SLEEP_S = 0.05


@dataclass(frozen=True)
class PlayResult:
    """What one :meth:`PlayerNode.play` did."""

    messages_published: int
    clock_messages: int
    passes: int
    interrupted: bool


class PlayerNode(Node):
    """Republishes one bag.

    Parameters
    ----------
    options : PlayOptions
        Bag and playback options.
    """

    def __init__(self, options: PlayOptions) -> None:
        super().__init__('knee_bags_player')
        self.options = options
        self.reader = BagReader(options.bag)
        topics = self.reader.topics
        self.topics = select_topics(list(topics), options.topics, clock_hz=options.clock_hz)
        self._topic_publishers = {}
        for topic in self.topics:
            info = topics[topic]
            self._topic_publishers[topic] = self.create_publisher(
                message_class(info.type_name), options.remap.get(topic, topic),
                publisher_qos(info.qos))
        self._clock_publisher = None
        if options.clock_hz > 0:
            self._clock_publisher = self.create_publisher(
                Clock, CLOCK_TOPIC, QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE))

    def wait_for_subscribers(self, timeout_s: float) -> bool:
        """Poll until every publisher has a subscriber or the timeout passes."""
        deadline = time.monotonic() + timeout_s
        publishers = list(self._topic_publishers.values())
        while rclpy.ok():
            if all(p.get_subscription_count() > 0 for p in publishers):
                return True
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.01)
        return False

    def _publish_clock(self, bag_ns: int) -> None:
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(int(bag_ns), 1_000_000_000)
        self._clock_publisher.publish(msg)

    def play(self) -> PlayResult:
        """Play the bag (all passes when looping); stops on shutdown."""
        options = self.options
        start_ns = self.reader.start_ns + options.start_offset_ns
        clock_period_ns = round(1e9 / options.clock_hz) if options.clock_hz > 0 else 0
        published = clocks = passes = 0
        if options.delay_s > 0:
            time.sleep(options.delay_s)
        while rclpy.ok():
            passes += 1
            wall0 = time.monotonic_ns()
            next_clock = wall0
            for raw in self.reader.messages(self.topics, start_ns=start_ns):
                due = wall0 + due_wall_ns(raw.log_time_ns, playback_start_ns=start_ns,
                                          rate=options.rate)
                while rclpy.ok():
                    now = time.monotonic_ns()
                    if clock_period_ns and next_clock <= min(now, due):
                        self._publish_clock(bag_time_ns(next_clock - wall0,
                                                        playback_start_ns=start_ns,
                                                        rate=options.rate))
                        clocks += 1
                        next_clock += clock_period_ns
                        continue
                    if now >= due:
                        break
                    wake = min(due, next_clock) if clock_period_ns else due
                    time.sleep(min(_MAX_SLEEP_S, (wake - now) * 1e-9))
                if not rclpy.ok():
                    return PlayResult(published, clocks, passes, True)
                self._topic_publishers[raw.topic].publish(raw.data)
                published += 1
            if clock_period_ns:
                self._publish_clock(max(start_ns, self.reader.end_ns))
                clocks += 1
            if not options.loop:
                return PlayResult(published, clocks, passes, False)
        return PlayResult(published, clocks, passes, True)


def run(options: PlayOptions, *, args: Sequence[str] | None = None) -> int:
    """Play a bag; return the exit code."""
    init_ros(args)
    node = None
    try:
        node = PlayerNode(options)
        if options.wait_for_subscribers_s > 0 and not node.wait_for_subscribers(
                options.wait_for_subscribers_s):
            node.get_logger().warning('not every topic has a subscriber; playing anyway')
        result = node.play()
        node.get_logger().info(f'published {result.messages_published} messages '
                               f'({result.clock_messages} clock) in {result.passes} pass(es)')
    except (KeyboardInterrupt, ExternalShutdownException, Terminated):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def main(args: Sequence[str] | None = None) -> int:
    """``ros2 run knee_bags player BAG [ros2 bag play options]``."""
    argv = list(sys.argv[1:] if args is None else args)
    ours, ros_args = split_ros_args(argv)
    parsed = build_parser().parse_args(['play'] + ours)
    return run(play_options(parsed), args=['player'] + ros_args)

if __name__ == '__main__':
    sys.exit(main())
