"""Progress of a multi-run experiment: ``[i/N]`` and the time left, on a terminal only.

Shown when stdout is a terminal, or with ``HCR_PROGRESS=1``; off otherwise (logs and CI keep the one-line
summary each run prints anyway). The estimate is the mean wall time of the runs done so far times the
runs left.
"""

from __future__ import annotations

import os
import sys
import time


class Progress:
    def __init__(self, total: int, prog: str, enabled: bool | None = None) -> None:
        self.total, self.prog = total, prog
        self.enabled = (sys.stdout.isatty() or os.environ.get('HCR_PROGRESS') == '1') if enabled is None else enabled
        self._t0 = time.monotonic()
        self.done = 0

    def start(self, what: str) -> None:
        """Before run ``done + 1``: ``prog: [i/N] what (about T left)``."""
        if not self.enabled or self.total < 2:
            return
        left = ''
        if self.done:
            per = (time.monotonic() - self._t0) / self.done
            left = f' (about {per * (self.total - self.done):.0f} s left)'
        print(f'{self.prog}: [{self.done + 1}/{self.total}] {what}{left}', flush=True)

    def finish_one(self) -> None:
        self.done += 1
