"""Whether a graph run's numbers stand for the controller: the plants' own counters against stated limits.

A run is invalid, with one reason per finding, when

* a plant's watchdog replaced a command by the safe value (``watchdog_steps > 0``): the device then ran
  without its controller, and the result is not the controller's;
* more than ``max_stale_share`` of a plant's steps ran on stale input (``late_steps``: a step for which some
  input brought nothing new during the period, the zero-order hold of free-running); default
  :data:`MAX_STALE_SHARE`, 1 %;
* free-running, the plants' first steps (``first_step_wall`` of their timing summaries) lie more than one
  period (of wall time: ``Ts / real_time_factor``) apart: they did not start together;
* a plant left no counters (no ``counters {...}`` line in its log).

The experiment scripts stop such a run with exit 1 and ``FAILED:`` naming the node and the counter, unless
``--allow-faults`` is given; ``metrics.json`` and ``run.json`` carry ``valid`` and ``reasons`` either way.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

MAX_STALE_SHARE = 0.01


@dataclass(frozen=True)
class Validity:
    valid: bool
    reasons: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        return {'valid': self.valid, 'reasons': list(self.reasons)}


def judge(plants: Sequence[str], counters: Mapping[str, Mapping[str, Any]],
          timing: Mapping[str, Mapping[str, Any]], period: float, free_running: bool,
          max_stale_share: float = MAX_STALE_SHARE) -> Validity:
    """The verdict on one run from the plants' ``counters`` and ``timing`` summaries (by node name);
    ``period``: the wall time of one step."""
    reasons = []
    for node in plants:
        c = counters.get(node)
        if c is None:
            reasons.append(f'{node}: no fault counters in its log (the run did not end normally)')
            continue
        held = int(c.get('watchdog_steps', 0))
        if held > 0:
            reasons.append(f'{node}: watchdog_steps={held} (watchdog_trips={int(c.get("watchdog_trips", 0))}): '
                           f'the watchdog applied zero force in {held} steps')
        steps = int(c.get('step', 0))
        late = int(c.get('late_steps', 0))
        if steps > 0 and late / steps > max_stale_share:
            reasons.append(f'{node}: late_steps={late} of {steps} ({late / steps:.1%} > {max_stale_share:.1%}) '
                           f'ran on stale input')
    spread = start_spread(plants, timing)
    if free_running and spread is not None and spread > period:
        reasons.append(f'the plants did not start together: their first steps lie {spread * 1e3:.3f} ms apart '
                       f'(more than one period, {period * 1e3:g} ms)')
    return Validity(not reasons, reasons)


def start_spread(plants: Sequence[str], timing: Mapping[str, Mapping[str, Any]]) -> float | None:
    """Seconds between the first and the last plant's first step (None with fewer than two plants)."""
    firsts = [timing[n]['first_step_wall'] for n in plants if timing.get(n, {}).get('first_step_wall')]
    return max(firsts) - min(firsts) if len(firsts) > 1 else None
