"""CDR (XCDR1, little endian) of the loop's two message types, without rclpy's message conversion.

The loop's subscriptions take raw bytes and its publishers send bytes: converting a
``sensor_msgs/JointState`` between C and Python costs rclpy 10-20 us each way (a generated ``__init__``
per nested message, a checked property setter per field), a ``struct`` pass over the bytes 1-3 us
(measured in ``bench/``). The decoders give light views with the same attributes as the messages
(``header.stamp.sec``, ``name``, ``position``, ``wrench.force.x`` ...), so every check of
:mod:`hadamard_contact_ros.ros.messages` reads them unchanged. Bytes in any other encoding (big endian,
XCDR2) go through ``rclpy.serialization.deserialize_message`` instead; bytes that do not parse raise
:class:`ValueError`.

Layout (Fast-CDR, offsets aligned relative to the end of the 4-byte encapsulation header): ``int32 sec``,
``uint32 nanosec``; a string is ``uint32`` length including the NUL, the bytes and the NUL, aligned 4; a
sequence is an ``uint32`` count aligned 4, then its doubles aligned 8 (no padding for an empty one).
Padding bytes are written as zeros, so equal messages give equal bytes (``test/ros/test_cdr.py`` checks the
bytes against rclpy's own serializer both ways).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

CDR_LE = b'\x00\x01\x00\x00'
_HEAD = struct.Struct('<iII')
_U32 = struct.Struct('<I')
_VEC6 = struct.Struct('<6d')


class StampView:
    __slots__ = ('sec', 'nanosec')

    def __init__(self, sec: int, nanosec: int) -> None:
        self.sec, self.nanosec = sec, nanosec


class HeaderView:
    __slots__ = ('stamp', 'frame_id')

    def __init__(self, stamp: StampView, frame_id: str) -> None:
        self.stamp, self.frame_id = stamp, frame_id


class JointStateView:
    """Read-only stand-in for ``sensor_msgs/JointState`` (arrays are tuples)."""

    __slots__ = ('header', 'name', 'position', 'velocity', 'effort')

    def __init__(self, header, name, position, velocity, effort) -> None:
        self.header, self.name, self.position, self.velocity, self.effort = header, name, position, velocity, effort


class Vector3View:
    __slots__ = ('x', 'y', 'z')

    def __init__(self, x: float, y: float, z: float) -> None:
        self.x, self.y, self.z = x, y, z


class WrenchView:
    __slots__ = ('force', 'torque')

    def __init__(self, force: Vector3View, torque: Vector3View) -> None:
        self.force, self.torque = force, torque


class WrenchStampedView:
    """Read-only stand-in for ``geometry_msgs/WrenchStamped``."""

    __slots__ = ('header', 'wrench')

    def __init__(self, header: HeaderView, wrench: WrenchView) -> None:
        self.header, self.wrench = header, wrench


def _a4(off: int) -> int:
    return (off + 3) & ~3


def _a8(off: int) -> int:
    """Align to 8 relative to the data start (offset 4)."""
    return ((off - 4 + 7) & ~7) + 4


def _string(b, off: int) -> tuple[str, int]:
    off = _a4(off)
    n, = _U32.unpack_from(b, off)
    end = off + 4 + n
    if n == 0 or end > len(b):
        raise ValueError(f'bad string length {n} at offset {off}')
    return bytes(b[off + 4:end - 1]).decode(), end


def _header(b) -> tuple[HeaderView, int]:
    sec, nsec, n = _HEAD.unpack_from(b, 4)
    end = 16 + n
    if n == 0 or end > len(b):
        raise ValueError(f'bad frame_id length {n}')
    return HeaderView(StampView(sec, nsec), bytes(b[16:end - 1]).decode()), end


def _doubles(b, off: int) -> tuple[tuple[float, ...], int]:
    off = _a4(off)
    n, = _U32.unpack_from(b, off)
    off += 4
    if n == 0:
        return (), off
    off = _a8(off)
    if off + 8 * n > len(b):
        raise ValueError(f'sequence of {n} doubles runs past the end ({len(b)} bytes)')
    return struct.unpack_from(f'<{n}d', b, off), off + 8 * n


def decode_joint_state(b) -> JointStateView:
    if b[:2] != CDR_LE[:2]:
        return _fallback(b, 'JointState')
    try:
        header, off = _header(b)
        off = _a4(off)
        n, = _U32.unpack_from(b, off)
        off += 4
        if n > len(b):
            raise ValueError(f'{n} names in {len(b)} bytes')
        names = []
        for _ in range(n):
            s, off = _string(b, off)
            names.append(s)
        p, off = _doubles(b, off)
        v, off = _doubles(b, off)
        e, off = _doubles(b, off)
    except (struct.error, UnicodeDecodeError) as err:
        raise ValueError(f'malformed JointState CDR: {err}') from None
    return JointStateView(header, names, p, v, e)


def decode_wrench_stamped(b) -> WrenchStampedView:
    if b[:2] != CDR_LE[:2]:
        return _fallback(b, 'WrenchStamped')
    try:
        header, off = _header(b)
        fx, fy, fz, tx, ty, tz = _VEC6.unpack_from(b, _a8(off))
    except (struct.error, UnicodeDecodeError) as err:
        raise ValueError(f'malformed WrenchStamped CDR: {err}') from None
    return WrenchStampedView(header, WrenchView(Vector3View(fx, fy, fz), Vector3View(tx, ty, tz)))


def _fallback(b, kind: str):
    from rclpy.serialization import deserialize_message
    if kind == 'JointState':
        from sensor_msgs.msg import JointState as T
    else:
        from geometry_msgs.msg import WrenchStamped as T
    try:
        return deserialize_message(bytes(b), T)
    except Exception as err:  # noqa: BLE001 - any failure of the C deserializer is a malformed message
        raise ValueError(f'{kind} in an encoding that does not deserialize: {err}') from None


def _string_bytes(s: str, off: int) -> tuple[bytes, int]:
    """Padding to 4 (zeros), length, text and NUL, starting at ``off``; returns the bytes and the end."""
    raw = s.encode() + b'\x00'
    pad = _a4(off) - off
    return b'\x00' * pad + _U32.pack(len(raw)) + raw, off + pad + 4 + len(raw)


class JointStateEncoder:
    """Bytes of a JointState with fixed ``frame_id`` and ``name``; one ``struct`` per array-length layout."""

    def __init__(self, names: Sequence[str], frame_id: str = '') -> None:
        fixed, off = _string_bytes(frame_id, 12)
        names_b = b'\x00' * (_a4(off) - off) + _U32.pack(len(names))
        off = _a4(off) + 4
        for s in names:
            sb, off = _string_bytes(s, off)
            names_b += sb
        self._fixed = fixed + names_b
        self._end = off
        self._structs: dict[tuple[int, int, int], struct.Struct] = {}

    def _layout(self, counts: tuple[int, int, int]) -> struct.Struct:
        fmt = ['<4siI', f'{len(self._fixed)}s']
        off = self._end
        for n in counts:
            pad = _a4(off) - off
            fmt.append(f'{pad}xI' if pad else 'I')
            off += pad + 4
            if n:
                pad = _a8(off) - off
                fmt.append(f'{pad}x{n}d' if pad else f'{n}d')
                off += pad + 8 * n
        s = struct.Struct(''.join(fmt))
        self._structs[counts] = s
        return s

    def encode(self, sec: int, nanosec: int, position: Sequence[float] = (), velocity: Sequence[float] = (),
               effort: Sequence[float] = ()) -> bytes:
        counts = (len(position), len(velocity), len(effort))
        s = self._structs.get(counts) or self._layout(counts)
        return s.pack(CDR_LE, sec, nanosec, self._fixed, counts[0], *position, counts[1], *velocity,
                      counts[2], *effort)


class ClockEncoder:
    """Bytes of a ``rosgraph_msgs/Clock``."""

    _s = struct.Struct('<4siI')

    def encode(self, sec: int, nanosec: int) -> bytes:
        return self._s.pack(CDR_LE, sec, nanosec)


class WrenchStampedEncoder:
    """Bytes of a WrenchStamped with a fixed ``frame_id``."""

    def __init__(self, frame_id: str = '') -> None:
        fixed, off = _string_bytes(frame_id, 12)
        pad = _a8(off) - off
        self._s = struct.Struct(f'<4siI{len(fixed)}s{pad}x6d' if pad else f'<4siI{len(fixed)}s6d')
        self._fixed = fixed

    def encode(self, sec: int, nanosec: int, fx: float, fy: float = 0.0, fz: float = 0.0, tx: float = 0.0,
               ty: float = 0.0, tz: float = 0.0) -> bytes:
        return self._s.pack(CDR_LE, sec, nanosec, self._fixed, fx, fy, fz, tx, ty, tz)
