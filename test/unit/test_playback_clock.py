"""The player's bag-time <-> wall-time mapping, driven by a fake wall clock (no sleeping, no ROS)."""

from __future__ import annotations

from hadamard_contact_ros.bag.playback import Lateness, PlayClock


class FakeWall(PlayClock):
    now = 0

    def wall(self) -> int:  # type: ignore[override]
        return self.now


def test_due_times_follow_rate_changes_and_pauses() -> None:
    c = FakeWall(rate=2.0)
    c.start_at(1_000)
    assert c.due(1_000) == 0 and c.due(3_000) == 1_000  # twice as fast
    c.now = 500
    assert c.bag_now() == 2_000
    c.set_rate(1.0)  # re-anchored: bag 2000 at wall 500
    assert c.due(3_000) == 1_500
    c.now = 1_000
    assert c.set_paused(True) and not c.set_paused(True)
    assert c.due(3_000) is None and c.bag_now() == 2_500
    c.now = 9_000  # a long pause costs no lateness
    assert c.bag_now() == 2_500
    c.set_paused(False)
    assert c.due(3_000) == 9_500


def test_lateness_summary() -> None:
    lat = Lateness()
    assert lat.summary() == (0.0, 0.0, 0.0)
    for ns in range(1, 101):
        lat.add(ns * 1_000_000)
    mx, p99, med = lat.summary()
    assert mx == 100.0 and p99 == 99.0 and med in (50.0, 51.0)
