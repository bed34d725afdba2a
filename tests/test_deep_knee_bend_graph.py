"""The README's main job through the real graph: ``ros2 run kks_rig run_experiment``.

Starts the solver, five controllers, the camera, the experiment node and the
recorder as separate processes, runs the bundled deep knee bend on ps_tka and
checks what issue 4 asks of it: the knee reaches the activity's flexion range
while the ankle holds zero I-E torque and M-L load, the bag is readable, and no
process is left behind -- also when the operator presses Ctrl-C mid-run.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]

RUN_TIMEOUT_S = 1200.0  # the first run after a fresh set-up also compiles the numba kernels
RUN_RUNNING = 1  # knee_msgs/RigState.RUN_RUNNING


def _our_rig_processes() -> list[str]:
    """Rig processes of this session's DDS domain still alive (by their environment)."""
    domain = os.environ["ROS_DOMAIN_ID"].encode()
    left = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        if int(pid) == os.getpid():
            continue
        try:
            environ = Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
            cmdline = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if b"ROS_DOMAIN_ID=" + domain in environ and any(
                exe in cmdline for exe in ("solver_node", "_controller", "optotrak_node", "experiment_node",
                                           "recorder", "run_experiment")):
            left.append(f"{pid}: {cmdline}")
    return left


def _wait_gone(timeout_s: float = 15.0) -> list[str]:
    deadline = time.monotonic() + timeout_s
    while (left := _our_rig_processes()) and time.monotonic() < deadline:
        time.sleep(0.2)
    return left


def _start(bag: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen(["ros2", "run", "kks_rig", "run_experiment", "--bag", str(bag), "--compare-with", "none",
                             "--seed", "3", *extra], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            stdin=subprocess.DEVNULL)


def test_deep_knee_bend_reaches_its_range_with_the_ankle_loads_held_at_zero(tmp_path):
    from kks_rig.core.activity import load_activity
    from knee_bags.core.bagio import BagReader

    bag = tmp_path / "dkb"
    proc = _start(bag)
    out, _ = proc.communicate(timeout=RUN_TIMEOUT_S)
    assert proc.returncode == 0, out[-4000:]
    assert "run: complete" in out, out[-4000:]
    assert not _wait_gone(), "processes left behind:\n" + "\n".join(_our_rig_processes())

    activity = load_activity("deep_knee_bend")
    target = activity.targets["flexion_rad"]
    reader = BagReader(bag)
    flexion = np.array([m.tibiofemoral.flexion_rad for _, m in reader.decoded(["/knee/kinematics"])])
    assert flexion.size > 100
    # the peak within 5 deg of the profile's; back near the start at the end
    assert abs(flexion.max() - target.peak) < math.radians(5.0), math.degrees(flexion.max())
    assert flexion.min() < target.start + math.radians(5.0), math.degrees(flexion.min())

    loads = {"ankle_ie": [], "ankle_ml": [], "quadriceps": []}
    for _, state in reader.decoded(["/kks/rig_state"]):
        if state.run_state != RUN_RUNNING:
            continue
        for a in state.actuators:
            if a.name in loads:
                loads[a.name].append(a.load)
    ie_nm, ml_n = np.array(loads["ankle_ie"]), np.array(loads["ankle_ml"])
    assert ie_nm.size > 1000
    # held near zero while the quadriceps load runs to hundreds of newtons
    assert np.sqrt(np.mean(ie_nm ** 2)) < 0.5, f"ankle I-E torque RMS {np.sqrt(np.mean(ie_nm ** 2)):.3f} N m"
    assert np.sqrt(np.mean(ml_n ** 2)) < 10.0, f"ankle M-L load RMS {np.sqrt(np.mean(ml_n ** 2)):.2f} N"
    assert max(abs(v) for v in loads["quadriceps"]) > 300.0


def test_ctrl_c_mid_run_stops_every_process_and_leaves_a_readable_bag(tmp_path):
    from knee_bags.core.bagio import BagReader

    bag = tmp_path / "interrupted"
    proc = _start(bag)
    seen = []
    deadline = time.monotonic() + RUN_TIMEOUT_S
    for line in proc.stdout:  # wait until the run phase is under way
        seen.append(line)
        if " run " in line and "flexion" in line:
            break
        assert time.monotonic() < deadline, "".join(seen[-40:])
    proc.send_signal(signal.SIGINT)
    rest, _ = proc.communicate(timeout=60)
    assert proc.returncode == 130, "".join(seen[-20:]) + rest
    assert not _wait_gone(), "processes left behind:\n" + "\n".join(_our_rig_processes())
    reader = BagReader(bag)  # finished properly: summary present, no recovery needed
    assert reader.topics["/kks/rig_state"].message_count > 100


def test_gait_completes_its_cycle_tracking_flexion_and_the_axial_load(tmp_path):
    """The bundled gait (10 s cycle, 3131 scheduled setpoint changes) on ps_tka, composed rig."""
    from kks_rig.core.activity import load_activity
    from knee_bags.core.bagio import BagReader

    bag = tmp_path / "gait"
    proc = _start(bag, "--activity", "gait", "--rig", "composed", "--record-topics", "/knee/kinematics",
                  "/kks/rig_state", "/kks/setpoint_schedule")
    out, _ = proc.communicate(timeout=RUN_TIMEOUT_S)
    assert proc.returncode == 0 and "run: complete" in out, out[-4000:]
    assert not _wait_gone(), "processes left behind:\n" + "\n".join(_our_rig_processes())

    activity = load_activity("gait")
    reader = BagReader(bag)
    schedules = [m for _, m in reader.decoded(["/kks/setpoint_schedule"])]
    assert len(schedules) == 1 and len(schedules[0].changes) > 3000
    flexion = np.array([m.tibiofemoral.flexion_rad for _, m in reader.decoded(["/knee/kinematics"])])
    peak = activity.target("flexion_rad", activity.run_start_s + 0.73 * activity.cycle_s)
    assert abs(flexion.max() - peak) < math.radians(3.0), math.degrees(flexion.max())
    assert flexion.min() > math.radians(-3.0), math.degrees(flexion.min())   # no hyperextension
    hip_n, hip_setpoint_n = [], []
    for _, state in reader.decoded(["/kks/rig_state"]):
        if state.run_state == RUN_RUNNING:
            hip = next(a for a in state.actuators if a.name == "hip_is")
            hip_n.append(hip.load)
            hip_setpoint_n.append(hip.setpoint)
    hip_n, hip_setpoint_n = np.array(hip_n), np.array(hip_setpoint_n)
    # the axial load follows the schedule to its stance peak (150 N + 0.3 x 2600 N compressive)
    assert hip_setpoint_n.min() == pytest.approx(-930.0, abs=1.0)
    assert hip_n.min() < -880.0 and np.sqrt(np.mean((hip_n - hip_setpoint_n) ** 2)) < 25.0
