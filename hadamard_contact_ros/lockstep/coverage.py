"""Which steps of a run a bag holds, and whether that makes the run complete. Pure Python, no ROS.

A loop message is identified by its header stamp: step ``k = stamp / Ts``. A run of ``N`` steps has the
states ``0..N`` of every plant and the answers (commands, forces, the controller's outputs) ``0..N-1``.

* Lockstep: complete when every loop topic holds every one of its steps. Each plant waits for each input
  of each step, so a message the bag lacks was sent and lost by the recorder (or the run ended early).
* Free-running: complete when every state topic holds every step ``0..N``. The plants tick on their own
  timers and apply the newest command they have (zero-order hold), so an answer topic may lack steps
  without anything being lost; those steps are counted as ``held`` (the analysis holds the previous
  answer, as the plant did), not as missing.

The analysis uses the steps up to the first gap (``covered``); a report of an incomplete run says so
(``complete: false`` and the steps covered), it never passes a prefix off as the run.
"""

from __future__ import annotations

import re
from collections.abc import Collection, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


def step_ranges(steps: Iterable[int]) -> list[tuple[int, int]]:
    """Sorted steps as inclusive ranges: ``[3, 4, 5, 9] -> [(3, 5), (9, 9)]``."""
    out: list[tuple[int, int]] = []
    for k in sorted(set(steps)):
        if out and k == out[-1][1] + 1:
            out[-1] = (out[-1][0], k)
        else:
            out.append((k, k))
    return out


def format_ranges(ranges: list[tuple[int, int]], limit: int = 6) -> str:
    """``64-66, 70`` (the first ``limit`` ranges, then how many more)."""
    parts = [f'{a}' if a == b else f'{a}-{b}' for a, b in ranges[:limit]]
    if len(ranges) > limit:
        parts.append(f'... ({len(ranges) - limit} more ranges)')
    return ', '.join(parts)


def count(ranges: list[tuple[int, int]]) -> int:
    return sum(b - a + 1 for a, b in ranges)


@dataclass
class Coverage:
    """The steps a bag holds of a run of ``expected`` steps (see the module doc)."""

    expected: int
    """``N``: steps of the run (states ``0..N``, answers ``0..N-1``)."""
    covered: int
    """Steps the analysis uses: up to the first gap of any topic it needs."""
    free_running: bool
    missing: dict[str, list[tuple[int, int]]] = field(default_factory=dict)
    """Per topic, the steps that must be there and are not."""
    held: dict[str, int] = field(default_factory=dict)
    """Free-running: per answer topic, the steps without an answer (the plant held the one before)."""

    @property
    def complete(self) -> bool:
        return not self.missing

    def as_dict(self) -> dict[str, Any]:
        """The fields of ``metrics.json``."""
        out: dict[str, Any] = {'complete': self.complete, 'steps_expected': self.expected,
                               'steps_covered': self.covered,
                               'timing': 'free_running' if self.free_running else 'lockstep'}
        if self.missing:
            out['missing_steps'] = {t: {'count': count(r), 'steps': format_ranges(r, limit=50)}
                                    for t, r in self.missing.items()}
        if self.held:
            out['held_steps'] = dict(self.held)
        return out



def _per_topic(counts: Mapping[str, int]) -> str:
    return ', '.join(f'{n} on {t}' for t, n in sorted(counts.items()))


def metrics_fields(report: Mapping[str, Any]) -> dict[str, Any]:
    """What ``metrics.json`` says about the bag it was computed from, from the ``report`` of
    ``run_from_bag``/``result_from_bag`` (plus ``recorder_lost`` where a runner knows it): the coverage
    (``complete``, steps expected and covered, steps missing per topic), the messages that do not decode
    per topic (``undecodable``), those left out as malformed or contradicting (``bag``)."""
    left_out = ('malformed', 'conflicts', 'parameter_changes')
    out = {**report['coverage'], 'undecodable': dict(report.get('undecodable', {})),
           'bag': {k: report[k] for k in left_out if k in report}}
    if 'recorder_lost' in report:
        out['recorder_lost'] = report['recorder_lost']
    return out


