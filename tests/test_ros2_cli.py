"""Our `ros2` command against real nodes in real processes.

Output formats are those of ros2cli (Jazzy): YAML documents separated by
``---`` for echo, one name per line for list verbs, the expanded definition
for ``interface show``.
"""

import shutil
import time

import pytest
import yaml

pytestmark = pytest.mark.ros


def test_ros2_is_ours_or_the_real_one(cli):
    assert shutil.which("ros2"), "ros2 is not on PATH: source scripts/env.sh"
    out = cli("ros2", "--help").stdout
    assert "run" in out and "topic" in out


def test_run_reports_unknown_package_and_executable_like_ros2run(cli):
    proc = cli("ros2", "run", "no_such_package", "x", check=False)
    assert proc.returncode == 1 and "Package not found" in proc.stderr
    proc = cli("ros2", "run", "kks_rig", "no_such_exe", check=False)
    assert proc.returncode == 1 and "No executable found" in proc.stderr


def test_interface_show_expands_nested_types(cli):
    out = cli("ros2", "interface", "show", "knee_msgs/msg/KneeKinematics").stdout
    lines = out.splitlines()
    assert "std_msgs/Header header            # stamp: simulation time; frame_id: \"femur_anatomical\"" in lines
    assert "\tbuiltin_interfaces/Time stamp" in lines and "\t\tint32 sec" in lines
    assert "TibiofemoralKinematics tibiofemoral" in lines
    assert "\tfloat64 flexion_rad" in lines  # nested comments are dropped, as in ros2cli
    no_comments = cli("ros2", "interface", "show", "--no-comments", "knee_msgs/msg/KneeKinematics").stdout
    assert "#" not in no_comments
    action = cli("ros2", "interface", "show", "knee_msgs/action/RunActivity").stdout
    assert action.count("---") == 2
    bad = cli("ros2", "interface", "show", "knee_msgs/msg/Nope", check=False)
    assert bad.returncode != 0 and "Nope" in bad.stderr


def test_pub_in_one_process_reaches_echo_in_another_as_yaml(launch, graph):
    echo = launch.command(["ros2", "topic", "echo", "/test/kinematics", "knee_msgs/msg/KneeKinematics", "--once"])
    graph.wait_for_subscriber("/test/kinematics")
    pub = launch.command(["ros2", "topic", "pub", "-r", "5", "/test/kinematics", "knee_msgs/msg/KneeKinematics",
                          "{source: optotrak, valid: true, side: 1, tibiofemoral: {flexion_rad: 0.5, varus_rad: -0.01}}"])
    assert echo.popen.wait(timeout=30) == 0
    pub.stop()
    documents = [d for d in echo.output().split("---") if d.strip()]
    msg = yaml.safe_load(documents[0])
    assert msg["source"] == "optotrak" and msg["valid"] is True and msg["side"] == 1
    assert msg["tibiofemoral"]["flexion_rad"] == 0.5
    assert msg["tibiofemoral"]["varus_rad"] == -0.01
    assert msg["header"] == {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""}
    assert "publisher: beginning loop" in pub.output()


def test_controller_node_runs_answers_ticks_and_shows_in_the_graph(launch, graph, cli):
    from knee_msgs.msg import ActuatorCommand, ActuatorState, RigState
    from kks_rig.ros.controller_node import LOCKSTEP_QOS

    node = launch("kks_rig", "hip_is_controller", "--ros-args", "-p", "register:=false")
    node.wait_for_output("controlling 'hip_is'")
    graph.wait_for_subscriber("/kks/rig_state")
    commands = graph.collect(ActuatorCommand, "/kks/actuator_command", LOCKSTEP_QOS)
    rig_pub = graph.node.create_publisher(RigState, "/kks/rig_state", LOCKSTEP_QOS)
    graph.spin_until(lambda: rig_pub.get_subscription_count() >= 1, what="controller subscription matched")

    # Operator changes the setpoint live, as a user would from a shell.
    cli("ros2", "topic", "pub", "--once", "/kks/setpoint", "knee_msgs/msg/ActuatorSetpoint",
        "{name: hip_is, value: -200.0}", timeout_s=60)

    def tick(n, load):
        msg = RigState(tick=n, control_period_s=0.005, run_state=RigState.RUN_RUNNING)
        msg.header.stamp.nanosec = n * 5_000_000
        msg.actuators = [ActuatorState(name="hip_is", mode=ActuatorState.MODE_LOAD, load=load),
                         ActuatorState(name="quadriceps", mode=ActuatorState.MODE_POSITION)]
        rig_pub.publish(msg)

    for n in range(1, 6):
        tick(n, -150.0)
        graph.spin_until(lambda: any(c.tick == n for c in commands), what=f"answer to tick {n}")
    answered = {c.tick: c for c in commands}
    assert sorted(answered) == [1, 2, 3, 4, 5]
    last = answered[5]
    assert last.name == "hip_is" and last.mode == ActuatorState.MODE_LOAD
    assert last.setpoint == -200.0
    # Feedforward plus feedback on a -50 N error: the demand is beyond the setpoint.
    assert last.command < -200.0

    # Each CLI call is a new DDS participant without a daemon: discovery can take a
    # few seconds, so ask again until the graph shows up (as a user would). Until
    # then `ros2 topic info` exits 1 ("Unknown topic"): that is asked again too.
    def eventually(argv, predicate, timeout_s=30.0):
        deadline = time.monotonic() + timeout_s
        while True:
            out = cli(*argv, check=False).stdout
            if predicate(out) or time.monotonic() > deadline:
                return out

    nodes = eventually(["ros2", "node", "list"], lambda o: "/hip_is_controller" in o.split())
    assert "/hip_is_controller" in nodes.split()
    topics = eventually(["ros2", "topic", "list", "-t"], lambda o: "/kks/actuator_command [" in o)
    assert "/kks/actuator_command [knee_msgs/msg/ActuatorCommand]" in topics.splitlines()
    info = eventually(["ros2", "topic", "info", "/kks/rig_state"], lambda o: "Subscription count: 1" in o)
    assert "Type: knee_msgs/msg/RigState" in info and "Subscription count: 1" in info


def test_topic_hz_measures_a_publisher(launch, graph):
    launch.command(["ros2", "topic", "pub", "-r", "20", "/test/hz", "std_msgs/msg/String", "{data: x}"])
    graph.wait_for_publisher("/test/hz")
    hz = launch.command(["ros2", "topic", "hz", "/test/hz", "--reports", "2"])
    assert hz.popen.wait(timeout=30) == 0
    out = hz.output()
    rates = [float(line.split(":")[1]) for line in out.splitlines() if line.startswith("average rate:")]
    assert rates and 15.0 < rates[-1] < 25.0, out
