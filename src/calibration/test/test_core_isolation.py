"""The core modules must not pull in ROS."""

import subprocess
import sys


def test_core_imports_without_rclpy():
    code = (
        "import sys\n"
        "import calibration.core.annealing, calibration.core.calibrate\n"
        "bad = [m for m in sys.modules if m.split('.')[0] in ('rclpy', 'knee_msgs', 'knee_solver')]\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_laxity_and_study_cores_import_without_ros():
    code = (
        "import sys\n"
        "import calibration.core.curves, calibration.core.cost, calibration.core.study, calibration.core.cli\n"
        "import knee_solver.core.protocols\n"
        "bad = [m for m in sys.modules if m.split('.')[0] in ('rclpy', 'knee_msgs')]\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