def warnings(fields: Mapping[str, Any], incomplete: bool = True) -> list[str]:
    """One line per thing a reader of :func:`metrics_fields` must know: undecodable or contradicting
    messages left out, a loss the recorder reports, and (``incomplete``) the steps missing."""
    out = []
    undecodable = fields.get('undecodable') or {}
    if undecodable:
        out.append(f'{sum(undecodable.values())} message(s) in the bag do not decode ({_per_topic(undecodable)}): '
                   f'left out; something else published on the graph\'s topics')
    bag = fields.get('bag') or {}
    if bag.get('malformed') or bag.get('conflicts'):
        out.append(f'the bag holds {bag.get("malformed", 0)} malformed messages (left out) and '
                   f'{bag.get("conflicts", 0)} that contradict an earlier one for the same step (the first '
                   f'kept): something else published on the graph\'s topics')
    if fields.get('recorder_lost') and fields.get('complete'):
        out.append(f'the recorder reports {fields["recorder_lost"]} message(s) lost, none of them a loop '
                   f'message the analysis needs')
    if incomplete and fields.get('complete') is False:
        out.append(f'incomplete run: {describe(fields)}; the metrics cover the first {fields["steps_covered"]} of '
                   f'{fields["steps_expected"]} steps (complete: false)')
    return out


def describe(cov: Mapping[str, Any]) -> str:
    """One line from :meth:`Coverage.as_dict`: which topic misses which steps."""
    return '; '.join(f'{t} misses {m["count"]} steps ({m["steps"]})' for t, m in cov.get('missing_steps', {}).items())


def coverage(steps: Mapping[str, Collection[int]], states: Iterable[str], answers: Iterable[str], covered: int,
             expected: int | None = None, free_running: bool = False) -> Coverage:
    """The :class:`Coverage` of the recorded ``steps`` per topic. ``expected`` defaults to the last state
    step recorded on any state topic (a bag on its own does not tell how long the run was meant to be)."""
    states, answers = list(states), list(answers)
    if expected is None:
        expected = max((max(steps[t]) for t in states if steps.get(t)), default=0)
    missing: dict[str, list[tuple[int, int]]] = {}
    held: dict[str, int] = {}
    for topic in states + answers:
        need = expected + 1 if topic in states else expected
        have = steps.get(topic, ())
        gaps = step_ranges(k for k in range(need) if k not in have)
        if not gaps:
            continue
        if free_running and topic not in states:
            held[topic] = count(gaps)
        else:
            missing[topic] = gaps
    return Coverage(expected, min(covered, expected), free_running, missing, held)


_RECORDED = re.compile(r'recorded (\d+) messages on (\d+) topics to .* \(lost (\d+)\)')


def recorder_loss(log: Path) -> int | None:
    """``L`` of the recorder's last ``recorded M messages on N topics to PATH (lost L)`` line, None if its
    log has no such line (it did not close the bag)."""
    try:
        text = log.read_text(errors='replace')
    except OSError:
        return None
    found = _RECORDED.findall(text)
    return int(found[-1][2]) if found else None


def run_timing(bag: str | Path, node: str) -> str | None:
    """``lockstep`` or ``free_running``: the ``timing`` of ``node`` (or of ``'**'``) in the ``params.yaml``
    of the run beside ``bag`` (lockstep, the default, when neither sets it); None without a readable one."""
    import yaml

    side = Path(bag).resolve().parent / 'params.yaml'
    try:
        doc = yaml.safe_load(side.read_text())
    except (OSError, yaml.YAMLError, UnicodeDecodeError):
        return None
    if not isinstance(doc, dict):
        return None
    for section in (node, '**'):
        params = (doc.get(section) or {}).get('ros__parameters') if isinstance(doc.get(section), dict) else None
        if isinstance(params, dict) and params.get('timing') in ('lockstep', 'free_running'):
            return str(params['timing'])
    return 'lockstep'
