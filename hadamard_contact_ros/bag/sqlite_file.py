"""A rosbag2 sqlite3 storage file (schema version 4, as rosbag2_storage_sqlite3 of Jazzy creates it).

Tables ``schema``, ``metadata``, ``topics`` (with ``offered_qos_profiles`` as the v9 YAML string and
``type_description_hash``), ``message_definitions`` and ``messages``. Messages are inserted inside one
open transaction that :meth:`SqliteFile.flush` commits, so a killed process leaves a database holding
everything up to the last flush (rollback journal: the next opener discards the uncommitted part; readers
that open immutable, like rosbags, see the committed state as long as no commit was cut mid-way). A
commit that fails (the disk is full) is rolled back: the database stays at the last commit, the failure
is an :class:`OSError` (``ENOSPC``) like a failed write of any other file, and the file takes no more
writes (:meth:`SqliteFile.abandon` closes it).
"""

from __future__ import annotations

import errno
import sqlite3
from pathlib import Path

SQLITE_FULL = 13
"""sqlite3.h's result code for a full disk (the ``sqlite3`` module names it from Python 3.11 on)."""

SCHEMA = """
CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);
CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER NOT NULL, metadata TEXT NOT NULL);
CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,
  serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL,
  type_description_hash TEXT NOT NULL);
CREATE TABLE message_definitions(id INTEGER PRIMARY KEY, topic_type TEXT NOT NULL, encoding TEXT NOT NULL,
  encoded_message_definition TEXT NOT NULL, type_description_hash TEXT NOT NULL);
CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, timestamp INTEGER NOT NULL,
  data BLOB NOT NULL);
CREATE INDEX timestamp_idx ON messages (timestamp ASC);
INSERT INTO schema(schema_version, ros_distro) VALUES (4, 'jazzy');
"""


class SqliteFile:
    """One .db3 storage file."""

    def __init__(self, path: Path) -> None:
        self.path = path
        if path.exists():
            raise FileExistsError(path)
        self._conn = sqlite3.connect(str(path), isolation_level=None, check_same_thread=False)
        self._conn.execute('PRAGMA journal_mode=DELETE')
        self._conn.execute('PRAGMA synchronous=NORMAL')
        self._conn.executescript(SCHEMA)
        self._cur = self._conn.cursor()
        self._cur.execute('BEGIN')
        self._bytes = path.stat().st_size
        self.closed = False

    @property
    def size(self) -> int:
        """Approximate file size (bytes written, used for splitting)."""
        return self._bytes

    def add_msgtype(self, msgtype: str, encoding: str, definition: str, type_hash: str) -> None:
        self._cur.execute('INSERT INTO message_definitions (topic_type, encoding, encoded_message_definition,'
                          ' type_description_hash) VALUES (?, ?, ?, ?)', (msgtype, encoding, definition, type_hash))

    def add_topic(self, topic_id: int, name: str, msgtype: str, serialization_format: str, qos: str,
                  type_hash: str) -> None:
        self._cur.execute('INSERT INTO topics VALUES (?, ?, ?, ?, ?, ?)',
                          (topic_id, name, msgtype, serialization_format, qos, type_hash))

    def _failed(self, e: sqlite3.Error) -> OSError:
        """Roll the open transaction back (the database stays at the last commit); the error as an OSError."""
        if self._conn.in_transaction:
            self._conn.rollback()
        full = getattr(e, 'sqlite_errorcode', None) == SQLITE_FULL or 'full' in str(e)
        return OSError(errno.ENOSPC if full else errno.EIO, 'No space left on device' if full else f'sqlite3: {e}')

    def write(self, topic_id: int, timestamp: int, data: bytes | memoryview) -> None:
        try:
            self._cur.execute('INSERT INTO messages (topic_id, timestamp, data) VALUES (?, ?, ?)',
                              (topic_id, timestamp, data))
        except sqlite3.Error as e:  # the page cache spilling to a full disk
            raise self._failed(e) from None
        self._bytes += len(data) + 24

    def flush(self, serialized_metadata: str) -> None:
        if self.closed:
            return
        try:
            self._cur.execute('INSERT OR REPLACE INTO metadata (id, metadata_version, metadata) VALUES (1, 9, ?)',
                              (serialized_metadata,))
            self._cur.execute('COMMIT')
        except sqlite3.Error as e:
            raise self._failed(e) from None
        self._cur.execute('BEGIN')

    def abandon(self) -> None:
        """Close without committing more: the database stays at the last commit."""
        if not self.closed:
            if self._conn.in_transaction:
                self._conn.rollback()
            self._conn.close()
            self.closed = True

    def close(self, serialized_metadata: str) -> None:
        if self.closed:
            return
        self.flush(serialized_metadata)
        self._cur.execute('COMMIT')
        self._conn.close()
        self.closed = True
