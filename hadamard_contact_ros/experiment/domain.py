"""A ROS domain of its own for every experiment and test on this machine.

An id is taken by holding an exclusive ``flock`` on ``$TMPDIR/hadamard_contact_ros-domain-<id>.lock`` for
the life of the run, so two runs at once never share a domain (and never see each other's nodes); with
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` nothing leaves the machine either. Ids 1-101 are the ones whose
Fast DDS ports are valid on Linux for many participants per domain.

The lock belongs to the open file, not to the process: every node process of a run inherits the lock's
file descriptor (:attr:`DomainLease.fd`, passed by the supervisor), so the id stays taken until the last
process of the run has exited, whatever killed the runner. :meth:`release` therefore only closes the
runner's descriptor (an explicit unlock would free the id under the nodes still running).
"""

from __future__ import annotations

import fcntl
import os
import random
import tempfile
from pathlib import Path
from typing import IO

FIRST, LAST = 1, 101


def domain_env(domain_id: int, discovery: str, base: dict[str, str] | None = None) -> dict[str, str]:
    """The environment of a run's node processes: ``base`` (default ``os.environ``) in ``domain_id`` with
    ``ROS_AUTOMATIC_DISCOVERY_RANGE=discovery`` (``ROS_STATIC_PEERS``, if set, passes through)."""
    env = dict(os.environ if base is None else base)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = discovery
    env.pop('ROS_LOCALHOST_ONLY', None)
    env.setdefault('RCUTILS_LOGGING_BUFFERED_STREAM', '1')
    env.setdefault('PYTHONUNBUFFERED', '1')
    return env


class DomainLease:
    """Holds a domain id until :meth:`release` (or process exit) and every child given :attr:`fd` exits."""

    _fh: IO[str] | None

    def __init__(self, preferred: int | None = None) -> None:
        ids = list(range(FIRST, LAST + 1))
        random.Random(os.getpid()).shuffle(ids)
        if preferred is not None:
            ids.remove(preferred) if preferred in ids else None
            ids.insert(0, preferred)
        for i in ids:
            path = Path(tempfile.gettempdir()) / f'hadamard_contact_ros-domain-{i}.lock'
            fh = open(path, 'a+')  # noqa: SIM115 - held open for the lease
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                fh.close()
                continue
            self.domain_id, self._fh = i, fh
            return
        raise RuntimeError(f'no free ROS domain id in {FIRST}-{LAST} (all locked by other runs)')

    @property
    def fd(self) -> int:
        """The lock's file descriptor, for children that must hold the id as long as they live."""
        assert self._fh is not None, 'the lease is released'
        return self._fh.fileno()

    def env(self, base: dict[str, str] | None = None) -> dict[str, str]:
        return domain_env(self.domain_id, 'LOCALHOST', base)

    def release(self) -> None:
        fh = getattr(self, '_fh', None)
        if fh is not None:
            fh.close()  # the lock goes with the last descriptor of it (children may hold one)
            self._fh = None

    def __enter__(self) -> DomainLease:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()
