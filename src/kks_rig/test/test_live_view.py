"""Live view: strain colours, fibre geometry, and the real node's markers."""

from pathlib import Path

import numpy as np
import pytest

from kks_rig.core.live_view import SLACK_GREY, contact_marker_scale_m, fibre_segments_world, strain_colour


def test_strain_colours_run_from_grey_through_blue_green_to_red():
    assert strain_colour(-0.01) == SLACK_GREY and strain_colour(float("nan")) == SLACK_GREY
    assert strain_colour(1e-9)[2] == pytest.approx(1.0)  # just taut: blue
    assert strain_colour(0.04) == pytest.approx((0.0, 1.0, 0.0))
    assert strain_colour(0.08) == pytest.approx((1.0, 0.0, 0.0))
    assert strain_colour(0.5) == strain_colour(0.08)


def test_fibre_segments_follow_their_bodies():
    T_a = np.eye(4)
    T_b = np.eye(4)
    T_b[:3, 3] = [0.0, 0.0, -0.1]
    seg = fibre_segments_world(T_a, np.array([[0.0, 0.0, 0.01]]), T_b, np.array([[0.0, 0.0, -0.01]]))
    assert seg.shape == (1, 2, 3)
    assert np.allclose(seg[0, 0], [0, 0, 0.01]) and np.allclose(seg[0, 1], [0, 0, -0.11])
    assert contact_marker_scale_m(0.0) == pytest.approx(1e-3)
    assert contact_marker_scale_m(400.0) > contact_marker_scale_m(100.0)


@pytest.mark.ros
def test_live_view_node_publishes_meshes_and_strain_coloured_ligaments(launch, graph):
    from geometry_msgs.msg import Pose
    from knee_msgs.msg import BodyStates, LigamentBundle, LigamentState
    from visualization_msgs.msg import MarkerArray

    node = launch("kks_rig", "live_view_node")
    node.wait_for_output("live view of", timeout_s=120)
    markers = graph.collect(MarkerArray, "/knee/markers")
    bodies_pub = graph.node.create_publisher(BodyStates, "/knee/body_states", 10)
    lig_pub = graph.node.create_publisher(LigamentState, "/knee/ligaments", 10)
    graph.spin_until(lambda: bodies_pub.get_subscription_count() and lig_pub.get_subscription_count(),
                     what="live view subscriptions")
    lig_pub.publish(LigamentState(bundles=[LigamentBundle(name="LCL", fibre_strain=[0.08, 0.08, 0.08, 0.08])]))
    graph.spin_for(0.2)
    msg = BodyStates(names=["femur", "tibia", "patella", "quadriceps"], poses=[Pose() for _ in range(4)])
    for p in msg.poses:
        p.orientation.w = 1.0
    bodies_pub.publish(msg)
    graph.spin_until(lambda: markers, what="a MarkerArray")
    array = markers[-1]
    meshes = [m for m in array.markers if m.ns == "meshes"]
    assert len(meshes) >= 3
    for m in meshes:
        assert Path(m.mesh_resource.removeprefix("file://")).is_file()
    lines = next(m for m in array.markers if m.ns == "ligaments")
    assert len(lines.points) >= 2 and len(lines.points) == len(lines.colors)
    assert any(c.r == pytest.approx(1.0) and c.g == pytest.approx(0.0) for c in lines.colors)  # LCL at 8 %: red
