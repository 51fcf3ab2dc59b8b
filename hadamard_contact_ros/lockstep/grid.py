"""The lockstep time grid: step ``k`` is at ``t_k = k Ts``, kept in integer nanoseconds like a header stamp."""

from __future__ import annotations


def period_ns(ts: float) -> int:
    """The control period ``Ts`` [s] in integer nanoseconds, so that every ``t_k`` is an exact integer."""
    return int(round(ts * 1e9))
