"""Print the Markdown table of the paddle-foot metrics, ICEM against the baseline, per terrain.

    .venv/bin/python scripts/paddle_foot_table.py DIR [DIR2]

``DIR/<terrain>/{baseline,icem}/metrics.json`` as written by
``experiments/paddle_foot.sh --icem both --terrain <terrain> --out DIR/<terrain>``. With ``DIR2`` (e.g. the
``--offline`` runs of the same commands) it also says whether every summary value is the same in both. It prints the
full table
(docs/paddle_foot.md), then the compact one (README.md); ``test/unit/test_docs.py`` checks that both are current.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from hadamard_contact_ros.foot.params import TERRAINS

COLUMNS = [('peak_force_bw', 'peak F / BW', '{:.2f}'), ('impact_force_bw', 'impact F / BW (50 ms)', '{:.2f}'),
           ('max_corner_force', 'max corner F [N]', '{:.0f}'), ('liftoffs', 'corner lift-offs', '{}'),
           ('cop_excursion', 'CoP excursion', '{:.2f}'), ('tipped', 'tipped landings', '{}'),
           ('alignment_error', 'alignment error at +50 ms [mrad]', '{:.1f}', 1e3),
           ('settling_roll', 'roll settling [ms]', '{:.0f}', 1e3),
           ('settling_pitch', 'pitch settling [ms]', '{:.0f}', 1e3),
           ('diverged', 'diverged', '{}')]


def _cell(s: dict, col) -> str:
    key, _, fmt, *scale = col
    v = s.get(key)
    if v is None:
        return 'n/a'
    if isinstance(v, bool):
        return 'yes' if v else 'no'
    return fmt.format(v * scale[0] if scale else v)


def summaries(root: Path) -> dict[tuple[str, str], dict]:
    out = {}
    for t in TERRAINS:
        for name in ('baseline', 'icem'):
            f = root / t / name / 'metrics.json'
            if f.exists():
                out[t, name] = json.loads(f.read_text())['summary']
    return out


def render(s: dict[tuple[str, str], dict]) -> str:
    """The full table (docs/paddle_foot.md): one row per terrain and controller."""
    head = '| terrain | controller | ' + ' | '.join(c[1] for c in COLUMNS) + ' |'
    rows = [head, '|' + '---|' * (len(COLUMNS) + 2)]
    for (t, name), v in s.items():
        rows.append(f'| {t} | {"ICEM" if name == "icem" else "baseline"} | ' + ' | '.join(_cell(v, c) for c in COLUMNS)
                    + ' |')
    return '\n'.join(rows)


COMPACT = [('peak_force_bw', 'peak F/BW'), ('liftoffs', 'corner lift-offs'),
           ('cop_excursion', 'CoP excursion (1 = edge)'),
           ('tipped', 'tipped landings'), ('alignment_error', 'alignment error at +50 ms [mrad]')]


def render_compact(s: dict[tuple[str, str], dict]) -> str:
    """The README's table: one row per terrain, each cell ``baseline / ICEM``."""
    cols = {c[0]: c for c in COLUMNS}
    rows = ['| terrain (baseline / ICEM) | ' + ' | '.join(title for _, title in COMPACT) + ' |',
            '|---|' + '---|' * len(COMPACT)]
    for t in dict.fromkeys(t for t, _ in s):
        if (t, 'baseline') in s and (t, 'icem') in s:
            rows.append(f'| {t} | ' + ' | '.join(f'{_cell(s[t, "baseline"], cols[k])} / {_cell(s[t, "icem"], cols[k])}'
                                                  for k, _ in COMPACT) + ' |')
    return '\n'.join(rows)

if __name__ == '__main__':
    a = Path(sys.argv[1])
    print(render(summaries(a)))
    print()
    print(render_compact(summaries(a)))
    if len(sys.argv) > 2:
        b = summaries(Path(sys.argv[2]))
        same = {k: v == b.get(k) for k, v in summaries(a).items()}
        print(f'\n{sum(same.values())} of {len(same)} runs have identical summaries in {sys.argv[2]}'
              + ('' if all(same.values()) else f'; differ: {[k for k, v in same.items() if not v]}'))
