"""The command-line options the experiment runners, ``simulate`` and ``analyze`` share, and what they turn into.

:class:`Parser` is :class:`argparse.ArgumentParser` whose errors are one line on stderr (``prog: error:
...``, exit 2) instead of the usage block and the error. :func:`positive_float` is the type of a wall-time
bound. :func:`out_problem` says why ``--out`` cannot take a run's outputs (a file, or a bag already there),
before the run rather than after it.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

from hadamard_contact_ros.bilateral.params import CONTROLLERS
from hadamard_contact_ros.foot.config import CONTROLLER as FOOT_CONTROLLER
from hadamard_contact_ros.foot.config import PLANT as FOOT_PLANT


class Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        usage_error(self.prog, f'{message} (see --help)')


def usage_error(prog: str, message: str) -> NoReturn:
    print(f'{prog}: error: {" ".join(message.split())}', file=sys.stderr)
    sys.exit(2)


def positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
    if not v > 0 or v == float('inf'):
        raise argparse.ArgumentTypeError(f'{text} must be a positive number of seconds')
    return v


def out_problem(out: Path | None, runs: Sequence[str] = ()) -> str | None:
    """Why ``out`` (None: a new folder) cannot take the outputs of ``runs`` (one: ``out/bag``; several:
    ``out/<run>/bag``): a non-folder in the way of it or of one of its parents, or a bag there already;
    None if it can."""
    if out is None:
        return None
    for p in (out, *out.parents):
        if p.exists() and not p.is_dir():
            return f'--out {out}: {p} exists and is not a folder'
    for bag in [out / 'bag'] if len(runs) <= 1 else [out / r / 'bag' for r in runs]:
        if bag.exists():
            return f'--out {out}: {bag} exists already; choose another --out'
    return None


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
                    offline_help: str, real_time_help: str) -> None:
    """The options every experiment runner has: output, storage, offline or graph, executor, pacing,
    params file, overrides and the run's wall-time limit (the process layout:
    :func:`hadamard_contact_ros.experiment.processes.add_arguments`)."""
    ap.add_argument('--out', type=Path, default=None, help='output folder (default: a new one under runs/)')
    ap.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap')
    ap.add_argument('--offline', action='store_true', help=offline_help)
    ap.add_argument('--executor', choices=('events', 'single'), default='events')
    ap.add_argument('--real-time-factor', type=float, default=None, help=real_time_help)
    ap.add_argument('--config', type=Path, default=config)
    ap.add_argument('--set', action='append', default=[], metavar=set_metavar, help=set_help)
    ap.add_argument('--timeout', type=positive_float, default=600.0, help='wall seconds allowed per run')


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
    if getattr(a, 'timing', None) is not None:
        sets += [f'{FOOT_PLANT}.timing={a.timing}', f'{FOOT_CONTROLLER}.timing={a.timing}']
    return sets + list(a.set)
