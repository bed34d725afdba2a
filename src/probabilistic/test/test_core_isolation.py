"""The core modules must not pull in ROS."""

import subprocess
import sys


def test_core_imports_without_rclpy():
    code = (
        "import sys\n"
        "import probabilistic.core.distributions, probabilistic.core.sampling, probabilistic.core.amv\n"
        "import probabilistic.core.statistics, probabilistic.core.study\n"
        "bad = [m for m in sys.modules if m.split('.')[0] in ('rclpy', 'knee_msgs', 'knee_solver')]\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
