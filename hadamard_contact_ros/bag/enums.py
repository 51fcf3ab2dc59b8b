"""Storage plugins and compression choices, spelled as rosbag2 spells them in metadata.yaml."""

from __future__ import annotations

from enum import Enum


class Storage(str, Enum):
    """``storage_identifier`` of metadata.yaml; the value is also the CLI/parameter spelling."""

    MCAP = 'mcap'
    SQLITE3 = 'sqlite3'

    @property
    def extension(self) -> str:
        """File extension of one storage file (rosbag2 names them ``<bag>_<index><ext>``)."""
        return '.mcap' if self is Storage.MCAP else '.db3'


class Compression(str, Enum):
    """``compression_format``: the compressor. Only zstd exists in rosbag2."""

    NONE = ''
    ZSTD = 'zstd'


class CompressionMode(str, Enum):
    """Where compression applies.

    * ``chunk``: mcap chunk compression, inside the storage file. rosbag2 records this as no compression
      in metadata.yaml (``compression_mode: ''``), because any mcap reader decompresses chunks itself.
    * ``message``: each message's bytes (sqlite3 only; rosbag2's mcap plugin refuses message mode).
    * ``file``: each finished storage file is compressed whole to ``<file>.zstd`` (sqlite3 here).
    """

    NONE = ''
    CHUNK = 'chunk'
    MESSAGE = 'message'
    FILE = 'file'
