"""Rebuild a damaged bag into a new, complete one: ``reindex(BAG, OUT)``, or
``python -m hadamard_contact_ros.bag.reindex BAG [OUT]`` (OUT defaults to ``BAG_reindexed``).

For a bag whose files were cut short (a recorder killed while flushing, a full disk, a copy that stopped)
or whose metadata.yaml is missing or stale. The storage files are read tolerantly, without metadata.yaml:

* ``.mcap``: records are walked front to back (the ``mcap`` package's stream reader); every chunk that is
  complete and whose CRC matches is kept, reading stops at the first damaged or missing record. Schemas
  and channels give the connections (type, definition, ``offered_qos_profiles`` and ``topic_type_hash``
  from the channel metadata).
* ``.db3``: opened normally, so SQLite rolls back a transaction that was cut (a hot journal), then read
  whole (``.db3.zstd`` is decompressed first).

Everything is written to OUT with :class:`~.writer.BagWriter` (same storage, no compression), so OUT has a
fresh metadata.yaml and opens everywhere. The original bag is left untouched. Like ``ros2 bag reindex``,
but it rewrites the data instead of trusting damaged indexes.
"""

from __future__ import annotations

import sqlite3
import struct
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import yaml

from hadamard_contact_ros.bag.errors import BagError, BagNotFoundError, NotABagError
from hadamard_contact_ros.bag.reader import BagInfo, bag_info
from hadamard_contact_ros.bag.writer import BagWriter, Connection

if sys.version_info >= (3, 14):
    from compression import zstd
else:  # pragma: no cover
    from backports import zstd

MAGIC = b'\x89MCAP0\r\n'


@dataclass
class _Topic:
    topic: str
    msgtype: str
    msgdef: str
    qos: list[dict]
    type_hash: str
    encoding: str = 'cdr'


def _mcap_messages(path: Path, topics: dict[tuple[str, int], _Topic]) -> Iterator[tuple[_Topic, int, bytes]]:
    """Messages of every complete chunk of ``path`` (and loose messages), stopping at the first damage.

    The records come from the ``mcap`` package's stream reader, which checks each chunk's CRC before it
    hands out the chunk's records (all of a chunk or nothing); a record cut short or damaged ends the read."""
    from mcap.exceptions import McapError
    from mcap.records import Channel, DataEnd, Footer, Message, Schema
    from mcap.stream_reader import StreamReader

    with open(path, 'rb') as f:
        if f.read(len(MAGIC)) != MAGIC:
            raise NotABagError(f'{path} is not an MCAP file (bad magic)')
        f.seek(0)
        records = StreamReader(f, validate_crcs=True).records
        schemas: dict[int, tuple[str, str]] = {}
        key = path.name
        while True:
            try:
                record = next(records)
            except StopIteration:
                return
            except (McapError, ValueError, EOFError, struct.error, UnicodeDecodeError, OSError):
                return  # damaged or cut short: keep what came before
            if isinstance(record, Schema):
                schemas[record.id] = (record.name, record.data.decode(errors='replace'))
            elif isinstance(record, Channel):
                name, msgdef = schemas.get(record.schema_id, ('', ''))
                try:
                    qos = yaml.safe_load(record.metadata.get('offered_qos_profiles') or '[]') or []
                except yaml.YAMLError:
                    qos = []
                topics[(key, record.id)] = _Topic(record.topic, name, msgdef, qos,
                                                  record.metadata.get('topic_type_hash', ''),
                                                  record.message_encoding)
            elif isinstance(record, Message):
                t = topics.get((key, record.channel_id))
                if t is not None:
                    yield t, record.log_time, record.data
            elif isinstance(record, (DataEnd, Footer)):
                return


def _db3_messages(path: Path, topics: dict[tuple[str, int], _Topic]) -> Iterator[tuple[_Topic, int, bytes]]:
    with tempfile.TemporaryDirectory() as tmp:
        db = path
        if path.suffix == '.zstd':
            db = Path(tmp) / path.stem
            with zstd.open(path, 'rb') as fin, open(db, 'wb') as fout:
                fout.write(fin.read())
        conn = sqlite3.connect(str(db))  # not immutable: a cut transaction is rolled back
        try:
            defs = {r[0]: r[1] for r in conn.execute('SELECT topic_type, encoded_message_definition '
                                                      'FROM message_definitions')}
            for tid, name, msgtype, fmt, qos, thash in conn.execute(
                    'SELECT id, name, type, serialization_format, offered_qos_profiles, type_description_hash '
                    'FROM topics'):
                topics[(path.name, tid)] = _Topic(name, msgtype, defs.get(msgtype, ''), yaml.safe_load(qos or '[]')
                                                  or [], thash, fmt)
            for tid, t, blob in conn.execute('SELECT topic_id, timestamp, data FROM messages ORDER BY id'):
                if (path.name, tid) in topics:
                    yield topics[(path.name, tid)], t, bytes(blob)
        except sqlite3.DatabaseError as e:
            raise BagError(f'{path}: the database is damaged beyond reading ({e})') from None
        finally:
            conn.close()


def _message_compression(bag: Path) -> bool:
    try:
        meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
        return str(meta.get('compression_mode', '')).upper() == 'MESSAGE'
    except Exception:  # noqa: BLE001 - no usable metadata: assume no message compression
        return False


def _order(p: Path) -> tuple[int, str]:
    stem = p.name.split('.')[0]
    idx = stem.rsplit('_', 1)[-1]
    return (int(idx) if idx.isdigit() else 0, p.name)


def reindex(bag: str | Path, out: str | Path | None = None) -> BagInfo:
    """Rewrite the readable part of ``bag`` into ``out`` (default ``<bag>_reindexed``); returns its info."""
    bag = Path(bag)
    if not bag.is_dir():
        raise BagNotFoundError(f'bag directory {bag} does not exist') if not bag.exists() else \
            NotABagError(f'{bag} is not a bag directory')
    files = sorted([p for p in bag.iterdir() if p.name.endswith(('.mcap', '.db3', '.db3.zstd'))], key=_order)
    if not files:
        raise NotABagError(f'{bag} holds no .mcap or .db3 file to reindex')
    storage = 'mcap' if files[0].suffix == '.mcap' else 'sqlite3'
    out = Path(out) if out is not None else bag.with_name(bag.name + '_reindexed')
    decompress = _message_compression(bag)
    topics: dict[tuple[str, int], _Topic] = {}
    conns: dict[str, Connection] = {}
    with BagWriter(out, storage) as writer:
        for f in files:
            source = _mcap_messages(f, topics) if f.suffix == '.mcap' else _db3_messages(f, topics)
            for t, stamp, data in source:
                conn = conns.get(t.topic)
                if conn is None:
                    conn = conns[t.topic] = writer.add_connection(
                        t.topic, t.msgtype, qos=t.qos, type_hash=t.type_hash or None, msgdef=t.msgdef or None,
                        serialization_format=t.encoding)
                writer.write(conn, stamp, zstd.decompress(data) if decompress else data)
    return bag_info(out)


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if not 1 <= len(args) <= 2:
        print('usage: python -m hadamard_contact_ros.bag.reindex BAG [OUT]', file=sys.stderr)
        return 2
    try:
        info = reindex(*args)
    except BagError as e:
        print(f'reindex: {e}', file=sys.stderr)
        return 1
    print(f'reindexed {info.message_count} messages on {len(info.topics)} topics to {info.path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
