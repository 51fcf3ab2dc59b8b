"""The on-disk metadata of a rosbag2 bag, version 9 (ROS 2 Jazzy), as typed dicts, and its writing.

``metadata.yaml`` holds one mapping ``rosbag2_bagfile_information`` (:class:`BagMetadata`). In version 9
``offered_qos_profiles`` is a YAML *sequence* of :class:`QosDict` with the policies spelled as strings
(``keep_last``, ``reliable``, ``volatile``, ``automatic``; ``unknown`` where the middleware does not
report a policy, as Fast DDS does for a publisher's history) and durations as ``{sec, nsec}``, infinite
being ``{sec: 9223372036, nsec: 854775807}``. Inside the storage files (mcap channel metadata, the sqlite3
``topics`` table) the same sequence is stored as one YAML *string*.

The file is replaced atomically (write a temporary file, then rename), so a reader, or a recorder killed
while updating it, never leaves a half-written metadata.yaml.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, TypedDict

import yaml

from hadamard_contact_ros import files
from hadamard_contact_ros.bag.errors import BagWriteError

VERSION = 9
"""rosbag2 metadata version of Jazzy."""
ROS_DISTRO = 'jazzy'
INFINITE_NS = 2**63 - 1
"""RMW_DURATION_INFINITE in nanoseconds (= sec 9223372036, nsec 854775807)."""

_DUMPER = getattr(yaml, 'CSafeDumper', yaml.SafeDumper)
"""libyaml's emitter where PyYAML has it: the same text as the pure-Python one, 5x faster (a recorder
rewrites the metadata at every flush: 22 ms each time for 11 topics in pure Python, 4 ms with libyaml)."""


def _yaml(data: Any) -> str:
    return yaml.dump(data, Dumper=_DUMPER, default_flow_style=False, sort_keys=False)


class QosTime(TypedDict):
    sec: int
    nsec: int


class QosDict(TypedDict):
    """One offered QoS profile (rosbag2 ``Rosbag2QoS`` YAML encoding, version 9)."""

    history: str
    depth: int
    reliability: str
    durability: str
    deadline: QosTime
    lifespan: QosTime
    liveliness: str
    liveliness_lease_duration: QosTime
    avoid_ros_namespace_conventions: bool


class TopicMetadata(TypedDict):
    name: str
    type: str
    serialization_format: str
    offered_qos_profiles: list[QosDict]
    type_description_hash: str


class TopicWithMessageCount(TypedDict):
    topic_metadata: TopicMetadata
    message_count: int


class Nanoseconds(TypedDict):
    nanoseconds: int


class SinceEpoch(TypedDict):
    nanoseconds_since_epoch: int


class FileInformation(TypedDict):
    path: str
    starting_time: SinceEpoch
    duration: Nanoseconds
    message_count: int


class BagMetadata(TypedDict):
    """``rosbag2_bagfile_information``: the keys rosbag2's ``YAML::convert<BagMetadata>`` reads (v9)."""

    version: int
    storage_identifier: str
    duration: Nanoseconds
    starting_time: SinceEpoch
    message_count: int
    topics_with_message_count: list[TopicWithMessageCount]
    compression_format: str
    compression_mode: str
    relative_file_paths: list[str]
    files: list[FileInformation]
    custom_data: dict[str, str] | None
    ros_distro: str


# rmw enum values (the version <= 8 integer encoding) -> version 9 strings.
_HISTORY = {0: 'system_default', 1: 'keep_last', 2: 'keep_all', 3: 'unknown'}
_RELIABILITY = {0: 'system_default', 1: 'reliable', 2: 'best_effort', 3: 'unknown', 4: 'best_available'}
_DURABILITY = {0: 'system_default', 1: 'transient_local', 2: 'volatile', 3: 'unknown', 4: 'best_available'}
_LIVELINESS = {0: 'system_default', 1: 'automatic', 2: 'manual_by_node', 3: 'manual_by_topic', 4: 'unknown',
               5: 'best_available'}


