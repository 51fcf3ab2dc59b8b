"""One publisher per loop input topic, from what the middleware's graph shows (no SROS2 here).

rclpy 7.1 does not hand a raw subscription the writer of a sample: its ``MessageInfo`` holds the source
and reception timestamps and sequence numbers but no ``publisher_gid``, and the EventsExecutor does not
call two-argument callbacks. What DDS does give is discovery: a sample reaches a reader only from a writer
matched to it, and every matched writer is in the graph (``get_publishers_info_by_topic``: its node's name
and its endpoint GID). So the guard pins one publisher per input topic (:class:`PublisherPin`: the node
the run names in ``expected_publishers``, else the first one seen) and a message is taken only while the
pinned publisher is the only one on its topic. The publisher count is read on every message (the topic's
full name expanded once) and the list of publishers whenever the count changes, and once a second.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

from rclpy.clock import Clock, ClockType
from rclpy.expand_topic_name import expand_topic_name
from rclpy.node import Node
from rclpy.validate_full_topic_name import validate_full_topic_name

from hadamard_contact_ros.lockstep.admission import Endpoint, Pin, PublisherPin, expected_of, qualified
from hadamard_contact_ros.params.errors import ParameterError

EXIT_FOREIGN = 4
"""Exit code of a node that found a publisher other than the one its run names on an input topic."""


class PublisherGuard:
    """The :class:`PublisherPin` of each input topic of ``node``, fed from the graph."""

    def __init__(self, node: Node, topics: Iterable[str], expected: Iterable[str],
                 on_failure: Callable[[str], None]) -> None:
        """``on_failure(text)`` is called once when :meth:`failure` first has something to say."""
        try:
            names = expected_of(expected)
        except ValueError as e:
            raise ParameterError(f'expected_publishers: {e}') from None
        self._node = node
        self._on_failure = on_failure
        self.failed = False
        self.pins = {t: PublisherPin(t, names.get(t)) for t in topics}
        self._full = {t: self._full_name(t) for t in self.pins}
        self._count = {t: -1 for t in self.pins}
        self.verdict = {t: Pin.WAITING for t in self.pins}
        self._timer = node.create_timer(1.0, self.refresh_all, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def admit(self, topic: str) -> Pin:
        """Whether a message that just arrived on ``topic`` is taken (see the module doc). A topic with no
        named publisher (a node started by hand) looks at the graph's publishers on every message (about
        70 us): its pinned publisher may have left and another come between two messages, which the count
        alone would not show."""
        handle = self._node.handle  # (Node.count_publishers expands and validates the name at every call)
        with handle:
            n = handle.get_count_publishers(self._full[topic])
        if (n != self._count[topic] or self.verdict[topic] is not Pin.ACCEPTED
                or self.pins[topic].expected is None):
            self.refresh(topic)
        return self.verdict[topic]

    def _full_name(self, topic: str) -> str:
        full: str = expand_topic_name(topic, self._node.get_name(), self._node.get_namespace())
        validate_full_topic_name(full)
        return full

    def refresh(self, topic: str) -> Pin:
        infos = self._node.get_publishers_info_by_topic(topic)
        self._count[topic] = len(infos)
        eps = [Endpoint(qualified(i.node_name, i.node_namespace), bytes(i.endpoint_gid)) for i in infos]
        verdict = self.verdict[topic] = self.pins[topic].update(eps)
        if verdict is Pin.FOREIGN and not self.failed:
            text = self.failure()
            if text is not None:
                self.failed = True
                self._on_failure(text)
        return verdict

    def refresh_all(self) -> None:
        for topic in self.pins:
            self.refresh(topic)

    def failure(self) -> str | None:
        """``FAILED: ...`` naming the foreign node, when a topic whose publisher the run names has another."""
        for topic, pin in self.pins.items():
            if pin.expected is not None and self.verdict[topic] is Pin.FOREIGN:
                return (f'FAILED: foreign publisher {pin.foreign_names()} on {topic} (the run names '
                        f'{pin.expected}); its messages cannot be told from the graph\'s, so none are taken')
        return None

    def refusal(self, topic: str) -> tuple[str, str, str | None]:
        """(counter, log text, news) for a message refused on ``topic``; ``news`` names the foreign
        publishers, so that the log names a node as soon as the graph knows its name (the first refusal may
        come before the node's name has arrived)."""
        pin = self.pins[topic]
        if self.verdict[topic] is Pin.FOREIGN:
            names = pin.foreign_names()
            return 'foreign_publisher', (f'{topic}: refused while {names} also publishes on it '
                                         f'(taking {pin.pinned.node if pin.pinned else pin.expected} only)'), names
        want = pin.expected or 'a single publisher'
        return 'unidentified_publisher', f'{topic}: refused, its publisher is not yet identified as {want}', None
