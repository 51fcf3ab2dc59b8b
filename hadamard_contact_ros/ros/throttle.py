"""Count rejections and problems; log each kind at most once per period (wall clock), and at once whenever
its ``news`` (e.g. which node a refused message came from) is one not logged before."""

from __future__ import annotations

import time
from collections import Counter


class ThrottledLog:
    def __init__(self, logger, period: float = 1.0) -> None:
        self._logger = logger
        self._period = period
        self._last: dict[str, float] = {}
        self._news: set[tuple[str, str]] = set()
        self.counts: Counter[str] = Counter()

    def warn(self, kind: str, text: str, news: str | None = None) -> None:
        self.counts[kind] += 1
        now = time.monotonic()
        fresh = news is not None and (kind, news) not in self._news
        if fresh or now - self._last.get(kind, -1e9) >= self._period:
            if news is not None:
                self._news.add((kind, news))
            self._last[kind] = now
            self._logger.warning(f'{text} [{kind}: {self.counts[kind]} so far]')
