"""reindex: a bag cut short, or one whose metadata.yaml is gone, is rebuilt into a complete bag."""

from __future__ import annotations

from pathlib import Path

import pytest
from test_bag_library import write_sample

from hadamard_contact_ros.bag import BagCorruptError, NotABagError, read_messages
from hadamard_contact_ros.bag.reindex import main, reindex


def velocities(path: Path, topic: str = '/master/state') -> list[float]:
    return [m.velocity[0] for t, _, _, m in read_messages(path) if t == topic]


def test_mcap_cut_inside_a_chunk(tmp_path: Path) -> None:
    write_sample(tmp_path / 'run', n=3000, chunk_size=16 * 1024)
    f = tmp_path / 'run' / 'run_0.mcap'
    whole = f.read_bytes()
    f.write_bytes(whole[: int(len(whole) * 0.6)])  # as if the disk filled up mid-write
    with pytest.raises(BagCorruptError):
        list(read_messages(tmp_path / 'run'))
    info = reindex(tmp_path / 'run')
    assert info.path == tmp_path / 'run_reindexed'
    got = velocities(info.path)
    assert 1000 < len(got) < 3000
    assert got == [float(i) for i in range(len(got))]  # every complete chunk, in order, nothing invented
    assert info.topics['/master/state'].offered_qos_profiles[0]['depth'] == 1000  # from channel metadata
    assert info.message_count == len(list(read_messages(info.path)))


def test_mcap_with_a_torn_tail_keeps_every_chunk(tmp_path: Path) -> None:
    """A kill inside a flush's write: new chunks are on disk but the summary behind them is garbage."""
    write_sample(tmp_path / 'run', n=500)
    f = tmp_path / 'run' / 'run_0.mcap'
    from mcap.reader import SeekingReader
    with open(f, 'rb') as s:
        tail = SeekingReader(s).get_summary().metadata_indexes[0].offset  # the tail starts at this record
    data = bytearray(f.read_bytes())
    data[tail + 20:] = b'\xff' * (len(data) - tail - 20)
    f.write_bytes(bytes(data))
    with pytest.raises(BagCorruptError):
        list(read_messages(tmp_path / 'run'))
    info = reindex(tmp_path / 'run', tmp_path / 'fixed')
    assert info.message_count == 1000 and velocities(tmp_path / 'fixed') == [float(i) for i in range(500)]


def test_sqlite3_without_metadata_and_with_message_compression(tmp_path: Path) -> None:
    write_sample(tmp_path / 'db', n=200, storage='sqlite3', compression='zstd', compression_mode='message')
    assert main([str(tmp_path / 'db'), str(tmp_path / 'kept')]) == 0  # with metadata: MESSAGE mode known
    assert velocities(tmp_path / 'kept') == [float(i) for i in range(200)]
    write_sample(tmp_path / 'plain', n=200, storage='sqlite3', max_bag_duration_ns=50_000_000)
    (tmp_path / 'plain' / 'metadata.yaml').unlink()
    info = reindex(tmp_path / 'plain')
    assert info.storage == 'sqlite3' and info.message_count == 400
    assert velocities(info.path) == [float(i) for i in range(200)]  # split files read in order


def test_reindex_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / 'empty').mkdir()
    with pytest.raises(NotABagError, match='no .mcap or .db3'):
        reindex(tmp_path / 'empty')
    assert main([str(tmp_path / 'missing')]) == 1
    assert capsys.readouterr().err.startswith('reindex: bag directory')
