"""The ROS-free bag library: round trips, rosbag2 v9 layout, crash safety, errors, independent readers."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import yaml

from hadamard_contact_ros.bag import (
    BagCorruptError,
    BagExistsError,
    BagNotFoundError,
    BagWriteError,
    BagWriter,
    NotABagError,
    UnknownStorageError,
    UnknownTypeError,
    bag_info,
    deserialize,
    make_qos,
    open_bag,
    read_messages,
    serialize,
    type_hash,
)

JS = 'sensor_msgs/msg/JointState'
WS = 'geometry_msgs/msg/WrenchStamped'


def joint_state(i: int) -> dict:
    return {'header': {'stamp': {'sec': i // 1000, 'nanosec': (i % 1000) * 1_000_000}, 'frame_id': 'master'},
            'name': ['x'], 'position': [i * 1e-3], 'velocity': [float(i)], 'effort': [-1.0]}


def wrench(i: int) -> dict:
    v = {'x': float(i), 'y': 0.0, 'z': 0.0}
    return {'header': {'stamp': {'sec': 0, 'nanosec': i}, 'frame_id': 'wall'},
            'wrench': {'force': v, 'torque': {'x': 0.0, 'y': 0.0, 'z': 0.0}}}


def write_sample(path: Path, n: int = 300, **kw) -> None:
    with BagWriter(path, **kw) as bag:
        a = bag.add_connection('/master/state', JS, qos=[make_qos(depth=1000)])
        b = bag.add_connection('/slave/force', WS, qos=[make_qos(history='unknown', depth=0)])
        for i in range(n):
            bag.write(a, 1_000_000 * i, serialize(joint_state(i), JS))
            bag.write(b, 1_000_000 * i + 500, serialize(wrench(i), WS))
            if i % 100 == 99:
                bag.flush()


CASES = [('mcap', None, None), ('mcap', 'zstd', None), ('sqlite3', None, None), ('sqlite3', 'zstd', 'message'),
         ('sqlite3', 'zstd', 'file')]


@pytest.mark.parametrize('storage,compression,mode', CASES)
def test_round_trip(tmp_path: Path, storage: str, compression: str | None, mode: str | None) -> None:
    path = tmp_path / 'run'
    write_sample(path, storage=storage, compression=compression, compression_mode=mode)
    msgs = list(read_messages(path))
    assert len(msgs) == 600
    assert [m[2] for m in msgs] == sorted(m[2] for m in msgs)
    states = [m for m in msgs if m[0] == '/master/state']
    assert [s[3].velocity[0] for s in states] == [float(i) for i in range(300)]
    assert states[0][1] == JS
    forces = [m[3].wrench.force.x for m in msgs if m[0] == '/slave/force']
    assert forces == [float(i) for i in range(300)]
    info = bag_info(path)
    assert info.message_count == 600 and info.storage == storage and info.version == 9
    assert info.topics['/master/state'].message_count == 300
    assert info.topics['/master/state'].type_hash == type_hash(JS)
    assert info.topics['/master/state'].offered_qos_profiles[0]['depth'] == 1000
    assert info.topics['/slave/force'].offered_qos_profiles[0]['history'] == 'unknown'
    assert info.start_ns == 0 and info.end_ns == 299_000_500
    with open_bag(path) as bag:  # raw access, as the player uses it: undecoded CDR bytes
        raw = list(bag.messages(['/slave/force'], start_ns=100_000_000, stop_ns=200_000_000))
    assert len(raw) == 100 and isinstance(raw[0].data, bytes) and raw[0].msgtype == WS
    assert deserialize(raw[0].data, WS).wrench.force.x == 100.0


def test_metadata_is_rosbag2_v9(tmp_path: Path) -> None:
    write_sample(tmp_path / 'run', n=10)
    meta = yaml.safe_load((tmp_path / 'run' / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert set(meta) == {'version', 'storage_identifier', 'duration', 'starting_time', 'message_count',
                         'topics_with_message_count', 'compression_format', 'compression_mode',
                         'relative_file_paths', 'files', 'custom_data', 'ros_distro'}
    assert meta['version'] == 9 and meta['ros_distro'] == 'jazzy'
    assert meta['relative_file_paths'] == ['run_0.mcap']
    assert (meta['compression_format'], meta['compression_mode']) == ('', '')
    topic = meta['topics_with_message_count'][0]['topic_metadata']
    assert set(topic) == {'name', 'type', 'serialization_format', 'offered_qos_profiles', 'type_description_hash'}
    assert isinstance(topic['offered_qos_profiles'], list)  # v9: a sequence, not a string
    q = topic['offered_qos_profiles'][0]
    assert q['reliability'] == 'reliable' and q['deadline'] == {'sec': 9223372036, 'nsec': 854775807}


def test_mcap_read_by_the_mcap_packages(tmp_path: Path) -> None:
    """The independent reader (mcap + mcap-ros2-support) decodes every message, with CRCs validated."""
    from mcap.reader import NonSeekingReader, SeekingReader
    from mcap_ros2.decoder import DecoderFactory
    write_sample(tmp_path / 'run', compression='zstd')
    f = tmp_path / 'run' / 'run_0.mcap'
    with open(f, 'rb') as s:
        r = SeekingReader(s, validate_crcs=True, decoder_factories=[DecoderFactory()])
        header = r.get_header()
        assert header.profile == 'ros2'
        summary = r.get_summary()
        assert summary.statistics.message_count == 600
        assert {sc.encoding for sc in summary.schemas.values()} == {'ros2msg'}
        for ch in summary.channels.values():
            assert ch.message_encoding == 'cdr'
            assert set(ch.metadata) == {'offered_qos_profiles', 'topic_type_hash'}
            assert yaml.safe_load(ch.metadata['offered_qos_profiles'])[0]['durability'] == 'volatile'
        meta = [m for m in r.iter_metadata() if m.name == 'rosbag2']
        assert len(meta) == 1
        inner = yaml.safe_load(meta[0].metadata['serialized_metadata'])
        assert inner['version'] == 9 and inner['message_count'] == 600
        decoded = [(ch.topic, m.log_time, d) for _, ch, m, d in r.iter_decoded_messages(log_time_order=True)]
    assert len(decoded) == 600
    assert [d.position[0] for t, _, d in decoded if t == '/master/state'][-1] == pytest.approx(0.299)
    with open(f, 'rb') as s:  # a streaming reader walks the records front to back, CRCs included
        assert sum(1 for _ in NonSeekingReader(s, validate_crcs=True).iter_messages()) == 600


def test_mcap_offsets_point_at_their_records(tmp_path: Path) -> None:
    """Summary offsets, chunk indexes and message index offsets each land on a record of the right kind."""
    from mcap.records import ChunkIndex, SummaryOffset
    from mcap.stream_reader import StreamReader
    write_sample(tmp_path / 'run', n=2000, chunk_size=20000)
    f = tmp_path / 'run' / 'run_0.mcap'
    data = f.read_bytes()
    with open(f, 'rb') as s:
        records = list(StreamReader(s, emit_chunks=True).records)
    offsets = [r for r in records if isinstance(r, SummaryOffset)]
    assert {o.group_opcode for o in offsets} == {0x03, 0x04, 0x08, 0x0B, 0x0D}
    for o in offsets:
        assert data[o.group_start] == o.group_opcode
    chunks = [r for r in records if isinstance(r, ChunkIndex)]
    assert len(chunks) > 10
    for c in chunks:
        assert data[c.chunk_start_offset] == 0x06
        assert all(data[off] == 0x07 for off in c.message_index_offsets.values())


def test_split_by_size_and_duration(tmp_path: Path) -> None:
    write_sample(tmp_path / 'size', n=2000, max_bag_size=64 * 1024, chunk_size=16 * 1024)
    write_sample(tmp_path / 'dur', n=2000, storage='sqlite3', max_bag_duration_ns=500_000_000)
    for name in ('size', 'dur'):
        info = bag_info(tmp_path / name)
        assert len(info.files) > 1, info.files
        assert info.message_count == 4000
        assert sum(1 for _ in read_messages(tmp_path / name)) == 4000
    meta = yaml.safe_load((tmp_path / 'dur' / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['relative_file_paths'] == ['dur_0.db3', 'dur_1.db3', 'dur_2.db3', 'dur_3.db3']
    assert [f['message_count'] for f in meta['files']] == [1000, 1000, 1000, 1000]


def test_sqlite3_compression_is_recorded_as_rosbag2_spells_it(tmp_path: Path) -> None:
    for mode, files in (('message', ['m_0.db3']), ('file', ['f_0.db3.zstd'])):
        name = mode[0]
        write_sample(tmp_path / name, n=5, storage='sqlite3', compression='zstd', compression_mode=mode)
        meta = yaml.safe_load((tmp_path / name / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
        assert (meta['compression_format'], meta['compression_mode']) == ('zstd', mode.upper())
        assert meta['relative_file_paths'] == files
        assert sorted(p.name for p in (tmp_path / name).iterdir()) == sorted(files + ['metadata.yaml'])


KILLED = textwrap.dedent('''
    import os, signal, sys
    from hadamard_contact_ros.bag import BagWriter, serialize
    from test_bag_library import joint_state, JS
    bag = BagWriter(sys.argv[1], storage=sys.argv[2], chunk_size=4096)
    c = bag.add_connection('/master/state', JS)
    for i in range(700):
        bag.write(c, i * 1000, serialize(joint_state(i), JS))
        if i == 499:
            bag.flush()
    os.kill(os.getpid(), signal.SIGKILL)
''')


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_killed_writer_leaves_a_readable_bag(tmp_path: Path, storage: str) -> None:
    path = tmp_path / 'killed'
    proc = subprocess.run([sys.executable, '-c', KILLED, str(path), storage], cwd=Path(__file__).parent,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    msgs = list(read_messages(path))
    # Everything up to the flush, nothing after it (unflushed data never reaches the file).
    assert len(msgs) == 500
    assert [m[3].velocity[0] for m in msgs] == [float(i) for i in range(len(msgs))]
    assert bag_info(path).message_count == 500  # metadata.yaml as of the flush
    if storage == 'mcap':
        from mcap.reader import make_reader
        with open(path / 'killed_0.mcap', 'rb') as s:
            assert sum(1 for _ in make_reader(s, validate_crcs=True).iter_messages()) == len(msgs)


def test_bag_is_readable_before_any_message(tmp_path: Path) -> None:
    bag = BagWriter(tmp_path / 'empty')
    bag.add_connection('/a', JS)
    bag.flush()
    assert bag_info(tmp_path / 'empty').message_count == 0
    assert list(read_messages(tmp_path / 'empty')) == []
    bag.close()


def test_reader_errors(tmp_path: Path) -> None:
    with pytest.raises(BagNotFoundError, match='does not exist'):
        bag_info(tmp_path / 'nope')
    (tmp_path / 'plain').mkdir()
    with pytest.raises(NotABagError, match='no metadata.yaml'):
        bag_info(tmp_path / 'plain')
    (tmp_path / 'notes.txt').write_text('hello')
    with pytest.raises(NotABagError):
        bag_info(tmp_path / 'notes.txt')
    (tmp_path / 'foreign.mcap').write_bytes(b'PK\x03\x04 this is a zip file' * 10)
    with pytest.raises(BagCorruptError, match='truncated or damaged'):
        bag_info(tmp_path / 'foreign.mcap')

    write_sample(tmp_path / 'cut', n=200)
    f = tmp_path / 'cut' / 'cut_0.mcap'
    f.write_bytes(f.read_bytes()[: f.stat().st_size // 2])
    with pytest.raises(BagCorruptError, match='cut'):
        list(read_messages(tmp_path / 'cut'))

    write_sample(tmp_path / 'db', n=50, storage='sqlite3')
    db = tmp_path / 'db' / 'db_0.db3'
    db.write_bytes(b'\0' * 100 + db.read_bytes()[100:])
    with pytest.raises(BagCorruptError):
        list(read_messages(tmp_path / 'db'))

    write_sample(tmp_path / 'odd', n=5)
    meta = tmp_path / 'odd' / 'metadata.yaml'
    meta.write_text(meta.read_text().replace('storage_identifier: mcap', 'storage_identifier: hdf5'))
    with pytest.raises(UnknownStorageError, match='hdf5'):
        bag_info(tmp_path / 'odd')
    meta.write_text('rosbag2_bagfile_information: [unclosed')
    with pytest.raises(BagCorruptError, match='not valid YAML'):
        bag_info(tmp_path / 'odd')


def test_writer_errors(tmp_path: Path) -> None:
    (tmp_path / 'taken').mkdir()
    with pytest.raises(BagExistsError, match='exists'):
        BagWriter(tmp_path / 'taken')
    with pytest.raises(UnknownStorageError, match='mcap or sqlite3'):
        BagWriter(tmp_path / 'x', storage='hdf5')
    with pytest.raises(UnknownStorageError, match='chunks only'):
        BagWriter(tmp_path / 'y', compression='zstd', compression_mode='message')
    with BagWriter(tmp_path / 'z') as bag:
        with pytest.raises(UnknownTypeError, match='register'):
            bag.add_connection('/a', 'my_msgs/msg/Unknown')
        with pytest.raises(BagWriteError, match='history'):
            bag.add_connection('/b', JS, qos=[{'history': 'keep_most'}])
        c = bag.add_connection('/c', JS)
        with pytest.raises(BagWriteError, match='added already'):
            bag.add_connection('/c', JS)
    with pytest.raises(BagWriteError, match='closed'):
        bag.write(c, 0, b'')
    other = BagWriter(tmp_path / 'w')
    with pytest.raises(BagWriteError, match='does not belong'):
        other.write(c, 0, b'')
    other.close()


def test_cdr_and_type_hash_match_rclpy(domain: int) -> None:
    """Our serializer produces rclpy's bytes, and the RIHS01 hashes are the ones rclpy advertises."""
    rclpy = pytest.importorskip('rclpy')
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    m = JointState()
    m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id = 1, 2, 'master'
    m.name, m.position, m.velocity, m.effort = ['x'], [0.5], [1.5], [-1.0]
    d = {'header': {'stamp': {'sec': 1, 'nanosec': 2}, 'frame_id': 'master'}, 'name': ['x'],
         'position': [0.5], 'velocity': [1.5], 'effort': [-1.0]}
    ours, theirs = serialize(d, JS), serialize_message(m)
    # Same length and layout; alignment padding is not initialised by Fast CDR, so compare decoded values.
    assert len(ours) == len(theirs)
    from rclpy.serialization import deserialize_message
    assert deserialize_message(ours, JointState) == m
    back = deserialize(theirs, JS)
    assert (back.header.frame_id, list(back.position), list(back.effort)) == ('master', [0.5], [-1.0])

    import time

    from geometry_msgs.msg import WrenchStamped
    from rosgraph_msgs.msg import Clock
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    try:
        node = rclpy.create_node('hash_probe', context=context)
        types = {'/a': (JointState, JS), '/b': (WrenchStamped, WS), '/c': (Clock, 'rosgraph_msgs/msg/Clock')}
        for topic, (cls, _) in types.items():
            node.create_publisher(cls, topic, 1)
        for topic, (_, name) in types.items():
            deadline = time.monotonic() + 5.0
            while not (infos := node.get_publishers_info_by_topic(topic)) and time.monotonic() < deadline:
                time.sleep(0.02)
            assert infos, topic
            assert str(infos[0].topic_type_hash) == type_hash(name)
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)


