"""Print the Markdown table of the bilateral metrics, the modal controller against position symmetric.

    .venv/bin/python scripts/bilateral_table.py runs/paper/metrics.json

The file is the ``metrics.json`` of ``experiments/bilateral.sh --controller modal,position_symmetric``
(one entry per controller; the offline ``--offline`` run writes the same numbers). The tables in README.md
and docs/bilateral.md are this script's output; ``test/unit/test_docs.py`` checks that they still are.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

CONTROLLERS = (('modal', 'modal (Fig. 3)'), ('position_symmetric', 'position symmetric (Fig. 2)'))

ROWS: tuple[tuple[str, tuple[str, ...], str, float, str], ...] = (
    # label, metric keys (joined by ' / '), unit, scale, number format
    ('first contact', ('contact_time_s',), 's', 1.0, '{:.3f}'),
    ('position error `|x_m - x_s|` in free motion, max / rms',
     ('position_error_free_max_m', 'position_error_free_rms_m'), 'µm', 1e6, '{:.1f}'),
    ('position error in contact, max / rms',
     ('position_error_contact_max_m', 'position_error_contact_rms_m'), 'µm', 1e6, '{:.0f}'),
    ('action-reaction error `|f_h + f_e|` in settled contact, mean / max',
     ('action_reaction_error_settled_mean_N', 'action_reaction_error_settled_max_N'), 'mN', 1e3, '{:.1f}'),
    ('operator force in free motion, max / rms', ('operator_force_free_max_N', 'operator_force_free_rms_N'),
     'N', 1.0, '{:.3f}'),
    ('static contact force', ('static_contact_force_N',), 'N', 1.0, '{:.2f}'),
    ('impact peak of the wall force', ('peak_contact_force_N',), 'N', 1.0, '{:.1f}'),
)


def _cell(m: Mapping[str, Any], keys: tuple[str, ...], unit: str, scale: float, fmt: str) -> str:
    values = [m.get(k) for k in keys]
    if any(v is None for v in values):
        return 'n/a'
    return ' / '.join(fmt.format(float(v) * scale) for v in values) + f' {unit}'


def render(metrics: Mapping[str, Mapping[str, Any]]) -> str:
    """The table for the controllers of :data:`CONTROLLERS` present in ``metrics`` (name -> metrics)."""
    cols = [(name, title) for name, title in CONTROLLERS if name in metrics]
    if not cols:
        raise ValueError('no metrics of modal or position_symmetric in the file')
    lines = ['| metric | ' + ' | '.join(title for _, title in cols) + ' |',
             '|---|' + '---|' * len(cols)]
    for label, keys, unit, scale, fmt in ROWS:
        lines.append(f'| {label} | ' + ' | '.join(_cell(metrics[n], keys, unit, scale, fmt) for n, _ in cols) + ' |')
    return '\n'.join(lines) + '\n'


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print('usage: bilateral_table.py METRICS_JSON', file=sys.stderr)
        return 2
    try:
        data = json.loads(Path(argv[0]).read_text())
        print(render(data), end='')
    except (OSError, ValueError) as e:
        print(f'bilateral_table.py: {argv[0]}: {e}', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
