"""Bag writer/reader/recovery: round trips through rosbags and mcap_ros2."""

import shutil

import numpy as np
import pytest
import yaml
from rclpy.serialization import deserialize_message, serialize_message

from knee_bags.core import bagio
from knee_bags.core.bagio import BagError, BagReader, BagWriter, RunProvenance, recover_bag
from knee_bags.core.cdr import CdrError, TypeRegistry


def _rclpy_messages(n):
    """(topic, type, rclpy message) triples covering empty and full sequences."""
    from geometry_msgs.msg import Pose, PoseArray
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String

    out = []
    for i in range(n):
        js = JointState()
        js.header.stamp.sec = i
        js.header.frame_id = 'f' * (i % 4)
        k = i % 3  # k == 0: every sequence empty
        js.name = [f'j{j}' for j in range(k)]
        js.position = [0.5 * j + i for j in range(k)]
        out.append(('/joint_states', 'sensor_msgs/msg/JointState', js))
        arr = Float64MultiArray()
        if i % 2:
            arr.layout.dim = [MultiArrayDimension(label='x', size=2, stride=2)]
            arr.data = [float(i), -float(i)]
        out.append(('/array', 'std_msgs/msg/Float64MultiArray', arr))
        poses = PoseArray()
        poses.header.frame_id = 'world' if i % 2 else ''
        poses.poses = [Pose() for _ in range(i % 2)]
        out.append(('/poses', 'geometry_msgs/msg/PoseArray', poses))
        out.append(('/text', 'std_msgs/msg/String', String(data='é' * (i % 5))))
        clock = Clock()
        clock.clock.sec, clock.clock.nanosec = divmod(i * 10_000_000, 1_000_000_000)
        out.append(('/clock', 'rosgraph_msgs/msg/Clock', clock))
    return out


