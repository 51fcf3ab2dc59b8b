"""``analyze``: metrics (JSON) and figures (PNG) from any bag of this package.

    analyze BAG [--out DIR] [--label NAME] [--compare BAG2 ...] [--csv]

The report is chosen from the bag's topics (bilateral: ``/master/joint_states``; paddle foot:
``/foot/joint_states``). ``--compare`` overlays other runs of the same kind; ``--csv`` writes every topic
as a table ``DIR/csv/<topic>.csv`` (one row per message, header stamp and flattened numeric fields).
A missing, truncated or foreign bag gives one error line and exit status 1. A bag that misses loop
messages, or holds messages that do not decode, is analysed on what it holds and says so: a warning line
on stderr per finding, and ``complete``, the steps covered, the steps missing per topic and the
undecodable messages per topic in ``metrics.json``. The timing of the run (lockstep or free-running,
which decides what complete means) is read from the ``params.yaml`` beside the bag (lockstep without one).
"""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path
from typing import Any

from hadamard_contact_ros.bag.errors import BagError
from hadamard_contact_ros.bag.reader import open_bag
from hadamard_contact_ros.experiment.cli_args import Parser, out_problem, usage_error
from hadamard_contact_ros.lockstep.coverage import metrics_fields, run_timing, warnings


def bag_kind(path: Path) -> str:
    with open_bag(path) as bag:
        topics = {c.topic for c in bag.connections}
    if '/master/joint_states' in topics:
        return 'bilateral'
    if '/foot/joint_states' in topics:
        return 'paddle_foot'
    raise BagError(f'{path}: neither a bilateral nor a paddle-foot bag (topics: {", ".join(sorted(topics)) or "none"})')


def _flatten(prefix: str, value: Any, out: dict[str, Any]) -> None:
    if hasattr(value, '__dataclass_fields__'):
        for name in value.__dataclass_fields__:
            if name == '__msgtype__':
                continue
            _flatten(f'{prefix}.{name}' if prefix else name, getattr(value, name), out)
    elif hasattr(value, 'tolist') and not isinstance(value, (int, float)):
        for i, v in enumerate(value.tolist()):
            out[f'{prefix}[{i}]'] = v
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            _flatten(f'{prefix}[{i}]', v, out)
    else:
        out[prefix] = value


def export_csv(path: Path, out: Path) -> list[Path]:
    """One CSV per topic with the bag time and every field of each message (those that do not decode
    are left out, as in the metrics)."""
    rows: dict[str, list[dict[str, Any]]] = {}
    with open_bag(path) as bag:
        for m, msg in bag.decoded():
            flat: dict[str, Any] = {'bag_time_ns': m.timestamp_ns}
            _flatten('', msg, flat)
            rows.setdefault(m.topic, []).append(flat)
    written = []
    (out / 'csv').mkdir(parents=True, exist_ok=True)
    for topic, items in rows.items():
        f = out / 'csv' / (topic.strip('/').replace('/', '__') + '.csv')
        keys = list(dict.fromkeys(k for r in items for k in r))
        with f.open('w', newline='') as fh:
            w = csv.DictWriter(fh, fieldnames=keys)
            w.writeheader()
            w.writerows(items)
        written.append(f)
    return written


def _config_beside(bag: Path) -> Any:
    """The bilateral configuration of the run whose ``params.yaml`` is beside ``bag`` (None without one): its
    wall and settings for the figure."""
    from hadamard_contact_ros.bilateral.config import load_config
    from hadamard_contact_ros.params.errors import ParameterError
    params = Path(bag).resolve().parent / 'params.yaml'
    try:
        return load_config(params) if params.exists() else None
    except (ParameterError, OSError, ValueError):
        return None


def analyze_bilateral(bag: Path, out: Path, label: str, compare: list[Path]) -> dict[str, Any]:
    from hadamard_contact_ros.bilateral.bag_io import run_from_bag
    from hadamard_contact_ros.bilateral.report import report_comparison, report_run

    seen: dict[str, Any] = {}
    run = run_from_bag(bag, report=seen, hold=run_timing(bag, 'master_plant') == 'free_running')
    metrics = report_run(run, out, label, extra={'source': str(bag), **metrics_fields(seen)}, cfg=_config_beside(bag))
    if compare:
        runs, allm = {label: run}, {label: metrics}
        for i, other in enumerate(compare):
            name = other.parent.name if other.name == 'bag' else other.name
            name = name if name not in runs else f'{name}_{i + 1}'
            runs[name] = run_from_bag(other)
            allm[name] = report_run(runs[name], out / 'compare' / name, name, extra={'source': str(other)})
        report_comparison(runs, allm, out / 'compare')
    return metrics


def main(argv: list[str] | None = None) -> None:
    ap = Parser(prog='analyze', description=__doc__.split('\n\n')[0])
    ap.add_argument('bag', type=Path)
    ap.add_argument('--out', type=Path, default=None, help='output folder (default: the bag\'s parent)')
    ap.add_argument('--label', default=None, help='name of the run in titles (default: from the folder)')
    ap.add_argument('--compare', type=Path, action='append', default=[], metavar='BAG2')
    ap.add_argument('--csv', action='store_true', help='also export every topic as CSV')
    a = ap.parse_args(argv)
    problem = out_problem(a.out)
    if problem and 'not a folder' in problem:
        usage_error(ap.prog, problem)
    out = a.out or a.bag.resolve().parent
    try:
        kind = bag_kind(a.bag)
        for other in a.compare:
            if bag_kind(other) != kind:
                raise BagError(f'{other}: a {bag_kind(other)} bag cannot be compared with the {kind} bag {a.bag}')
        label = a.label or (a.bag.resolve().parent.name if a.bag.name == 'bag' else a.bag.name)
        if kind == 'bilateral':
            metrics = analyze_bilateral(a.bag, out, label, a.compare)
        else:
            from hadamard_contact_ros.foot.analysis import analyze_foot_bag  # added with the paddle foot
            metrics = analyze_foot_bag(a.bag, out, label, a.compare)
        if a.csv:
            export_csv(a.bag, out)
    except BagError as e:
        print(f'analyze: {e}', file=sys.stderr)
        sys.exit(1)
    for line in warnings(json.loads((out / 'metrics.json').read_text())):  # what the report says of the bag
        print(f'analyze: warning: {line}', file=sys.stderr)
    shown = {k: v for k, v in metrics.items() if isinstance(v, (int, float)) and not isinstance(v, bool)}
    print(f'analyze: {kind} run {label!r} -> {out}')
    for k, v in list(shown.items())[:20]:
        print(f'  {k}: {v:.6g}')


if __name__ == '__main__':
    main()
