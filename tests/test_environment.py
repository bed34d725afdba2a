"""The DDS settings scripts/env.sh gives every process of the lab."""

import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NS = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
PROFILE = ROOT / "config" / "fastdds_profiles.xml"


def test_service_replies_wait_seconds_for_a_slowly_discovered_client():
    # rmw_fastrtps drops a service reply whose client reader is not matched within the
    # reply writer's max_blocking_time (100 ms by default); discovery here can take 2.4 s.
    root = ET.parse(PROFILE).getroot()
    service = root.find("f:profiles/f:publisher[@profile_name='service']", NS)
    assert service is not None, f"{PROFILE}: no publisher profile named 'service'"
    blocking_s = int(service.find("f:qos/f:reliability/f:max_blocking_time/f:sec", NS).text)
    assert blocking_s >= 3


def test_env_sh_points_fast_dds_at_the_profile_unless_the_user_chose_one():
    script = f"source {ROOT / 'scripts' / 'env.sh'} >/dev/null && printf %s \"$FASTRTPS_DEFAULT_PROFILES_FILE\""
    env = {k: v for k, v in os.environ.items() if k != "FASTRTPS_DEFAULT_PROFILES_FILE"}
    ours = subprocess.run(["bash", "-c", script], env=env, capture_output=True, text=True, timeout=60)
    assert ours.stdout == str(PROFILE), ours.stderr
    theirs = subprocess.run(["bash", "-c", script], env=dict(env, FASTRTPS_DEFAULT_PROFILES_FILE="/my/own.xml"),
                            capture_output=True, text=True, timeout=60)
    assert theirs.stdout == "/my/own.xml", theirs.stderr


def test_fast_dds_parses_the_profiles_without_error():
    code = "import rclpy; rclpy.init(); from rclpy.node import Node; Node('profiles_check'); rclpy.shutdown()"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                          env=dict(os.environ, FASTRTPS_DEFAULT_PROFILES_FILE=str(PROFILE)))
    assert proc.returncode == 0, proc.stderr
    assert "XMLPARSER" not in proc.stderr + proc.stdout, proc.stderr
