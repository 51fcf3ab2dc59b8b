"""bag_recorder's bag time: the header stamp of stamped messages with ``bag_time: header``, /clock's own
time, receipt time by default; real recorder and publisher processes."""

from __future__ import annotations

import struct
import time
from pathlib import Path

import pytest
from nodes_util import publish, recorder

from hadamard_contact_ros.bag import read_messages

pytestmark = pytest.mark.graph  # real node processes over DDS


def ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def test_stamped_messages_are_recorded_at_their_header_stamp(tmp_path: Path, domain: int) -> None:
    topics = "['/a', '/b', '/clock']"
    rec = recorder(tmp_path, 'stamped', domain, f'topics:={topics}', f'wait_for_topics:={topics}',
                   'bag_time:=header', 'use_sim_time:=true')
    try:
        res = publish(domain, ['/a', '/b'], 500, 1000, '--clock')
        assert res.returncode == 0, res.stderr
    finally:
        code = rec.stop()
    assert code == 0, rec.err[-10:]
    assert rec.lines[-1].endswith('(lost 0)'), rec.lines[-1]
    seen = {'/a': [], '/b': [], '/clock': []}
    last = -1
    for topic, _, t, msg in read_messages(tmp_path / 'stamped'):
        stamp = ns(msg.clock) if topic == '/clock' else ns(msg.header.stamp)
        assert t == stamp, (topic, t, stamp)
        assert t >= last  # read in bag-time order: step k's messages before step k+1's
        last = t
        seen[topic].append(stamp // 1_000_000)
    assert seen == {t: list(range(500)) for t in seen}


def test_receipt_time_by_default(tmp_path: Path, domain: int) -> None:
    rec = recorder(tmp_path, 'receipt', domain, "topics:=['/a']", "wait_for_topics:=['/a']")
    t0 = time.time_ns()
    try:
        res = publish(domain, ['/a'], 200, 1000)
        assert res.returncode == 0, res.stderr
    finally:
        rec.stop()
    t1 = time.time_ns()
    got = [(t, ns(msg.header.stamp)) for _, _, t, msg in read_messages(tmp_path / 'receipt')]
    assert len(got) == 200
    assert all(t0 <= t <= t1 for t, _ in got)  # the wall clock at receipt, not the stamps (0 .. 0.2 s)
    assert all(stamp < 1_000_000_000 for _, stamp in got)


def test_stamp_of_cdr_and_which_types_are_stamped() -> None:
    from geometry_msgs.msg import WrenchStamped
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    from hadamard_contact_ros.bag import serialize
    from hadamard_contact_ros.bag.recorder_node import is_stamped, stamp_ns
    assert [is_stamped(c) for c in (JointState, WrenchStamped, Clock, String)] == [True, True, False, False]
    data = serialize({'header': {'stamp': {'sec': 3, 'nanosec': 7}, 'frame_id': 'f'}},
                     'geometry_msgs/msg/WrenchStamped')
    assert stamp_ns(data) == 3_000_000_007
    with pytest.raises(struct.error):
        stamp_ns(b'\x00\x01\x00\x00')  # no stamp in it: the recorder falls back to the receipt time
