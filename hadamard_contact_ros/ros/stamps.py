"""Step index <-> header stamp. Lockstep keys everything by step, ``t_k = k Ts``, in integer nanoseconds."""

from __future__ import annotations

from builtin_interfaces.msg import Time


def set_stamp(stamp: Time, k: int, ts_ns: int) -> None:
    """Write ``t_k`` into an existing stamp (messages are reused in the hot loop)."""
    ns = k * ts_ns
    stamp.sec = ns // 1_000_000_000
    stamp.nanosec = ns % 1_000_000_000


def step_of_stamp(stamp: Time, ts_ns: int) -> int | None:
    """The step a stamp belongs to, or None if it is not a valid stamp (``builtin_interfaces/Time`` keeps
    ``0 <= nanosec < 1e9``) or not on the grid (off by more than 1 % of Ts)."""
    if not 0 <= stamp.nanosec < 1_000_000_000:
        return None
    ns = stamp.sec * 1_000_000_000 + stamp.nanosec
    k, rem = divmod(ns + ts_ns // 2, ts_ns)
    if abs(rem - ts_ns // 2) > ts_ns // 100:
        return None
    return int(k)
