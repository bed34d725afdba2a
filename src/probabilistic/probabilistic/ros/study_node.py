"""Study orchestrator: runs study files over the trial workers of the DDS domain.

Action server
    /study_node/run_study (knee_msgs/action/RunStudy): ``study_path`` (a file or a
    bundled study name), ``output_dir`` (an existing one is resumed: only the
    missing trials run), ``seed`` (0 = the seeds in the file, else every
    sampled analysis uses it). Feedback: trials done, failed, workers, ETA.
    Cancel stops dispatching, cancels the trials in flight and keeps every
    stored result.

Trials go to workers through ``RosTrialDispatcher`` (one in flight per
worker; workers may join and leave). The study logic is
``probabilistic.core.studyfile``; the report ``probabilistic.core.report``.
"""

from __future__ import annotations

import dataclasses
import threading
import time
from pathlib import Path

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node

from knee_solver.ros.spin import spin_node
from knee_msgs.action import RunStudy

from ..core.cli import git_revision, write_provenance
from ..core.report import write_report
from ..core.study import StudyInterrupted
from ..core.studyfile import load_study_file, run_study_file
from .dispatcher import RosTrialDispatcher


class StudyNode(Node):
    """One study at a time, dispatched to discovered workers."""

    def __init__(self):
        super().__init__("study_node")
        d = self.declare_parameter
        d("heartbeat_timeout_s", 5.0, ParameterDescriptor(
            description="Silence of a busy worker after which its trial is re-dispatched [s]", read_only=True))
        d("discovery_period_s", 0.5, ParameterDescriptor(description="Worker discovery poll period [s]",
                                                         read_only=True))
        d("figures", True, ParameterDescriptor(description="Write PNG figures with the report", read_only=True))
        g = lambda name: self.get_parameter(name).value  # noqa: E731
        self.figures = bool(g("figures"))
        group = ReentrantCallbackGroup()
        self.dispatcher = RosTrialDispatcher(self, discovery_period_s=float(g("discovery_period_s")),
                                             heartbeat_timeout_s=float(g("heartbeat_timeout_s")))
        self._busy = threading.Lock()
        self.action_server = ActionServer(self, RunStudy, "~/run_study", execute_callback=self.execute_callback,
                                          goal_callback=self.goal_callback, cancel_callback=self.cancel_callback,
                                          callback_group=group)
        self.get_logger().info("study node ready on /study_node/run_study")

    def goal_callback(self, goal_request) -> GoalResponse:
        if not self._busy.acquire(blocking=False):
            return GoalResponse.REJECT
        self._busy.release()
        return GoalResponse.ACCEPT

    def cancel_callback(self, goal_handle) -> CancelResponse:
        return CancelResponse.ACCEPT

    def execute_callback(self, goal_handle):
        with self._busy:
            return self._run(goal_handle)

    def _run(self, goal_handle):
        goal = goal_handle.request
        result = RunStudy.Result()
        try:
            study = load_study_file(goal.study_path)
        except (ValueError, FileNotFoundError) as exc:
            result.success = False
            result.message = f"study_path: {exc}"
            goal_handle.abort()
            return result
        if goal.seed:
            study = dataclasses.replace(study, analyses=tuple(
                {**a, "seed": int(goal.seed)} if a["method"] in ("mc", "lhs") else a for a in study.analyses))
        out = Path(goal.output_dir) if goal.output_dir else Path.cwd() / f"study_{study.name}"
        revision = git_revision()  # the code this run starts with
        start = time.monotonic()
        state = {"last": 0.0, "first_done": None}

        def progress(done: int, total: int, failed: int) -> None:
            now = time.monotonic()
            if state["first_done"] is None:
                state["first_done"] = (done, now)
            d0, t0 = state["first_done"]
            rate = (done - d0) / (now - t0) if now > t0 and done > d0 else 0.0
            eta = (total - done) / rate if rate > 0 else -1.0
            if now - state["last"] > 0.1 or done == total:
                state["last"] = now
                goal_handle.publish_feedback(RunStudy.Feedback(
                    trials_total=total, trials_done=done, trials_failed=failed,
                    workers=self.dispatcher.n_workers, eta_s=float(eta)))

        try:
            results = run_study_file(study, out, dispatcher=self.dispatcher, progress=progress,
                                     should_stop=lambda: goal_handle.is_cancel_requested)
        except StudyInterrupted as exc:
            result.success = False
            result.message = f"canceled ({exc}); stored results are kept, resend the goal to resume"
            goal_handle.canceled()
            return result
        wall = time.monotonic() - start
        write_provenance(study, goal.study_path, out, results, wall_time_s=wall,
                         dispatcher=f"ros workers {self.dispatcher.served_by_worker()}", revision=revision)
        report = write_report(study, results, out, figures=self.figures)
        n = sum(r.x.shape[0] for r in results)
        nf = sum(len(r.failures) for r in results)
        nd = sum(r.n_dispatched for r in results)
        result.trials_total = n
        result.trials_done = n - nf
        result.trials_failed = nf
        result.report_path = str(report)
        result.success = nf == 0
        result.message = (f"{study.name}: {n} trials, {nd} dispatched now, {nf} failed, "
                          f"{self.dispatcher.n_redispatched} re-dispatched after a worker loss, {wall:.2f} s")
        if nf:
            result.message += "; failed: " + "; ".join(
                f"{r.case}/{r.analysis}#{f['index']}: {f['error']}" for r in results for f in r.failures[:3])
        self.get_logger().info(result.message)
        goal_handle.succeed()
        return result


def main(args=None) -> None:
    spin_node(StudyNode, "study_node", num_threads=4, args=args)
