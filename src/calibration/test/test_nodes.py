"""laxity_node and calibrate_node as real processes (ros2 run), driven through their actions."""

from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]  # each runs the model for minutes

DATA = Path(__file__).resolve().parent / "data"
START_TIMEOUT_S = 120.0
RUN_TIMEOUT_S = 300.0


def _send(graph, client, goal, feedback):
    graph.spin_until(lambda: client.server_is_ready(), what="action server")
    fut = client.send_goal_async(goal, feedback_callback=lambda fb: feedback.append(fb.feedback))
    graph.spin_until(fut.done, what="goal response")
    handle = fut.result()
    assert handle.accepted
    return handle


def test_laxity_action_returns_curves_with_feedback_per_step_and_publishes_them(launch, graph, tmp_path):
    from rclpy.action import ActionClient

    from calibration.ros.laxity_node import CURVES_QOS
    from knee_msgs.action import RunLaxityTest
    from knee_msgs.msg import LaxityCurve

    published = graph.collect(LaxityCurve, "/calibration/laxity_curves", CURVES_QOS)
    node = launch("calibration", "laxity_node", "--ros-args", "-p", f"output_dir:={tmp_path}",
                  "-p", "representation:=spring")
    node.wait_for_output("laxity_node ready", timeout_s=START_TIMEOUT_S)
    client = ActionClient(graph.node, RunLaxityTest, "/laxity_node/run_laxity_test")
    feedback = []
    handle = _send(graph, client, RunLaxityTest.Goal(protocol=str(DATA / "tiny_ie.yaml")), feedback)
    res_fut = handle.get_result_async()
    graph.spin_until(res_fut.done, timeout_s=RUN_TIMEOUT_S, what="laxity result")
    result = res_fut.result().result
    assert result.success, result.message
    assert len(result.curves) == 1
    curve = result.curves[0]
    assert curve.test == "ie_torque" and curve.load_kind == LaxityCurve.LOAD_TORQUE
    assert list(curve.load) == [-5.0, 5.0]
    assert curve.response[0] < 0 < curve.response[1]  # external torque rotates externally, internal internally
    assert [f.step for f in feedback] == [1, 2]
    assert Path(result.output_path).is_file()
    graph.spin_until(lambda: len(published) >= 1, what="published curve")
    assert list(published[0].response) == list(curve.response)


def test_calibrate_action_returns_a_result_and_can_be_canceled(launch, graph, tmp_path):
    from action_msgs.msg import GoalStatus
    from rclpy.action import ActionClient

    from calibration.core.cost import evaluate_curves
    from calibration.core.curves import write_curves_csv
    from calibration.core.study import resolve_protocol, resolve_specimen
    from knee_msgs.action import Calibrate

    experiment = tmp_path / "experiment.csv"
    curves = evaluate_curves(resolve_specimen("ps_tka"), resolve_protocol(DATA / "tiny_ie.yaml"),
                             {"ligaments.sMCL.linear_stiffness_n_per_strain": 3000.0, "ligaments.LCL.reference_strain": 0.08},
                             representation="spring", source="experiment")
    write_curves_csv(experiment, curves)
    node = launch("calibration", "calibrate_node", "--ros-args", "-p", "workers:=1")
    node.wait_for_output("calibrate_node ready", timeout_s=START_TIMEOUT_S)
    client = ActionClient(graph.node, Calibrate, "/calibrate_node/calibrate")

    feedback = []
    goal = Calibrate.Goal(config_path=str(DATA / "tiny_cal.yaml"), experiment_path=str(experiment),
                          output_dir=str(tmp_path / "run1"), seed=0, resume=False)
    handle = _send(graph, client, goal, feedback)
    res_fut = handle.get_result_async()
    graph.spin_until(res_fut.done, timeout_s=RUN_TIMEOUT_S, what="calibration result")
    result = res_fut.result().result
    assert result.success, result.message
    assert result.status in (0, 1) and result.nfev == 5
    assert list(result.names) == ["ligaments.sMCL.linear_stiffness_n_per_strain", "ligaments.LCL.reference_strain"]
    assert feedback and feedback[-1].best_cost >= result.cost  # the last temperature may be cut by max_evals
    assert Path(result.specimen_path, "specimen.yaml").is_file()

    # cancel: requested at the first feedback, honoured at the end of that temperature
    feedback2 = []
    goal.output_dir = str(tmp_path / "run2")
    goal.config_path = str(DATA / "tiny_cal_long.yaml")
    handle = _send(graph, client, goal, feedback2)
    graph.spin_until(lambda: feedback2, timeout_s=RUN_TIMEOUT_S, what="first temperature")
    cancel = handle.cancel_goal_async()
    graph.spin_until(cancel.done, what="cancel response")
    res_fut = handle.get_result_async()
    graph.spin_until(res_fut.done, timeout_s=RUN_TIMEOUT_S, what="canceled result")
    assert res_fut.result().status == GoalStatus.STATUS_CANCELED
    assert res_fut.result().result.status == 2
    assert node.popen.poll() is None
