"""The experiment node refuses a controller file it cannot use, naming the file and field, and goals
that name an activity file outside its activity path."""

from __future__ import annotations


def test_experiment_node_exits_naming_the_controller_file_and_field(launch, tmp_path):
    bad = tmp_path / "controllers.yaml"
    bad.write_text("channels: {}\nflexion_loop: {kp_m_per_rad: -1.0}\n")
    node = launch("kks_rig", "experiment_node", "--ros-args", "-p", f"controller_config:={bad}")
    assert node.popen.wait(timeout=30) == 2
    out = node.output()
    assert str(bad) in out and "kp_m_per_rad" in out


def test_experiment_node_exits_for_a_controller_file_without_a_flexion_loop(launch, tmp_path):
    bad = tmp_path / "controllers.yaml"
    bad.write_text("channels: {}\n")
    node = launch("kks_rig", "experiment_node", "--ros-args", "-p", f"controller_config:={bad}")
    assert node.popen.wait(timeout=30) == 2
    assert "flexion_loop: missing" in node.output()


def test_a_goal_naming_a_file_outside_the_activity_path_is_refused_without_reading_it(launch, graph, tmp_path):
    from rclpy.action import ActionClient

    from knee_msgs.action import RunActivity

    secret = tmp_path / "secret.yaml"
    secret.write_text("xyzzy: the contents must not reach a result\n")
    node = launch("kks_rig", "experiment_node", "--ros-args", "-p", f"activity_path:={tmp_path / 'lab'}")
    node.wait_for_output("ready", timeout_s=60.0)
    client = ActionClient(graph.node, RunActivity, "/experiment/run_activity")
    assert client.wait_for_server(timeout_sec=60.0)
    for name, reason in (("/etc/passwd", "not a bundled activity name"), (str(secret), "outside the activity path")):
        sent = client.send_goal_async(RunActivity.Goal(activity=name, cycles=1, record=False))
        graph.spin_until(sent.done, 30.0, "goal response")
        result = sent.result().get_result_async()
        graph.spin_until(result.done, 30.0, "the refusal")
        res = result.result().result
        assert not res.success and reason in res.message, res.message
        assert "xyzzy" not in res.message and "root:x:" not in res.message
    assert node.popen.poll() is None
