"""Offline ICEM paddle-foot run: ``simulate`` -> ``metrics.json`` and ``figures/*.png``.

    python -m hadamard_contact_ros.foot.cli --icem true --terrain slope_lateral --steps 4 --seed 0 --out runs/x
    python -m hadamard_contact_ros.foot.cli --icem both --terrain height_error --out runs/y
    ... --set controller.kp=3000 --set terrain.height_error=-0.01     (any parameter, see FootSimConfig)

``--icem both`` runs the baseline and ICEM on the same terrain, writes both metrics and the comparison
figure. Exit status 0, or 1 if a run diverged, 2 on bad parameters.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import yaml

from hadamard_contact_ros.foot.figures import plot_landing_compare, plot_modes, plot_walk
from hadamard_contact_ros.foot.metrics import jsonable, run_metrics
from hadamard_contact_ros.foot.params import TERRAINS, FootSimConfig
from hadamard_contact_ros.foot.simulate import simulate
from hadamard_contact_ros.params import ParameterError, to_mapping


def _value(text: str) -> Any:
    return yaml.safe_load(text)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog='paddle_foot_simulate', description=__doc__.split('\n')[0])
    ap.add_argument('--icem', choices=('true', 'false', 'both'), default='true')
    ap.add_argument('--terrain', choices=TERRAINS, default='height_error')
    ap.add_argument('--steps', type=int, default=4, help='landings (alternating feet)')
    ap.add_argument('--seed', type=int, default=0, help='seed of the random terrain')
    ap.add_argument('--out', type=Path, default=Path('runs/paddle_foot'))
    ap.add_argument('--set', action='append', default=[], metavar='GROUP.NAME=VALUE',
                    help='any parameter, e.g. controller.kp=3000 (repeatable)')
    ap.add_argument('--no-figures', action='store_true')
    return ap.parse_args(argv)


def config_for(args: argparse.Namespace, icem: bool) -> FootSimConfig:
    values: dict[str, Any] = {'controller.icem': icem, 'terrain.terrain': args.terrain,
                              'walking.steps': args.steps, 'terrain.seed': args.seed}
    for item in args.set:
        key, sep, val = item.partition('=')
        if not sep:
            raise ParameterError(f'--set {item!r}: expected GROUP.NAME=VALUE')
        values[key.strip()] = _value(val)
    return FootSimConfig.from_mapping(values)


def _params(cfg: FootSimConfig) -> dict[str, Any]:
    out = {}
    for name in ('plant', 'ground', 'terrain', 'walking', 'controller', 'metrics'):
        out.update(to_mapping(getattr(cfg, name), prefix=name + '.'))
    return out


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    modes = {'true': (True,), 'false': (False,), 'both': (False, True)}[args.icem]
    try:
        configs = {icem: config_for(args, icem) for icem in modes}
    except ParameterError as e:
        print(f'paddle_foot_simulate: {e}', file=sys.stderr)
        return 2
    out: Path = args.out
    fig_dir = out / 'figures'
    results, metrics = {}, {}
    for icem, cfg in configs.items():
        r = simulate(cfg)
        name = 'icem' if icem else 'baseline'
        results[name] = r
        metrics[name] = {**run_metrics(r), 'parameters': _params(cfg)}
        if not args.no_figures:
            plot_walk(r, fig_dir / f'walk_{name}.png')
            plot_modes(r, fig_dir / f'modes_{name}.png')
    if len(results) == 2 and not args.no_figures:
        for j in range(1, min(args.steps, 2) + 1):
            plot_landing_compare(results['baseline'], results['icem'], fig_dir / f'landing{j}_compare.png', j)
    doc = metrics[next(iter(metrics))] if len(metrics) == 1 else metrics
    out.mkdir(parents=True, exist_ok=True)
    (out / 'metrics.json').write_text(json.dumps(jsonable(doc), indent=2, allow_nan=False) + '\n')
    for name, m in metrics.items():
        s = m['summary']
        print(f"{name:8s} {s['terrain']:18s} peak {s['peak_force_bw']:.2f} BW  corner {s['max_corner_force']:.0f} N  "
              f"lift-offs {s['liftoffs']}  CoP {s['cop_excursion']:.2f}  tipped {s['tipped']}  "
              f"align {1e3 * s['alignment_error']:.1f} mrad  diverged {s['diverged']}")
    return 1 if any(m['summary']['diverged'] for m in metrics.values()) else 0


if __name__ == '__main__':
    sys.exit(main())
