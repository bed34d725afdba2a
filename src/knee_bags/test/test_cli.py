"""ros2-bag-style argument parsing, graph-free verbs, playback rules."""

import hashlib

import pytest

from knee_bags.core import cli, playback
from knee_bags.core.bagio import BagError, BagReader, BagWriter


def _parse(*argv):
    return cli.build_parser().parse_args(list(argv))


def test_record_options_match_ros2_bag_record():
    opts = cli.record_options(_parse('record', '/a', '/b', '--topics', '/c', '-o', 'out',
                                     '--use-sim-time', '--max-cache-size', '1024'))
    assert opts.topics == ('/a', '/b', '/c') and opts.output == 'out'
    assert opts.use_sim_time and opts.chunk_size_bytes == 1024 and not opts.all_topics
    assert cli.record_options(_parse('record', '-a')).all_topics
    assert cli.record_options(_parse('record', '-a')).output.startswith('rosbag2_')
    with pytest.raises(BagError, match='give topics'):
        cli.record_options(_parse('record', '-o', 'x'))
    with pytest.raises(BagError, match='not absolute'):
        cli.record_options(_parse('record', 'rel'))
    with pytest.raises(SystemExit):
        _parse('record', '-a', '-s', 'sqlite3')


def test_play_options_match_ros2_bag_play():
    opts = cli.play_options(_parse('play', 'bag', '-r', '0.5', '--start-offset', '2', '-l',
                                   '--topics', '/x', '/y', '--remap', '/x:=/z', '--clock'))
    assert opts.rate == 0.5 and opts.start_offset_ns == 2_000_000_000 and opts.loop
    assert opts.topics == ('/x', '/y') and opts.remap == {'/x': '/z'}
    assert opts.clock_hz == cli.DEFAULT_CLOCK_HZ
    assert cli.play_options(_parse('play', 'bag', '--clock', '100')).clock_hz == 100.0
    assert cli.play_options(_parse('play', 'bag')).clock_hz == 0.0
    with pytest.raises(SystemExit):
        _parse('play', 'bag', '-r', '0')
    with pytest.raises(playback.PlaybackError, match='/old:=/new'):
        cli.play_options(_parse('play', 'bag', '--remap', '/x=/z'))


def test_playback_rules():
    assert playback.due_wall_ns(3_000, playback_start_ns=1_000, rate=2.0) == 1_000
    assert playback.bag_time_ns(1_000, playback_start_ns=1_000, rate=2.0) == 3_000
    assert playback.select_topics(['/b', '/clock', '/a'], []) == ['/a', '/b', '/clock']
    assert playback.select_topics(['/b', '/clock'], [], clock_hz=10) == ['/b']
    with pytest.raises(playback.PlaybackError, match='/nope'):
        playback.select_topics(['/a'], ['/nope'])
    with pytest.raises(playback.PlaybackError, match='rate'):
        playback.PlayOptions(bag='x', rate=-1.0)


def _small_bag(path, definitions):
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    with BagWriter(path, definitions=definitions) as writer:
        writer.add_topic('/chatter', 'std_msgs/msg/String')
        for i in range(5):
            writer.write('/chatter', 1_000_000_000 * i, serialize_message(String(data='x')))


def test_info_and_recover_verbs(tmp_path, capsys, definitions):
    bag = tmp_path / 'b'
    _small_bag(bag, definitions)
    assert cli.main(['info', str(bag)]) == 0
    out = capsys.readouterr().out
    assert 'Duration:          4.000000000s' in out and 'Count: 5' in out
    assert cli.main(['recover', str(bag), '-o', str(tmp_path / 'r')]) == 0
    assert 'recovered 5 messages' in capsys.readouterr().out
    assert BagReader(tmp_path / 'r').message_count == 5
    assert cli.main(['info', str(tmp_path / 'missing')]) == 1
    assert 'no such bag' in capsys.readouterr().err


def test_import_and_compare_verbs(tmp_path, capsys, src_dir):
    lines = ['# activity: gait', 'time_s,tf_flexion_deg,tf_varus_deg']
    lines += [f'{i * 0.01:.2f},{i * 0.5:.3f},{1.0 + 0.1 * i:.3f}' for i in range(101)]
    (tmp_path / 'e.csv').write_text('\n'.join(lines) + '\n')
    lines = lines[:2] + [f'{i * 0.01:.2f},{i * 0.5:.3f},{1.5 + 0.1 * i:.3f}' for i in range(101)]
    (tmp_path / 'm.csv').write_text('\n'.join(lines) + '\n')
    for name in ('e', 'm'):
        assert cli.main(['import', str(tmp_path / f'{name}.csv'), '-o', str(tmp_path / name),
                         '--msg-source-dir', str(src_dir)]) == 0
    capsys.readouterr()
    assert cli.main(['compare', '--model', str(tmp_path / 'm'), '--experiment',
                     str(tmp_path / 'e'), '--csv', str(tmp_path / 't.csv'),
                     '--plots', str(tmp_path / 'fig')]) == 0
    out = capsys.readouterr().out
    row = next(line for line in out.splitlines() if line.startswith('TF V-V'))
    assert row.split()[2] == '0.50'                     # 0.5 deg offset everywhere
    assert (tmp_path / 't.csv').is_file() and (tmp_path / 'fig' / 'compare_tibiofemoral.png').is_file()


def test_provenance_file(tmp_path):
    (tmp_path / 'spec.yaml').write_text('name: S1\n')
    (tmp_path / 'femur.stl').write_bytes(b'solid femur\n')
    (tmp_path / 'run.yaml').write_text(
        'run_id: r7\nactivity: gait\nseed: 11\nsoftware_revision: abc\n'
        'configs: {specimen: spec.yaml, rig: {damping: 2.0}}\nmeshes: [femur.stl]\n')
    prov = cli.load_provenance_file(str(tmp_path / 'run.yaml'))
    assert prov.seed == 11 and prov.configs['specimen'] == 'name: S1\n'
    assert prov.configs['rig'] == 'damping: 2.0\n'
    assert prov.mesh_sha256['femur.stl'] == hashlib.sha256(b'solid femur\n').hexdigest()
    (tmp_path / 'bad.yaml').write_text('run_id: r\nsed: 1\n')
    with pytest.raises(BagError, match='unknown key.*sed'):
        cli.load_provenance_file(str(tmp_path / 'bad.yaml'))
