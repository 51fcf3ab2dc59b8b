"""``python -m hadamard_contact_ros.bag.info BAG``: what ``ros2 bag info`` shows, without ROS.

Prints the files, storage, duration, start and end, message count and one line per topic (type, count,
serialization format, type hash). Exit 1 with one line on stderr for a bag that cannot be read.
"""

from __future__ import annotations

import sys
from datetime import datetime, timezone

from hadamard_contact_ros.bag.errors import BagError
from hadamard_contact_ros.bag.reader import BagInfo, bag_info


def _when(ns: int) -> str:
    stamp = datetime.fromtimestamp(ns / 1e9, tz=timezone.utc).strftime('%b %d %Y %H:%M:%S.%f')
    return f'{stamp} ({ns / 1e9:.9f})'


def format_info(info: BagInfo) -> str:
    size = sum(f.stat().st_size for f in info.path.iterdir()) if info.path.is_dir() else info.path.stat().st_size
    lines = [f'Files:             {", ".join(info.files)}',
             f'Bag size:          {size} B',
             f'Storage id:        {info.storage}',
             f'ROS Distro:        {info.ros_distro or "unknown"}',
             f'Duration:          {info.duration_ns / 1e9:.9f}s',
             f'Start:             {_when(info.start_ns)}',
             f'End:               {_when(info.end_ns)}',
             f'Messages:          {info.message_count}',
             f'Compression:       {info.compression_format or "none"} {info.compression_mode or ""}'.rstrip()]
    first = True
    for name in sorted(info.topics):
        t = info.topics[name]
        head = 'Topic information: ' if first else '                   '
        lines.append(f'{head}Topic: {name} | Type: {t.msgtype} | Count: {t.message_count} | '
                     f'Serialization Format: cdr | Type hash: {t.type_hash or "-"}')
        first = False
    return '\n'.join(lines)


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print('usage: python -m hadamard_contact_ros.bag.info BAG', file=sys.stderr)
        return 2
    try:
        print(format_info(bag_info(args[0])))
    except BagError as e:
        print(f'info: {e}', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
