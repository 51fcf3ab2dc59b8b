"""Build and check the loop's standard messages. Checks raise :class:`Rejected` with the reason.

A subscriber hands every message through a check before it touches state: wrong array lengths, unknown
joint names, non-finite or implausible values (``|v| > PLAUSIBLE``, in m, m/s or N) and stamps off the
``k Ts`` grid are refused (the node counts and logs the rejection and keeps its last good state).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState

from hadamard_contact_ros.ros.stamps import set_stamp, step_of_stamp


PLAUSIBLE = 1e6
"""Largest magnitude accepted for a position [m], velocity [m/s] or force [N]; beyond it a value can only
be garbage, and letting it in could overflow the observers to inf a few steps later."""


class Rejected(ValueError):
    """An input message that fails its check; the text says why."""


def step_of(msg, ts_ns: int) -> int:
    k = step_of_stamp(msg.header.stamp, ts_ns)
    if k is None or k < 0:
        s = msg.header.stamp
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
    """Fills one reused JointState per publish (no per-step allocation of the message)."""

    def __init__(self, names: Sequence[str], ts_ns: int, frame_id: str = '') -> None:
        self.msg = JointState()
        self.msg.name = list(names)
        self.msg.header.frame_id = frame_id
        self.ts_ns = ts_ns

    def fill(self, k: int, position: Sequence[float] = (), velocity: Sequence[float] = (),
             effort: Sequence[float] = ()) -> JointState:
        set_stamp(self.msg.header.stamp, k, self.ts_ns)
        self.msg.position = [float(v) for v in position]
        self.msg.velocity = [float(v) for v in velocity]
        self.msg.effort = [float(v) for v in effort]
        return self.msg


class WrenchWriter:
    def __init__(self, frame_id: str, ts_ns: int) -> None:
        self.msg = WrenchStamped()
        self.msg.header.frame_id = frame_id
        self.ts_ns = ts_ns

    def fill(self, k: int, force_x: float) -> WrenchStamped:
        set_stamp(self.msg.header.stamp, k, self.ts_ns)
        self.msg.wrench.force.x = float(force_x)
        return self.msg
