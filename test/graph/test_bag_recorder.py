"""bag_recorder as a real process, fed by a real publisher process: counts, kill safety, selection."""

from __future__ import annotations

import subprocess
import time
from collections import defaultdict
from pathlib import Path

import pytest
import yaml
from fault_helpers import wait_for
from mcap.reader import make_reader
from nodes_util import (
    PUBLISHER,
    PY,
    Proc,
    assert_recorder_stopped_cleanly,
    publish,
    recorder,
    recorder_lost,
    ros_env,
    stop_gently,
)

from hadamard_contact_ros.bag import bag_info, read_messages, type_hash
from hadamard_contact_ros.experiment.sides import recorded_count
from hadamard_contact_ros.ros.qos import LOOP

pytestmark = pytest.mark.graph  # real node processes over DDS

JS = 'sensor_msgs/msg/JointState'


def indices(path: Path) -> dict[str, list[int]]:
    out: dict[str, list[int]] = defaultdict(list)
    for topic, _, _, msg in read_messages(path):
        out[topic].append(int(msg.velocity[0]))
    return out


N = LOOP.depth
"""Messages per topic: no more than the publisher's depth, so it holds every one until the recorder has it
and none may be lost, however loaded the machine (see hadamard_contact_ros.ros.qos)."""

CASES = {
    'mcap-zstd-split-simtime': (['storage:=mcap', 'compression:=zstd', 'max_bag_size:=20000',
                                      'use_sim_time:=true'], ['--clock']),
    'sqlite3-zstd-split': (['storage:=sqlite3', 'compression:=zstd', 'max_bag_duration:=0.4'], []),
}


@pytest.mark.parametrize('case', CASES)
def test_every_published_message_is_in_the_bag(tmp_path: Path, case: str, domain: int) -> None:
    params, pub_extra = CASES[case]
    topics = ['/master/state', '/slave/state']
    rec = recorder(tmp_path, 'run', domain, "topics:=['/master/state', '/slave/state']",
                   "wait_for_topics:=['/master/state', '/slave/state']", *params)
    try:
        # The publisher waits for the recorder's subscriptions; the recorder's ready line follows them.
        pub = subprocess.Popen([PY, PUBLISHER, '--topics', *topics, '--count', str(N), '--rate', '1000',
                                *pub_extra], env=ros_env(domain), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)
        ready = rec.wait_line('recording ')
        assert ready == f'recording 2 topics to {tmp_path / "run"}'
        out, err = pub.communicate(timeout=60)
        assert pub.returncode == 0, err
        assert f'published {2 * N}' in out.splitlines()[-1]  # Fast DDS may log to stdout before it
    finally:
        code = rec.stop()
    assert code == 0, rec.err[-10:]
    assert not any('Traceback' in line for line in rec.err), rec.err
    assert rec.lines[-1] == f'recorded {2 * N} messages on 2 topics to {tmp_path / "run"} (lost 0)'
    got = indices(tmp_path / 'run')
    assert got == {t: list(range(N)) for t in topics}
    info = bag_info(tmp_path / 'run')
    assert len(info.files) > 1  # split
    topic = info.topics['/master/state']
    assert topic.msgtype == JS and topic.type_hash == type_hash(JS) and topic.message_count == N
    offer = topic.offered_qos_profiles[0]
    # what the publisher offers: the loop profile (hadamard_contact_ros.ros.qos.LOOP)
    assert (offer['reliability'], offer['durability']) == ('reliable', 'transient_local')
    if 'use_sim_time:=true' in params:
        # receipt times on the publisher's sim clock (0 .. 1 s), not the wall clock
        assert 0 <= info.start_ns <= info.end_ns < 2_000_000_000


