"""Which Fast DDS shared-memory files are stale, and their removal, on a directory of the test's own with
real ``flock`` holders (child processes), no ROS needed."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

from hadamard_contact_ros.experiment.shm import clean, groups, stale_groups

SEG = 'fastrtps_0123456789abcdef'
PORT = 'fastrtps_port7411'
MUTEX = 'sem.fastrtps_port7411_mutex'

HOLDER = """
import fcntl, sys
fhs = []
for path in sys.argv[1:]:
    fh = open(path, 'ab'); fcntl.flock(fh, fcntl.LOCK_SH if path.endswith('_sl') else fcntl.LOCK_EX); fhs.append(fh)
print('held', flush=True)
sys.stdin.read()
"""


def _hold(*paths):
    p = subprocess.Popen([sys.executable, '-c', HOLDER, *map(str, paths)], stdin=subprocess.PIPE,
                         stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == 'held'
    return p


def _files(d, *names, size=64, age=100.0):
    t = time.time() - age
    for n in names:
        (d / n).write_bytes(b'\0' * (0 if n.endswith(('_el', '_sl')) else size))
        os.utime(d / n, (t, t))


def test_grouping_by_segment_and_port():
    g = groups([SEG, SEG + '_el', PORT, PORT + '_el', PORT + '_sl', MUTEX, 'other', 'fastrtps_short'])
    assert sorted(g) == ['port:7411', 'segment:0123456789abcdef']
    assert sorted(g['port:7411'].files) == sorted([PORT, PORT + '_el', PORT + '_sl', MUTEX])
    assert g['port:7411'].data == PORT and sorted(g['port:7411'].locks) == [PORT + '_el', PORT + '_sl']


def test_the_rules_without_the_file_system():
    names = [SEG, SEG + '_el', PORT, PORT + '_sl', MUTEX, 'fastrtps_port9000', 'sem.fastrtps_port9001_mutex',
             'fastrtps_port9002', 'fastrtps_fedcba9876543210']
    sizes = {'fastrtps_port9000': 0, 'fastrtps_port9002': 52400}

    def stale(locked, age=100.0):
        return [g.key for g in stale_groups(names, lambda n: n in locked, lambda n: age,
                                            lambda n: sizes.get(n, 64))]
    # Nothing locked: both lock-file groups, the 0-byte port, the lone mutex, the lock-less segment.
    assert stale(set()) == ['port:7411', 'port:9000', 'port:9001', 'segment:0123456789abcdef',
                            'segment:fedcba9876543210']
    # A full-size port with no lock (senders only) is never stale; a held lock keeps its group.
    assert stale({SEG + '_el', PORT + '_sl'}) == ['port:9000', 'port:9001', 'segment:fedcba9876543210']
    # Young files may be in creation (lock not taken yet): kept.
    assert stale(set(), age=1.0) == []


def test_clean_removes_exactly_what_no_live_process_holds(tmp_path):
    _files(tmp_path, SEG, SEG + '_el', PORT, PORT + '_el', MUTEX, 'fastrtps_aaaaaaaaaaaaaaaa',
           'fastrtps_aaaaaaaaaaaaaaaa_el', 'unrelated')
    holder = _hold(tmp_path / (SEG + '_el'), tmp_path / (PORT + '_el'))
    try:
        removed = clean(tmp_path, min_age=10.0)
        assert sorted(removed) == ['fastrtps_aaaaaaaaaaaaaaaa', 'fastrtps_aaaaaaaaaaaaaaaa_el']
        assert clean(tmp_path) == []
    finally:
        holder.send_signal(signal.SIGKILL)  # dies holding its locks: the kernel drops them
        holder.wait()
    assert sorted(clean(tmp_path)) == sorted([SEG, SEG + '_el', PORT, PORT + '_el', MUTEX])
    assert sorted(p.name for p in tmp_path.iterdir()) == ['unrelated']


def test_a_shared_lock_keeps_a_port_and_a_cut_short_creation_goes(tmp_path):
    _files(tmp_path, PORT, PORT + '_sl', MUTEX)
    _files(tmp_path, 'fastrtps_port9000', size=0)
    _files(tmp_path, 'sem.fastrtps_port9000_mutex')
    holder = _hold(tmp_path / (PORT + '_sl'))
    try:
        assert sorted(clean(tmp_path)) == ['fastrtps_port9000', 'sem.fastrtps_port9000_mutex']
        assert (tmp_path / PORT).exists() and (tmp_path / MUTEX).exists()
    finally:
        holder.stdin.close()
        holder.wait()


def test_young_files_without_a_lock_are_left(tmp_path):
    _files(tmp_path, 'fastrtps_port9000', size=0, age=0.0)
    assert clean(tmp_path, min_age=10.0) == []
    assert clean(tmp_path, min_age=0.0) == ['fastrtps_port9000']
