"""Recorder throughput: a publisher process sends N topics at R msg/s each, the recorder records them;
prints the message count in the bag against the count published and the recorder's loss report.

    .venv/bin/python bench/bag_throughput.py --topics 8 --rate 2000 --seconds 3 [--storage sqlite3]

Runs in a leased ROS domain (DomainLease), or in HCR_BENCH_DOMAIN if set. Numbers depend on the machine's load.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'test'))
from nodes_util import PUBLISHER, PY, recorder, ros_env

from hadamard_contact_ros.bag import bag_info
from hadamard_contact_ros.experiment.domain import DomainLease


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument('--topics', type=int, default=8)
    ap.add_argument('--rate', type=float, default=1000.0)
    ap.add_argument('--seconds', type=float, default=3.0)
    ap.add_argument('--storage', default='mcap')
    a = ap.parse_args()
    lease = None if 'HCR_BENCH_DOMAIN' in os.environ else DomainLease()
    domain = int(os.environ['HCR_BENCH_DOMAIN']) if lease is None else lease.domain_id
    topics = [f'/bench/t{i}' for i in range(a.topics)]
    count = int(a.rate * a.seconds)
    with tempfile.TemporaryDirectory() as tmp:
        listed = '[' + ', '.join(f"'{t}'" for t in topics) + ']'
        rec = recorder(Path(tmp), 'bench', domain, f'topics:={listed}', f'wait_for_topics:={listed}',
                       f'storage:={a.storage}')
        try:
            pub = subprocess.run([PY, PUBLISHER, '--topics', *topics, '--count', str(count), '--rate', str(a.rate)],
                                 env=ros_env(domain), capture_output=True, text=True, timeout=120)
        finally:
            rec.stop()
        info = bag_info(Path(tmp) / 'bench')
        print(f'{a.topics} topics x {a.rate:g}/s = {a.topics * a.rate:g} msg/s for {a.seconds:g} s ({a.storage}): '
              f'{pub.stdout.strip()}; in bag {info.message_count}; recorder: {rec.lines[-1]}')


if __name__ == '__main__':
    main()
