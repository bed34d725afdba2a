"""Fault injection: a node of the rig is killed mid-run (issue 21, items 4 and 5).

The solver is killed (SIGKILL, no chance to say goodbye) while the experiment node
runs a goal: the goal must end within seconds, naming the solver, instead of
repeating its last feedback forever; the experiment node must survive it, refuse the
next goal at once with the same reason, and run again once a solver is back.

The recorder the experiment node started is killed mid-run: the goal must fail
naming the recorder (the bag is truncated), and the rig must be left holding.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.faults]

START_TIMEOUT_S = 900.0   # a first start after a fresh set-up compiles the numba kernels
LIVELINESS_BOUND_S = 15.0  # lease 1 s; generous for a loaded 2-core machine, a hang is minutes


def _wait_joined(rig) -> None:
    """Until the composed rig has loaded and its five controllers joined the lockstep."""
    rig.wait_for_output("loaded", timeout_s=START_TIMEOUT_S)
    deadline = time.monotonic() + 120.0
    while rig.output().count("joined lockstep") < 5:
        assert time.monotonic() < deadline and rig.popen.poll() is None, rig.output()[-3000:]
        time.sleep(0.05)


def _start_rig(launch):
    rig = launch("kks_rig", "composed_rig", "--ros-args", "-p", "specimen:=ps_tka")
    experiment = launch("kks_rig", "experiment_node", "--ros-args", "-p", "specimen:=ps_tka")
    _wait_joined(rig)
    experiment.wait_for_output("ready", timeout_s=120.0)
    return rig, experiment


def _send(graph, client, **fields):
    from knee_msgs.action import RunActivity

    feedback: list = []
    goal = RunActivity.Goal(activity="deep_knee_bend", cycles=1, record=False, seed=1, **fields)
    sent = client.send_goal_async(goal, feedback_callback=lambda fb: feedback.append(fb.feedback))
    graph.spin_until(sent.done, 60.0, "goal response")
    handle = sent.result()
    assert handle.accepted
    return handle, handle.get_result_async(), feedback


def test_solver_killed_mid_run_ends_the_goal_naming_the_solver_and_the_lab_runs_again(launch, graph):
    from rclpy.action import ActionClient

    from knee_msgs.action import RunActivity

    rig, experiment = _start_rig(launch)
    client = ActionClient(graph.node, RunActivity, "/experiment/run_activity")
    assert client.wait_for_server(timeout_sec=60.0)

    _, result, feedback = _send(graph, client)
    graph.spin_until(lambda: any(fb.sim_time_s > 0.5 for fb in feedback), 300.0, "the run under way")
    rig.kill()
    killed_at = time.monotonic()
    graph.spin_until(result.done, 60.0, "the goal's end after the solver was killed")
    took_s = time.monotonic() - killed_at
    res = result.result().result
    assert not res.success
    assert "the solver is gone" in res.message and "/kks/rig_state" in res.message, res.message
    assert took_s < LIVELINESS_BOUND_S, f"{took_s:.1f} s to notice"
    assert experiment.popen.poll() is None, "the experiment node died with the solver"

    # the next goal is refused at once, with the reason, not after a 30 s wait
    asked_at = time.monotonic()
    _, result, _ = _send(graph, client)
    graph.spin_until(result.done, 30.0, "the refusal")
    res = result.result().result
    assert not res.success and "the solver is gone" in res.message, res.message
    assert time.monotonic() - asked_at < 10.0

    # a solver started again is found again: the next goal runs (and is canceled)
    rig = launch("kks_rig", "composed_rig", "--ros-args", "-p", "specimen:=ps_tka")
    _wait_joined(rig)
    experiment.wait_for_output("the solver is back", timeout_s=60.0)
    handle, result, feedback = _send(graph, client)
    graph.spin_until(lambda: any(fb.sim_time_s > 0.2 for fb in feedback) or result.done(), 300.0, "the new run")
    assert not result.done(), result.result().result.message
    handle.cancel_goal_async()
    graph.spin_until(result.done, 60.0, "the cancel")
    assert result.result().result.message == "canceled"


def _rig_processes(word: str) -> list[int]:
    """Processes of this session's DDS domain whose command line has ``word``."""
    domain = os.environ["ROS_DOMAIN_ID"].encode()
    pids = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            environ = Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
            cmdline = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if b"ROS_DOMAIN_ID=" + domain in environ and word in cmdline:
            pids.append(int(pid))
    return pids


def test_recorder_killed_mid_run_fails_the_goal_naming_the_recorder(tmp_path):
    bag = tmp_path / "dkb"
    proc = subprocess.Popen(["ros2", "run", "kks_rig", "run_experiment", "--rig", "composed", "--bag", str(bag),
                             "--compare-with", "none"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            stdin=subprocess.DEVNULL)
    seen = []
    deadline = time.monotonic() + START_TIMEOUT_S
    for line in proc.stdout:  # until the run is under way (the recorder has subscribed by then)
        seen.append(line)
        if "flexion" in line and " t = " in line:
            break
        assert time.monotonic() < deadline, "".join(seen[-40:])
    recorders = _rig_processes("knee_bags recorder") or _rig_processes("recorder -o")
    assert len(recorders) == 1, recorders
    os.kill(recorders[0], signal.SIGKILL)
    rest, _ = proc.communicate(timeout=120)
    out = "".join(seen) + rest
    assert proc.returncode == 1, out[-3000:]
    assert "run: FAILED (the recorder exited (code -9)" in out, out[-3000:]
    assert str(bag) in out
    experiment_log = (Path(str(bag) + ".logs") / "experiment.log").read_text()
    assert "the recorder exited" in experiment_log
    rig_log = (Path(str(bag) + ".logs") / "rig.log").read_text()
    assert "the recorder exited" in rig_log, rig_log[-2000:]   # the solver was told to hold, and why
