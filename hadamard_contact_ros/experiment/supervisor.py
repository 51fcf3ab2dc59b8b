"""Start node processes, watch them, stop them by PID: SIGINT first, SIGKILL last.

A :class:`Supervisor` owns every process it starts (each in its own process group, so a node's children
go with it) and leaves none behind: :meth:`~Supervisor.stop_all` runs on exit, on error and on
SIGINT/SIGTERM/SIGHUP of the experiment itself. Each node's output goes to ``<logs>/<name>.log``;
``<logs>/pids.json`` maps node names to process ids while the run goes (for users and fault-injection
tests), ``<logs>/exits.json`` holds their exit codes once stopped (negative: the signal; -9 is SIGKILL).
Nodes die with the supervisor whatever kills it, even SIGKILL, by two independent means:
``PR_SET_PDEATHSIG`` (the kernel's SIGTERM when the forking thread ends, so asked for only from the main
thread: by ``prctl`` between fork and exec where this process has no other thread, else by the node
runtime at its start, ``$HCR_PDEATHSIG``) and a lifeline pipe (``$HCR_LIFELINE_FD``, watched by
:mod:`hadamard_contact_ros.ros.lifeline`). Every child inherits ``keep_fds`` (the domain lease's lock), so
what they hold lasts until the last process of the run has exited. Why: docs/reliability.md ("Processes
that outlive their run").
"""

from __future__ import annotations

import functools
import json
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from hadamard_contact_ros.experiment.errors import ExperimentError
from hadamard_contact_ros.files import write_atomic
from hadamard_contact_ros.ros.lifeline import ENV_FD, ENV_PDEATHSIG, die_with_parent


@dataclass
class Proc:
    name: str
    argv: list[str]
    log: Path
    popen: subprocess.Popen
    started: float = field(default_factory=time.monotonic)

    @property
    def pid(self) -> int:
        return self.popen.pid

    def poll(self) -> int | None:
        return self.popen.poll()

    def log_tail(self, lines: int = 8) -> str:
        try:
            text = self.log.read_text(errors='replace').rstrip().splitlines()
        except OSError:
            return ''
        return '\n'.join('    ' + t for t in text[-lines:])