def test_serialize_fills_defaults_and_refuses_unknown_fields() -> None:
    from hadamard_contact_ros.bag import UnknownTypeError
    full = serialize({'header': {'stamp': {'sec': 0, 'nanosec': 0}, 'frame_id': ''},
                      'wrench': {'force': {'x': 1.5, 'y': 0.0, 'z': 0.0}, 'torque': {'x': 0.0, 'y': 0.0, 'z': 0.0}}},
                     WS)
    assert serialize({'wrench': {'force': {'x': 1.5}}}, WS) == full
    m = deserialize(serialize({'position': [0.25]}, JS), JS)
    assert list(m.position) == [0.25] and list(m.velocity) == [] and m.header.frame_id == ''
    imu = deserialize(serialize({}, 'sensor_msgs/msg/Imu'), 'sensor_msgs/msg/Imu')
    assert list(imu.orientation_covariance) == [0.0] * 9  # fixed-size arrays default to zeros
    with pytest.raises(UnknownTypeError, match='forse'):
        serialize({'wrench': {'forse': {}}}, WS)


def test_info_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from hadamard_contact_ros.bag.info import main
    write_sample(tmp_path / 'run', n=10)
    assert main([str(tmp_path / 'run')]) == 0
    out = capsys.readouterr().out
    assert 'Storage id:        mcap' in out and 'Messages:          20' in out
    assert f'Topic: /master/state | Type: {JS} | Count: 10 | Serialization Format: cdr | Type hash: RIHS01_' in out
    assert main([str(tmp_path / 'nope')]) == 1
    assert capsys.readouterr().err.startswith('info: bag ')
