"""bag_recorder as a real process, fed by a real publisher process: counts, kill safety, selection."""

from __future__ import annotations

import subprocess
import time
from collections import defaultdict
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from nodes_util import PUBLISHER, PY, Proc, publish, recorder, ros_env

from hadamard_contact_ros.bag import bag_info, read_messages, type_hash

JS = 'sensor_msgs/msg/JointState'


def indices(path: Path) -> dict[str, list[int]]:
    out: dict[str, list[int]] = defaultdict(list)
    for topic, _, _, msg in read_messages(path):
        out[topic].append(int(msg.velocity[0]))
    return out


CASES = {
    'mcap-zstd-split-simtime': (131, ['storage:=mcap', 'compression:=zstd', 'max_bag_size:=150000',
                                      'use_sim_time:=true'], ['--clock']),
    'sqlite3-zstd-split': (132, ['storage:=sqlite3', 'compression:=zstd', 'max_bag_duration:=0.4'], []),
}


@pytest.mark.parametrize('case', CASES)
def test_every_published_message_is_in_the_bag(tmp_path: Path, case: str) -> None:
    domain, params, pub_extra = CASES[case]
    topics = ['/master/state', '/slave/state']
    rec = recorder(tmp_path, 'run', domain, "topics:=['/master/state', '/slave/state']",
                   "wait_for_topics:=['/master/state', '/slave/state']", *params)
    try:
        # The publisher waits for the recorder's subscriptions; the recorder's ready line follows them.
        pub = subprocess.Popen([PY, PUBLISHER, '--topics', *topics, '--count', '4000', '--rate', '4000',
                                *pub_extra], env=ros_env(domain), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)
        ready = rec.wait_line('recording ')
        assert ready == f'recording 2 topics to {tmp_path / "run"}'
        out, err = pub.communicate(timeout=60)
        assert pub.returncode == 0, err
        assert out.startswith('published 8000')
    finally:
        code = rec.stop()
    assert code == 0, rec.err[-10:]
    assert rec.lines[-1] == f'recorded 8000 messages on 2 topics to {tmp_path / "run"} (lost 0)'
    got = indices(tmp_path / 'run')
    assert got == {t: list(range(4000)) for t in topics}
    info = bag_info(tmp_path / 'run')
    assert len(info.files) > 1  # split
    topic = info.topics['/master/state']
    assert topic.msgtype == JS and topic.type_hash == type_hash(JS) and topic.message_count == 4000
    offer = topic.offered_qos_profiles[0]
    # what the publisher offers: the loop profile (hadamard_contact_ros.ros.qos.LOOP)
    assert (offer['reliability'], offer['durability']) == ('reliable', 'transient_local')
    if 'use_sim_time:=true' in params:
        # receipt times on the publisher's sim clock (0 .. 4 s), not the wall clock
        assert 0 <= info.start_ns <= info.end_ns < 5_000_000_000


def test_sigkill_mid_run_leaves_a_readable_bag(tmp_path: Path) -> None:
    domain = 133
    rec = recorder(tmp_path, 'killed', domain, "topics:=['/a']", "wait_for_topics:=['/a']", 'flush_period:=0.1')
    pub = subprocess.Popen([PY, PUBLISHER, '--topics', '/a', '--count', '3000', '--rate', '1000',
                            '--timeout', '20'], env=ros_env(domain), stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
    try:
        rec.wait_line('recording ')
        time.sleep(1.5)  # mid-run: the publisher is about half way
        rec.kill()
    finally:
        pub.kill()
        pub.wait()
        rec.kill()
    assert rec.p.returncode == -9
    got = indices(tmp_path / 'killed')['/a']
    assert got, 'nothing flushed before the kill'
    assert got == list(range(len(got)))  # a clean prefix: nothing missing before the last flush
    meta = yaml.safe_load((tmp_path / 'killed' / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['message_count'] == len(got)
    with open(tmp_path / 'killed' / 'killed_0.mcap', 'rb') as f:  # the independent reader agrees
        assert sum(1 for _ in make_reader(f, validate_crcs=True).iter_messages()) == len(got)


def test_selection_by_regex_and_exclude(tmp_path: Path) -> None:
    domain = 134
    rec = recorder(tmp_path, 'sel', domain, 'regex:=^/keep/', "exclude_topics:=['/keep/b']",
                   "wait_for_topics:=['/keep/a']")
    try:
        res = publish(domain, ['/keep/a', '/keep/b', '/drop/c'], 50, 500, '--wait-on', '/keep/a')
        assert res.returncode == 0, res.stderr
    finally:
        rec.stop()
    assert indices(tmp_path / 'sel') == {'/keep/a': list(range(50))}
    assert set(bag_info(tmp_path / 'sel').topics) == {'/keep/a'}


def test_bad_parameter_is_one_line_and_exit_2(tmp_path: Path) -> None:
    rec = recorder(tmp_path, 'bad', 135, 'regex:=(')
    assert rec.p.wait(30) == 2
    rec.stop()
    assert len(rec.err) == 1 and 'regex' in rec.err[0] and 'regular expression' in rec.err[0], rec.err
    assert not (tmp_path / 'bad').exists()
