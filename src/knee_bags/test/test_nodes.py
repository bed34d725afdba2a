"""Recorder and player as real processes on a private ROS domain."""

import os
import random
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

rclpy = pytest.importorskip('rclpy')
from rclpy.context import Context  # noqa: E402
from rclpy.duration import Duration  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402

from knee_bags.core.bagio import BagReader, BagWriter, _salvage, recover_bag  # noqa: E402

PACKAGE_ROOT = Path(__file__).resolve().parents[1]
# The repository's test harness picks one ROS_DOMAIN_ID per session; run alone, pick 100-200.
DOMAIN_ID = int(os.environ.get('ROS_DOMAIN_ID')
                or random.Random(os.getpid() ^ time.time_ns()).randint(100, 200))
TIMEOUT_S = 20.0


@pytest.fixture(scope='module', autouse=True)
def private_domain():
    """One ROS_DOMAIN_ID for this module's processes."""
    saved = os.environ.get('ROS_DOMAIN_ID')
    os.environ['ROS_DOMAIN_ID'] = str(DOMAIN_ID)
    yield DOMAIN_ID
    if saved is None:
        os.environ.pop('ROS_DOMAIN_ID', None)
    else:
        os.environ['ROS_DOMAIN_ID'] = saved


class GraphClient:
    """An rclpy node in its own context, spun in a background thread."""

    def __init__(self, name):
        self.context = Context()
        rclpy.init(context=self.context, domain_id=DOMAIN_ID)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        try:
            while self.context.ok():
                self.executor.spin_once(timeout_sec=0.05)
        except Exception:  # context shut down under us
            pass

    def wait_until(self, predicate, what, timeout_s=TIMEOUT_S):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if predicate():
                return
            time.sleep(0.02)
        raise AssertionError(f'timed out waiting for {what}')

    def close(self):
        self.context.shutdown()
        self.thread.join(timeout=5)
        self.node.destroy_node()


@pytest.fixture()
def client():
    graph = GraphClient(f'knee_bags_test_{os.getpid()}')
    yield graph
    graph.close()


