"""The paddle-foot walk offline, in one process with the nodes' core code (``simulate --system paddle_foot``).

Per run the same outputs as the graph's runner: ``DIR/params.yaml`` (the effective params file),
``DIR/bag`` (written as the graph records it), ``DIR/metrics.json`` and ``DIR/figures/``.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

import yaml

from hadamard_contact_ros.foot.analysis import label_of, report_comparison, report_result, summary_line
from hadamard_contact_ros.foot.bag_io import write_result_bag
from hadamard_contact_ros.foot.config import config_of, effective_sections, params_document
from hadamard_contact_ros.foot.simulate import FootResult, simulate
from hadamard_contact_ros.params.errors import ParameterError

ICEM_CHOICES: dict[str, tuple[bool, ...]] = {'true': (True,), 'false': (False,), 'both': (False, True)}
"""``--icem`` to the runs it asks for (``both``: the baseline first, then ICEM on the same walk)."""


def run_name(icem: bool) -> str:
    return 'icem' if icem else 'baseline'


def run_offline(config: Path, runs: dict[bool, list[str]], out: Path, storage: str, bag: bool,
                figures: bool = True, prog: str = 'simulate') -> int:
    """One offline run per ``{icem: --set items}`` into ``out`` (several: ``out/baseline``, ``out/icem``).

    Returns 0, or 1 when a run diverged (its outputs are still written, and the line on stderr names it).
    """
    results: dict[str, FootResult] = {}
    metrics: dict[str, dict[str, Any]] = {}
    for icem, sets in runs.items():
        sections = effective_sections(config, sets)
        cfg = config_of(sections)
        name = run_name(icem)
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
        print(f'{prog}: paddle_foot {name}: {steps} steps in {wall:.3f} s '
              f'({steps * cfg.plant.control_period / wall:.1f}x real time) -> {where}')
    if len(runs) > 1:
        report_comparison(results, metrics, out, figures=figures)
    for name, m in metrics.items():
        print(summary_line(name, m['summary']))
    print(f'{prog}: wrote {out}')
    diverged = [name for name, m in metrics.items() if m['summary']['diverged']]
    if diverged:
        print(f'{prog}: FAILED: the {" and ".join(diverged)} run diverged (see {out})', file=sys.stderr)
        return 1
    return 0
