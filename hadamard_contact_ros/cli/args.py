"""What every command line of the package checks before it runs anything: one line per usage error.

:class:`Parser` is :class:`argparse.ArgumentParser` whose errors are one line on stderr (``prog: error:
...``, exit 2) instead of the usage block and the error. :func:`positive_float` is the type of a wall-time
bound. :func:`out_problem` says why ``--out`` cannot take a run's outputs (a file, or a bag already there),
before the run rather than after it.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn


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
