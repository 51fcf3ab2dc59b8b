"""A node process ends when the runner that started it is gone, whatever killed the runner.

The runner's supervisor gives each child the read end of a pipe whose write end only the runner holds
(``$HCR_LIFELINE_FD``). :func:`watch` reads it on a daemon thread: end-of-file means the runner is gone
(exit, crash, SIGKILL: the kernel closes its descriptors). The node then gets SIGTERM, which it takes like
SIGINT (drain, acknowledge, close), unless the kernel sent it already (``PR_SET_PDEATHSIG``, announced in
``$HCR_PDEATHSIG``); if it is still there :data:`GRACE` s later, SIGKILL. Without the variable (a node
started by hand) nothing is watched.
"""

from __future__ import annotations

import os
import signal
import threading
import time

ENV_FD = 'HCR_LIFELINE_FD'
ENV_PDEATHSIG = 'HCR_PDEATHSIG'
GRACE = 10.0
"""Seconds a node may take to stop on its own once its runner is gone."""


def watch(env: dict[str, str] | None = None) -> threading.Thread | None:
    """Start the watcher if the environment names a lifeline; the thread, or None."""
    env = os.environ if env is None else env
    try:
        fd = int(env[ENV_FD])
        os.fstat(fd)
    except (KeyError, ValueError, OSError):
        return None
    signalled = ENV_PDEATHSIG in env
    t = threading.Thread(target=_wait, args=(fd, signalled), name='lifeline', daemon=True)
    t.start()
    return t


def _wait(fd: int, signalled: bool) -> None:
    try:
        while os.read(fd, 1):
            pass
    except OSError:
        pass
    if not signalled:
        os.kill(os.getpid(), signal.SIGTERM)
    time.sleep(GRACE)
    os.kill(os.getpid(), signal.SIGKILL)
