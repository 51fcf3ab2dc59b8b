"""The command-line options the experiment runners and ``simulate`` share, and what they turn into."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from hadamard_contact_ros.bilateral.params import CONTROLLERS
from hadamard_contact_ros.foot.config import PLANT as FOOT_PLANT


def default_out(tag: str) -> Path:
    """A new output folder ``runs/<date>-<time>-<tag>``."""
    return Path('runs') / f'{time.strftime("%Y%m%d-%H%M%S")}-{tag}'


def controllers_arg(text: str) -> list[str]:
    """``--controller modal,position_symmetric``: known names, at least one."""
    names = [c.strip() for c in text.split(',') if c.strip()]
    bad = [c for c in names if c not in CONTROLLERS]
    if bad or not names:
        raise argparse.ArgumentTypeError(f'unknown controller {bad or text!r}; choose from {", ".join(CONTROLLERS)}')
    return names


def add_common_args(ap: argparse.ArgumentParser, *, config: Path, set_metavar: str, set_help: str,
                    offline_help: str, all_in_one_help: str, real_time_help: str) -> None:
    """The options every experiment runner has: output, storage, offline or graph, executor, pacing,
    params file, overrides and the run's wall-time limit."""
    ap.add_argument('--out', type=Path, default=None, help='output folder (default: a new one under runs/)')
    ap.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap')
    ap.add_argument('--offline', action='store_true', help=offline_help)
    ap.add_argument('--all-in-one', action='store_true', help=all_in_one_help)
    ap.add_argument('--executor', choices=('events', 'single'), default='events')
    ap.add_argument('--real-time-factor', type=float, default=None, help=real_time_help)
    ap.add_argument('--config', type=Path, default=config)
    ap.add_argument('--set', action='append', default=[], metavar=set_metavar, help=set_help)
    ap.add_argument('--timeout', type=float, default=600.0, help='wall seconds allowed per run')


def foot_run_sets(a: argparse.Namespace, icem: bool) -> list[str]:
    """The ``--set`` items of one paddle-foot run: the script's options, then the user's own ``--set``."""
    sets = [f'controller.icem={"true" if icem else "false"}']
    if a.terrain is not None:
        sets.append(f'terrain.terrain={a.terrain}')
    if a.steps is not None:
        sets.append(f'walking.steps={a.steps}')
    if a.seed is not None:
        sets.append(f'terrain.seed={a.seed}')
    if getattr(a, 'real_time_factor', None) is not None:
        sets.append(f'{FOOT_PLANT}.real_time_factor={a.real_time_factor!r}')
    return sets + list(a.set)
