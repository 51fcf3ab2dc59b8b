"""QoS profiles of the loop.

Loop topics are reliable, keep-last with a depth that covers a delay FIFO and the recorder's lag, and
transient-local: a reader matched a moment after the first samples (DDS matching runs behind graph
discovery) still receives them, so a recorder never misses the first steps. The recorder subscribes
keep-all so that nothing it is offered is dropped on its side. Nothing in the loop depends on ``/clock``.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

LOOP_DEPTH = 1000

LOOP = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=LOOP_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
                  durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Every message that flows in the lockstep loop, and the modal diagnostics."""

CLOCK = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.VOLATILE)
"""Offered reliable, so a recorder (which subscribes with what is offered) keeps every tick; rclpy's own
time sources subscribe best effort with depth 1, which a reliable publisher serves as well."""

RECORDER = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)

LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Rare messages that describe a run (a node's parameters): every reader gets them, late ones included."""
