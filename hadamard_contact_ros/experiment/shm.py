"""Stale Fast DDS shared-memory files: which they are, and removing them (ROS-free).

Fast DDS keeps its shared-memory transport in ``/dev/shm``, machine-wide:

* a **segment** ``fastrtps_<16 hex>`` per participant, with the lock file ``fastrtps_<16 hex>_el`` that
  its owner holds (``flock``, exclusive) while it lives;
* a **port** ``fastrtps_port<N>`` per listening locator, with ``_el`` (exclusive) or ``_sl`` (shared)
  lock files its readers hold while they live, and the named semaphore ``sem.fastrtps_port<N>_mutex``
  that guards the port's queue.

A file is stale when no live process holds its lock: the kernel drops an ``flock`` when its last holder
exits, however it died. This is the rule of Fast DDS's own ``fastdds shm clean``, plus what it misses: a
process killed in the middle of creating a port leaves a 0-byte port file (or a lone mutex, possibly held
at 0) with no lock file at all, and every later participant that opens that port waits on the mutex
forever. Those are stale too, and a segment without its lock file; nothing younger than ``min_age`` counts
(the creator may not have taken its lock yet). A lock file is tested by taking the exclusive lock without
blocking; a stale group is removed while that lock is held, so no participant can take the port over in
between.
"""

from __future__ import annotations

import fcntl
import os
import re
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

SHM_DIR = Path('/dev/shm')
MIN_AGE = 5.0
"""Seconds every file of a group must have existed before the group can count as stale (a live participant
creates a file and takes its lock within milliseconds)."""

_SEGMENT = re.compile(r'^fastrtps_([0-9a-z]{16})(_el|_sl)?$')
_PORT = re.compile(r'^fastrtps_port(\d{1,5})(_el|_sl)?$')
_MUTEX = re.compile(r'^sem\.fastrtps_port(\d{1,5})_mutex$')


@dataclass
class Group:
    """The files of one segment or port: the data file, its lock files, the port's mutex."""

    key: str
    files: list[str] = field(default_factory=list)
    locks: list[str] = field(default_factory=list)
    data: str | None = None


def groups(names: Iterable[str]) -> dict[str, Group]:
    """Fast DDS files among ``names`` grouped by segment or port (other names are left out)."""
    out: dict[str, Group] = {}
    for name in names:
        m = _SEGMENT.match(name) or _PORT.match(name)
        key = None
        if m is not None:
            key = ('port' if name.startswith('fastrtps_port') else 'segment') + ':' + m.group(1)
        else:
            mm = _MUTEX.match(name)
            if mm is not None:
                key = 'port:' + mm.group(1)
        if key is None:
            continue
        g = out.setdefault(key, Group(key))
        g.files.append(name)
        if name.endswith(('_el', '_sl')):
            g.locks.append(name)
        elif not name.startswith('sem.'):
            g.data = name
    return out


def stale_groups(names: Iterable[str], is_locked: Callable[[str], bool], age: Callable[[str], float],
                 size: Callable[[str], int], min_age: float = MIN_AGE) -> list[Group]:
    """The groups of ``names`` no live process holds.

    Files younger than ``min_age`` s may be in creation (made, lock not taken yet): their group is left.

    * with lock files: stale when none of them ``is_locked`` (Fast DDS's rule);
    * without: stale when, for a port, its data file is missing or empty (a creation cut short; a port written by
      senders only, with no reader yet, has no lock
      either, but its file has its full size);
    * a segment without a lock file older than ``min_age``: stale (only its owner creates one, and locks
      it at once).
    """
    out = []
    for g in groups(names).values():
        if any(age(f) < min_age for f in g.files):
            continue  # may be in creation (file made, lock not taken yet)
        if g.locks:
            if not any(is_locked(f) for f in g.locks):
                out.append(g)
            continue
        if g.key.startswith('segment:') or g.data is None or size(g.data) == 0:
            out.append(g)
    return sorted(out, key=lambda g: g.key)


def is_locked(path: Path) -> bool:
    """Whether some process holds an ``flock`` on ``path`` (an exclusive lock cannot be taken at once)."""
    try:
        with open(path, 'ab') as fh:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return False
    except BlockingIOError:
        return True
    except OSError:
        return True  # cannot tell (not ours to open): leave it alone


def clean(directory: Path = SHM_DIR, min_age: float = MIN_AGE) -> list[str]:
    """Remove the stale Fast DDS files of ``directory`` owned by this user; the names removed.

    Each group's lock files are held exclusively while the group is removed, and tested again under the
    lock, so a participant starting at that moment either sees the files gone or finds the lock taken.
    """
    uid = os.getuid()
    try:
        names = [e.name for e in os.scandir(directory) if e.is_file(follow_symlinks=False)
                 and e.stat(follow_symlinks=False).st_uid == uid]
    except FileNotFoundError:
        return []
    now = time.time()

    def age(name: str) -> float:
        try:
            return now - (directory / name).stat().st_mtime
        except OSError:
            return 0.0

    def size(name: str) -> int:
        try:
            return (directory / name).stat().st_size
        except OSError:
            return 0

    removed = []
    for g in stale_groups(names, lambda n: is_locked(directory / n), age, size, min_age):
        held = []
        try:
            for lock in g.locks:
                fh = open(directory / lock, 'ab')  # noqa: SIM115 - held while the group goes
                held.append(fh)
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            for fh in held:
                fh.close()
            continue  # taken meanwhile: alive
        for name in sorted(g.files, key=lambda n: n in g.locks):  # the lock files last
            try:
                os.unlink(directory / name)
                removed.append(name)
            except FileNotFoundError:
                pass
            except OSError:
                pass
        for fh in held:
            fh.close()
    return removed
