"""A disk that fills up while a bag is written: the flush fails with one clear error naming ``No space left
on device``, and the bag opens as the last successful flush left it, without ``reindex``. On a real small
tmpfs (root mounts it; skipped, saying why, where mounting is refused)."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

from hadamard_contact_ros.bag import BagError, BagWriter, make_qos, read_messages, serialize
from hadamard_contact_ros.bag.reader import bag_info

JS = 'sensor_msgs/msg/JointState'
BATCH = 500
"""Messages per flush: ~40 KB of storage file against ~1 KB of metadata.yaml, so the storage file's write
is the one the full disk refuses (not the metadata's), the case that needed ``reindex``."""


@pytest.fixture
def small_disk(tmp_path):
    """A 192 KiB tmpfs at ``tmp_path/disk``, unmounted afterwards."""
    mnt = tmp_path / 'disk'
    mnt.mkdir()
    r = subprocess.run(['mount', '-t', 'tmpfs', '-o', 'size=192k', 'tmpfs', str(mnt)], capture_output=True,
                       text=True)
    if r.returncode != 0:
        pytest.skip(f'cannot mount a tmpfs here: {r.stderr.strip() or r.returncode}')
    try:
        yield mnt
    finally:
        subprocess.run(['umount', '-l', str(mnt)], check=False)


def _fill(path: Path, storage: str) -> tuple[BagWriter, int, str]:
    """Write and flush until the disk is full; the writer, the messages flushed, the error text."""
    bag = BagWriter(path, storage=storage, chunk_size=4096)
    conn = bag.add_connection('/joint_states', JS, qos=[make_qos(depth=1000)])
    k = 0
    while True:
        for _ in range(BATCH):
            bag.write(conn, k * 1_000_000, serialize({'header': {'stamp': {'sec': 0, 'nanosec': k}},
                                                      'name': ['j'], 'position': [float(k)]}, JS))
            k += 1
        try:
            bag.flush()
        except BagError as e:
            return bag, bag.flushed_message_count, str(e)
        assert k < 1_000_000, 'the disk never filled up'


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_disk_full_bag_opens_as_last_flushed(small_disk, storage):
    path = small_disk / 'bag'
    bag, flushed, error = _fill(path, storage)
    assert 'No space left on device' in error and '\n' not in error, error
    assert f'cannot write {path / ("bag_0." + ("mcap" if storage == "mcap" else "db3"))}' in error, error
    assert flushed > 0
    with pytest.raises(BagError, match='No space left on device'):
        bag.write(bag.connections[0], 0, b'')  # frozen at the last flush
    with pytest.raises(BagError, match='No space left on device'):
        bag.close()  # closes the file as it is and says why once more
    stamps = [msg.header.stamp.nanosec for _, _, _, msg in read_messages(path)]
    # the storage file holds exactly what the last successful flush wrote, in order
    assert stamps == list(range(flushed))
    # metadata.yaml as of that flush, or of the one before when even its own rewrite found no room
    assert flushed - BATCH <= bag_info(path).message_count <= flushed
    assert not [f for f in os.listdir(path) if f.endswith('.tmp')]
