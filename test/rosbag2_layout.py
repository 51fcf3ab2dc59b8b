"""A bag as ``ros2 bag record`` (Jazzy, mcap storage) writes one, made with the ``rosbags`` library, as a
test fixture for the package's readers. What rosbag2 does, from its sources (branch ``jazzy``):

* ``rosbag2_transport/src/rosbag2_transport/recorder.cpp``: each message is written with
  ``received_timestamp`` (bag time = receipt time on the wall clock, ns since the epoch) and
  ``source_timestamp`` (the publisher's send time); the offered QoS profiles are the publishers'
  (``get_publishers_info_by_topic``: Fast DDS reports no history, so ``history: unknown``, ``depth: 0``).
* ``rosbag2_storage_mcap/src/mcap_storage.cpp``: profile ``ros2``; one schema per type (``ros2msg``, the
  concatenated definition); channel metadata ``offered_qos_profiles`` (the v9 YAML string) and
  ``topic_type_hash`` (RIHS01); messages with ``sequence = 0``, ``logTime`` = receipt, ``publishTime`` =
  send; a metadata record ``rosbag2`` holding only ``serialized_metadata`` (``ros_distro`` inside it).
* ``rosbag2_storage/include/rosbag2_storage/yaml.hpp``: metadata.yaml keys in the order ``version,
  storage_identifier, duration, starting_time, message_count, topics_with_message_count,
  compression_format, compression_mode, relative_file_paths, files, custom_data, ros_distro``; topics as
  ``name, type, serialization_format, offered_qos_profiles`` (v9: a YAML sequence), ``type_description_hash``.

``rosbags`` writes the same container; :class:`Rosbag2Writer` adds what it leaves out (the type hash in
the channel metadata, the send time, rosbag2's key order and ``ros_distro: jazzy``).
"""

from __future__ import annotations

from io import BytesIO
from pathlib import Path
from typing import Any

import yaml
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.metadata import parse_qos
from rosbags.rosbag2.storage_mcap import (
    Channel,
    McapWriter,
    write_channel,
    write_record,
    write_string,
    write_uint16,
    write_uint32,
    write_uint64,
)
from rosbags.typesys import Stores, get_typestore

INFINITE = {'sec': 9223372036, 'nsec': 854775807}
METADATA_KEYS = ('version', 'storage_identifier', 'duration', 'starting_time', 'message_count',
                 'topics_with_message_count', 'compression_format', 'compression_mode', 'relative_file_paths',
                 'files', 'custom_data', 'ros_distro')


def offered(durability: str) -> dict[str, Any]:
    """A reliable publisher's profile as rmw_fastrtps reports it to the recorder."""
    return {'history': 'unknown', 'depth': 0, 'reliability': 'reliable', 'durability': durability,
            'deadline': dict(INFINITE), 'lifespan': dict(INFINITE), 'liveliness': 'automatic',
            'liveliness_lease_duration': dict(INFINITE), 'avoid_ros_namespace_conventions': False}


class Rosbag2McapStorage(McapWriter):
    """rosbags' mcap storage with rosbag2_storage_mcap's channel metadata and message times."""

    send_time: int | None = None
    """Set before each write: the message's publishTime (its source timestamp)."""

    def add_connection(self, connection: Any, offered_qos_profiles: str) -> None:
        metadata = BytesIO()
        for key, value in (('offered_qos_profiles', offered_qos_profiles), ('topic_type_hash', connection.digest)):
            write_string(metadata, key)
            write_string(metadata, value)
        self.channels.append(Channel(connection.id, connection.msgtype, connection.topic,
                                     connection.ext.serialization_format, metadata.getvalue()))
        self.channel_stats[connection.id] = 0
        write_channel(self.chunk.bio, self.channels[-1], self.schemas)

    def write(self, connection: Any, timestamp: int, data: bytes | memoryview) -> None:
        self.message_start_time = min(timestamp, self.message_start_time)
        self.message_end_time = max(timestamp, self.message_end_time)
        self.channel_stats[connection.id] += 1
        self.chunk.message_start_time = min(timestamp, self.chunk.message_start_time)
        self.chunk.message_end_time = max(timestamp, self.chunk.message_end_time)
        self.chunk.msgs[connection.id].append((timestamp, self.chunk.bio.tell()))
        rec = BytesIO()
        write_uint16(rec, connection.id)
        write_uint32(rec, 0)                                   # rosbag2: sequence 0
        write_uint64(rec, timestamp)                           # logTime: receipt
        write_uint64(rec, self.send_time if self.send_time is not None else timestamp)  # publishTime: send
        rec.write(data)
        write_record(self.chunk.bio, 0x05, rec)
        if self.chunk.bio.tell() > 2**20:
            self.close_chunk()

    def close(self, version: int, metadata: str) -> None:
        super().close(version, _dump(_as_rosbag2(yaml.safe_load(metadata))))


