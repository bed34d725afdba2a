"""Calibration node: dual-phase ligament calibration as an action.

Action
    /calibrate_node/calibrate (knee_msgs/action/Calibrate): feedback after every
    annealing temperature (phase, temperature index and value, evaluations,
    best and current cost); a cancel request stops the run at the end of the
    current temperature (the checkpoint written there lets ``resume`` continue it).

All work is in ``calibration.core.study``; this node converts messages.
"""

from __future__ import annotations

import dataclasses
import math
import threading
from dataclasses import dataclass

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node

from knee_solver.ros.spin import spin_node
from knee_msgs.action import Calibrate

from ..core.study import available_workers, load_study, run_calibration

STATUS_CONVERGED, STATUS_MAX_EVALS, STATUS_CANCELED, STATUS_ERROR = 0, 1, 2, 3


@dataclass(frozen=True)
class CalibrateNodeConfig:
    """Parameters, read once at start."""

    workers: int


class CalibrateNode(Node):
    """Action server for calibrations."""

    def __init__(self):
        super().__init__("calibrate_node")
        self.declare_parameter("workers", 0, ParameterDescriptor(
            description="Parallel cost evaluations (0: available cores; 1: in this process)", read_only=True))
        workers = int(self.get_parameter("workers").value)
        if workers < 0:
            raise ValueError(f"parameter workers: must be >= 0, got {workers}")
        self.config = CalibrateNodeConfig(workers=workers or available_workers())
        self._busy = threading.Lock()
        self.server = ActionServer(self, Calibrate, "~/calibrate", execute_callback=self.execute_callback,
                                   goal_callback=self.goal_callback, cancel_callback=self.cancel_callback,
                                   callback_group=ReentrantCallbackGroup())
        self.get_logger().info("calibrate_node ready")

    def goal_callback(self, goal_request) -> GoalResponse:
        if self._busy.locked():
            self.get_logger().warn("rejecting calibration goal: a calibration is running")
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def cancel_callback(self, goal_handle) -> CancelResponse:
        return CancelResponse.ACCEPT

    def execute_callback(self, goal_handle):
        goal = goal_handle.request
        result = Calibrate.Result()
        with self._busy:
            try:
                study = load_study(goal.config_path)
                if goal.seed:
                    study = dataclasses.replace(study, annealing=dataclasses.replace(study.annealing,
                                                                                     seed=int(goal.seed)))
            except (ValueError, FileNotFoundError) as err:
                goal_handle.abort()
                result.success, result.status, result.message = False, STATUS_ERROR, str(err)
                return result

            def progress(phase, state):
                goal_handle.publish_feedback(Calibrate.Feedback(
                    phase=f"phase_{phase}", temperature=int(state.nit), nfev=int(state.nfev),
                    temperature_value=float(state.temperature), best_cost=float(state.fun_best),
                    current_cost=float(state.fun_current)))
                return goal_handle.is_cancel_requested

            try:
                res, summary = run_calibration(study, goal.experiment_path, goal.output_dir, resume=goal.resume,
                                               workers=self.config.workers, progress=progress)
            except Exception as err:  # bad files or model errors reach the client; the node stays up
                self.get_logger().error(f"calibration failed: {err}")
                goal_handle.abort()
                result.success, result.status = False, STATUS_ERROR
                result.message = f"{type(err).__name__}: {err}"
                return result
            result.names = list(res.x)
            result.x = [float(v) for v in res.x.values()]
            result.cost = float(res.fun) if math.isfinite(res.fun) else math.inf
            result.nfev = int(res.nfev)
            result.nit = int(res.nit)
            result.seed = int(res.seed)
            result.specimen_path = summary.get("specimen_path", "")
            result.message = res.message
            if summary.get("canceled"):
                result.status, result.success = STATUS_CANCELED, False
                goal_handle.canceled()
            else:
                result.status = STATUS_CONVERGED if res.status == 0 else STATUS_MAX_EVALS
                result.success = True
                goal_handle.succeed()
            return result


def main(args=None) -> None:
    spin_node(CalibrateNode, "calibrate_node", args=args)


if __name__ == "__main__":
    main()
