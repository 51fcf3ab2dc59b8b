"""``simulate``: an experiment in one process with the nodes' core code; writes bag, metrics and figures.

    simulate [--system bilateral] [--config config/bilateral.yaml] [--controller modal[,position_symmetric,...]]
             [--set NODE.PARAM=VALUE ...] [--out DIR] [--storage mcap|sqlite3] [--no-bag]
    simulate --system paddle_foot [--config config/paddle_foot.yaml] [--icem true|false|both]
             [--terrain T] [--steps N] [--seed S] [--set [NODE.]GROUP.NAME=VALUE ...] [--out DIR] ...

Outputs: :mod:`hadamard_contact_ros.bilateral.offline` and :mod:`hadamard_contact_ros.foot.offline`. The bag
is written as the graph records it, so ``analyze`` reads it like a graph's. Exit status 0; 1 when a
paddle-foot run diverged; 2 on a bad parameter (one line naming it and its range).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hadamard_contact_ros.bilateral import offline as bilateral_offline
from hadamard_contact_ros.bilateral.config import DEFAULT_CONFIG, load_config, parse_overrides
from hadamard_contact_ros.experiment.cli_args import (
    Parser,
    controllers_arg,
    default_out,
    foot_run_sets,
    out_problem,
    usage_error,
)
from hadamard_contact_ros.experiment.runner import cli_main
from hadamard_contact_ros.foot import offline as foot_offline
from hadamard_contact_ros.foot.config import DEFAULT_CONFIG as FOOT_CONFIG
from hadamard_contact_ros.foot.params import TERRAINS

PROG = 'simulate'


def parser() -> argparse.ArgumentParser:
    ap = Parser(prog=PROG, description=(__doc__ or '').split('\n\n')[0])
    ap.add_argument('--system', choices=('bilateral', 'paddle_foot'), default='bilateral')
    ap.add_argument('--config', type=Path, default=None,
                    help=f'params file (default: {DEFAULT_CONFIG} or {FOOT_CONFIG})')
    ap.add_argument('--controller', type=controllers_arg, default=None,
                    help='controller(s), comma separated (default: the one in the params file)')
    ap.add_argument('--set', action='append', default=[], metavar='NODE.PARAM=VALUE',
                    help='override a parameter, e.g. --set environment.enabled=false or controller.kp=3000')
    ap.add_argument('--out', type=Path, default=None, help='output folder (default: a new one under runs/)')
    ap.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap')
    ap.add_argument('--no-bag', action='store_true', help='only metrics and figures')
    foot = ap.add_argument_group('paddle foot (--system paddle_foot)')
    foot.add_argument('--icem', choices=tuple(foot_offline.ICEM_CHOICES), default='true',
                      help='true: ICEM, false: the position-controlled baseline, both: one run of each')
    foot.add_argument('--terrain', choices=TERRAINS, default=None,
                      help="terrain of every landing (default: the params file's)")
    foot.add_argument('--steps', type=int, default=None, help="landings (default: the params file's)")
    foot.add_argument('--seed', type=int, default=None, help='seed of the random terrain')
    foot.add_argument('--no-figures', action='store_true', help='only the bag and metrics.json')
    return ap


def _run(a: argparse.Namespace) -> int:
    if a.system == 'paddle_foot':
        problem = out_problem(a.out, [('icem' if icem else 'baseline') for icem in foot_offline.ICEM_CHOICES[a.icem]])
        if problem:
            usage_error(PROG, problem)
        out = a.out or default_out(f'paddle_foot-{a.terrain or "default"}-{a.icem}-offline')
        runs = {icem: foot_run_sets(a, icem) for icem in foot_offline.ICEM_CHOICES[a.icem]}
        return foot_offline.run_offline(a.config or FOOT_CONFIG, runs, out, a.storage, not a.no_bag,
                                        not a.no_figures, prog=PROG)
    config = a.config or DEFAULT_CONFIG
    cfg = load_config(config, parse_overrides(a.set))
    bilateral_offline.check_steps(cfg)
    controllers = a.controller or [cfg.controller.controller]
    problem = out_problem(a.out, controllers if not a.no_bag else [])
    if problem:
        usage_error(PROG, problem)
    out = a.out or default_out('-'.join(controllers) + '-offline')
    return bilateral_offline.run_offline(config, controllers, a.set, out, a.storage, not a.no_bag, prog=PROG)


def main(argv: list[str] | None = None) -> None:
    a = parser().parse_args(argv)
    a.real_time_factor = None  # offline runs are not paced
    cli_main(PROG, lambda: _run(a))


def main_paddle_foot(argv: list[str] | None = None) -> None:
    """``paddle_foot_simulate``: ``simulate --system paddle_foot`` under its older name."""
    main(['--system', 'paddle_foot', *(sys.argv[1:] if argv is None else argv)])


if __name__ == '__main__':
    main()
