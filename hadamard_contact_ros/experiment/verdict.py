"""The runners' verdict on the bag of a run: read it, say what it lacks, fail a run that is not whole.

After the graph has finished, the runner reads ``DIR/bag`` back (by header stamp) through :func:`read_run`
and writes its metrics with :func:`~hadamard_contact_ros.lockstep.coverage.metrics_fields` merged in: ``complete``
(every loop message of every
step is in the bag, :mod:`hadamard_contact_ros.lockstep.coverage`), the steps expected and covered, the steps
missing per topic, the messages that do not decode per topic (``undecodable``), those left out as
malformed or contradicting (``bag``), and the recorder's own loss count from ``DIR/logs/bag_recorder.log``. Then
:func:`check` fails an incomplete run:
``FAILED:`` naming each topic with its missing steps and the recorder's loss count (exit 1); the metrics,
computed on the steps covered and marked ``complete: false``, stay for inspection.

:func:`failure_reason` is what the runner adds to the line of a node that failed: the node's own one
error line from its log and, when the disk of the run is full, ``No space left on device`` (a node that
cannot write may not get its line into its log either).

Left-out messages that do not cost a step (garbage from a foreign publisher, a second message for a step
already recorded) are warnings on stderr, one line per kind, naming topics and counts.
"""

from __future__ import annotations

import shutil
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from hadamard_contact_ros.bag.errors import BagError
from hadamard_contact_ros.experiment.errors import ExperimentError
from hadamard_contact_ros.lockstep.coverage import describe, metrics_fields, recorder_loss, warnings

R = TypeVar('R')


def _loss_note(lost: int | None, log: Path) -> str:
    if lost is None:
        return f'; the recorder did not report closing the bag (see {log})'
    return f'; the recorder reports {lost} message(s) lost ({log})'


def read_run(prog: str, where: Path, read: Callable[[dict[str, Any]], R]) -> tuple[R, dict[str, Any]]:
    """``read(report)`` (``run_from_bag``/``result_from_bag`` of ``where/bag``) and its report, with the
    recorder's loss count added; a bag that cannot be analysed at all is one ``FAILED`` line."""
    report: dict[str, Any] = {}
    log = where / 'logs' / 'bag_recorder.log'
    try:
        result = read(report)
    except BagError as e:
        cov = report.get('coverage')
        missing = f'; {describe(cov)}' if cov and not cov['complete'] else ''
        raise ExperimentError(f'{e}{missing}{_loss_note(recorder_loss(log), log)}; no metrics written') from None
    report['recorder_lost'] = recorder_loss(log)
    for line in warnings(metrics_fields(report), incomplete=False):  # check() fails an incomplete run
        print(f'{prog}: warning: {line}', file=sys.stderr, flush=True)
    return result, report


def check(where: Path, report: dict[str, Any]) -> None:
    """Raise :class:`ExperimentError` (``FAILED``, exit 1) if the bag misses loop messages of the run."""
    cov = report['coverage']
    if cov['complete']:
        return
    log = where / 'logs' / 'bag_recorder.log'
    raise ExperimentError(
        f'the bag {where / "bag"} misses loop messages of the {cov["timing"]} run of {cov["steps_expected"]} '
        f'steps: {describe(cov)}{_loss_note(report.get("recorder_lost"), log)}; {where / "metrics.json"} '
        f'holds the first {cov["steps_covered"]} steps only, marked complete: false')


def failure_reason(name: str, log: Path) -> str:
    """``': <the node's first error line>'`` (a line of its log starting ``<name>: ``), plus a note if the
    disk holding the log is full; ``''`` if there is neither."""
    try:
        lines = log.read_text(errors='replace').splitlines()
    except OSError:
        lines = []
    own = [t[len(name) + 2:].strip() for t in lines if t.startswith(f'{name}: ')]
    reason = f': {own[0]}' if own else ''
    try:
        full = shutil.disk_usage(log.parent).free == 0
    except OSError:
        full = False
    if full and 'No space left on device' not in reason:
        reason += f' (No space left on device: the disk of {log.parent.parent} is full)'
    return reason
