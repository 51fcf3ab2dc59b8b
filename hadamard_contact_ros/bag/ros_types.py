"""rclpy <-> bag conversions shared by the recorder and the player (needs rclpy).

* :func:`qos_to_dict` / :func:`qos_from_dict`: rclpy ``QoSProfile`` <-> the v9 :class:`~.metadata.QosDict`.
* :func:`request_qos`: the subscription profile for recording, adapted to the offers as rosbag2 does
  (reliable only if every publisher is; transient local only if every one is), with KEEP_ALL history so
  the recorder's reader queue never drops what it was sent.
* :func:`offer_qos`: the publisher profile for playback from the recorded offers (rosbag2's rule: all
  offers effectively equal -> that one, else the default), with a keep-last depth large enough for a
  1 kHz replay.
* :func:`message_class`: the rclpy message class of ``pkg/msg/Name`` (needed even for raw pub/sub).
* :func:`ensure_definition`: the ros2msg text of a type, from the rosbags typestore, or else from the
  installed ``share/<pkg>/msg/*.msg`` files (registered into the typestore with their dependencies).
"""

from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSPolicyEnum, QoSProfile, ReliabilityPolicy
from rosbags.typesys import get_types_from_msg
from rosbags.typesys.base import Nodetype

from hadamard_contact_ros.bag import metadata as md
from hadamard_contact_ros.bag.errors import UnknownTypeError
from hadamard_contact_ros.bag.typestore import message_definition, normalize_msgtype, typestore


def _ns(d: Duration) -> int:
    return int(d.nanoseconds)


def qos_to_dict(q: QoSProfile) -> md.QosDict:
    """The recorded form of an offered profile (Fast DDS reports history as unknown, depth 0)."""
    return md.make_qos(history=int(q.history), depth=int(q.depth), reliability=int(q.reliability),
                       durability=int(q.durability), deadline=_ns(q.deadline), lifespan=_ns(q.lifespan),
                       liveliness=int(q.liveliness), liveliness_lease_duration=_ns(q.liveliness_lease_duration),
                       avoid_ros_namespace_conventions=bool(q.avoid_ros_namespace_conventions))


def _duration(t: md.QosTime) -> Duration:
    ns = t['sec'] * 1_000_000_000 + t['nsec']
    return Duration(nanoseconds=min(ns, md.INFINITE_NS))


_ENUMS: dict[str, tuple[type[QoSPolicyEnum], dict[str, QoSPolicyEnum]]] = {
    'reliability': (ReliabilityPolicy, {'reliable': ReliabilityPolicy.RELIABLE,
                                        'best_effort': ReliabilityPolicy.BEST_EFFORT}),
    'durability': (DurabilityPolicy, {'volatile': DurabilityPolicy.VOLATILE,
                                      'transient_local': DurabilityPolicy.TRANSIENT_LOCAL}),
    'liveliness': (LivelinessPolicy, {'automatic': LivelinessPolicy.AUTOMATIC,
                                      'manual_by_topic': LivelinessPolicy.MANUAL_BY_TOPIC}),
}


def qos_from_dict(q: Mapping[str, Any], depth: int) -> QoSProfile:
    """A publisher profile from a recorded offer; unknown/system-default policies become ROS defaults."""
    def pick(key: str, default: Any) -> Any:
        return _ENUMS[key][1].get(str(q.get(key, '')), default)
    profile = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=max(depth, int(q.get('depth') or 0)),
                         reliability=pick('reliability', ReliabilityPolicy.RELIABLE),
                         durability=pick('durability', DurabilityPolicy.VOLATILE),
                         liveliness=pick('liveliness', LivelinessPolicy.AUTOMATIC))
    for key in ('deadline', 'lifespan', 'liveliness_lease_duration'):
        if isinstance(q.get(key), dict):
            t = _duration(q[key])
            if t.nanoseconds < md.INFINITE_NS:
                setattr(profile, key, t)
    profile.avoid_ros_namespace_conventions = bool(q.get('avoid_ros_namespace_conventions', False))
    return profile


def request_qos(offers: Sequence[QoSProfile]) -> QoSProfile:
    reliable = all(o.reliability == ReliabilityPolicy.RELIABLE for o in offers)
    latched = bool(offers) and all(o.durability == DurabilityPolicy.TRANSIENT_LOCAL for o in offers)
    return QoSProfile(history=HistoryPolicy.KEEP_ALL,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def offer_qos(offers: Sequence[Mapping[str, Any]], depth: int) -> QoSProfile:
    keys = ('reliability', 'durability', 'deadline', 'liveliness', 'liveliness_lease_duration')
    if offers and all(all(o.get(k) == offers[0].get(k) for k in keys) for o in offers):
        return qos_from_dict(offers[0], depth)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE)


def message_class(msgtype: str) -> type:
    """The rclpy class of ``pkg/msg/Name``; :class:`UnknownTypeError` says which package to install."""
    parts = normalize_msgtype(msgtype).split('/')
    if len(parts) != 3 or parts[1] != 'msg':
        raise UnknownTypeError(f'{msgtype} is not a message type (pkg/msg/Name)')
    try:
        return getattr(importlib.import_module(f'{parts[0]}.msg'), parts[2])
    except (ImportError, AttributeError):
        raise UnknownTypeError(f'message type {msgtype} is not installed for Python; install the {parts[0]} '
                               f'package (or source its workspace)') from None


def _share_dirs() -> list[Path]:
    dirs = [Path(p) / 'share' for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    return dirs + [Path(sys.prefix) / 'share']


def _register_from_share(msgtype: str, depth: int = 0) -> None:
    store = typestore()
    if msgtype in store.fielddefs:
        return
    if depth > 32:
        raise UnknownTypeError(f'{msgtype}: definition nesting too deep')
    pkg, _, name = msgtype.split('/')
    for d in _share_dirs():
        f = d / pkg / 'msg' / f'{name}.msg'
        if f.is_file():
            types = get_types_from_msg(f.read_text(), msgtype)
            for _, fdef in types[msgtype][1]:
                kind, spec = fdef
                inner = spec if kind == Nodetype.NAME else (spec[0][1] if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE)
                                                            and spec[0][0] == Nodetype.NAME else None)
                if isinstance(inner, str):
                    _register_from_share(inner, depth + 1)
            store.register(types)
            return
    raise UnknownTypeError(f'no definition of {msgtype}: not in the Jazzy typestore and no {pkg}/msg/{name}.msg '
                           f'under {", ".join(str(d) for d in _share_dirs())}')


def ensure_definition(msgtype: str) -> str:
    msgtype = normalize_msgtype(msgtype)
    _register_from_share(msgtype)
    return message_definition(msgtype)
