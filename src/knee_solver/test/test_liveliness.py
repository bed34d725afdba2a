"""LivelinessWatch: lost only after a writer was seen alive, back when one returns."""

from collections import namedtuple

from knee_solver.ros.liveliness import LEASE_S, LivelinessWatch, with_liveliness

Info = namedtuple("Info", "alive_count")


def test_a_topic_is_lost_only_after_it_was_alive_and_back_when_a_writer_returns():
    watch = LivelinessWatch()
    assert watch.on_change(Info(0)) is None and not watch.lost   # never seen alive
    assert watch.on_change(Info(1)) is None and not watch.lost
    assert watch.on_change(Info(0)) == "lost" and watch.lost
    assert watch.on_change(Info(0)) is None and watch.lost
    assert watch.on_change(Info(1)) == "back" and not watch.lost


def test_with_liveliness_sets_the_lease_on_a_copy():
    from rclpy.qos import LivelinessPolicy, QoSProfile

    base = QoSProfile(depth=5)
    offered = with_liveliness(base)
    assert offered.liveliness == LivelinessPolicy.AUTOMATIC
    assert offered.liveliness_lease_duration.nanoseconds == int(LEASE_S * 1e9)
    assert base.liveliness_lease_duration.nanoseconds != offered.liveliness_lease_duration.nanoseconds
