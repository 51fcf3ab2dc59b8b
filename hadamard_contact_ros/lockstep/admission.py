"""Which loop inputs a node takes: the stamp window of free-running plants, one publisher per input topic,
and the steps a replay never completed. Free of ROS; each class holds its state explicitly.

* :class:`FreeWindow`: a free-running plant at step ``n`` takes a command stamped ``k`` only if
  ``n - max_age <= k <= n + lead`` and ``k`` is newer than the command it holds. ``lead`` covers the other
  plant's step count (the plants start their first period at a common instant, so their counts agree to
  within a period; a command answering the other plant's state may be a step ahead); ``max_age`` is the
  watchdog's ``command_timeout`` in steps. The watchdog judges the age of the command it applies,
  ``(n - k) Ts``, not the arrival time, so a command stamped far ahead can neither be taken nor keep the
  watchdog quiet.
* :class:`PublisherPin`: each input topic is taken from one publisher, named by the run (the expected
  node) or, without a name, the first one seen on the topic. The node lists the topic's publishers (node
  name and endpoint GID, from the middleware's graph) and takes a message only while the pinned publisher
  is the only one; while any other is matched, every message of the topic is refused (the take does not
  say which writer sent it, so none of them can be trusted).
* :class:`Gaps`: the steps a replay never completed, as ranges, for a counter that names them.
"""

from __future__ import annotations

import enum
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field


class Stamp(enum.Enum):
    """A free-running plant's verdict on one input's stamp."""

    ACCEPTED = 'accepted'
    DUPLICATE = 'duplicate'
    """The step of the command held (a re-publish): ignored, not counted."""
    FUTURE = 'future'
    """More than ``lead`` steps ahead of the plant."""
    STALE = 'stale'
    """Not newer than the command held, or older than ``max_age`` steps."""


@dataclass
class FreeWindow:
    """The stamp window of one free-running input (see the module doc)."""

    lead: int
    max_age: int | None = None
    """None: no age limit (an input without a watchdog)."""
    held: int | None = None
    """Step of the input held (zero-order hold), None before the first."""

    def offer(self, now: int, k: int) -> Stamp:
        if k > now + self.lead:
            return Stamp.FUTURE
        if self.held is not None and k <= self.held:
            return Stamp.DUPLICATE if k == self.held else Stamp.STALE
        if self.max_age is not None and now - k > self.max_age:
            return Stamp.STALE
        self.held = k
        return Stamp.ACCEPTED

    def age_steps(self, now: int) -> int:
        """Steps since the stamp of the input held (since step 0 before the first); 0 for one stamped ahead."""
        return max(0, now - (self.held if self.held is not None else 0))


def timeout_steps(command_timeout: float, ts: float) -> int | None:
    """``command_timeout`` in whole steps (None when the watchdog is off)."""
    return None if command_timeout <= 0.0 else int(command_timeout / ts + 1e-9)


UNKNOWN_NODE = '_NODE_NAME_UNKNOWN_'
"""The node name the ROS graph gives an endpoint before its node's description has arrived."""


@dataclass(frozen=True)
class Endpoint:
    """A publisher on a topic as the graph shows it: fully qualified node name and endpoint GID. Two are the
    same publisher when their GIDs are (the graph may show an endpoint before its node's name)."""

    node: str = field(compare=False)
    gid: bytes = b''


def qualified(name: str, namespace: str = '/') -> str:
    """``/ns/name`` from a node name (with or without its namespace) and namespace."""
    if name.startswith('/'):
        return name
    ns = namespace if namespace.endswith('/') else namespace + '/'
    return ns + name


def expected_of(entries: Iterable[str]) -> dict[str, str]:
    """``TOPIC=NODE`` entries -> {topic: fully qualified node}; raises ValueError on a malformed entry."""
    out = {}
    for e in entries:
        topic, sep, node = e.partition('=')
        if not sep or not topic.startswith('/') or not node:
            raise ValueError(f'{e!r}: expected TOPIC=NODE, e.g. /master/effort_command=bilateral_controller')
        out[topic] = qualified(node)
    return out


class Pin(enum.Enum):
    ACCEPTED = 'accepted'
    WAITING = 'waiting'
    """No publisher pinned yet (none seen, or several at once and none named)."""
    FOREIGN = 'foreign_publisher'


@dataclass
class PublisherPin:
    """One input topic's publisher (see the module doc)."""

    topic: str
    expected: str | None = None
    """Fully qualified name of the node the run names for this topic; None: the first publisher seen."""
    pinned: Endpoint | None = None
    foreign: tuple[Endpoint, ...] = field(default=())
    foreign_seen: bool = False
    """Whether any other publisher was seen on the topic since the pin."""

    def update(self, publishers: Sequence[Endpoint]) -> Pin:
        """The topic's publishers now -> whether its messages are taken.

        With a name to check, a publisher whose node the graph does not know yet (its node's description
        arrives apart from its endpoint's) is neither taken nor called foreign: WAITING until it is known.
        With no publisher left, what is still queued is taken if the pinned one was the only one ever seen
        since the pin (a player that has finished while its last samples wait to be taken)."""
        if self.expected is not None and any(UNKNOWN_NODE in p.node for p in publishers):
            self.foreign = ()
            return Pin.WAITING
        if self.pinned is not None and self.expected is not None and self.pinned not in publishers:
            # The expected node restarted (a new GID under the same name): pin it again by name.
            named = [p for p in publishers if p.node == self.expected]
            if len(named) == 1:
                self.pinned = named[0]
        if self.pinned is None:
            if self.expected is not None:
                named = [p for p in publishers if p.node == self.expected]
                if len(named) == 1:
                    self.pinned = named[0]
            elif len(publishers) == 1:
                self.pinned = publishers[0]
        self.foreign = tuple(p for p in publishers if p != self.pinned)
        self.foreign_seen |= bool(self.foreign) and self.pinned is not None
        if not publishers and self.pinned is not None and not self.foreign_seen:
            return Pin.ACCEPTED
        if self.foreign and (self.pinned is not None or self.expected is not None):
            return Pin.FOREIGN
        if self.pinned is None or self.pinned not in publishers:
            return Pin.WAITING
        return Pin.ACCEPTED

    def foreign_names(self) -> str:
        """The foreign publishers' nodes, each with the start of its GID (two nodes may share a name)."""
        return ', '.join(sorted(f'{p.node} (gid {p.gid[:8].hex()})' for p in self.foreign)) or 'none'


class Gaps:
    """Steps never completed, kept as inclusive ranges ``[(first, last), ...]`` in order."""

    def __init__(self) -> None:
        self.ranges: list[tuple[int, int]] = []
        self.count = 0

    def add(self, first: int, last: int) -> None:
        if last < first:
            return
        self.count += last - first + 1
        if self.ranges and self.ranges[-1][1] + 1 == first:
            self.ranges[-1] = (self.ranges[-1][0], last)
        else:
            self.ranges.append((first, last))

    def steps(self) -> list[int]:
        return [k for a, b in self.ranges for k in range(a, b + 1)]

    def text(self, limit: int = 20) -> str:
        """``3, 7-9`` (the first ``limit`` ranges, then how many more)."""
        parts = [str(a) if a == b else f'{a}-{b}' for a, b in self.ranges[:limit]]
        if len(self.ranges) > limit:
            parts.append(f'... ({len(self.ranges) - limit} more ranges)')
        return ', '.join(parts) or 'none'
