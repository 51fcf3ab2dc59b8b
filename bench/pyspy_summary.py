"""Summarize a py-spy ``--format raw`` file (collapsed stacks): the top functions by own and total time.

    python -m bench.pyspy_summary FILE [--top 25]
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter


def summarize(path: str, top: int = 25) -> str:
    own: Counter[str] = Counter()
    total: Counter[str] = Counter()
    n = 0
    with open(path) as f:
        lines = f.read().splitlines()
    for line in lines:
        line = line.rstrip('\n')
        if not line:
            continue
        stack, _, count = line.rpartition(' ')
        c = int(count)
        n += c
        frames = [f.split(' (')[0] + ' (' + f.split(' (')[1].split(':')[0].rsplit('/', 1)[-1] + ')'
                  if ' (' in f else f for f in stack.split(';')]
        if frames:
            own[frames[-1]] += c
        for f in set(frames):
            total[f] += c
    lines = [f'{path}: {n} samples', '', 'own time (leaf frame):']
    lines += [f'{100 * c / n:6.1f}%  {f}' for f, c in own.most_common(top)]
    lines += ['', 'total time (frame anywhere on the stack):']
    lines += [f'{100 * c / n:6.1f}%  {f}' for f, c in total.most_common(top)]
    return '\n'.join(lines)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument('file')
    ap.add_argument('--top', type=int, default=25)
    a = ap.parse_args(argv)
    print(summarize(a.file, a.top))


if __name__ == '__main__':
    sys.exit(main())