def test_sigkill_mid_run_leaves_a_readable_bag(tmp_path: Path, domain: int) -> None:
    rec = recorder(tmp_path, 'killed', domain, "topics:=['/a']", "wait_for_topics:=['/a']", 'flush_period:=0.1')
    pub = subprocess.Popen([PY, PUBLISHER, '--topics', '/a', '--count', '3000', '--rate', '1000',
                            '--timeout', '20'], env=ros_env(domain), stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
    try:
        rec.wait_line('recording ')
        time.sleep(1.5)  # mid-run: the publisher is about half way
        rec.kill()
    finally:
        stop_gently(pub)
        rec.kill()
    assert rec.p.returncode == -9
    got = indices(tmp_path / 'killed')['/a']
    assert got, 'nothing flushed before the kill'
    assert got == list(range(len(got)))  # a clean prefix: nothing missing before the last flush
    meta = yaml.safe_load((tmp_path / 'killed' / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['message_count'] == len(got)
    with open(tmp_path / 'killed' / 'killed_0.mcap', 'rb') as f:  # the independent reader agrees
        assert sum(1 for _ in make_reader(f, validate_crcs=True).iter_messages()) == len(got)


def test_selection_by_regex_and_exclude(tmp_path: Path, domain: int) -> None:
    # The ros2-bag-record-like CLI this time (the other tests use parameters).
    rec = Proc([PY, '-m', 'hadamard_contact_ros.bag.recorder_node', '-e', '^/keep/', '-o', str(tmp_path / 'sel'),
                '--wait-for-topics', '/keep/a', '--exclude-topics', '/keep/b'], ros_env(domain))
    try:
        res = publish(domain, ['/keep/a', '/keep/b', '/drop/c'], 50, 500, '--wait-on', '/keep/a')
        assert res.returncode == 0, res.stderr
    finally:
        rec.stop()
    assert indices(tmp_path / 'sel') == {'/keep/a': list(range(50))}
    assert set(bag_info(tmp_path / 'sel').topics) == {'/keep/a'}


def test_bad_parameter_is_one_line_and_exit_2(tmp_path: Path, domain: int) -> None:
    rec = recorder(tmp_path, 'bad', domain, 'regex:=(')
    assert rec.p.wait(30) == 2
    rec.stop()
    assert len(rec.err) == 1 and 'regex' in rec.err[0] and 'regular expression' in rec.err[0], rec.err
    assert not (tmp_path / 'bad').exists()


def test_a_flood_is_accounted_for(tmp_path: Path, domain: int) -> None:
    """Past what it can take (20 kHz from a keep-last-1000 publisher) the recorder may lose messages, but
    it reports every one the middleware saw lost: recorded + reported lost == published."""
    rec = recorder(tmp_path, 'flood', domain, "topics:=['/f']", "wait_for_topics:=['/f']")
    try:
        res = publish(domain, ['/f'], 20000, 20000)
        assert res.returncode == 0, res.stderr
    finally:
        code = rec.stop()
    assert_recorder_stopped_cleanly(rec, code)
    recorded = len(indices(tmp_path / 'flood')['/f'])
    assert recorded + recorder_lost(rec) == 20000, rec.lines[-1]


def test_existing_bag_is_refused_in_one_line(tmp_path: Path, domain: int) -> None:
    (tmp_path / 'taken').mkdir()
    rec = recorder(tmp_path, 'taken', domain, "topics:=['/a']")
    assert rec.p.wait(30) == 1
    rec.stop()
    assert rec.err == [f'bag_recorder: {tmp_path / "taken"} exists already; choose a new bag name or delete it']


def test_sigint_mid_run_closes_a_complete_bag(tmp_path: Path, domain: int) -> None:
    rec = recorder(tmp_path, 'stopped', domain, "topics:=['/a']", "wait_for_topics:=['/a']")
    count = 600_000  # 300 s at 2000/s: the stop comes mid-run however slow the machine
    pub = subprocess.Popen([PY, PUBLISHER, '--topics', '/a', '--count', str(count), '--rate', '2000'],
                           env=ros_env(domain), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        rec.wait_line('recording ')
        wait_for(lambda: recorded_count(tmp_path / 'stopped', '/a') >= 200, 300.0, '200 recorded messages of /a',
                 pub)
        assert pub.poll() is None  # mid-run: the bag has some, the publisher goes on
        code = rec.stop()
    finally:
        stop_gently(pub)
    assert_recorder_stopped_cleanly(rec, code)
    final = rec.lines[-1]
    assert final.startswith('recorded ') and final.endswith('(lost 0)'), final
    got = indices(tmp_path / 'stopped')['/a']
    assert got == list(range(len(got))) and 200 <= len(got) < count
    assert final.startswith(f'recorded {len(got)} messages on 1 topics')
    meta = yaml.safe_load((tmp_path / 'stopped' / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['message_count'] == len(got)  # closed: metadata.yaml matches the data



def test_clock_time_from_cdr_in_both_byte_orders() -> None:
    from hadamard_contact_ros.bag import serialize
    from hadamard_contact_ros.bag.recorder_node import stamp_ns
    data = serialize({'clock': {'sec': 12, 'nanosec': 345_000_000}}, 'rosgraph_msgs/msg/Clock')
    assert stamp_ns(data) == 12_345_000_000
    big = b'\x00\x00\x00\x00' + (12).to_bytes(4, 'big') + (345_000_000).to_bytes(4, 'big')
    assert stamp_ns(big) == 12_345_000_000


def test_recorder_loads_neither_numpy_nor_the_bag_reader() -> None:
    """Its memory: numpy and rosbags' rosbag2 reader were 13 MB of the recorder's ~90 MB resident."""
    code = ('import sys, hadamard_contact_ros.bag.recorder_node; '
            'print(sorted(m for m in ("numpy", "hadamard_contact_ros.bag.reader", "rosbags.rosbag2") '
            'if m in sys.modules))')
    r = subprocess.run([PY, '-c', code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == '[]'


def test_nice_applies_to_every_thread(tmp_path: Path, domain: int) -> None:
    """``nice`` reaches the middleware's receive threads too, which exist before the node reads it (a
    value above the current one needs no privilege)."""
    rec = recorder(tmp_path, 'nice', domain, "topics:=['/a']", 'nice:=7')
    try:
        rec.wait_line('recording ')
        tasks = list(Path(f'/proc/{rec.p.pid}/task').iterdir())
        names = {t.name: (t / 'comm').read_text().strip() for t in tasks}
        nice = {t.name: int((t / 'stat').read_text().rsplit(')', 1)[1].split()[16]) for t in tasks}
    finally:
        code = rec.stop()
    assert code == 0, rec.err[-5:]
    assert any(n.startswith('dds.') for n in names.values()), names
    assert set(nice.values()) == {7}, {names[t]: v for t, v in nice.items()}
