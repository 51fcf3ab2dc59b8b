"""A bag recorded by ``ros2 bag record`` (rosbag2's own layout, :mod:`rosbag2_layout`) opens in ``bag.info``,
``analyze`` and ``bag_player``: bag time = receipt time on the wall clock, rosbag2's QoS and metadata."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from nodes_util import PY, Proc, recorder, ros_env
from rosbag2_layout import METADATA_KEYS, write_recorded_bag

from hadamard_contact_ros.bag import open_bag, read_messages, serialize
from hadamard_contact_ros.bilateral import topics as T
from hadamard_contact_ros.bilateral.bag_io import run_from_bag, run_messages
from hadamard_contact_ros.bilateral.config import load_config, parse_overrides
from hadamard_contact_ros.bilateral.metrics import bilateral_metrics
from hadamard_contact_ros.bilateral.simulate import simulate

REPO = Path(__file__).resolve().parents[2]
STEP_WALL_NS = 3_300_000
"""Wall time per step of a lockstep graph here (~300 steps/s): the spacing of the receipt times."""
LOG = 'rcl_interfaces/msg/Log'


@pytest.fixture(scope='module')
def recorded_bag(tmp_path_factory):
    """A 300-step modal run as ``ros2 bag record -a`` records the graph: every topic plus ``/rosout``."""
    run = simulate(load_config(None, parse_overrides(['**.duration=0.3'])))
    ts_ns = int(round(run.ts * 1e9))
    msgs = [(0, '/rosout', LOG, serialize({'name': 'master_plant', 'msg': 'starting: 300 steps', 'level': 20},
                                          LOG))]
    last_k, i = -1, 0
    for ns, topic, msg in run_messages(run):
        k = ns // ts_ns
        i = 0 if k != last_k else i + 1
        last_k = k
        msgs.append((k * STEP_WALL_NS + i * 30_000, topic, T.TYPES[topic], serialize(msg, T.TYPES[topic])))
    qos = {t: 'volatile' if t in (T.CLOCK_TOPIC, '/rosout') else 'transient_local' for t in T.TYPES}
    return write_recorded_bag(tmp_path_factory.mktemp('ros2_bag_record') / 'rosbag2_2025_12_06-10_00_00', msgs,
                              qos), run


def test_the_fixture_has_rosbag2s_layout(recorded_bag):
    path, run = recorded_bag
    meta = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert tuple(meta) == METADATA_KEYS and meta['version'] == 9 and meta['ros_distro'] == 'jazzy'
    topic = next(t['topic_metadata'] for t in meta['topics_with_message_count']
                 if t['topic_metadata']['name'] == T.MASTER_STATE)
    assert list(topic) == ['name', 'type', 'serialization_format', 'offered_qos_profiles', 'type_description_hash']
    assert topic['offered_qos_profiles'][0]['history'] == 'unknown' and topic['type_description_hash'].startswith(
        'RIHS01_')
    data = next(path.glob('*.mcap')).read_bytes()
    assert data.count(b'topic_type_hash') == 2 * len(meta['topics_with_message_count'])  # data and summary
    assert meta['starting_time']['nanoseconds_since_epoch'] > 1.7e18   # receipt time on the wall clock


def test_reader_and_info_open_it(recorded_bag):
    path, run = recorded_bag
    with open_bag(path) as bag:
        info = bag.info
        assert info.topics[T.MASTER_STATE].offered_qos_profiles[0]['durability'] == 'transient_local'
        assert info.topics[T.MASTER_STATE].message_count == run.steps + 1
        assert info.topics['/rosout'].msgtype == LOG
    assert sum(1 for _ in read_messages(path)) == info.message_count
    r = subprocess.run([sys.executable, '-m', 'hadamard_contact_ros.bag.info', str(path)], cwd=REPO,
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and f'Messages:          {info.message_count}' in r.stdout, r.stdout + r.stderr


def test_analyze_gives_the_runs_metrics(recorded_bag, tmp_path):
    path, run = recorded_bag
    report: dict = {}
    back = run_from_bag(path, report=report)
    assert report['coverage']['complete'] and back.steps == run.steps
    r = subprocess.run([sys.executable, '-m', 'hadamard_contact_ros.cli.analyze', str(path), '--out', str(tmp_path)],
                       cwd=REPO, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    m = json.loads((tmp_path / 'metrics.json').read_text())
    offline = bilateral_metrics(run)
    for key in ('steps', 'contact_time_s', 'operator_force_free_max_N', 'position_error_free_max_m'):
        assert m[key] == offline[key], key
    assert m['complete'] is True and m['steps_covered'] == run.steps


@pytest.mark.graph
def test_bag_player_replays_it(recorded_bag, tmp_path, domain):
    path, run = recorded_bag
    topics = [T.MASTER_STATE, T.SLAVE_STATE, T.MASTER_COMMAND]
    play = Proc([PY, '-m', 'hadamard_contact_ros.bag.player_node', str(path), '--wait-for-subscribers', '1',
                 '--topics', *topics, '--rate', '4'], ros_env(domain))
    rec = recorder(tmp_path, 'copy', domain, f'topics:={topics}', f'wait_for_topics:={topics}')
    try:
        report = play.wait_line('played ', timeout=120)
        assert play.p.wait(30) == 0, play.err[-5:]
    finally:
        play.stop()
        rec.stop()
    n = 2 * (run.steps + 1) + run.steps
    assert report.startswith(f'played {n} messages'), report
    got: dict[str, list[float]] = {}
    for topic, _, _, msg in read_messages(tmp_path / 'copy'):
        got.setdefault(topic, []).append(msg.header.stamp.nanosec + msg.header.stamp.sec * 10**9)
    assert {t: len(v) for t, v in got.items()} == {T.MASTER_STATE: run.steps + 1, T.SLAVE_STATE: run.steps + 1,
                                                   T.MASTER_COMMAND: run.steps}, (rec.err[-5:], play.err[-5:])
