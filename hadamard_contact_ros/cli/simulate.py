"""``simulate``: an experiment in one process with the nodes' core code; writes bag, metrics and figures.

    simulate [--config config/bilateral.yaml] [--controller modal[,position_symmetric,...]]
             [--set NODE.PARAM=VALUE ...] [--out DIR] [--storage mcap|sqlite3] [--no-bag]

One controller: ``DIR/bag``, ``DIR/metrics.json``, ``DIR/figures/``. Several: the same per controller in
``DIR/<controller>/``, plus ``DIR/metrics.json`` with all of them and ``DIR/figures/comparison.png``.
Exit status 2 on a bad parameter (one line naming it and its range).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from hadamard_contact_ros.bilateral.config import DEFAULT_CONFIG, load_config, parse_overrides
from hadamard_contact_ros.bilateral.params import CONTROLLERS
from hadamard_contact_ros.params.errors import ParameterError


def default_out(tag: str) -> Path:
    return Path('runs') / f'{time.strftime("%Y%m%d-%H%M%S")}-{tag}'


def controllers_arg(text: str) -> list[str]:
    names = [c.strip() for c in text.split(',') if c.strip()]
    bad = [c for c in names if c not in CONTROLLERS]
    if bad or not names:
        raise argparse.ArgumentTypeError(f'unknown controller {bad or text!r}; choose from {", ".join(CONTROLLERS)}')
    return names


def run_bilateral(config: Path, controllers: list[str], sets: list[str], out: Path, storage: str,
                  bag: bool) -> int:
    from hadamard_contact_ros.bilateral.bag_io import write_run_bag
    from hadamard_contact_ros.bilateral.report import report_comparison, report_run
    from hadamard_contact_ros.bilateral.simulate import simulate

    overrides = parse_overrides(sets)
    runs, metrics = {}, {}
    for name in controllers:
        ov = {k: dict(v) for k, v in overrides.items()}
        ov.setdefault('bilateral_controller', {})['controller'] = name
        cfg = load_config(config, ov)
        t0 = time.perf_counter()
        run = simulate(cfg)
        wall = time.perf_counter() - t0
        where = out if len(controllers) == 1 else out / name
        if bag:
            write_run_bag(run, where / 'bag', storage)
        m = report_run(run, where, name, cfg.wall.position if cfg.wall.enabled else None,
                       {'source': 'simulate', 'wall_time_s': wall})
        runs[name], metrics[name] = run, m
        print(f'simulate: {name}: {cfg.steps} steps in {wall:.3f} s ({cfg.steps * cfg.master.ts / wall:.0f}x '
              f'real time) -> {where}')
    if len(controllers) > 1:
        report_comparison(runs, metrics, out)
    print(f'simulate: wrote {out}')
    return 0


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog='simulate', description=__doc__.split('\n\n')[0])
    ap.add_argument('--system', choices=('bilateral',), default='bilateral')
    ap.add_argument('--config', type=Path, default=DEFAULT_CONFIG, help='params file (default: %(default)s)')
    ap.add_argument('--controller', type=controllers_arg, default=None,
                    help='controller(s), comma separated (default: the one in the params file)')
    ap.add_argument('--set', action='append', default=[], metavar='NODE.PARAM=VALUE',
                    help='override a parameter, e.g. --set environment.enabled=false')
    ap.add_argument('--out', type=Path, default=None, help='output folder (default: a new one under runs/)')
    ap.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap')
    ap.add_argument('--no-bag', action='store_true', help='only metrics and figures')
    a = ap.parse_args(argv)
    try:
        controllers = a.controller or [load_config(a.config, parse_overrides(a.set)).controller.controller]
        out = a.out or default_out('-'.join(controllers) + '-offline')
        sys.exit(run_bilateral(a.config, controllers, a.set, out, a.storage, not a.no_bag))
    except ParameterError as e:
        print(f'simulate: parameter error: {e}', file=sys.stderr)
        sys.exit(2)


if __name__ == '__main__':
    main()
