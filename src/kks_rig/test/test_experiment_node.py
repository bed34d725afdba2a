"""The experiment node refuses a controller file it cannot use, naming the file and field."""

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
