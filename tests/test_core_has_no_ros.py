"""Every package's ``core`` imports in a fresh interpreter without rclpy or messages."""

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
CORE_PACKAGES = sorted(p.parent.parent.name + "." + p.parent.name
                       for p in REPO.glob("src/*/*/core/__init__.py"))

PROBE = r"""
import importlib, pkgutil, sys
root = importlib.import_module(sys.argv[1])
for info in pkgutil.walk_packages(root.__path__, root.__name__ + "."):
    importlib.import_module(info.name)
def is_ros(name):
    top, _, rest = name.partition(".")
    if top == "rclpy":
        return True
    # generated interface modules (std_msgs.msg, knee_msgs.action, ...); rosbags' own
    # pure-Python type system (rosbags.typesys.msg) is not ROS and is allowed
    return top != "rosbags" and name.rsplit(".", 1)[-1] in ("msg", "srv", "action")
bad = sorted(m for m in sys.modules if is_ros(m))
print("LOADED:" + ",".join(bad))
"""


def test_every_package_has_a_core():
    names = {c.split(".")[0] for c in CORE_PACKAGES}
    assert {"knee_solver", "kks_rig", "calibration", "probabilistic"} <= names, CORE_PACKAGES


@pytest.mark.parametrize("core", CORE_PACKAGES)
def test_core_imports_without_rclpy(core):
    proc = subprocess.run([sys.executable, "-c", PROBE, core], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    loaded = proc.stdout.strip().splitlines()[-1].removeprefix("LOADED:")
    assert loaded == "", f"{core} pulled in ROS modules: {loaded}"