def _mcap_ros2_decode(path):
    """Decode every message with mcap-ros2-support's schema-driven decoder."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(path, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        return [item for item in reader.iter_decoded_messages(log_time_order=True)]


def _write_bag(path, messages, definitions, **kwargs):
    writer = BagWriter(path, definitions=definitions, **kwargs)
    writer.write_provenance(RunProvenance(
        run_id='run-1', activity='deep_knee_bend', seed=7, software_revision='deadbeef',
        configs={'specimen': 'name: s1\nside: right\n', 'activity': 'kind: dkb\n'},
        mesh_sha256={'femur.stl': 'ab' * 32}))
    for index, (topic, type_name, msg) in enumerate(messages):
        writer.add_topic(topic, type_name)
        writer.write(topic, 1_000_000 * index, serialize_message(msg))
    return writer


def test_fast_cdr_leaves_trailing_bytes_that_rosbags_rejects(definitions):
    """The bug the sanitizer exists for (if rclpy fixes it, this fails and says so)."""
    from sensor_msgs.msg import JointState

    registry = TypeRegistry(definitions)
    registry.ensure('sensor_msgs/msg/JointState')
    raw = serialize_message(JointState())
    with pytest.raises(CdrError):
        registry.deserialize(raw, 'sensor_msgs/msg/JointState')
    clean = registry.sanitize(raw, 'sensor_msgs/msg/JointState')
    assert len(clean) < len(raw)
    assert deserialize_message(clean, JointState) == JointState()
    # deterministic: same message -> same bytes, whatever the garbage was
    assert registry.sanitize(raw + b'\xaa' * 3, 'sensor_msgs/msg/JointState') == clean


def test_round_trip_rosbags_and_mcap_ros2(tmp_path, definitions):
    from rosbags.highlevel import AnyReader

    messages = _rclpy_messages(30)
    bag = tmp_path / 'run'
    summary = _write_bag(bag, messages, definitions, chunk_size_bytes=2048).close()
    assert summary.message_count == len(messages)
    classes = {type_name: type(msg) for _, type_name, msg in messages}

    # rosbags: strict CDR deserialization of every stored payload
    with AnyReader([bag]) as reader:
        got = [(c.topic, t, reader.deserialize(raw, c.msgtype), raw)
               for c, t, raw in reader.messages()]
    assert len(got) == len(messages)
    for (topic, type_name, msg), (g_topic, g_time, g_msg, raw) in zip(messages, got):
        assert g_topic == topic
        assert deserialize_message(raw, classes[type_name]) == msg
    for (_, type_name, msg), (_, _, g_msg, _) in zip(messages, got):
        if type_name == 'sensor_msgs/msg/JointState':
            assert list(g_msg.name) == list(msg.name)
            np.testing.assert_array_equal(g_msg.position, np.asarray(msg.position))
            assert g_msg.header.frame_id == msg.header.frame_id

    # mcap_ros2: decodes from the schema text alone
    decoded = _mcap_ros2_decode(bag / 'run_0.mcap')
    assert len(decoded) == len(messages)
    for (topic, type_name, msg), item in zip(messages, decoded):
        assert item.channel.topic == topic
        assert item.schema.name == type_name
        if type_name == 'std_msgs/msg/String':
            assert item.decoded_message.data == msg.data
        if type_name == 'std_msgs/msg/Float64MultiArray':
            assert list(item.decoded_message.data) == list(msg.data)

    # our reader, with a registry that knows nothing but the bag's schemas
    reader = BagReader(bag, registry=TypeRegistry(definitions=bagio.MessageDefinitions(
        source_dirs=[], prefixes=[])))
    ours = list(reader.decoded())
    assert [raw.topic for raw, _ in ours] == [m[0] for m in messages]
    assert [raw.log_time_ns for raw, _ in ours] == [1_000_000 * i for i in range(len(messages))]


def test_metadata_yaml_matches_counts_and_rosbag2_fields(tmp_path, definitions):
    from rosbags.rosbag2 import Reader

    messages = _rclpy_messages(10)
    bag = tmp_path / 'meta'
    _write_bag(bag, messages, definitions).close()
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    expected_keys = {'version', 'storage_identifier', 'duration', 'starting_time',
                     'message_count', 'topics_with_message_count', 'compression_format',
                     'compression_mode', 'relative_file_paths', 'files', 'custom_data',
                     'ros_distro'}
    assert set(info) == expected_keys
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['ros_distro'] == 'jazzy'
    assert info['message_count'] == len(messages)
    assert info['relative_file_paths'] == ['meta_0.mcap']
    assert info['duration']['nanoseconds'] == 1_000_000 * (len(messages) - 1)
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in info['topics_with_message_count']}
    assert counts == {'/joint_states': 10, '/array': 10, '/poses': 10, '/text': 10,
                      '/clock': 10}
    for topic in info['topics_with_message_count']:
        meta = topic['topic_metadata']
        assert meta['serialization_format'] == 'cdr'
        assert meta['type_description_hash'].startswith('RIHS01_')
        assert meta['offered_qos_profiles'][0]['reliability'] == 'reliable'
    assert info['custom_data']['kneesim.seed'] == '7'
    with Reader(bag) as reader:
        assert reader.message_count == len(messages)
        assert {c.topic: c.msgcount for c in reader.connections} == counts


def test_schema_text_is_rosbag2_concatenation(definitions):
    text = definitions.schema_text('sensor_msgs/msg/JointState')
    sep = '\n' + '=' * 80 + '\n'
    sections = text.split(sep)
    assert sections[0] == definitions.msg_text('sensor_msgs/msg/JointState')
    assert [s.splitlines()[0] for s in sections[1:]] == [
        'MSG: std_msgs/Header', 'MSG: builtin_interfaces/Time']


def test_knee_msgs_from_source_definitions(tmp_path, definitions):
    """knee_msgs types (unbuilt) encode, store and decode through both readers."""

    registry = TypeRegistry(definitions)
    registry.ensure('knee_msgs/msg/RigState')
    header = registry.new('std_msgs/msg/Header',
                          stamp=registry.new('builtin_interfaces/msg/Time', sec=1, nanosec=5),
                          frame_id='rig')
    actuator = registry.new(
        'knee_msgs/msg/ActuatorState', name='quadriceps', kind=0, mode=2, position=0.01,
        velocity=0.0, load=250.0, setpoint=0.01, command=0.01, output=250.0, fault=0,
        fault_reason='')
    states = [registry.new('knee_msgs/msg/RigState', header=header, tick=t,
                           control_period_s=0.001, run_state=1, fault_reason='',
                           actuators=[actuator] * (t % 2)) for t in range(4)]
    bag = tmp_path / 'rig'
    with BagWriter(bag, registry=registry) as writer:
        for t, state in enumerate(states):
            writer.write_message('/rig/state', t * 1000, state)
    decoded = _mcap_ros2_decode(bag / 'rig_0.mcap')
    assert [len(d.decoded_message.actuators) for d in decoded] == [0, 1, 0, 1]
    assert decoded[1].decoded_message.actuators[0].load == 250.0
    back = [m for _, m in BagReader(bag).decoded()]
    assert [m.tick for m in back] == [0, 1, 2, 3]


def _messages_in_complete_chunks(mcap_path, cut):
    """Messages of the chunks that lie wholly before byte ``cut`` (from the summary)."""
    from mcap.reader import make_reader

    with open(mcap_path, 'rb') as stream:
        summary = make_reader(stream).get_summary()
    last = [c.message_end_time for c in summary.chunk_indexes
            if c.chunk_start_offset + c.chunk_length <= cut]
    return max(last) if last else None


def test_truncated_bag_recovers_every_complete_chunk(tmp_path, definitions):
    """Simulated SIGKILL: the file is cut at arbitrary points while still being written."""
    messages = _rclpy_messages(60)
    live = tmp_path / 'live'
    writer = _write_bag(live, messages, definitions, chunk_size_bytes=4096,
                        compression='zstd')
    # the writer is not closed: these are the bytes a killed recorder leaves
    data = (live / 'live_0.mcap').read_bytes()
    with pytest.raises(BagError, match='recover'):
        BagReader(live)
    writer.close()
    full = [(r.topic, r.log_time_ns, r.data) for r in BagReader(live).messages()]
    assert len(full) == len(messages)

    previous = -1
    for fraction in (0.2, 0.5, 0.75, 0.999):
        cut_at = int(len(data) * fraction)
        last_safe_ns = _messages_in_complete_chunks(live / 'live_0.mcap', cut_at)
        cut = tmp_path / f'cut{int(fraction * 1000)}'
        cut.mkdir()
        (cut / f'{cut.name}_0.mcap').write_bytes(data[:cut_at])
        report = recover_bag(cut)
        assert report.output == cut and not report.complete
        assert report.stop_reason and report.bytes_read <= cut_at
        assert (cut / f'{cut.name}_0.mcap.corrupt').is_file()
        reader = BagReader(cut)
        got = [(r.topic, r.log_time_ns, r.data) for r in reader.messages()]
        assert report.messages == len(got) > previous
        previous = len(got)
        assert got == full[:len(got)]                     # a prefix, bytes intact
        assert last_safe_ns is not None
        assert got[-1][1] == last_safe_ns                 # every complete chunk is back
        assert reader.provenance().seed == 7              # provenance survives
        assert reader.provenance().configs['specimen'].startswith('name: s1')
        assert bagio.read_metadata_yaml(cut)['message_count'] == len(got)


def test_recover_unfinished_file_to_new_directory(tmp_path, definitions):
    messages = _rclpy_messages(20)
    live = tmp_path / 'live'
    writer = _write_bag(live, messages, definitions, chunk_size_bytes=512)
    writer.flush()  # everything written so far is on disk
    report = recover_bag(live / 'live_0.mcap', output=tmp_path / 'fixed')
    assert not report.complete and report.messages == len(messages)
    assert report.bytes_read <= report.bytes_total
    assert BagReader(tmp_path / 'fixed').message_count == len(messages)
    writer.close()


def test_info_text_lists_topics_and_counts(tmp_path, definitions):
    bag = tmp_path / 'info'
    _write_bag(bag, _rclpy_messages(3), definitions).close()
    text = bagio.format_info(bagio.summarize_bag(bag))
    assert 'Storage id:        mcap' in text
    assert 'Messages:          15' in text
    assert 'Duration:          0.014000000s' in text
    assert 'Topic: /clock' in text and 'Count: 3' in text
    assert 'Type: sensor_msgs/msg/JointState' in text


def test_bad_inputs_name_what_is_wrong(tmp_path, definitions):
    bag = tmp_path / 'bad'
    writer = BagWriter(bag, definitions=definitions)
    with pytest.raises(BagError, match='already exists'):
        BagWriter(bag)
    with pytest.raises(BagError, match='not absolute'):
        writer.add_topic('rel', 'std_msgs/msg/String')
    with pytest.raises(LookupError, match='no_such_pkg/msg/Nope'):
        writer.add_topic('/x', 'no_such_pkg/msg/Nope')
    with pytest.raises(BagError, match='not added'):
        writer.write('/y', 0, b'\x00\x01\x00\x00')
    writer.close()
    with pytest.raises(BagError, match='no such bag'):
        BagReader(tmp_path / 'missing')
    shutil.rmtree(bag)


def test_reads_bag_written_by_rosbags(tmp_path):
    """Interop the other way: a bag from rosbags' own rosbag2 writer (MCAP, version 9)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    string_cls = store.types['std_msgs/msg/String']
    bag = tmp_path / 'theirs'
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection('/chatter', 'std_msgs/msg/String', typestore=store)
        for i in range(3):
            writer.write(conn, 10 + i, store.serialize_cdr(string_cls(data=f'm{i}'),
                                                           'std_msgs/msg/String'))
    reader = BagReader(bag)
    assert reader.topics['/chatter'].message_count == 3
    assert [m.data for _, m in reader.decoded()] == ['m0', 'm1', 'm2']
    assert bagio.summarize_bag(bag).duration_ns == 2


def test_same_input_gives_identical_bag_bytes(tmp_path, definitions):
    """No wall clock or random ids in what the writer produces."""
    messages = _rclpy_messages(8)
    for name in ('a', 'b'):
        _write_bag(tmp_path / name, messages, definitions, chunk_size_bytes=1024).close()
    data_a = (tmp_path / 'a' / 'a_0.mcap').read_bytes().replace(b'a_0.mcap', b'X')
    data_b = (tmp_path / 'b' / 'b_0.mcap').read_bytes().replace(b'b_0.mcap', b'X')
    assert data_a == data_b          # the file name in the rosbag2 record is the only difference
    meta_a = (tmp_path / 'a' / 'metadata.yaml').read_text().replace('a_0.mcap', 'X')
    meta_b = (tmp_path / 'b' / 'metadata.yaml').read_text().replace('b_0.mcap', 'X')
    assert meta_a == meta_b
