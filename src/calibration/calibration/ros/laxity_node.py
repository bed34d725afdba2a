"""Laxity test node: runs a protocol on a specimen as an action.

Action
    /laxity_node/run_laxity_test (knee_msgs/action/RunLaxityTest): feedback after
    every load step; cancel is checked after every step.
Publishes
    /calibration/laxity_curves (knee_msgs/LaxityCurve): every curve of a finished test.

All physics is in ``knee_solver.core.protocols``; this node converts messages.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from pathlib import Path

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from knee_solver.ros.spin import spin_node
from knee_msgs.action import RunLaxityTest
from knee_msgs.msg import LaxityCurve

from ..core.cost import evaluate_curves
from ..core.curves import CURVE_KIND, write_curves_csv
from ..core.representation import REPRESENTATION_HELP, parse_representation_text
from ..core.study import resolve_protocol, resolve_specimen

CURVES_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                        history=HistoryPolicy.KEEP_LAST, depth=64)


@dataclass(frozen=True)
class LaxityNodeConfig:
    """Parameters, read once at start."""

    specimen: str
    representation: str
    output_dir: str


def curve_to_msg(curve, stamp) -> LaxityCurve:
    """``curves.Curve`` -> knee_msgs/LaxityCurve."""
    msg = LaxityCurve(test=curve.test, source=curve.source, flexion_rad=float(curve.flexion_rad),
                      load_kind=LaxityCurve.LOAD_TORQUE if CURVE_KIND[curve.load_kind] == "torque"
                      else LaxityCurve.LOAD_FORCE,
                      load=[float(v) for v in curve.load], response=[float(v) for v in curve.response],
                      converged=[bool(v) for v in curve.converged])
    msg.header.stamp = stamp
    return msg


class LaxityNode(Node):
    """Action server for laxity tests."""

    def __init__(self):
        super().__init__("laxity_node")
        d = self.declare_parameter
        d("specimen", "ps_tka", ParameterDescriptor(
            description="Specimen used when a goal leaves specimen_path empty (bundled name or directory)",
            read_only=True))
        d("representation", "own", ParameterDescriptor(
            description=REPRESENTATION_HELP[0].upper() + REPRESENTATION_HELP[1:], read_only=True))
        d("output_dir", "", ParameterDescriptor(
            description="Directory for <protocol>.csv of each test (empty: curves are not saved)", read_only=True))
        g = lambda name: self.get_parameter(name).value  # noqa: E731
        self.config = LaxityNodeConfig(specimen=g("specimen"), representation=g("representation"),
                                       output_dir=g("output_dir"))
        self.representation = parse_representation_text(self.config.representation, "parameter representation")
        self._busy = threading.Lock()
        self.curves_pub = self.create_publisher(LaxityCurve, "/calibration/laxity_curves", CURVES_QOS)
        self.server = ActionServer(self, RunLaxityTest, "~/run_laxity_test", execute_callback=self.execute_callback,
                                   goal_callback=self.goal_callback, cancel_callback=self.cancel_callback,
                                   callback_group=ReentrantCallbackGroup())
        self.get_logger().info("laxity_node ready")

    def goal_callback(self, goal_request) -> GoalResponse:
        if self._busy.locked():
            self.get_logger().warn("rejecting laxity goal: a test is running")
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def cancel_callback(self, goal_handle) -> CancelResponse:
        return CancelResponse.ACCEPT

    def execute_callback(self, goal_handle):
        from knee_solver.core.protocols import LaxityCanceled

        goal = goal_handle.request
        result = RunLaxityTest.Result()
        with self._busy:
            try:
                protocol = resolve_protocol(goal.protocol)
                specimen = resolve_specimen(goal.specimen_path or self.config.specimen)
            except (FileNotFoundError, ValueError) as err:
                goal_handle.abort()
                result.success, result.message = False, str(err)
                return result
            rep = self.representation

            def progress(step):
                fb = RunLaxityTest.Feedback(test=step.test, flexion_rad=float(step.flexion_rad), step=int(step.step),
                                            load=float(step.load), response=float(step.response))
                goal_handle.publish_feedback(fb)
                return goal_handle.is_cancel_requested

            try:
                curves = evaluate_curves(specimen, protocol, {}, representation=rep, progress=progress)
            except LaxityCanceled as err:
                goal_handle.canceled()
                result.success, result.message = False, str(err)
                return result
            except Exception as err:  # model errors reach the client, the node stays up
                self.get_logger().error(f"laxity test failed: {err}")
                goal_handle.abort()
                result.success, result.message = False, f"{type(err).__name__}: {err}"
                return result
            stamp = self.get_clock().now().to_msg()
            msgs = [curve_to_msg(c, stamp) for c in curves]
            for m in msgs:
                self.curves_pub.publish(m)
            if self.config.output_dir:
                path = Path(self.config.output_dir) / f"{protocol.name}.csv"
                write_curves_csv(path, curves, comment=f"protocol {protocol.source}; specimen {specimen}")
                result.output_path = str(path)
            n_bad = sum(int((~c.converged).sum()) for c in curves)
            result.curves = msgs
            result.success = True
            result.message = f"{len(curves)} curves" + (f", {n_bad} points not converged" if n_bad else "")
            goal_handle.succeed()
            return result


def main(args=None) -> None:
    spin_node(LaxityNode, "laxity_node", args=args)


if __name__ == "__main__":
    main()
