"""The communication channel between the master side and the slave side, on the step grid (ROS-free).

The controller is on the slave side: the master's state reaches it through the uplink, its master command
reaches the master through the downlink, each ``channel_delay_steps`` late plus a jitter drawn from
``0..channel_jitter_steps``, or lost with probability ``channel_loss``; the receiver holds the newest
sample that has arrived. The draws are a pure function of ``(channel_seed, direction, k)`` (a splitmix64
hash), so in lockstep the node and :func:`~.simulate.simulate` see the same arrivals. With every parameter
0 the channel is the identity (``deliver(k, x) is x``). docs/design.md, "Master-slave channel".
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, field
from typing import Any

_MASK = (1 << 64) - 1
UPLINK, DOWNLINK = 1, 2
_FIRST = object()


def _splitmix64(x: int) -> int:
    x = (x + 0x9E3779B97F4A7C15) & _MASK
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & _MASK
    return x ^ (x >> 31)


def draw(seed: int, stream: int, k: int, which: int) -> float:
    """A uniform number in ``[0, 1)`` for ``(seed, stream, step k, which draw)``; reproducible anywhere."""
    h = _splitmix64(_splitmix64(_splitmix64(seed & _MASK) ^ (stream * 0x100 + which)) ^ (k & _MASK))
    return (h >> 11) * (1.0 / (1 << 53))


@dataclass
class ChannelStats:
    sent: int = 0
    lost: int = 0
    delivered: int = 0
    overtaken: int = 0
    """Arrived after a newer sample (jitter) and was dropped."""
    held_steps: int = 0
    """Steps at which nothing new arrived (the receiver held its last sample)."""


@dataclass
class DelayLine:
    """One direction of the link. Call :meth:`deliver` once per step, in step order."""

    delay: int = 0
    jitter: int = 0
    loss: float = 0.0
    seed: int = 0
    stream: int = UPLINK
    initial: Any = _FIRST
    """Held before the first arrival; by default the first sample offered (known at session start)."""
    stats: ChannelStats = field(default_factory=ChannelStats)

    def __post_init__(self) -> None:
        self._queue: list[tuple[int, int, Any]] = []  # (arrival step, send step, value)
        self._held = self.initial
        self._held_step = -1

    @property
    def identity(self) -> bool:
        return self.delay == 0 and self.jitter == 0 and self.loss == 0.0

    def schedule(self, k: int) -> int | None:
        """Arrival step of the sample sent at step ``k``, or None if it is lost."""
        if self.loss > 0.0 and draw(self.seed, self.stream, k, 0) < self.loss:
            return None
        extra = int(draw(self.seed, self.stream, k, 1) * (self.jitter + 1)) if self.jitter > 0 else 0
        return k + self.delay + extra

    def deliver(self, k: int, value: Any) -> Any:
        """Send ``value`` at step ``k``; return what the receiver holds at step ``k``."""
        st = self.stats
        st.sent += 1
        if self.identity:
            st.delivered += 1
            return value
        if self._held is _FIRST:
            self._held = value
        arrival = self.schedule(k)
        if arrival is None:
            st.lost += 1
        else:
            heapq.heappush(self._queue, (arrival, k, value))
        fresh = False
        while self._queue and self._queue[0][0] <= k:
            _, sent_at, v = heapq.heappop(self._queue)
            if sent_at > self._held_step:
                self._held, self._held_step = v, sent_at
                st.delivered += 1
                fresh = True
            else:
                st.overtaken += 1
        if not fresh:
            st.held_steps += 1
        return self._held

    @property
    def age(self) -> int | None:
        """Send step of the sample held now (-1: the initial value)."""
        return self._held_step


@dataclass
class Link:
    """Both directions between the master side and the controller (on the slave side)."""

    uplink: DelayLine
    downlink: DelayLine

    @property
    def identity(self) -> bool:
        return self.uplink.identity and self.downlink.identity


def link_of(p: Any) -> Link:
    """The link of a :class:`~.params.ControllerParams` (its ``channel_*`` parameters)."""
    kw = dict(delay=p.channel_delay_steps, jitter=p.channel_jitter_steps, loss=p.channel_loss,
              seed=p.channel_seed)
    return Link(DelayLine(stream=UPLINK, **kw), DelayLine(stream=DOWNLINK, initial=0.0, **kw))
