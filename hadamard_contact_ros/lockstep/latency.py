"""Running statistics of a latency (ROS-free): a fixed-resolution histogram with exact count, mean and max.

A free-running plant measures the loop latency of each input that answers its own state: from the wall
instant it published state ``k`` to the instant of its step that applies the input stamped ``k`` (the
answer computed from that state). One sample per applied answer; :class:`LatencyStats` keeps them in O(1)
memory per sample: a histogram of ``resolution_ns`` bins up to ``range_ns`` (quantiles exact to one bin)
and the samples beyond the range themselves (rare by construction: they are the outliers the maximum is
made of), so every quantile is within ``resolution_ns`` of the sample quantile and the maximum is exact.

Quantile ``q`` is the nearest-rank one: the smallest sample ``v`` with at least ``ceil(q n)`` samples
``<= v`` (numpy's ``method='inverted_cdf'``); the histogram returns the upper edge of that sample's bin,
so it never understates a latency.
"""

from __future__ import annotations

import math
from array import array
from collections.abc import Iterable


class LatencyStats:
    """Samples in nanoseconds (non-negative integers; a negative one is a caller's error)."""

    def __init__(self, resolution_ns: int = 1_000, range_ns: int = 20_000_000) -> None:
        if resolution_ns <= 0 or range_ns < resolution_ns:
            raise ValueError(f'resolution_ns {resolution_ns} must be > 0 and <= range_ns {range_ns}')
        self.resolution_ns = int(resolution_ns)
        self.range_ns = int(range_ns)
        self._bins = array('q', bytes(8 * (self.range_ns // self.resolution_ns)))
        self._beyond: list[int] = []
        self.count = 0
        self.total_ns = 0
        self.min_ns: int | None = None
        self.max_ns: int | None = None

    def add(self, ns: int) -> None:
        if ns < 0:
            raise ValueError(f'a latency cannot be negative ({ns} ns)')
        ns = int(ns)
        i = ns // self.resolution_ns
        if i < len(self._bins):
            self._bins[i] += 1
        else:
            self._beyond.append(ns)
        self.count += 1
        self.total_ns += ns
        if self.min_ns is None or ns < self.min_ns:
            self.min_ns = ns
        if self.max_ns is None or ns > self.max_ns:
            self.max_ns = ns

    def extend(self, samples: Iterable[int]) -> None:
        for s in samples:
            self.add(s)

    @property
    def mean_ns(self) -> float | None:
        return self.total_ns / self.count if self.count else None

    def quantile_ns(self, q: float) -> int | None:
        """Nearest-rank quantile (see the module doc); None without samples."""
        if not 0.0 <= q <= 1.0:
            raise ValueError(f'quantile {q} outside [0, 1]')
        if not self.count:
            return None
        assert self.max_ns is not None  # set by the first sample
        rank = max(1, math.ceil(q * self.count))  # the rank-th smallest sample
        seen = 0
        for i, c in enumerate(self._bins):
            if c:
                seen += c
                if seen >= rank:
                    return min((i + 1) * self.resolution_ns, self.max_ns)
        return sorted(self._beyond)[rank - seen - 1]

    def quantiles_ns(self, qs: Iterable[float]) -> list[int | None]:
        """Several quantiles in one pass over the bins."""
        qs = list(qs)
        if not self.count:
            return [None] * len(qs)
        assert self.max_ns is not None  # set by the first sample
        order = sorted(range(len(qs)), key=lambda j: qs[j])
        out: list[int | None] = [None] * len(qs)
        ranks = [max(1, math.ceil(qs[j] * self.count)) for j in order]
        seen, r = 0, 0
        for i, c in enumerate(self._bins):
            if not c:
                continue
            seen += c
            while r < len(ranks) and seen >= ranks[r]:
                out[order[r]] = min((i + 1) * self.resolution_ns, self.max_ns)
                r += 1
            if r == len(ranks):
                return out
        beyond = sorted(self._beyond)
        for rr in range(r, len(ranks)):
            out[order[rr]] = beyond[ranks[rr] - seen - 1]
        return out

    def summary_ms(self) -> dict[str, float | int | None]:
        """``count`` and mean / median / p90 / p99 / p99.9 / max in milliseconds (None without samples)."""
        p50, p90, p99, p999 = self.quantiles_ns((0.5, 0.9, 0.99, 0.999))

        def ms(ns: float | None) -> float | None:
            return None if ns is None else ns / 1e6

        return {'count': self.count, 'mean': ms(self.mean_ns), 'median': ms(p50), 'p90': ms(p90),
                'p99': ms(p99), 'p99.9': ms(p999), 'max': ms(self.max_ns)}


class StepLatency:
    """The loop latency of one input, in wall time and in steps.

    ``steps`` counts how many of the plant's own steps lay between the state and the step that applies the
    answer: 0 = the answer was in for the very next step (the best a sampled loop can do), 1 = one step
    later, and so on (a histogram of small integers)."""

    def __init__(self, resolution_ns: int = 1_000, range_ns: int = 20_000_000) -> None:
        self.wall = LatencyStats(resolution_ns, range_ns)
        self.steps: dict[int, int] = {}

    def add(self, published_step: int, applying_step: int, published_ns: int, applied_ns: int) -> None:
        """State ``published_step`` went out at ``published_ns``; its answer is applied by the step that
        advances ``applying_step`` (to ``applying_step + 1``) at ``applied_ns``."""
        lag = applying_step - published_step
        if lag < 0:
            raise ValueError(f'an answer to step {published_step} applied at the earlier step {applying_step}')
        self.steps[lag] = self.steps.get(lag, 0) + 1
        self.wall.add(applied_ns - published_ns)

    def summary(self) -> dict[str, object]:
        return {**{f'{k}_ms': v for k, v in self.wall.summary_ms().items() if k != 'count'},
                'count': self.wall.count,
                'lag_steps': {str(k): v for k, v in sorted(self.steps.items())}}
