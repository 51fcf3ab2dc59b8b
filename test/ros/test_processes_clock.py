"""The free-running clock's grid (ROS-free parts of :mod:`hadamard_contact_ros.ros.ticker`)."""

from __future__ import annotations

from hadamard_contact_ros.ros.ticker import grid_start, next_deadline

P = 1_000_000


def test_grid_start_is_a_period_multiple_of_the_real_time_clock():
    # Two plants reading their clocks at different moments land on the same real-time grid.
    for mono, real in ((5_000_123, 1_700_000_000_000_250_000), (9_999_999, 1_700_000_000_000_999_999)):
        first = grid_start(P, mono, real)
        assert mono < first <= mono + P
        assert (real + (first - mono)) % P == 0


def test_next_deadline_keeps_the_grid_and_skips_when_far_behind():
    assert next_deadline(10 * P, 10 * P + 200_000, P) == (11 * P, 0)  # on time
    assert next_deadline(10 * P, 11 * P + P // 2, P) == (11 * P, 0)  # late, within half a period: no burst
    assert next_deadline(10 * P, 11 * P + P // 2 + 1, P) == (12 * P, 1)  # past half a period: skip one
    assert next_deadline(10 * P, 14 * P + 300_000, P) == (15 * P, 4)
