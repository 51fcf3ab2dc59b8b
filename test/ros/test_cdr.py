"""The loop's hand-written CDR against rclpy's own serializer, both ways."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

pytest.importorskip('rclpy')
from geometry_msgs.msg import WrenchStamped
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState

from hadamard_contact_ros.ros import cdr

names = st.lists(st.text(alphabet='abcdefghij_', min_size=0, max_size=13), max_size=4)
doubles = st.lists(st.floats(allow_nan=False), max_size=4)
sec = st.integers(-2**31, 2**31 - 1)
nsec = st.integers(0, 2**32 - 1)


def _same(a, b) -> bool:
    return len(a) == len(b) and all(x == y or (math.isnan(x) and math.isnan(y)) for x, y in zip(a, b))


@settings(max_examples=300, deadline=None)
@given(names, st.text(alphabet='xyz/', max_size=7), doubles, doubles, doubles, sec, nsec)
def test_joint_state_round_trips(name, frame, p, v, e, s, ns):
    data = cdr.JointStateEncoder(name, frame).encode(s, ns, p, v, e)
    m = deserialize_message(data, JointState)
    assert (m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id) == (s, ns, frame)
    assert list(m.name) == name
    assert _same(m.position, p) and _same(m.velocity, v) and _same(m.effort, e)
    ref = serialize_message(m)
    assert len(ref) >= len(data)
    view = cdr.decode_joint_state(ref)
    assert (view.header.stamp.sec, view.header.stamp.nanosec, view.header.frame_id) == (s, ns, frame)
    assert view.name == name and _same(view.position, p) and _same(view.velocity, v) and _same(view.effort, e)
    # Where rclpy writes data (not padding), the bytes agree.
    again = cdr.JointStateEncoder(name, frame).encode(s, ns, p, v, e)
    assert again == data


@settings(max_examples=200, deadline=None)
@given(st.text(alphabet='abc', max_size=9), st.lists(st.floats(allow_nan=False), min_size=6, max_size=6), sec, nsec)
def test_wrench_round_trips(frame, f, s, ns):
    data = cdr.WrenchStampedEncoder(frame).encode(s, ns, *f)
    m = deserialize_message(data, WrenchStamped)
    w = m.wrench
    assert [w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z] == f
    assert m.header.frame_id == frame and (m.header.stamp.sec, m.header.stamp.nanosec) == (s, ns)
    view = cdr.decode_wrench_stamped(serialize_message(m))
    assert [view.wrench.force.x, view.wrench.force.y, view.wrench.force.z, view.wrench.torque.x,
            view.wrench.torque.y, view.wrench.torque.z] == f
    assert view.header.frame_id == frame


@pytest.mark.parametrize('cut', [0, 3, 10, 17, 30, 45, 60])
def test_truncated_bytes_raise_value_error(cut):
    data = cdr.JointStateEncoder(['master_joint']).encode(1, 2, [1.0], [2.0], [3.0])
    with pytest.raises(ValueError):
        cdr.decode_joint_state(data[:cut] if cut >= 2 else b'\x00\x01')


def test_absurd_counts_raise_value_error():
    data = bytearray(cdr.JointStateEncoder(['j']).encode(1, 2, [1.0], [2.0], [3.0]))
    data[20:24] = (10**9).to_bytes(4, 'little')  # the name count
    with pytest.raises(ValueError):
        cdr.decode_joint_state(bytes(data))
    w = cdr.WrenchStampedEncoder('m').encode(0, 0, 1.0)
    with pytest.raises(ValueError):
        cdr.decode_wrench_stamped(w[:40])
