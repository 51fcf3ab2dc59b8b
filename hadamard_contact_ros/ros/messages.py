"""Build and check the loop's standard messages. Checks raise :class:`Rejected` with the reason.

A subscriber hands every message through a check before it touches state: wrong array lengths, unknown
joint names, non-finite or implausible values (``|v| > PLAUSIBLE``, in m, m/s or N) and stamps off the
``k Ts`` grid are refused (the node counts and logs the rejection and keeps its last good state).

On the loop, messages travel as CDR bytes (raw subscriptions, bytes published): :func:`decoder` turns the
bytes into the message (or a view with the same fields, :mod:`.cdr`) and the writers give bytes, which
saves rclpy's conversion between C and Python messages on every take and publish.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState

from hadamard_contact_ros.ros import cdr
from hadamard_contact_ros.ros.stamps import step_of_stamp

PLAUSIBLE = 1e6
"""Largest magnitude accepted for a position [m], velocity [m/s] or force [N]; beyond it a value can only
be garbage, and letting it in could overflow the observers to inf a few steps later."""


class Rejected(ValueError):
    """An input message that fails its check; the text says why."""


def decoder(msg_type: type):
    """A function ``bytes -> message`` for a raw subscription of ``msg_type``; it raises :class:`Rejected`."""
    decode: Callable[[Any], Any]
    if msg_type is JointState:
        decode = cdr.decode_joint_state
    elif msg_type is WrenchStamped:
        decode = cdr.decode_wrench_stamped
    else:
        from rclpy.serialization import deserialize_message

        def decode(data):
            try:
                return deserialize_message(bytes(data), msg_type)
            except Exception as e:  # noqa: BLE001
                raise ValueError(str(e)) from None

    def checked(data):
        if not isinstance(data, (bytes, bytearray, memoryview)):
            return data  # a message object already (a callback called in-process, as in the tests)
        try:
            return decode(data)
        except ValueError as e:
            raise Rejected(f'undecodable {msg_type.__name__}: {e}') from None
    return checked


def step_of(msg, ts_ns: int) -> int:
    k = step_of_stamp(msg.header.stamp, ts_ns)
    if k is None or k < 0:
        s = msg.header.stamp
        if not 0 <= s.nanosec < 1_000_000_000:
            raise Rejected(f'stamp sec={s.sec} nanosec={s.nanosec}: nanosec is not below 1e9')
        raise Rejected(f'stamp {s.sec}.{s.nanosec:09d} is not on the k*Ts grid (Ts = {ts_ns} ns)')
    return k


def _finite(values: Sequence[float], what: str) -> None:
    for v in values:
        if not -PLAUSIBLE <= v <= PLAUSIBLE:  # also false for nan
            raise Rejected(f'{what} is not finite ({v})' if not math.isfinite(v) else
                           f'{what} = {v:g} is beyond the plausible {PLAUSIBLE:g}')


def read_joint_state(msg: JointState, joints: Sequence[str], need: str = 'pve') -> tuple[list[float], ...]:
    """Position, velocity and effort arrays of a JointState for ``joints`` (in that order).

    ``need`` names the arrays that must be present (``p``, ``v``, ``e``); each present array must have
    one entry per name. An empty ``name`` array is accepted for a single joint (positional).
    """
    names = list(msg.name)
    n = len(joints)
    if names and names != list(joints):
        raise Rejected(f'joint names {names} != expected {list(joints)}')
    if not names and n != 1:
        raise Rejected(f'no joint names; expected {list(joints)}')
    out = []
    for key, arr in (('p', msg.position), ('v', msg.velocity), ('e', msg.effort)):
        if key in need and len(arr) != n:
            raise Rejected(f'{ {"p": "position", "v": "velocity", "e": "effort"}[key]} has {len(arr)} '
                           f'entries, expected {n}')
        if len(arr) not in (0, n):
            raise Rejected(f'array of length {len(arr)} for {n} joints')
        _finite(arr, {'p': 'position', 'v': 'velocity', 'e': 'effort'}[key])
        out.append(list(arr))
    return tuple(out)


def read_force_x(msg: WrenchStamped) -> float:
    f = msg.wrench.force
    t = msg.wrench.torque
    _finite((f.x, f.y, f.z, t.x, t.y, t.z), 'wrench')
    return f.x


class JointStateWriter:
    """The CDR bytes of a JointState stamped ``t_k`` (fixed names and frame), for ``Publisher.publish``."""

    def __init__(self, names: Sequence[str], ts_ns: int, frame_id: str = '') -> None:
        self._enc = cdr.JointStateEncoder(list(names), frame_id)
        self.ts_ns = ts_ns

    def fill(self, k: int, position: Sequence[float] = (), velocity: Sequence[float] = (),
             effort: Sequence[float] = ()) -> bytes:
        sec, nsec = divmod(k * self.ts_ns, 1_000_000_000)
        return self._enc.encode(sec, nsec, position, velocity, effort)


class WrenchWriter:
    """The CDR bytes of a WrenchStamped stamped ``t_k`` with only ``force.x`` set."""

    def __init__(self, frame_id: str, ts_ns: int) -> None:
        self._enc = cdr.WrenchStampedEncoder(frame_id)
        self.ts_ns = ts_ns

    def fill(self, k: int, force_x: float) -> bytes:
        sec, nsec = divmod(k * self.ts_ns, 1_000_000_000)
        return self._enc.encode(sec, nsec, float(force_x))


class ClockWriter:
    """The CDR bytes of ``/clock`` at ``t_k``."""

    def __init__(self, ts_ns: int) -> None:
        self._enc = cdr.ClockEncoder()
        self.ts_ns = ts_ns

    def fill(self, k: int) -> bytes:
        sec, nsec = divmod(k * self.ts_ns, 1_000_000_000)
        return self._enc.encode(sec, nsec)
