"""``simulate``: an experiment in one process with the nodes' core code; writes bag, metrics and figures.

    simulate [--system bilateral] [--config config/bilateral.yaml] [--controller modal[,position_symmetric,...]]
             [--set NODE.PARAM=VALUE ...] [--out DIR] [--storage mcap|sqlite3] [--no-bag]
    simulate --system paddle_foot [--config config/paddle_foot.yaml] [--icem true|false|both]
             [--terrain T] [--steps N] [--seed S] [--set [NODE.]GROUP.NAME=VALUE ...] [--out DIR] ...

One controller: ``DIR/bag``, ``DIR/metrics.json``, ``DIR/figures/``. Several: the same per controller in
``DIR/<controller>/``, plus ``DIR/metrics.json`` with all of them and ``DIR/figures/comparison.png``
(paddle foot: ``DIR/baseline``, ``DIR/icem`` and ``DIR/figures/landing<j>_compare.png``). The bag is
written as the graph records it, so ``analyze`` reads it like a graph's. Exit status 2 on a bad parameter
(one line naming it and its range).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from hadamard_contact_ros.bag.errors import BagError
from hadamard_contact_ros.bilateral.config import DEFAULT_CONFIG, load_config, parse_overrides
from hadamard_contact_ros.bilateral.params import CONTROLLERS
from hadamard_contact_ros.cli.args import Parser, out_problem, usage_error
from hadamard_contact_ros.params.errors import ParameterError


def default_out(tag: str) -> Path:
    return Path('runs') / f'{time.strftime("%Y%m%d-%H%M%S")}-{tag}'


def controllers_arg(text: str) -> list[str]:
    names = [c.strip() for c in text.split(',') if c.strip()]
    bad = [c for c in names if c not in CONTROLLERS]
    if bad or not names:
        raise argparse.ArgumentTypeError(f'unknown controller {bad or text!r}; choose from {", ".join(CONTROLLERS)}')
    return names


def check_steps(cfg) -> None:
    """Refuse a run without a single control period (``duration`` below ``ts``): it could record nothing to
    analyse, and the error would come only after the run."""
    if cfg.steps < 1:
        raise ParameterError(f'duration={cfg.master.duration:g} s is shorter than one control period '
                             f'(ts={cfg.master.ts:g} s): the run would have no step')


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


def run_paddle_foot(config: Path, runs: dict[bool, list[str]], out: Path, storage: str, bag: bool,
                    figures: bool = True) -> int:
    """The paddle-foot walk offline, one run per ``{icem: --set items}``; same outputs as the graph's runner
    (``DIR/params.yaml``, ``DIR/bag``, ``DIR/metrics.json``, ``DIR/figures``)."""
    import yaml

    from hadamard_contact_ros.experiment.paddle_foot import effective_sections, summary_line
    from hadamard_contact_ros.foot.analysis import label_of, report_comparison, report_result
    from hadamard_contact_ros.foot.bag_io import write_result_bag
    from hadamard_contact_ros.foot.config import config_of, params_document
    from hadamard_contact_ros.foot.simulate import simulate

    results, metrics = {}, {}
    for icem, sets in runs.items():
        sections = effective_sections(config, sets)
        cfg = config_of(sections)
        name = 'icem' if icem else 'baseline'
        where = out if len(runs) == 1 else out / name
        t0 = time.perf_counter()
        r = simulate(cfg)
        wall = time.perf_counter() - t0
        where.mkdir(parents=True, exist_ok=True)
        (where / 'params.yaml').write_text(yaml.safe_dump(params_document(sections), sort_keys=False))
        if bag:
            if (where / 'bag').exists():
                raise ParameterError(f'{where / "bag"} exists already; choose another --out')
            write_result_bag(r, where / 'bag', storage)
        m = report_result(r, where, label_of(r), {'source': 'simulate', 'wall_time_s': wall}, figures=figures)
        results[name], metrics[name] = r, m
        steps = len(r.t) - 1
        print(f'simulate: paddle_foot {name}: {steps} steps in {wall:.3f} s '
              f'({steps * cfg.plant.control_period / wall:.1f}x real time) -> {where}')
    if len(runs) > 1:
        report_comparison(results, metrics, out, figures=figures)
    for name, m in metrics.items():
        print(summary_line(name, m['summary']))
    print(f'simulate: wrote {out}')
    return 0


def main(argv: list[str] | None = None) -> None:
    ap = Parser(prog='simulate', description=__doc__.split('\n\n')[0])
    ap.add_argument('--system', choices=('bilateral', 'paddle_foot'), default='bilateral')
    ap.add_argument('--config', type=Path, default=None,
                    help=f'params file (default: {DEFAULT_CONFIG} or config/paddle_foot.yaml)')
    ap.add_argument('--controller', type=controllers_arg, default=None,
                    help='controller(s), comma separated (default: the one in the params file)')
    ap.add_argument('--set', action='append', default=[], metavar='NODE.PARAM=VALUE',
                    help='override a parameter, e.g. --set environment.enabled=false')
    ap.add_argument('--out', type=Path, default=None, help='output folder (default: a new one under runs/)')
    ap.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap')
    ap.add_argument('--no-bag', action='store_true', help='only metrics and figures')
    foot = ap.add_argument_group('paddle foot (--system paddle_foot)')
    foot.add_argument('--icem', choices=('true', 'false', 'both'), default='true')
    foot.add_argument('--terrain', default=None, help='flat, height_error, slope_lateral, slope_longitudinal, '
                      'bump or random (default: the params file\'s)')
    foot.add_argument('--steps', type=int, default=None, help='landings (default: the params file\'s)')
    foot.add_argument('--seed', type=int, default=None, help='seed of the random terrain')
    foot.add_argument('--no-figures', action='store_true')
    a = ap.parse_args(argv)
    if a.system == 'paddle_foot':
        from hadamard_contact_ros.experiment import paddle_foot as pf
        from hadamard_contact_ros.experiment.runner import cli_main
        from hadamard_contact_ros.foot.config import DEFAULT_CONFIG as FOOT_CONFIG
        a.real_time_factor = None
        config = a.config or FOOT_CONFIG
        problem = out_problem(a.out, [('icem' if icem else 'baseline') for icem in pf.MODES[a.icem]])
        if problem:
            usage_error(ap.prog, problem)
        out = a.out or default_out(f'paddle_foot-{a.terrain or "default"}-{a.icem}-offline')
        runs = {icem: pf.run_sets(a, icem) for icem in pf.MODES[a.icem]}
        cli_main('simulate', lambda: run_paddle_foot(config, runs, out, a.storage, not a.no_bag,
                                                     not a.no_figures))
        return
    a.config = a.config or DEFAULT_CONFIG
    try:
        cfg = load_config(a.config, parse_overrides(a.set))
        check_steps(cfg)
        controllers = a.controller or [cfg.controller.controller]
        problem = out_problem(a.out, controllers if not a.no_bag else [])
        if problem:
            usage_error(ap.prog, problem)
        out = a.out or default_out('-'.join(controllers) + '-offline')
        sys.exit(run_bilateral(a.config, controllers, a.set, out, a.storage, not a.no_bag))
    except ParameterError as e:
        print(f'simulate: parameter error: {e}', file=sys.stderr)
        sys.exit(2)
    except (BagError, OSError) as e:
        print(f'simulate: FAILED: {e}', file=sys.stderr)
        sys.exit(1)


if __name__ == '__main__':
    main()
