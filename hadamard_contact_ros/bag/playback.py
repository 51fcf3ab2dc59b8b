"""The player's clock: maps bag time to steady wall time under rate changes and pauses, and keeps the
lateness statistics. Pure Python, no ROS, so it can be tested on its own.

``bag_now = bag_anchor + (wall_now - wall_anchor) * rate`` while playing; pausing freezes ``bag_now``;
every change (rate, pause, resume, a new loop) re-anchors at the current instant, so a message's due time
``wall_anchor + (t - bag_anchor) / rate`` never jumps backwards and a pause is not counted as lateness.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field


@dataclass
class Lateness:
    """How late messages went out (publish instant minus due instant), in ns."""

    samples: list[int] = field(default_factory=list)

    def add(self, ns: int) -> None:
        self.samples.append(ns)

    def summary(self) -> tuple[float, float, float]:
        """(max, p99, median) in ms; zeros when nothing was played."""
        if not self.samples:
            return 0.0, 0.0, 0.0
        s = sorted(self.samples)
        def q(f: float) -> float:
            return s[min(len(s) - 1, int(f * (len(s) - 1) + 0.5))] / 1e6
        return s[-1] / 1e6, q(0.99), q(0.5)


class PlayClock:
    """Thread-safe: the playback thread waits on it; services and parameters change it."""

    def __init__(self, rate: float, paused: bool = False) -> None:
        self.cond = threading.Condition()
        self._rate = rate
        self._paused = paused
        self._wall_anchor = time.monotonic_ns()
        self._bag_anchor = 0
        self.stopped = False

    @staticmethod
    def wall() -> int:
        return time.monotonic_ns()

    def _bag_at(self, wall: int) -> int:
        if self._paused:
            return self._bag_anchor
        return self._bag_anchor + int((wall - self._wall_anchor) * self._rate)

    def start_at(self, bag_ns: int) -> None:
        """Make ``bag_ns`` the bag time of now (start of playback or of a loop)."""
        with self.cond:
            self._wall_anchor, self._bag_anchor = self.wall(), bag_ns
            self.cond.notify_all()

    def _reanchor(self) -> None:
        now = self.wall()
        self._bag_anchor = self._bag_at(now)
        self._wall_anchor = now

    @property
    def rate(self) -> float:
        return self._rate

    @property
    def paused(self) -> bool:
        return self._paused

    def set_rate(self, rate: float) -> None:
        with self.cond:
            self._reanchor()
            self._rate = rate
            self.cond.notify_all()

    def set_paused(self, paused: bool) -> bool:
        """Pause or resume; returns whether the state changed."""
        with self.cond:
            if paused == self._paused:
                return False
            self._reanchor()
            self._paused = paused
            self.cond.notify_all()
            return True

    def stop(self) -> None:
        with self.cond:
            self.stopped = True
            self.cond.notify_all()

    def bag_now(self) -> int:
        with self.cond:
            return self._bag_at(self.wall())

    def due(self, bag_ns: int) -> int | None:
        """Wall instant (monotonic ns) at which bag time ``bag_ns`` is due; None while paused."""
        with self.cond:
            if self._paused:
                return None
            return self._wall_anchor + int((bag_ns - self._bag_anchor) / self._rate)

    def wait(self, until_wall: int | None, max_s: float) -> None:
        """Sleep until ``until_wall`` (or at most ``max_s``), waking early on any change."""
        with self.cond:
            if self.stopped:
                return
            timeout = max_s if until_wall is None else min(max_s, (until_wall - self.wall()) / 1e9)
            if timeout > 0:
                self.cond.wait(timeout)