def _start(module, *args):
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN_ID),
               PYTHONPATH=str(PACKAGE_ROOT) + os.pathsep + os.environ.get('PYTHONPATH', ''))
    return subprocess.Popen([sys.executable, '-m', module, *args], cwd=PACKAGE_ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _stop(process, sig=signal.SIGINT):
    if process.poll() is None:
        process.send_signal(sig)
    try:
        out, _ = process.communicate(timeout=TIMEOUT_S)
    except subprocess.TimeoutExpired:
        process.kill()
        out, _ = process.communicate()
        raise AssertionError(f'process did not stop on {sig!r}:\n{out}')
    return out


def _publishers(client):
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    reliable = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    return (client.node.create_publisher(Clock, '/clock', reliable),
            client.node.create_publisher(String, '/chatter', reliable),
            client.node.create_publisher(JointState, '/js', reliable),
            client.node.create_publisher(String, '/ignored', reliable))


def _publish_run(client, pubs, n, t0_s=1000.0):
    """Clock ticks of 10 ms sim time, each followed by one message per topic."""
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    clock_pub, chatter, js_pub, ignored = pubs
    for i in range(n):
        clock = Clock()
        clock.clock.sec, clock.clock.nanosec = divmod(int((t0_s + 0.01 * i) * 1e9), 10 ** 9)
        clock_pub.publish(clock)
        chatter.publish(String(data=f'msg {i}'))
        js = JointState()                       # empty sequences: Fast-CDR leaves garbage
        js.header.stamp = clock.clock
        js.name = ['a'] * (i % 2)
        js.position = [float(i)] * (i % 2)
        js_pub.publish(js)
        ignored.publish(String(data='no'))
        time.sleep(0.002)
    for pub in pubs:
        assert pub.wait_for_all_acked(Duration(seconds=TIMEOUT_S))


@pytest.mark.parametrize('stop_signal', [signal.SIGINT, signal.SIGTERM], ids=['int', 'term'])
def test_recorder_records_sim_time_and_stops_cleanly(tmp_path, client, stop_signal):
    pubs = _publishers(client)
    bag = tmp_path / 'rec'
    (tmp_path / 'run.yaml').write_text('run_id: r1\nactivity: gait\nseed: 5\n'
                                       'configs: {rig: {damping: 1.0}}\n')
    proc = _start('knee_bags.ros.recorder_node', '-o', str(bag), '--use-sim-time',
                  '/clock', '/chatter', '--topics', '/js', '--flush-period', '0.2',
                  '--stamp-source', 'header', '--provenance', str(tmp_path / 'run.yaml'))
    try:
        # matched on our publishers (not only seen in the graph), so nothing published is lost
        client.wait_until(lambda: all(p.get_subscription_count() >= 1 for p in pubs[:3]),
                          'recorder subscriptions')
        # the recorder's own /clock subscription (use_sim_time) plus the recording one
        client.wait_until(lambda: pubs[0].get_subscription_count() >= 2, 'time source')
        _publish_run(client, pubs, 50)
    finally:
        out = _stop(proc, stop_signal)
    assert proc.returncode == 0, out
    reader = BagReader(bag)
    counts = {name: info.message_count for name, info in reader.topics.items()}
    assert counts == {'/clock': 50, '/chatter': 50, '/js': 50}, out
    chatter = [(raw.log_time_ns, msg.data) for raw, msg in reader.decoded(['/chatter'])]
    assert [d for _, d in chatter] == [f'msg {i}' for i in range(50)]
    stamps = [t for t, _ in chatter]
    assert stamps == sorted(stamps)
    # /chatter has no header: stamped with the recorder's sim clock at reception
    # (1000 s + ..., not wall time); executor batching may put it a few ticks off
    assert all(1000e9 <= t <= (1000.0 + 0.01 * 49) * 1e9 + 1 for t in stamps)
    # /js has a header: with --stamp-source header its log time is exactly its stamp
    js_times = [raw.log_time_ns for raw in reader.messages(['/js'])]
    assert js_times == [round((1000.0 + 0.01 * i) * 1e9) for i in range(50)]
    js = [m for _, m in reader.decoded(['/js'])]        # strict rosbags decoding
    assert [len(m.name) for m in js] == [i % 2 for i in range(50)]
    assert (bag / 'metadata.yaml').is_file()
    provenance = reader.provenance()
    assert (provenance.run_id, provenance.seed) == ('r1', 5)
    assert provenance.configs['rig'] == 'damping: 1.0\n'


def test_recorder_stamps_messages_before_the_first_clock_with_its_time(tmp_path, client):
    """With sim time, messages that arrive before any /clock are held for the first clock time, not stamped 0."""
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String

    clock_pub, chatter = _publishers(client)[:2]
    bag = tmp_path / 'early'
    proc = _start('knee_bags.ros.recorder_node', '-o', str(bag), '--use-sim-time', '/clock', '/chatter',
                  '--flush-period', '0.2')
    try:
        # both the recording /clock reader and the recorder's time source
        client.wait_until(lambda: chatter.get_subscription_count() >= 1 and clock_pub.get_subscription_count() >= 2,
                          'recorder subscriptions')
        for i in range(3):
            chatter.publish(String(data=f'early {i}'))
        assert chatter.wait_for_all_acked(Duration(seconds=TIMEOUT_S))  # in the recorder's reader, no clock yet
        clock = Clock()
        clock.clock.sec = 2000
        clock_pub.publish(clock)
        assert clock_pub.wait_for_all_acked(Duration(seconds=TIMEOUT_S))
        chatter.publish(String(data='late'))
        assert chatter.wait_for_all_acked(Duration(seconds=TIMEOUT_S))
    finally:
        out = _stop(proc)
    assert proc.returncode == 0, out
    chatter_msgs = [(raw.log_time_ns, msg.data) for raw, msg in BagReader(bag).decoded(['/chatter'])]
    assert [d for _, d in chatter_msgs] == ['early 0', 'early 1', 'early 2', 'late'], out
    assert [t for t, _ in chatter_msgs] == [2000 * 10**9] * 4, out


def test_recorder_sigkill_leaves_recoverable_bag(tmp_path, client):
    pubs = _publishers(client)
    bag = tmp_path / 'killed'
    proc = _start('knee_bags.ros.recorder_node', '-o', str(bag), '-a', '--exclude-regex',
                  '^/(rosout|parameter_events|ignored)$', '--flush-period', '0.1',
                  '--max-cache-size', '4096')
    try:
        # matched on our publishers (not only seen in the graph), so nothing published is lost
        client.wait_until(lambda: all(p.get_subscription_count() >= 1 for p in pubs[:3]),
                          'recorder subscriptions')
        _publish_run(client, pubs, 40)
        mcap = bag / 'killed_0.mcap'

        def flushed():
            records = _salvage(mcap)[0]
            return sum(type(r).__name__ == 'Message' for r in records) >= 120
        client.wait_until(flushed, 'periodic flush of all messages')
    finally:
        _stop(proc, signal.SIGKILL)
    assert not (bag / 'metadata.yaml').exists()
    report = recover_bag(bag)
    assert report.topic_counts == {'/clock': 40, '/chatter': 40, '/js': 40}
    reader = BagReader(bag)
    assert reader.message_count == 120
    assert [m.data for _, m in reader.decoded(['/chatter'])] == [f'msg {i}' for i in range(40)]


def _play_bag(path):
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    with BagWriter(path) as writer:
        writer.add_topic('/chatter', 'std_msgs/msg/String')
        writer.add_topic('/other', 'std_msgs/msg/String')
        for i in range(10):
            t_ns = 5_000_000_000 + i * 100_000_000          # 5.0 .. 5.9 s
            writer.write('/chatter', t_ns, serialize_message(String(data=f'c{i}')))
            writer.write('/other', t_ns, serialize_message(String(data=f'o{i}')))


def test_player_timing_rate_offset_remap_clock(tmp_path, client):
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String

    bag = tmp_path / 'play'
    _play_bag(bag)
    got, clocks, other = [], [], []
    lock = threading.Lock()
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)

    def on_talk(msg):
        with lock:
            got.append((time.monotonic(), msg.data))
    client.node.create_subscription(String, '/talk', on_talk, qos)
    client.node.create_subscription(String, '/other', lambda m: other.append(m.data), qos)
    client.node.create_subscription(Clock, '/clock', lambda m: clocks.append(
        m.clock.sec * 10 ** 9 + m.clock.nanosec), qos)
    proc = _start('knee_bags.ros.player_node', str(bag), '-r', '2.0', '--start-offset', '0.3',
                  '--topics', '/chatter', '--remap', '/chatter:=/talk', '--clock', '50',
                  '--wait-for-subscribers', str(TIMEOUT_S))
    out = proc.communicate(timeout=TIMEOUT_S * 2)[0]
    assert proc.returncode == 0, out
    client.wait_until(lambda: len(got) >= 7, 'replayed messages', timeout_s=5.0)
    time.sleep(0.2)  # let any stray late message arrive before asserting on absence
    assert [d for _, d in got] == [f'c{i}' for i in range(3, 10)]
    assert other == []
    span_s = got[-1][0] - got[0][0]
    assert 0.6 * 0.3 <= span_s <= 0.3 + 0.5          # 0.6 s of bag at rate 2 -> 0.3 s
    assert clocks and clocks == sorted(clocks)
    assert 5_300_000_000 <= clocks[0] <= 5_400_000_000 and clocks[-1] == 5_900_000_000


