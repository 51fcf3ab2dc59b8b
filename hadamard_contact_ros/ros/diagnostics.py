"""Expose a node's fault counters: ``diagnostic_msgs/DiagnosticArray`` on ``/diagnostics`` at 1 Hz wall time.

Every loop node publishes one ``DiagnosticStatus`` (name = node name, hardware_id = ``hadamard_contact_ros``)
whose values are its counters: rejected inputs by reason (``rejected``: failed a content check; ``future``,
``stale``: a stamp for a step the node does not expect; ``foreign_publisher``: from a publisher other than
the topic's one), late inputs, and what the node adds (replay ``missed_steps``, saturated steps, watchdog
trips, channel statistics), then any statistics the node adds (:meth:`Diagnostics.add`: a free-running
plant's loop latency, median / p99 / max per input). Level WARN once anything was rejected or tripped, else OK. The
same counters are logged once when the node finishes (:func:`summary`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

TOPIC = '/diagnostics'
_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
_WARN_KEYS = ('rejected', 'future', 'stale', 'watchdog_trips', 'foreign_publisher', 'missed_steps')


class Diagnostics:
    """Publishes ``counters()`` of ``node`` every ``period`` s of wall (steady) time."""

    def __init__(self, node: Node, counters: Callable[[], Mapping[str, int | float | str]],
                 period: float = 1.0) -> None:
        self._node = node
        self._counters = counters
        self._values: list[Callable[[], Mapping[str, int | float | str]]] = []
        self._pub = node.create_publisher(DiagnosticArray, TOPIC, _QOS)
        self._timer = node.create_timer(period, self.publish, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def add(self, values: Callable[[], Mapping[str, int | float | str]]) -> None:
        """More values for the status, not fault counters (e.g. latency statistics); they never raise
        the level."""
        self._values.append(values)

    def status(self) -> DiagnosticStatus:
        values = dict(self._counters())
        warn = any(int(values.get(k, 0) or 0) > 0 for k in _WARN_KEYS)
        for more in self._values:
            values.update(more())
        return DiagnosticStatus(
            level=DiagnosticStatus.WARN if warn else DiagnosticStatus.OK, name=self._node.get_name(),
            hardware_id='hadamard_contact_ros',
            message='inputs rejected or faults handled' if warn else 'ok',
            values=[KeyValue(key=str(k), value=str(v)) for k, v in values.items()])

    def publish(self) -> None:
        msg = DiagnosticArray()
        msg.header.stamp = self._node.get_clock().now().to_msg()
        msg.status = [self.status()]
        self._pub.publish(msg)


def summary(counters: Mapping[str, int | float | str]) -> str:
    """One log line: ``key=value`` pairs of the non-zero counters (``none`` if all are zero)."""
    items = [f'{k}={v}' for k, v in counters.items() if v not in (0, 0.0, '')]
    return ' '.join(items) if items else 'none'
