"""Message types without ROS: the rosbags Jazzy typestore.

* :func:`serialize` / :func:`deserialize`: CDR bytes <-> message objects (rosbags dataclasses), the same
  bytes rclpy puts on the wire (little-endian CDR with the 4-byte encapsulation header).
* :func:`type_hash`: the RIHS01 type description hash. rosbags computes it from the definitions; it equals
  the ``topic_type_hash`` rclpy reports in ``get_publishers_info_by_topic`` for the Jazzy interfaces
  (checked in test/ros/test_bag_library.py against rclpy when it is importable).
* :func:`message_definition`: the ``ros2msg`` text (main type, then ``====`` separated ``MSG:`` blocks of
  every dependency) that rosbag2 stores as the mcap schema and in the sqlite3 ``message_definitions`` table.

Types outside the typestore can be added with :func:`register_msg` (the .msg text).
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import lru_cache
from typing import Any

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.base import Nodetype
from rosbags.typesys.store import Typestore

from hadamard_contact_ros.bag.errors import UnknownTypeError


@lru_cache(maxsize=1)
def typestore() -> Typestore:
    """The process-wide Jazzy typestore (types registered with :func:`register_msg` are added to it)."""
    return get_typestore(Stores.ROS2_JAZZY)


def normalize_msgtype(msgtype: str) -> str:
    """``pkg/msg/Name`` (the form rosbag2 stores); ``pkg/Name`` is accepted and expanded."""
    parts = msgtype.split('/')
    if len(parts) == 2:
        return f'{parts[0]}/msg/{parts[1]}'
    return msgtype


def _require(msgtype: str) -> str:
    name = normalize_msgtype(msgtype)
    if name not in typestore().fielddefs:
        raise UnknownTypeError(
            f'message type {msgtype!r} is not in the rosbags Jazzy typestore; register its .msg text with '
            f'hadamard_contact_ros.bag.typestore.register_msg() or pass msgdef= and type_hash=')
    return name


def register_msg(msgtype: str, text: str) -> None:
    """Add a message type from its .msg text (dependencies must be known or registered first)."""
    typestore().register(get_types_from_msg(text, normalize_msgtype(msgtype)))


def type_hash(msgtype: str) -> str:
    """``RIHS01_<sha256 hex>`` of ``msgtype``."""
    return typestore().hash_rihs01(_require(msgtype))


def message_definition(msgtype: str) -> str:
    """The concatenated ``ros2msg`` definition text of ``msgtype``."""
    text, _ = typestore().generate_msgdef(_require(msgtype), ros_version=2)
    return text


def message_class(msgtype: str) -> type:
    """The rosbags dataclass of ``msgtype`` (construct messages with it)."""
    return typestore().types[_require(msgtype)]


def _build(msgtype: str, value: Any) -> Any:
    """Turn a nested dict into the typestore's dataclass; objects of the right class pass through."""
    store = typestore()
    cls = store.types[msgtype]
    if not isinstance(value, Mapping):
        return value
    fields = dict(store.fielddefs[msgtype][1])
    kwargs = {}
    for fname, fdef in fields.items():
        # A field left out takes its default (0, '', empty sequence, zero array), as in rclpy messages.
        kwargs[fname] = _build_field(fdef, value[fname]) if fname in value else _default(fdef)
    extra = set(value) - set(fields)
    if extra:
        raise UnknownTypeError(f'{msgtype}: unknown field(s) {sorted(extra)}; fields are {", ".join(fields)}')
    return cls(**kwargs)


_NUMERIC = ('bool', 'int8', 'uint8', 'byte', 'char', 'int16', 'uint16', 'int32', 'uint32', 'int64', 'uint64',
            'float32', 'float64')
"""Base types whose arrays are numpy arrays in rosbags messages (numpy is imported only when one is built,
so that the recorder, which never builds messages, does without it)."""


def _dtype(base: str) -> Any:
    import numpy as np
    return {'bool': np.bool_, 'byte': np.uint8, 'char': np.uint8}.get(base) or getattr(np, base)


def _default(fdef: Any) -> Any:
    kind, spec = fdef
    if kind == Nodetype.NAME:
        return _build(spec, {})
    if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
        inner, size = spec
        n = size if kind == Nodetype.ARRAY else 0
        if inner[0] == Nodetype.NAME:
            return [_build(inner[1], {}) for _ in range(n)]
        base = inner[1][0]
        if base in _NUMERIC:
            import numpy as np
            return np.zeros(n, dtype=_dtype(base))
        return [''] * n
    name = spec[0]
    if name == 'string' or name == 'wstring':
        return ''
    if name == 'bool':
        return False
    return 0.0 if name.startswith('float') else 0


def _build_field(fdef: Any, value: Any) -> Any:
    # fdef is (Nodetype, spec): BASE (name, bound), NAME (msgtype), ARRAY/SEQUENCE ((inner), size)
    kind, spec = fdef
    if kind == Nodetype.NAME:  # a nested message
        return _build(spec, value)
    if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
        inner, _ = spec
        if inner[0] == Nodetype.NAME:
            return [_build(inner[1], v) for v in value]
        base = inner[1][0]
        if base in _NUMERIC:
            import numpy as np
            return np.asarray(value, dtype=_dtype(base))
        return list(value)
    return value


def serialize(msg: Any, msgtype: str) -> bytes:
    """CDR bytes of ``msg``: a typestore dataclass instance or a nested dict of its fields (fields left out
    take their defaults; unknown fields are an error)."""
    name = _require(msgtype)
    return bytes(typestore().serialize_cdr(_build(name, msg), name))


def deserialize(data: bytes | memoryview, msgtype: str) -> Any:
    """The typestore dataclass of CDR bytes ``data``."""
    return typestore().deserialize_cdr(bytes(data), _require(msgtype))