def test_played_bag_re_recorded_has_the_same_content(tmp_path, client):
    """Round trip through the graph: a bag played by the player (with its /clock) and recorded
    again by the recorder (sim time) holds the same messages, byte for byte and in order, at
    their original times to within one clock period of the player (10 ms) plus delivery."""
    original = tmp_path / 'original'
    _play_bag(original)
    again = tmp_path / 'again'
    rec = _start('knee_bags.ros.recorder_node', '-o', str(again), '--use-sim-time',
                 '/chatter', '/other', '--flush-period', '0.1')
    try:
        # the recorder subscribes once it sees the player's publishers; the player waits for
        # that match before its first message
        play = _start('knee_bags.ros.player_node', str(original), '--clock', '100',
                      '--wait-for-subscribers', str(TIMEOUT_S))
        out = play.communicate(timeout=TIMEOUT_S * 2)[0]
        assert play.returncode == 0, out
        client.wait_until(lambda: (again / 'again_0.mcap').is_file() and sum(
            type(r).__name__ == 'Message' for r in _salvage(again / 'again_0.mcap')[0]) >= 20,
            're-recorded messages')
    finally:
        out = _stop(rec)
    assert rec.returncode == 0, out
    for topic in ('/chatter', '/other'):
        first = list(BagReader(original).messages([topic]))
        second = list(BagReader(again).messages([topic]))
        assert [m.data for m in second] == [m.data for m in first], topic
        late_ns = [b.log_time_ns - a.log_time_ns for a, b in zip(first, second)]
        assert all(-10_000_000 <= d <= 60_000_000 for d in late_ns), (topic, late_ns)


