"""A study dispatcher over trial workers on the DDS domain: ``submit(fn, x) -> Future``.

Workers are found by their action names, ``/knee_solver/workers/<name>/run_trial``
(see ``knee_solver.ros.trial_worker``), polled every ``discovery_period_s``:
any number, on any host, joining and leaving while a study runs.

- One trial in flight per worker; queued trials go to idle workers in
  submission order, new workers are used as soon as their server is ready.
- A worker that leaves the graph, or stays silent (no feedback heartbeat)
  for ``heartbeat_timeout_s`` while it holds a trial, is dropped and its
  trial goes back to the front of the queue. That is not a trial failure:
  the study core's retry-once is kept for trials that fail on a live worker.
- A goal the worker rejects (it is busy, e.g. serving another orchestrator)
  is requeued and the worker is tried again later.
- A future cancelled by the caller cancels its remote goal.

``fn`` must be a ``probabilistic.core.studyfile.TrialModel`` (it provides
``goal_fields(x)`` and ``outputs_from(...)``).
"""

from __future__ import annotations

import threading
import time
from collections import deque
from concurrent.futures import Future
from dataclasses import dataclass, field
from typing import Any

from rclpy.action import ActionClient, get_action_names_and_types
from rclpy.callback_groups import ReentrantCallbackGroup

from knee_msgs.action import RunTrial

from ..core.studyfile import TrialFailed

WORKERS_PREFIX = "/knee_solver/workers/"
ACTION_SUFFIX = "/run_trial"
STATUS_NAMES = {RunTrial.Result.STATUS_OK: "ok", RunTrial.Result.STATUS_DIVERGED: "diverged",
                RunTrial.Result.STATUS_TIMEOUT: "timeout", RunTrial.Result.STATUS_BAD_INPUT: "bad_input",
                RunTrial.Result.STATUS_CANCELED: "canceled"}


@dataclass
class _Job:
    fn: Any
    x: Any
    future: Future
    dispatches: int = 0


@dataclass
class _Worker:
    name: str
    client: ActionClient
    job: _Job | None = None
    goal_handle: Any = None
    last_heard_s: float = 0.0
    sent_s: float = 0.0
    lost: bool = False
    cancel_sent: bool = False
    served: int = 0
    token: int = 0            # identifies the current dispatch (stale callbacks are ignored)
    retry_after_s: float = 0.0


