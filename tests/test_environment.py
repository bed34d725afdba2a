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


def test_env_sh_keeps_discovery_on_this_machine_and_gives_each_user_a_domain():
    script = (f"source {ROOT / 'scripts' / 'env.sh'} >/dev/null && "
              "printf '%s %s' \"$ROS_AUTOMATIC_DISCOVERY_RANGE\" \"$ROS_DOMAIN_ID\"")
    env = {k: v for k, v in os.environ.items() if k not in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_DOMAIN_ID")}
    ours = subprocess.run(["bash", "-c", script], env=env, capture_output=True, text=True, timeout=60)
    assert ours.stdout == f"LOCALHOST {os.getuid() % 100 + 1}", ours.stderr
    theirs = subprocess.run(["bash", "-c", script],
                            env=dict(env, ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET", ROS_DOMAIN_ID="42"),
                            capture_output=True, text=True, timeout=60)
    assert theirs.stdout == "SUBNET 42", theirs.stderr


def test_a_killed_node_leaves_the_graph_within_seconds():
    # a dead participant's readers stay matched until its lease runs out (Fast DDS default
    # 20 s); a restarted rig's schedule waits on their acknowledgements meanwhile
    root = ET.parse(PROFILE).getroot()
    participant = root.find("f:profiles/f:participant[@is_default_profile='true']", NS)
    assert participant is not None, f"{PROFILE}: no default participant profile"
    config = participant.find("f:rtps/f:builtin/f:discovery_config", NS)
    lease_s = int(config.find("f:leaseDuration/f:sec", NS).text)
    announce_s = int(config.find("f:leaseAnnouncement/f:sec", NS).text)
    assert lease_s <= 5 and lease_s >= 4 * announce_s
