"""A node process ends when the runner that started it is gone, whatever killed the runner.

The runner's supervisor gives each child the read end of a pipe whose write end only the runner holds
(``$HCR_LIFELINE_FD``). :func:`watch` reads it on a daemon thread: end-of-file means the runner is gone
(exit, crash, SIGKILL: the kernel closes its descriptors). The node then gets SIGTERM, which it takes like
SIGINT (drain, acknowledge, close), unless the kernel sent it already; if it is still there :data:`GRACE` s
later, SIGKILL. Without the variable (a node started by hand) nothing is watched.

``$HCR_PDEATHSIG`` (the runner's pid, set when the runner forked from its main thread) asks for
``PR_SET_PDEATHSIG`` = SIGTERM: the kernel signals the node when that thread, i.e. the runner, ends. The
supervisor sets it between fork and exec when it can do so safely (no other thread in the runner), and
:func:`watch` sets it again in any case; if the runner is gone already by then, the node signals itself.
"""

from __future__ import annotations

import ctypes
import os
import signal
import stat
import threading
import time
from collections.abc import Mapping

ENV_FD = 'HCR_LIFELINE_FD'
ENV_PDEATHSIG = 'HCR_PDEATHSIG'
GRACE = 10.0
"""Seconds a node may take to stop on its own once its runner is gone."""


PR_SET_PDEATHSIG = 1


def die_with_parent(parent: int) -> None:
    """SIGTERM to this process when the thread that forked it ends; at once if ``parent`` is gone already."""
    ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
    if os.getppid() != parent:
        os.kill(os.getpid(), signal.SIGTERM)


def watch(env: Mapping[str, str] | None = None) -> threading.Thread | None:
    """Ask for the parent-death signal if the environment says so, and start the watcher if it names a
    lifeline; the watcher thread, or None."""
    env = os.environ if env is None else env
    parent = env.get(ENV_PDEATHSIG, '')
    if parent.isdigit():
        die_with_parent(int(parent))
    try:
        fd = int(env[ENV_FD])
        if not stat.S_ISFIFO(os.fstat(fd).st_mode):
            return None  # not the runner's pipe (the variable came through some other process's environment)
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
