"""Helpers for tests that run real node graphs in separate processes."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def run_experiment(module: str, *args: str, timeout: float = 300.0) -> subprocess.CompletedProcess:
    """Run ``python -m <module> args`` (an experiment runner) to completion; output captured."""
    return subprocess.run([sys.executable, '-m', module, *args], cwd=REPO, capture_output=True, text=True,
                          timeout=timeout, env=dict(os.environ))


def start_experiment(module: str, *args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, '-m', module, *args], cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=dict(os.environ))


def no_process_left(pids: dict[str, int]) -> list[str]:
    """Names of the nodes whose process still exists."""
    alive = []
    for name, pid in pids.items():
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            continue
        # A zombie is gone for our purposes (its parent has not reaped it yet).
        try:
            state = Path(f'/proc/{pid}/stat').read_text().split()[2]
        except OSError:
            continue
        if state != 'Z':
            alive.append(name)
    return alive
