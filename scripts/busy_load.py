"""Hog the CPU: N busy-loop processes for a bounded time, to run tests as on a busy machine.

    .venv/bin/python scripts/busy_load.py [--procs 2] [--seconds 3600] -- COMMAND [ARGS...]

Starts ``--procs`` processes that spin in pure Python (one per core by default), runs COMMAND, stops the
loops when it ends (or after ``--seconds``, whichever comes first) and exits with COMMAND's status.
Without COMMAND it just loads the machine for ``--seconds``. Example, the graph tests five times in a row
with both cores taken::

    for i in 1 2 3 4 5; do .venv/bin/python scripts/busy_load.py -- .venv/bin/python -m pytest -m graph -q; done
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import subprocess
import sys
import time


def _spin(until: float) -> None:
    x = 0
    while time.monotonic() < until:
        for _ in range(100_000):
            x += 1


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='busy_load.py', description=__doc__.split('\n\n')[0])
    ap.add_argument('--procs', type=int, default=os.cpu_count() or 2, help='busy processes (default: one per core)')
    ap.add_argument('--seconds', type=float, default=3600.0, help='upper bound of the load (default 3600)')
    ap.add_argument('command', nargs=argparse.REMAINDER, help='command to run under load (after --)')
    a = ap.parse_args(argv)
    if a.procs < 1 or a.seconds <= 0:
        ap.error('--procs must be >= 1 and --seconds > 0')
    cmd = a.command[1:] if a.command[:1] == ['--'] else a.command
    until = time.monotonic() + a.seconds
    loops = [multiprocessing.Process(target=_spin, args=(until,), daemon=True) for _ in range(a.procs)]
    for p in loops:
        p.start()
    try:
        if not cmd:
            for p in loops:
                p.join()
            return 0
        try:
            return subprocess.call(cmd)
        except OSError as e:
            print(f'busy_load.py: {cmd[0]}: {e.strerror}', file=sys.stderr)
            return 127
    except KeyboardInterrupt:
        return 130
    finally:
        for p in loops:
            p.terminate()
        for p in loops:
            p.join(timeout=5)


if __name__ == '__main__':
    sys.exit(main())