def test_player_loops_until_stopped(tmp_path, client):
    from std_msgs.msg import String

    bag = tmp_path / 'loop'
    _play_bag(bag)
    got = []
    client.node.create_subscription(String, '/chatter', lambda m: got.append(m.data),
                                    QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    proc = _start('knee_bags.ros.player_node', str(bag), '-l', '-r', '10', '--topics',
                  '/chatter', '--wait-for-subscribers', str(TIMEOUT_S))
    try:
        client.wait_until(lambda: len(got) >= 25, 'looped playback')
    finally:
        out = _stop(proc, signal.SIGTERM)
    assert proc.returncode == 0, out
    assert got[:20] == [f'c{i}' for i in range(10)] * 2


def test_recorder_records_built_knee_msgs(tmp_path, client):
    """With knee_msgs built (project environment), its real types record and decode."""
    knee_msgs = pytest.importorskip('knee_msgs.msg')
    from knee_bags.core import channels as ch

    pub = client.node.create_publisher(knee_msgs.RigState, '/rig/state',
                                       QoSProfile(depth=100,
                                                  reliability=ReliabilityPolicy.RELIABLE))
    bag = tmp_path / 'rig'
    proc = _start('knee_bags.ros.recorder_node', '-o', str(bag), '/rig/state',
                  '--stamp-source', 'header', '--flush-period', '0.1')
    try:
        client.wait_until(lambda: pub.get_subscription_count() >= 1, 'recorder subscription')
        # The writer can match the recorder's reader before the reader matches the writer
        # (discovery is not symmetric); what is written in between never reaches a volatile
        # reader. Prime until a message is seen in the flushed file, then send the real ones.
        primed = [0]

        def recorder_receives():
            msg = knee_msgs.RigState()
            msg.header.stamp.sec = 6
            msg.header.stamp.nanosec = primed[0]
            primed[0] += 1
            pub.publish(msg)
            time.sleep(0.05)
            mcap = bag / 'rig_0.mcap'
            return mcap.is_file() and any(type(r).__name__ == 'Message' for r in _salvage(mcap)[0])
        client.wait_until(recorder_receives, 'first message in the flushed bag')
        for tick in range(5):
            msg = knee_msgs.RigState()
            msg.header.stamp.sec = 7
            msg.header.stamp.nanosec = tick
            msg.tick = tick
            if tick % 2:
                quad = knee_msgs.ActuatorState()
                quad.name = 'quadriceps'
                quad.load = 100.0 * tick
                msg.actuators = [quad]
            pub.publish(msg)
        assert pub.wait_for_all_acked(Duration(seconds=TIMEOUT_S))
    finally:
        out = _stop(proc)
    assert proc.returncode == 0, out
    reader = BagReader(bag)
    rows = [(raw.log_time_ns, ch.rig_values(m)) for raw, m in reader.decoded()
            if raw.log_time_ns >= 7_000_000_000]  # the priming messages are stamped 6 s
    assert [t for t, _ in rows] == [7_000_000_000 + k for k in range(5)]
    assert [r.get('machine.quadriceps.load') for _, r in rows] == [None, 100.0, None, 300.0,
                                                                   None]
    assert reader.topics['/rig/state'].type_hash.startswith('RIHS01_')


def test_stopping_the_recorder_writes_messages_delivered_but_not_yet_handed_over(tmp_path, client):
    """A message acknowledged to its publisher is in the bag even if the executor never ran its callback.

    The recorder node is built in this process and never spun: every message
    sits in its DDS reader when close() runs, as one does when SIGINT stops the
    executor right after the message arrived (seen once in CI: five acked
    messages, an empty bag).
    """
    from std_msgs.msg import String

    from knee_bags.core.cli import build_parser, record_options
    from knee_bags.ros.recorder_node import RecorderNode

    topic = '/drain_check/text'
    pub = client.node.create_publisher(String, topic, QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    assert not rclpy.ok(), 'the default context is in use elsewhere in this process'
    rclpy.init(domain_id=DOMAIN_ID)
    node = None
    try:
        bag = tmp_path / 'drained'
        node = RecorderNode(record_options(build_parser().parse_args(['record', '-o', str(bag), topic])))
        client.wait_until(lambda: (node.discovery_callback(), topic in node.recorded_topics)[1], 'topic discovered')
        client.wait_until(lambda: pub.get_subscription_count() >= 1, 'recorder subscription')
        for k in range(5):
            pub.publish(String(data=f'message {k}'))
        assert pub.wait_for_all_acked(Duration(seconds=TIMEOUT_S))
        rclpy.shutdown()  # what rclpy's SIGINT handler does before the recorder's finally block runs
        node.close()
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    texts = [m.data for _, m in BagReader(bag).decoded()]
    assert texts == [f'message {k}' for k in range(5)]


def test_a_topic_known_only_from_subscribers_is_recorded_with_its_publishers_qos(tmp_path, client):
    """A latched message published right after the recorder subscribes reaches the bag.

    The topic exists first only through a subscriber (as /kks/setpoint_schedule does
    through the controllers). Subscribed then, before any publisher is known, the
    recorder's reader was best effort and volatile, and it never got the one
    message of a reliable, transient-local publisher.
    """
    from rclpy.qos import DurabilityPolicy
    from std_msgs.msg import String

    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    client.node.create_subscription(String, '/schedule', lambda _m: None, latched)
    bag = tmp_path / 'latched'
    proc = _start('knee_bags.ros.recorder_node', '-o', str(bag), '/schedule', '--flush-period', '0.1')
    try:
        time.sleep(1.5)        # the recorder has seen the topic (through the subscriber) meanwhile
        pub = client.node.create_publisher(String, '/schedule', latched)
        pub.publish(String(data='the whole schedule'))
        client.wait_until(lambda: pub.get_subscription_count() >= 2, 'recorder subscription')
        assert pub.wait_for_all_acked(Duration(seconds=TIMEOUT_S))
        client.wait_until(lambda: (bag / 'latched_0.mcap').is_file() and any(
            type(r).__name__ == 'Message' for r in _salvage(bag / 'latched_0.mcap')[0]), 'message in the bag')
    finally:
        out = _stop(proc)
    assert proc.returncode == 0, out
    reader = BagReader(bag)
    assert [m.data for _, m in reader.decoded()] == ['the whole schedule']
    assert reader.topics['/schedule'].qos[0].durability == 'transient_local'
