"""A test publisher process: N JointState messages on each of some topics as fast as possible, or at a rate.

    python test/helpers/publisher.py --topics /a /b --count 5000 [--rate 1000] [--wait-subscribers 1]
        [--node-name test_publisher] [--joint x] [--first 0]

It waits until every topic has ``--wait-subscribers`` matched subscriptions, publishes ``--count``
messages per topic (``velocity[0]`` = index, stamp = ``first`` + index ms, so a receiver can check order
and gaps; joint name ``--joint``),
waits until the reliable samples are acknowledged, prints ``published N`` and exits 0. QoS: the loop's
(reliable, keep-last 1000). With ``--clock`` it is also the sim clock (``/clock`` = stamp; ``--clock-depth``
and ``--clock-durability`` override those of :data:`~hadamard_contact_ros.ros.qos.CLOCK`). ``--joint`` (or
``--name``) sets the joint name, so a reader can tell two publishers on one topic apart. Exit 3 if the subscribers
do not show up within
``--timeout``.
"""

from __future__ import annotations

import argparse
import sys
import time

import rclpy
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from hadamard_contact_ros.ros.qos import CLOCK, LOOP


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument('--topics', nargs='+', required=True)
    ap.add_argument('--count', type=int, required=True)
    ap.add_argument('--rate', type=float, default=0.0, help='messages/s per topic; 0 = as fast as possible')
    ap.add_argument('--wait-subscribers', type=int, default=1)
    ap.add_argument('--wait-on', nargs='*', help='topics whose subscribers to wait for (default: all)')
    ap.add_argument('--timeout', type=float, default=20.0)
    ap.add_argument('--clock', action='store_true', help='publish /clock = index ms before each message')
    ap.add_argument('--node-name', default='test_publisher')
    ap.add_argument('--joint', '--name', dest='joint', default='x', help='the joint name of every message')
    ap.add_argument('--first', type=int, default=0, help='stamp of the first message, in ms')
    ap.add_argument('--clock-depth', type=int, default=CLOCK.depth, help='history depth of /clock')
    ap.add_argument('--clock-durability', choices=('volatile', 'transient_local'), help='durability of /clock')
    a = ap.parse_args()
    rclpy.init()
    node = rclpy.create_node(a.node_name)
    pubs = [node.create_publisher(JointState, t, LOOP) for t in a.topics]
    durability = DurabilityPolicy[a.clock_durability.upper()] if a.clock_durability else CLOCK.durability
    clock_qos = QoSProfile(history=CLOCK.history, depth=a.clock_depth, reliability=CLOCK.reliability,
                           durability=durability)
    clock_pub = node.create_publisher(Clock, '/clock', clock_qos) if a.clock else None
    end = time.monotonic() + a.timeout
    waited = [p for p, t in zip(pubs, a.topics) if a.wait_on is None or t in a.wait_on]
    while any(p.get_subscription_count() < a.wait_subscribers for p in waited):
        if time.monotonic() > end:
            print('subscribers did not show up', file=sys.stderr)
            return 3
        time.sleep(0.01)
    time.sleep(0.2)  # let the other side finish matching too (both ends see the match independently)
    msg = JointState()
    msg.name = [a.joint]
    msg.position = [0.0]
    msg.effort = [0.0]
    period = 1.0 / a.rate if a.rate > 0 else 0.0
    start = time.monotonic()
    t0 = time.time()
    for i in range(a.count):
        if period:
            delay = start + i * period - time.monotonic()
            if delay > 0:
                time.sleep(delay)
        j = a.first + i
        msg.header.stamp.sec, msg.header.stamp.nanosec = j // 1000, (j % 1000) * 1_000_000
        if clock_pub is not None:
            clock_pub.publish(Clock(clock=msg.header.stamp))
        msg.velocity = [float(i)]
        for p in pubs:
            p.publish(msg)
    elapsed = time.time() - t0
    for p in pubs + ([clock_pub] if clock_pub is not None else []):
        p.wait_for_all_acked(Duration(seconds=10.0))
    print(f'published {a.count * len(pubs)} in {elapsed:.3f} s', flush=True)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
