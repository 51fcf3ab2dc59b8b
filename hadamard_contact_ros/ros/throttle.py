"""Count rejections and problems; log each kind at most once per period (wall clock)."""

from __future__ import annotations

import time
from collections import Counter


class ThrottledLog:
    def __init__(self, logger, period: float = 1.0) -> None:
        self._logger = logger
        self._period = period
        self._last: dict[str, float] = {}
        self.counts: Counter[str] = Counter()

    def warn(self, kind: str, text: str) -> None:
        self.counts[kind] += 1
        now = time.monotonic()
        if now - self._last.get(kind, -1e9) >= self._period:
            self._last[kind] = now
            self._logger.warning(f'{text} [{kind}: {self.counts[kind]} so far]')
