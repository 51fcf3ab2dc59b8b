"""Bag tooling: rosbag2 (metadata version 9, Jazzy) bags written and read with rosbags, without ROS.

* :mod:`.writer`: :class:`BagWriter` ``(path, storage='mcap'|'sqlite3', compression=None|'zstd', ...)`` with
  ``add_connection(topic, msgtype, qos=None, type_hash=None) -> Connection``,
  ``write(conn, timestamp_ns, data)`` (raw CDR), ``flush()``, ``close()``; a context manager.
* :mod:`.reader`: :func:`open_bag`, :func:`read_messages`, :func:`bag_info`.
* :mod:`.typestore`: :func:`serialize`, :func:`deserialize`, :func:`type_hash` (RIHS01),
  :func:`message_definition`, via ``get_typestore(Stores.ROS2_JAZZY)``.
* :mod:`.metadata`: the typed dicts of metadata.yaml and :func:`make_qos` for offered QoS profiles.
* :mod:`.reindex`: ``reindex(bag, out=None)`` rebuilds the readable part of a damaged bag into a new one
  (``python -m hadamard_contact_ros.bag.reindex BAG [OUT]``).
* :mod:`.info`: ``python -m hadamard_contact_ros.bag.info BAG`` prints what ``ros2 bag info`` shows.
* Nodes (need rclpy): ``recorder_node`` (``bag_recorder``) and ``player_node`` (``bag_player``).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from hadamard_contact_ros.bag.enums import Compression, CompressionMode, Storage
from hadamard_contact_ros.bag.errors import (
    BagCorruptError,
    BagError,
    BagExistsError,
    BagNotFoundError,
    BagWriteError,
    MessageDecodeError,
    NotABagError,
    UnknownStorageError,
    UnknownTypeError,
)

if TYPE_CHECKING:
    from hadamard_contact_ros.bag.metadata import make_qos
    from hadamard_contact_ros.bag.reader import BagInfo, BagReader, TopicInfo, bag_info, open_bag, read_messages
    from hadamard_contact_ros.bag.typestore import deserialize, message_definition, serialize, type_hash
    from hadamard_contact_ros.bag.writer import BagWriter, Connection

# Imported on first use: a process that needs one part (the recorder: the writer) does not load the
# others (the reader brings numpy and rosbags' whole rosbag2 package: 13 MB of the recorder's memory).
_LAZY = {'make_qos': 'metadata', 'BagInfo': 'reader', 'BagReader': 'reader', 'TopicInfo': 'reader',
         'bag_info': 'reader', 'open_bag': 'reader', 'read_messages': 'reader', 'deserialize': 'typestore',
         'message_definition': 'typestore', 'serialize': 'typestore', 'type_hash': 'typestore',
         'BagWriter': 'writer', 'Connection': 'writer'}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    value = getattr(importlib.import_module(f'{__name__}.{module}'), name)
    globals()[name] = value
    return value


__all__ = ['BagCorruptError', 'BagError', 'BagExistsError', 'BagInfo', 'BagNotFoundError', 'BagReader',
           'BagWriteError', 'BagWriter', 'Compression', 'CompressionMode', 'Connection', 'MessageDecodeError',
           'NotABagError',
           'Storage', 'TopicInfo', 'UnknownStorageError', 'UnknownTypeError', 'bag_info', 'deserialize',
           'make_qos', 'message_definition', 'open_bag', 'read_messages', 'serialize', 'type_hash']