TOPIC_KEYS = ('name', 'type', 'serialization_format', 'offered_qos_profiles', 'type_description_hash')
QOS_KEYS = ('history', 'depth', 'reliability', 'durability', 'deadline', 'lifespan', 'liveliness',
            'liveliness_lease_duration', 'avoid_ros_namespace_conventions')
FILE_KEYS = ('path', 'starting_time', 'duration', 'message_count')


def _ordered(d: dict[str, Any], keys: tuple[str, ...]) -> dict[str, Any]:
    return {k: d[k] for k in keys}


def _as_rosbag2(meta: dict[str, Any]) -> dict[str, Any]:
    """rosbags' metadata in rosbag2's key order (yaml.hpp's encoders), ``ros_distro: jazzy``."""
    meta = {**meta, 'ros_distro': 'jazzy'}
    topics = []
    for t in meta['topics_with_message_count']:
        tm = dict(t['topic_metadata'])
        tm['offered_qos_profiles'] = [_ordered(q, QOS_KEYS) for q in tm['offered_qos_profiles']]
        topics.append({'topic_metadata': _ordered(tm, TOPIC_KEYS), 'message_count': t['message_count']})
    meta['topics_with_message_count'] = topics
    meta['files'] = [_ordered(f, FILE_KEYS) for f in meta['files']]
    return _ordered(meta, METADATA_KEYS)


def _dump(doc: Any) -> str:
    """YAML in the given key order (as yaml-cpp emits rosbag2's nodes)."""
    return yaml.safe_dump(doc, default_flow_style=False, sort_keys=False)


class Rosbag2Writer(Writer):
    """``rosbags.rosbag2.Writer`` (version 9, mcap) writing rosbag2's layout (see the module doc)."""

    STORAGE_PLUGINS = {StoragePlugin.MCAP: Rosbag2McapStorage}

    def __init__(self, path: Path) -> None:
        super().__init__(path, version=9, storage_plugin=StoragePlugin.MCAP)

    def write_sent(self, connection: Any, received: int, sent: int, data: bytes) -> None:
        assert isinstance(self.storage, Rosbag2McapStorage)
        self.storage.send_time = sent
        self.write(connection, received, data)

    def close(self) -> None:
        super().close()
        doc = yaml.safe_load(self.metapath.read_text())
        self.metapath.write_text(_dump({'rosbag2_bagfile_information':
                                        _as_rosbag2(doc['rosbag2_bagfile_information'])}))


def write_recorded_bag(path: Path, messages: list[tuple[int, str, str, bytes]], qos: dict[str, str],
                       wall0_ns: int = 1_765_000_000_000_000_000, latency_ns: int = 150_000) -> Path:
    """``messages`` = ``(send time offset ns, topic, msgtype, cdr)`` in publication order, recorded as
    ``ros2 bag record`` does: bag time = receipt time on the wall clock (``wall0_ns`` + send offset +
    ``latency_ns`` + a deterministic jitter that keeps the order), each topic's offered profile with the
    durability ``qos[topic]``."""
    store = get_typestore(Stores.ROS2_JAZZY)
    with_hash = {t for _, t, _, _ in messages}
    writer = Rosbag2Writer(path)
    writer.open()
    conns = {}
    for _, topic, msgtype, _ in messages:
        if topic not in conns:
            conns[topic] = writer.add_connection(
                topic, msgtype, typestore=store, rihs01=store.hash_rihs01(msgtype),
                offered_qos_profiles=parse_qos([offered(qos.get(topic, 'volatile'))]))
    assert set(conns) == with_hash
    last = 0
    for i, (sent, topic, _, data) in enumerate(messages):
        received = max(last + 1, wall0_ns + sent + latency_ns + (i * 7919) % 40_000)
        writer.write_sent(conns[topic], received, wall0_ns + sent, data)
        last = received
    writer.close()
    return path