class RosTrialDispatcher:
    """Dispatch trials to discovered workers (thread-safe ``submit``).

    Parameters
    ----------
    node : rclpy Node, spun by a multi-threaded executor (callbacks run while a study thread waits)
    discovery_period_s : float, s, graph poll period
    heartbeat_timeout_s : float, s, silence after which a busy worker is considered gone
    accept_timeout_s : float, s, time a goal may wait for acceptance
    """

    def __init__(self, node, *, discovery_period_s: float = 0.5, heartbeat_timeout_s: float = 5.0,
                 accept_timeout_s: float = 10.0):
        self.node = node
        self.heartbeat_timeout_s = float(heartbeat_timeout_s)
        self.accept_timeout_s = float(accept_timeout_s)
        self._group = ReentrantCallbackGroup()
        self._lock = threading.RLock()
        self._queue: deque[_Job] = deque()
        self._workers: dict[str, _Worker] = {}
        self._gone: set[str] = set()    # dropped workers still listed in the graph
        self.n_redispatched = 0
        self._timer = node.create_timer(discovery_period_s, self._poll_callback, callback_group=self._group)

    # ------------------------------------------------------------ public

    def submit(self, fn, /, x) -> Future:
        fut: Future = Future()
        with self._lock:
            self._queue.append(_Job(fn, x, fut))
            self._pump()
        return fut

    @property
    def n_workers(self) -> int:
        with self._lock:
            return sum(1 for w in self._workers.values() if not w.lost and w.client.server_is_ready())

    def worker_names(self) -> list[str]:
        with self._lock:
            return sorted(n for n, w in self._workers.items() if not w.lost)

    def served_by_worker(self) -> dict[str, int]:
        with self._lock:
            return {n: w.served for n, w in self._workers.items()}

    def close(self) -> None:
        """Cancel queued and in-flight trials and release the clients."""
        with self._lock:
            self.node.destroy_timer(self._timer)
            for job in self._queue:
                job.future.cancel()
            self._queue.clear()
            for w in self._workers.values():
                if w.goal_handle is not None:
                    w.goal_handle.cancel_goal_async()
                w.client.destroy()
            self._workers.clear()

    # ------------------------------------------------------------ discovery and watchdog

    def _poll_callback(self) -> None:
        names = set()
        for action, _types in get_action_names_and_types(self.node):
            if action.startswith(WORKERS_PREFIX) and action.endswith(ACTION_SUFFIX):
                names.add(action[len(WORKERS_PREFIX):-len(ACTION_SUFFIX)])
        now = time.monotonic()
        with self._lock:
            self._gone &= names  # a name that left the graph may come back as a fresh worker
            for name in names - set(self._workers) - self._gone:
                client = ActionClient(self.node, RunTrial, WORKERS_PREFIX + name + ACTION_SUFFIX,
                                      callback_group=self._group)
                self._workers[name] = _Worker(name, client)
                self.node.get_logger().info(f"worker {name} joined")
            for name, w in list(self._workers.items()):
                if name not in names:
                    self._drop(w, "left the graph")
                elif w.job is not None:
                    if w.job.future.cancelled() and w.goal_handle is not None and not w.cancel_sent:
                        w.goal_handle.cancel_goal_async()
                        w.cancel_sent = True
                    silent = now - max(w.last_heard_s, w.sent_s)
                    limit = self.heartbeat_timeout_s if w.goal_handle is not None else self.accept_timeout_s
                    if silent > limit:
                        self._drop(w, f"silent for {silent:.1f} s")
            self._pump()

    def _drop(self, w: _Worker, why: str) -> None:
        self.node.get_logger().warning(f"worker {w.name} {why}" +
                                       ("; re-dispatching its trial" if w.job is not None else ""))
        if w.job is not None and not w.job.future.done():
            self._queue.appendleft(w.job)
            self.n_redispatched += 1
        w.job = None
        w.goal_handle = None
        w.token += 1
        del self._workers[w.name]
        self._gone.add(w.name)
        w.client.destroy()

    # ------------------------------------------------------------ dispatch

    def _pump(self) -> None:
        now = time.monotonic()
        for w in sorted(self._workers.values(), key=lambda w: w.name):
            if not self._queue:
                return
            if w.job is not None or w.lost or now < w.retry_after_s or not w.client.server_is_ready():
                continue
            job = None
            while self._queue:
                cand = self._queue.popleft()
                if not cand.future.cancelled():
                    job = cand
                    break
            if job is None:
                return
            self._send(w, job)

    def _send(self, w: _Worker, job: _Job) -> None:
        f = job.fn.goal_fields(job.x)
        goal = RunTrial.Goal(trial_id=f["trial_id"], specimen_path=f["specimen_path"],
                             rig_config_path=f["rig_config_path"], protocol=f["protocol"],
                             overrides_yaml=f["overrides_yaml"], outputs=f["outputs"], seed=f["seed"],
                             timeout_s=f["timeout_s"])
        w.job = job
        w.goal_handle = None
        w.cancel_sent = False
        w.token += 1
        w.sent_s = time.monotonic()
        w.last_heard_s = w.sent_s
        job.dispatches += 1
        token = w.token

        def feedback(_msg) -> None:
            with self._lock:
                if w.token == token:
                    w.last_heard_s = time.monotonic()

        sent = w.client.send_goal_async(goal, feedback_callback=feedback)
        sent.add_done_callback(lambda fut: self._accepted(w, token, fut))

    def _accepted(self, w: _Worker, token: int, fut) -> None:
        with self._lock:
            if w.token != token:
                return
            try:
                handle = fut.result()
            except Exception as exc:  # noqa: BLE001 - transport error: try again elsewhere
                handle = None
                self.node.get_logger().warning(f"worker {w.name}: goal not sent: {exc}")
            job = w.job
            if handle is None or not handle.accepted:
                w.job = None
                w.retry_after_s = time.monotonic() + 0.5
                if job is not None and not job.future.done():
                    self._queue.appendleft(job)
                self._pump()
                return
            w.goal_handle = handle
            w.last_heard_s = time.monotonic()
            if job.future.cancelled():
                handle.cancel_goal_async()
            handle.get_result_async().add_done_callback(lambda rf: self._finished(w, token, rf))

    def _finished(self, w: _Worker, token: int, rf) -> None:
        with self._lock:
            if w.token != token:
                return
            job = w.job
            w.job = None
            w.goal_handle = None
            w.served += 1
            try:
                res = rf.result().result
            except Exception as exc:  # noqa: BLE001
                res = None
                err = exc
            if job is not None and not job.future.done():
                if res is None:
                    job.future.set_exception(TrialFailed("diverged", f"no result from worker {w.name}: {err}"))
                else:
                    status = STATUS_NAMES.get(res.status, f"status {res.status}")
                    try:
                        row = job.fn.outputs_from(status, f"{res.message} (worker {w.name})", list(res.output_names),
                                                  list(res.output_lengths), list(res.output_values),
                                                  res.model_revision)
                    except Exception as exc:  # noqa: BLE001 - a failed trial, relayed to the study
                        job.future.set_exception(exc)
                    else:
                        job.future.set_result(row)
            self._pump()
