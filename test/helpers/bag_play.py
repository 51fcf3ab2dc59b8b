"""A test player that does what ``ros2 bag play BAG --topics ... [--rate R]`` does, no more:

    python test/helpers/bag_play.py BAG --topics /a /b [--rate 5] [--drop /b:37] [--order bag|stamp] [--depth N]

* reads the bag with the package's reader and publishes the raw messages in bag-time order (storage order
  among equal times), paced so message ``i`` goes out at ``start + (t_i - t_0) / rate``; no reordering by
  stamp (``--order stamp`` sorts by header stamp first, for a bag whose bag time is its receipt time, and
  then paces by the stamps, which is what the bag time of such a bag would be);
* QoS as rosbag2's player: the recorded offer's reliability and durability, keep-last with its default
  depth 10 (the recorded ``history: unknown, depth: 0`` carries no depth), or ``--depth N`` as a
  ``--qos-profile-overrides-path`` file with ``history: keep_last, depth: N`` gives it;
* waits only for discovery (every publisher matched to a subscription), never for an answer;
* ``--drop TOPIC:STEP`` leaves out the message of TOPIC stamped with STEP (Ts from ``--ts``);
* ``--resume-file PATH``: once matched, waits until PATH exists before the first message, as
  ``ros2 bag play --start-paused`` waits for the space key.

Prints ``played N messages`` once every sample is acknowledged, and exits 0 (3: no subscriber matched, or no resume
file, within ``--timeout``).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import rclpy
from rclpy.duration import Duration
from rclpy.qos import HistoryPolicy

from hadamard_contact_ros.bag.reader import BagReader
from hadamard_contact_ros.bag.ros_types import message_class, offer_qos

ROSBAG2_DEPTH = 10


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument('bag')
    ap.add_argument('--topics', nargs='+', required=True)
    ap.add_argument('--rate', type=float, default=1.0)
    ap.add_argument('--order', choices=('bag', 'stamp'), default='bag')
    ap.add_argument('--drop', action='append', default=[], metavar='TOPIC:STEP')
    ap.add_argument('--ts', type=float, default=0.001)
    ap.add_argument('--timeout', type=float, default=120.0)
    ap.add_argument('--depth', type=int, default=ROSBAG2_DEPTH)
    ap.add_argument('--resume-file', type=Path)
    a = ap.parse_args()
    ts_ns = int(round(a.ts * 1e9))
    drops = {(t, int(k)) for t, _, k in (d.rpartition(':') for d in a.drop)}
    with BagReader(a.bag) as bag:
        rows = []
        for m in bag.messages(a.topics):
            stamp = bag.deserialize(m).header.stamp
            stamp_ns = stamp.sec * 1_000_000_000 + stamp.nanosec
            if (m.topic, stamp_ns // ts_ns) not in drops:
                rows.append((m.timestamp_ns if a.order == 'bag' else stamp_ns, m.topic, m.msgtype, bytes(m.data)))
        if a.order == 'stamp':
            rows.sort(key=lambda r: r[0])  # stable: storage order among equal stamps
        qos = {t: offer_qos(ti.offered_qos_profiles, a.depth) for t, ti in bag.info.topics.items()}
        types = {t: ti.msgtype for t, ti in bag.info.topics.items()}
    rclpy.init()
    node = rclpy.create_node('rosbag2_player')
    pubs = {}
    for t in a.topics:
        q = qos[t]
        q.history, q.depth = HistoryPolicy.KEEP_LAST, a.depth
        pubs[t] = node.create_publisher(message_class(types[t]), t, q)
    end = time.monotonic() + a.timeout
    while any(p.get_subscription_count() < 1 for p in pubs.values()):
        if time.monotonic() > end:
            print('no subscriber matched', file=sys.stderr)
            return 3
        time.sleep(0.01)
    while a.resume_file is not None and not a.resume_file.exists():
        if time.monotonic() > end:
            print(f'not resumed: no {a.resume_file}', file=sys.stderr)
            return 3
        time.sleep(0.01)
    start = time.monotonic()
    t0 = rows[0][0] if rows else 0
    for t, topic, _, data in rows:
        delay = start + (t - t0) / 1e9 / a.rate - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        pubs[topic].publish(data)
    for p in pubs.values():
        p.wait_for_all_acked(Duration(seconds=30.0))
    print(f'played {len(rows)} messages', flush=True)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
