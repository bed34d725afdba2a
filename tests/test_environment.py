"""The DDS settings scripts/env.sh gives every process of the lab."""

import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NS = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}


def test_service_replies_wait_seconds_for_a_slowly_discovered_client():
    # rmw_fastrtps drops a service reply whose client reader is not matched within the
    # reply writer's max_blocking_time (100 ms by default); discovery here can take 2.4 s.
    path = Path(os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"])
    assert path == ROOT / "config" / "fastdds_profiles.xml"
    root = ET.parse(path).getroot()
    service = root.find("f:profiles/f:publisher[@profile_name='service']", NS)
    assert service is not None, f"{path}: no publisher profile named 'service'"
    blocking_s = int(service.find("f:qos/f:reliability/f:max_blocking_time/f:sec", NS).text)
    assert blocking_s >= 3


def test_fast_dds_parses_the_profiles_without_error():
    code = "import rclpy; rclpy.init(); from rclpy.node import Node; Node('profiles_check'); rclpy.shutdown()"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "XMLPARSER" not in proc.stderr + proc.stdout, proc.stderr