def qos_time(ns: int | Mapping[str, int]) -> QosTime:
    """``{sec, nsec}`` of a duration in ns (``INFINITE_NS`` -> rmw's infinite) or of a ``{sec, nsec}``."""
    if isinstance(ns, Mapping):
        return {'sec': int(ns['sec']), 'nsec': int(ns['nsec'])}
    ns = min(int(ns), INFINITE_NS)
    return {'sec': ns // 1_000_000_000, 'nsec': ns % 1_000_000_000}


def _policy(value: Any, table: dict[int, str], key: str) -> str:
    if isinstance(value, bool):
        raise BagWriteError(f'QoS {key}={value!r}: expected one of {sorted(set(table.values()))}')
    if isinstance(value, int):
        if value not in table:
            raise BagWriteError(f'QoS {key}={value}: expected an rmw value {sorted(table)}')
        return table[value]
    text = str(getattr(value, 'name', value)).lower()
    if text not in table.values():
        raise BagWriteError(f'QoS {key}={value!r}: expected one of {sorted(set(table.values()))}')
    return text


def make_qos(history: str | int = 'keep_last', depth: int = 10, reliability: str | int = 'reliable',
             durability: str | int = 'volatile', deadline: int | Mapping[str, int] = INFINITE_NS,
             lifespan: int | Mapping[str, int] = INFINITE_NS, liveliness: str | int = 'automatic',
             liveliness_lease_duration: int | Mapping[str, int] = INFINITE_NS,
             avoid_ros_namespace_conventions: bool = False) -> QosDict:
    """A checked :class:`QosDict`; durations in ns or ``{sec, nsec}``; policies as names or rmw ints."""
    return {
        'history': _policy(history, _HISTORY, 'history'),
        'depth': int(depth),
        'reliability': _policy(reliability, _RELIABILITY, 'reliability'),
        'durability': _policy(durability, _DURABILITY, 'durability'),
        'deadline': qos_time(deadline),
        'lifespan': qos_time(lifespan),
        'liveliness': _policy(liveliness, _LIVELINESS, 'liveliness'),
        'liveliness_lease_duration': qos_time(liveliness_lease_duration),
        'avoid_ros_namespace_conventions': bool(avoid_ros_namespace_conventions),
    }


def normalize_qos(profiles: Sequence[Mapping[str, Any]] | None) -> list[QosDict]:
    """Check and normalize offered profiles given as dicts (v8 ints or v9 strings) to v9 dicts."""
    out: list[QosDict] = []
    for i, p in enumerate(profiles or ()):
        if not isinstance(p, Mapping):
            raise BagWriteError(f'offered QoS profile #{i} is {type(p).__name__}; give a dict with keys '
                                f'{", ".join(QosDict.__annotations__)}')
        unknown = set(p) - set(QosDict.__annotations__)
        if unknown:
            raise BagWriteError(f'offered QoS profile #{i}: unknown key(s) {sorted(unknown)}; keys are '
                                f'{", ".join(QosDict.__annotations__)}')
        out.append(make_qos(**p))
    return out


def qos_string(profiles: Sequence[QosDict]) -> str:
    """The YAML string form stored in mcap channel metadata and the sqlite3 topics table."""
    return _yaml(list(profiles)).strip() if profiles else '[]'


def dump(meta: BagMetadata) -> str:
    """metadata.yaml text."""
    return _yaml({'rosbag2_bagfile_information': meta})


def dump_inner(meta: BagMetadata) -> str:
    """The serialized metadata that rosbag2 also stores inside the storage file (without the top key)."""
    return _yaml(meta)


def write_atomic(path: Path, text: str) -> None:
    """Replace ``path`` with ``text`` so that a reader sees the old or the new file, never a part
    (:func:`hadamard_contact_ros.files.write_atomic`), failing with :class:`BagWriteError`."""
    try:
        files.write_atomic(path, text)
    except OSError as e:
        raise BagWriteError(f'cannot write {path}: {e.strerror}; check free space and permissions') from None
