"""Take what a subscription holds even if the executor was not told about it.

rclpy's EventsExecutor takes as many messages as the middleware's "new data" events counted. Under load,
with a reader that joins late and receives a transient-local history in a burst, such events can go
missing: a recorder then keeps messages unread in its reader until it closes (the bag holds fewer than
were published, with no lost-message event). A periodic sweep that takes every
subscription until it is empty makes delivery independent of that count; taking is cheap when nothing is
there, and an event that comes later for a message already taken finds nothing and is skipped.

``handle.take_message`` is rclpy's internal take (what its executors call); rclpy has no public take
outside an executor. The public route is the SingleThreadedExecutor, whose level-triggered wait set
misses nothing; it costs the recorder 1.2 to 2.6 times the CPU per message of the EventsExecutor
(``python -m bench.recorder --only cpu``), so the recorder keeps the EventsExecutor and this sweep.
"""

from __future__ import annotations

from rclpy.node import Node


def sweep(node: Node, limit: int = 100_000) -> int:
    """Take and dispatch every message queued on ``node``'s subscriptions; returns how many."""
    taken = 0
    for sub in list(node.subscriptions):
        handle = getattr(sub, 'handle', None)
        if handle is None:
            continue
        while taken < limit:
            try:
                with handle:
                    got = handle.take_message(sub.msg_type, sub.raw)
            except Exception:  # noqa: BLE001 - a destroyed subscription; nothing to take
                break
            if got is None:
                break
            msg = got[0]
            if msg is None:
                break
            sub.callback(msg)
            taken += 1
    return taken
