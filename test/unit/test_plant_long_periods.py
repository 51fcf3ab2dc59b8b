"""``plant_base.long_periods``: where a free-running plant's stalls were (``run.json`` ``long_periods``)."""

from __future__ import annotations

import numpy as np

from hadamard_contact_ros.ros.plant_base import long_periods as _long_periods


def long_periods(t: np.ndarray, limit_ms: float, most: int = 100) -> list[list[float]]:
    return _long_periods(t, np.diff(t).astype(np.float64) / 1e6, limit_ms, most)


def test_the_long_periods_are_listed_at_their_end_in_time_order():
    """Steps at 0, 1, 2, 9, 10, 16 ms (periods 1, 1, 7, 1, 6 ms) with a 4 ms limit: the 7 ms period ending
    at 9 ms and the 6 ms one ending at 16 ms, in that order."""
    t = np.array([0, 1, 2, 9, 10, 16], dtype=np.int64) * 1_000_000
    assert long_periods(t, 4.0) == [[0.009, 7.0], [0.016, 6.0]]


def test_only_the_longest_are_kept_when_there_are_more_than_asked():
    t = np.array([0, 5, 6, 14, 15, 21], dtype=np.int64) * 1_000_000  # periods 5, 1, 8, 1, 6 ms
    assert long_periods(t, 4.0, most=2) == [[0.014, 8.0], [0.021, 6.0]]
    assert long_periods(t, 10.0) == []
    assert long_periods(t[:1], 4.0) == []
