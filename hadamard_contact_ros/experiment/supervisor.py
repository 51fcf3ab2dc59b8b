"""Start node processes, watch them, stop them by PID: SIGINT first, SIGKILL last.

A :class:`Supervisor` owns every process it starts (each in its own process group, so a node's children
go with it) and leaves none behind: :meth:`stop_all` runs on exit, on error and on SIGINT/SIGTERM of the
experiment itself. Output of each node goes to ``<logs>/<name>.log``; ``<logs>/pids.json`` maps node names
to process ids while the run goes (for users, and for fault-injection tests).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from hadamard_contact_ros.experiment.errors import ExperimentError
from hadamard_contact_ros.files import write_atomic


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
    def __init__(self, logs: Path, env: dict[str, str]) -> None:
        self.logs = logs
        self.env = env
        self.procs: dict[str, Proc] = {}
        logs.mkdir(parents=True, exist_ok=True)

    def start(self, name: str, argv: Sequence[str]) -> Proc:
        log = self.logs / f'{name}.log'
        fh = open(log, 'w')  # noqa: SIM115 - the child owns it
        fh.write('$ ' + ' '.join(argv) + '\n')
        fh.flush()
        p = subprocess.Popen(list(argv), stdout=fh, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                             env=self.env, start_new_session=True)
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

        Each SIGINT is followed by SIGCONT: a stopped process (SIGSTOP, ^Z, a debugger's halt) keeps SIGINT
        pending until it runs again, so without it a hung node always cost the whole grace before SIGKILL.
        """
        procs = [self.procs[n] for n in names if n in self.procs]
        for p in procs:
            if p.poll() is None:
                _signal_group(p.pid, signal.SIGINT)
                _signal_group(p.pid, signal.SIGCONT)
        deadline = time.monotonic() + grace
        for p in procs:
            while p.poll() is None and time.monotonic() < deadline:
                time.sleep(0.02)
        for p in procs:
            if p.poll() is None:
                _signal_group(p.pid, signal.SIGKILL)
                p.popen.wait(timeout=5)
            else:
                _signal_group(p.pid, signal.SIGKILL)  # stray children of an exited node
        return {p.name: p.poll() for p in procs}

    def stop_all(self, grace: float = 10.0) -> dict[str, int]:
        return self.stop(list(self.procs), grace)

    def kill(self, name: str) -> None:
        """SIGKILL one node now (fault injection in tests)."""
        _signal_group(self.procs[name].pid, signal.SIGKILL)


def _signal_group(pid: int, sig: int) -> None:
    try:
        os.killpg(pid, sig)
    except (ProcessLookupError, PermissionError):
        pass
