"""Trial worker: runs RunTrial goals (batch studies, calibration) one at a time.

Action server
    /knee_solver/workers/<worker_name>/run_trial (knee_msgs/action/RunTrial)
Publishes
    /knee_solver/workers (std_msgs/String, transient local): a JSON announcement
    ``{"name", "action", "host", "pid", "protocols"}``, so a late orchestrator
    still sees every worker that is up.

Discovery: an orchestrator lists the action names matching
``/knee_solver/workers/<name>/run_trial`` on the DDS domain; a worker that
stops (or is killed) drops out of the graph. While a trial runs the worker
publishes feedback every ``heartbeat_period_s`` (a heartbeat even when the
protocol reports no progress), so an orchestrator notices a dead worker well
before DDS liveliness expires.

One trial at a time: a goal that arrives while a trial runs is rejected
(the orchestrator sends it elsewhere). The trial itself is
``knee_solver.core.trials.TrialRunner.run`` (no physics here); it never
raises for a bad trial, so a bad goal cannot take the worker down.
"""

from __future__ import annotations

import json
import os
import re
import socket
import threading
import time
from dataclasses import dataclass

import numpy as np
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from .spin import spin_node
from knee_msgs.action import RunTrial

from ..core.trials import PROTOCOLS, TrialError, TrialRunner, parse_request
from ..workers import limit_blas_threads

WORKERS_PREFIX = "/knee_solver/workers"
ANNOUNCE_TOPIC = "/knee_solver/workers"
ANNOUNCE_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                          history=HistoryPolicy.KEEP_LAST, depth=1)
STATUS_CODES = {"ok": RunTrial.Result.STATUS_OK, "diverged": RunTrial.Result.STATUS_DIVERGED,
                "timeout": RunTrial.Result.STATUS_TIMEOUT, "bad_input": RunTrial.Result.STATUS_BAD_INPUT,
                "canceled": RunTrial.Result.STATUS_CANCELED}


def default_worker_name() -> str:
    """``<host>_<pid>``, made a valid ROS name token."""
    return re.sub(r"[^A-Za-z0-9_]", "_", f"{socket.gethostname()}_{os.getpid()}")


def action_name(worker_name: str) -> str:
    return f"{WORKERS_PREFIX}/{worker_name}/run_trial"


@dataclass(frozen=True)
class WorkerConfig:
    worker_name: str
    heartbeat_period_s: float
    max_cached_models: int


class TrialWorker(Node):
    """Serves RunTrial goals through a TrialRunner, one at a time."""

    def __init__(self):
        super().__init__("trial_worker")
        d = self.declare_parameter
        d("worker_name", "", ParameterDescriptor(
            description="Worker name in the action name (empty = <host>_<pid>)", read_only=True))
        d("heartbeat_period_s", 0.25, ParameterDescriptor(
            description="Feedback period while a trial runs [s]", read_only=True))
        d("max_cached_models", 4, ParameterDescriptor(
            description="Built models kept per worker (specimen, rig, options)", read_only=True))
        g = lambda name: self.get_parameter(name).value  # noqa: E731
        name = g("worker_name") or default_worker_name()
        if not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", name):
            raise ValueError(f"parameter worker_name: {name!r} is not a valid ROS name token")
        self.config = WorkerConfig(worker_name=name, heartbeat_period_s=float(g("heartbeat_period_s")),
                                   max_cached_models=int(g("max_cached_models")))
        if not self.config.heartbeat_period_s > 0:
            raise ValueError("parameter heartbeat_period_s: must be > 0")
        self.runner = TrialRunner(max_cached_models=self.config.max_cached_models)
        self._busy = False
        self._lock = threading.Lock()
        self.n_served = 0
        group = ReentrantCallbackGroup()
        self.action_server = ActionServer(
            self, RunTrial, action_name(name), execute_callback=self.execute_callback,
            goal_callback=self.goal_callback, cancel_callback=self.cancel_callback, callback_group=group)
        self.announce_pub = self.create_publisher(String, ANNOUNCE_TOPIC, ANNOUNCE_QOS)
        self.announce_pub.publish(String(data=json.dumps({
            "name": name, "action": action_name(name), "host": socket.gethostname(), "pid": os.getpid(),
            "protocols": sorted(PROTOCOLS)})))
        self.get_logger().info(f"trial worker {name} ready on {action_name(name)}")

    def goal_callback(self, goal_request) -> GoalResponse:
        with self._lock:
            if self._busy:
                return GoalResponse.REJECT
            self._busy = True
        return GoalResponse.ACCEPT

    def cancel_callback(self, goal_handle) -> CancelResponse:
        return CancelResponse.ACCEPT

    def execute_callback(self, goal_handle):
        goal = goal_handle.request
        start = time.monotonic()
        result = RunTrial.Result()
        try:
            try:
                request = parse_request(specimen=goal.specimen_path, protocol=goal.protocol,
                                        overrides=goal.overrides_yaml, outputs=list(goal.outputs),
                                        rig_config=goal.rig_config_path, seed=int(goal.seed),
                                        timeout_s=float(goal.timeout_s), trial_id=goal.trial_id)
            except TrialError as exc:
                return self._finish(goal_handle, result, exc.status, str(exc), start)
            state = {"progress": 0.0, "sim_time_s": 0.0, "outcome": None, "error": None}

            def progress(fraction: float, sim_time_s: float) -> None:
                state["progress"], state["sim_time_s"] = fraction, sim_time_s

            def work() -> None:
                try:
                    state["outcome"] = self.runner.run(request, should_stop=lambda: goal_handle.is_cancel_requested,
                                                       progress=progress)
                except BaseException as exc:  # noqa: BLE001 - reported as a failed trial, never kills the worker
                    state["error"] = f"{type(exc).__name__}: {exc}"

            thread = threading.Thread(target=work, name=f"trial-{goal.trial_id[:8]}", daemon=True)
            thread.start()
            while thread.is_alive():
                thread.join(self.config.heartbeat_period_s)
                goal_handle.publish_feedback(RunTrial.Feedback(progress=float(state["progress"]),
                                                               sim_time_s=float(state["sim_time_s"])))
            outcome = state["outcome"]
            if outcome is None:
                return self._finish(goal_handle, result, "diverged", state["error"] or "trial thread ended", start)
            result.output_names = list(outcome.output_names)
            result.output_lengths = [int(n) for n in outcome.output_lengths]
            result.output_values = np.ascontiguousarray(outcome.output_values, dtype=np.float64).tolist()
            result.model_revision = outcome.model_revision
            return self._finish(goal_handle, result, outcome.status, outcome.message, start)
        finally:
            with self._lock:
                self._busy = False

    def _finish(self, goal_handle, result, status: str, message: str, start: float):
        result.status = STATUS_CODES[status]
        result.success = status == "ok"
        result.message = message
        result.wall_time_s = time.monotonic() - start
        self.n_served += 1
        if status == "ok":
            goal_handle.succeed()
        elif status == "canceled" and goal_handle.is_cancel_requested:
            goal_handle.canceled()
        else:
            goal_handle.abort()
        self.get_logger().info(f"trial {goal_handle.request.trial_id[:12]} {status} in {result.wall_time_s:.3f} s"
                               + (f": {message}" if message else ""))
        return result


def main(args=None) -> None:
    # Workers share a host's cores with each other: one BLAS thread each (knee_solver.workers).
    limit_blas_threads()
    spin_node(TrialWorker, "trial_worker", num_threads=4, args=args)