class Supervisor:
    def __init__(self, logs: Path, env: dict[str, str], keep_fds: Sequence[int] = ()) -> None:
        self.logs = logs
        self.env = env
        self.keep_fds = tuple(keep_fds)
        self.procs: dict[str, Proc] = {}
        self.hurry = False
        """Set (by a second interrupt) to cut the grace of :meth:`stop` short; every node is still stopped."""
        self._lifeline_r, self._lifeline_w = os.pipe()
        logs.mkdir(parents=True, exist_ok=True)

    def start(self, name: str, argv: Sequence[str]) -> Proc:
        log = self.logs / f'{name}.log'
        fh = open(log, 'w')  # noqa: SIM115 - the child owns it
        fh.write('$ ' + ' '.join(argv) + '\n')
        fh.flush()
        env = {**self.env, ENV_FD: str(self._lifeline_r)}
        main = threading.current_thread() is threading.main_thread()
        if main:
            env[ENV_PDEATHSIG] = str(os.getpid())
        alone = main and threading.active_count() == 1
        p = subprocess.Popen(list(argv), stdout=fh, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                             env=env, start_new_session=True, pass_fds=(self._lifeline_r, *self.keep_fds),
                             preexec_fn=functools.partial(die_with_parent, os.getpid()) if alone else None)
        fh.close()
        proc = Proc(name, list(argv), log, p)
        self.procs[name] = proc
        write_atomic(self.logs / 'pids.json', json.dumps({n: q.pid for n, q in self.procs.items()}) + '\n')
        return proc

    def wait_for_line(self, name: str, text: str, timeout: float) -> None:
        """Block until ``text`` appears in the node's log; fail if it exits or the time runs out."""
        proc = self.procs[name]
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            # Past the log's first line, the command line, which may contain ``text`` (an --out path).
            if text in proc.log.read_text(errors='replace').partition('\n')[2]:
                return
            if proc.poll() is not None:
                raise ExperimentError(f'{name} exited with code {proc.poll()} before it was ready; log '
                                      f'{proc.log}:\n{proc.log_tail()}')
            time.sleep(0.05)
        raise ExperimentError(f'{name} did not report ready ({text!r}) within {timeout:g} s; log {proc.log}')

    def failed(self, names: Sequence[str] | None = None) -> list[Proc]:
        """Processes (of ``names``, default all) that have exited non-zero."""
        out = []
        for n, p in self.procs.items():
            if names is not None and n not in names:
                continue
            rc = p.poll()
            if rc is not None and rc != 0:
                out.append(p)
        return out

    def exited(self, names: Sequence[str] | None = None) -> list[Proc]:
        return [p for n, p in self.procs.items() if (names is None or n in names) and p.poll() is not None]

    def stop(self, names: Sequence[str], grace: float = 10.0) -> dict[str, int]:
        """SIGINT the named processes, SIGKILL whatever is left after ``grace`` s; their exit codes.

        Once :attr:`hurry` is set, the nodes still running get a second SIGINT (a node then stops draining
        and waiting for acknowledgements) and :data:`HURRIED_GRACE` s before SIGKILL.

        Each SIGINT is followed by SIGCONT: a stopped process (SIGSTOP, ^Z, a debugger's halt) keeps SIGINT
        pending until it runs again, so without it a hung node always cost the whole grace before SIGKILL.
        """
        procs = [self.procs[n] for n in names if n in self.procs]
        for p in procs:
            if p.poll() is None:
                _signal_group(p.pid, signal.SIGINT)
                _signal_group(p.pid, signal.SIGCONT)
        deadline = time.monotonic() + grace
        hurried = False
        for p in procs:
            while p.poll() is None and time.monotonic() < deadline:
                if self.hurry and not hurried:  # a node's second SIGINT: no more draining nor acknowledging
                    hurried = True
                    deadline = min(deadline, time.monotonic() + HURRIED_GRACE)
                    for q in procs:
                        if q.poll() is None:
                            _signal_group(q.pid, signal.SIGINT)
                time.sleep(0.02)
        for p in procs:
            if p.poll() is None:
                _signal_group(p.pid, signal.SIGKILL)
                p.popen.wait(timeout=5)
            else:
                _signal_group(p.pid, signal.SIGKILL)  # stray children of an exited node
        exits = {n: q.poll() for n, q in self.procs.items() if q.poll() is not None}
        try:
            write_atomic(self.logs / 'exits.json', json.dumps(exits) + '\n')
        except OSError as e:
            # A stop runs in the run's ``finally``: raising here would replace the run's own failure (the
            # recorder's full disk) with this one. The exit codes are returned all the same.
            print(f'warning: {e}', file=sys.stderr, flush=True)
        return {p.name: p.popen.wait() for p in procs}  # each has exited (above): wait() returns its code

    def close(self) -> None:
        """Drop the lifeline: every child still running starts stopping on its own."""
        for fd in (self._lifeline_r, self._lifeline_w):
            try:
                os.close(fd)
            except OSError:
                pass
        self._lifeline_r = self._lifeline_w = -1

    def stop_all(self, grace: float = 10.0) -> dict[str, int]:
        return self.stop(list(self.procs), grace)

    def kill(self, name: str) -> None:
        """SIGKILL one node now (fault injection in tests)."""
        _signal_group(self.procs[name].pid, signal.SIGKILL)


HURRIED_GRACE = 2.0
"""Seconds left to the nodes once :attr:`Supervisor.hurry` is set (a second Ctrl-C), before SIGKILL."""


def _signal_group(pid: int, sig: int) -> None:
    try:
        os.killpg(pid, sig)
    except (ProcessLookupError, PermissionError):
        pass
