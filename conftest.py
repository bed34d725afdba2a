"""Test harness shared by tests/ and every package's test/ directory.

- Each pytest session gets its own ROS_DOMAIN_ID and localhost-only discovery,
  set before any node starts, so concurrent test runs never cross-talk and no
  traffic leaves the machine.
- ``launch`` starts real nodes as real processes (``ros2 run pkg exe``), logs
  their output to files and stops every one of them at teardown.
- ``graph`` is an rclpy node in the test process, on its own Context, with
  waits for matched publishers and subscriptions instead of sleeps.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parent

# A shell without job control starts background jobs with SIGINT ignored, and an ignored
# signal survives exec: a test run launched that way (`.ci/run &`) would hand every node it
# starts a SIGINT that does nothing, and the Ctrl-C tests would fail on the runner, not on
# the nodes. Take SIGINT back, so children start with the default disposition.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

# Chosen once per session and exported, so every child process inherits it.
# Fast DDS computes ports from the domain id; 0..101 is the portable range.
_domain = os.environ.get("KNEESIM_TEST_DOMAIN_ID") or str(random.Random(os.getpid() ^ time.time_ns()).randint(10, 101))
os.environ["ROS_DOMAIN_ID"] = _domain
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
os.environ.setdefault("PYTHONUNBUFFERED", "1")

DISCOVERY_TIMEOUT_S = 15.0  # discovery is usually < 0.1 s, one time in ten ~2.4 s


def pytest_report_header(config):
    return f"kneesim: ROS_DOMAIN_ID={_domain} (localhost-only discovery)"


class LaunchedProcess:
    """A node process started by the ``launch`` fixture."""

    def __init__(self, argv: list[str], log_path: Path, env: dict[str, str]):
        self.argv = argv
        self.log_path = log_path
        self._log = open(log_path, "wb")
        self.popen = subprocess.Popen(argv, stdout=self._log, stderr=subprocess.STDOUT, env=env,
                                      stdin=subprocess.DEVNULL, start_new_session=True)

    @property
    def pid(self) -> int:
        return self.popen.pid

    def output(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(errors="replace")

    def wait_for_output(self, text: str, timeout_s: float = DISCOVERY_TIMEOUT_S) -> str:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            out = self.output()
            if text in out:
                return out
            if self.popen.poll() is not None:
                break
            time.sleep(0.05)
        raise AssertionError(f"{' '.join(self.argv)} did not print {text!r} within {timeout_s} s; "
                             f"exit={self.popen.poll()}; output:\n{self.output()}")

    def stop(self, sig: int = signal.SIGINT, timeout_s: float = 10.0) -> int:
        """Signal the process group (ros2 run execs into the node), escalate to SIGKILL."""
        if self.popen.poll() is None:
            try:
                os.killpg(self.popen.pid, sig)
            except ProcessLookupError:
                pass
            try:
                self.popen.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                os.killpg(self.popen.pid, signal.SIGKILL)
                self.popen.wait(timeout=timeout_s)
        if not self._log.closed:
            self._log.close()
        return self.popen.returncode

    def kill(self) -> None:
        self.stop(signal.SIGKILL)


@pytest.fixture
def launch(tmp_path):
    """Start real processes; ``launch("knee_solver", "solver_node", "--ros-args", ...)``.

    Also ``launch.command([...])`` for an arbitrary command (e.g. ``ros2 topic echo``).
    Every process is stopped at teardown, so none is left behind.
    """
    started: list[LaunchedProcess] = []

    def _start_command(argv: list[str], *, env: dict[str, str] | None = None, name: str | None = None) -> LaunchedProcess:
        full_env = dict(os.environ)
        full_env.update(env or {})
        log = tmp_path / f"{name or Path(argv[0]).name}-{len(started)}.log"
        proc = LaunchedProcess([str(a) for a in argv], log, full_env)
        started.append(proc)
        return proc

    def _start(package: str, executable: str, *args: str, env: dict[str, str] | None = None) -> LaunchedProcess:
        return _start_command(["ros2", "run", package, executable, *args], env=env, name=executable)

    _start.command = _start_command  # type: ignore[attr-defined]
    yield _start
    for proc in reversed(started):
        proc.stop()


class Graph:
    """An rclpy node on a private Context, for observing the graph from a test."""

    def __init__(self):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(f"_test_graph_{os.getpid()}", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.05, max(0.0, end - time.monotonic())))

    def spin_until(self, predicate, timeout_s: float = DISCOVERY_TIMEOUT_S, what: str = "condition"):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            value = predicate()
            if value:
                return value
            self.executor.spin_once(timeout_sec=0.05)
        raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")

    def wait_for_publisher(self, topic: str, count: int = 1, timeout_s: float = DISCOVERY_TIMEOUT_S) -> None:
        self.spin_until(lambda: self.node.count_publishers(topic) >= count, timeout_s, f"{count} publisher(s) on {topic}")

    def wait_for_subscriber(self, topic: str, count: int = 1, timeout_s: float = DISCOVERY_TIMEOUT_S) -> None:
        self.spin_until(lambda: self.node.count_subscribers(topic) >= count, timeout_s, f"{count} subscriber(s) on {topic}")

    def wait_for_matched(self, topic: str, count: int = 1, timeout_s: float = DISCOVERY_TIMEOUT_S) -> None:
        """Wait until every subscription of this node on `topic` has matched `count` publishers.

        Stricter than `wait_for_publisher`: the graph may list a publisher before DDS has
        matched it with our reader, and messages published in between are not delivered.
        """
        subs = [s for s in self.node.subscriptions if s.topic_name == topic]
        assert subs, f"this test node has no subscription on {topic}"
        self.spin_until(lambda: all(s.get_publisher_count() >= count for s in subs), timeout_s,
                        f"{count} matched publisher(s) on {topic}")

    def wait_for_node(self, name: str, timeout_s: float = DISCOVERY_TIMEOUT_S) -> None:
        self.spin_until(lambda: name in self.node.get_node_names(), timeout_s, f"node {name}")

    def collect(self, msg_type, topic: str, qos=10):
        """Subscribe and return the (growing) list of received messages."""
        received: list = []
        self.node.create_subscription(msg_type, topic, received.append, qos)
        return received

    def close(self) -> None:
        import rclpy
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def graph():
    g = Graph()
    yield g
    g.close()


def run_cli(*argv: str, timeout_s: float = 60.0, check: bool = True) -> subprocess.CompletedProcess:
    """Run a command line (e.g. ``ros2 interface show ...``) to completion."""
    proc = subprocess.run([str(a) for a in argv], capture_output=True, text=True, timeout=timeout_s,
                          stdin=subprocess.DEVNULL)
    if check and proc.returncode != 0:
        raise AssertionError(f"{' '.join(argv)} exited {proc.returncode}:\n{proc.stdout}\n{proc.stderr}")
    return proc


@pytest.fixture
def cli():
    return run_cli
