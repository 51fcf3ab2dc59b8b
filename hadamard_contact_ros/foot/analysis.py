"""Metrics and figures of paddle-foot runs into an output folder (shared by the graph runner, ``simulate``
and ``analyze``).

One run: ``out/metrics.json`` (``label``, ``source``, ``summary``, ``per_landing``, ``parameters``; see
:mod:`hadamard_contact_ros.foot.metrics`) and ``out/figures/walk_<label>.png`` (Fig. 6: body and feet),
``out/figures/modes_<label>.png`` (Figs. 7/8: gap and force modes through the landings). Several runs:
``out/metrics.json`` holding each run's metrics by name and, for a baseline and an ICEM run of the same
walk, ``out/figures/landing<j>_compare.png`` for the first landings.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from hadamard_contact_ros.foot.config import flat_parameters
from hadamard_contact_ros.foot.figures import plot_landing_compare, plot_modes, plot_walk
from hadamard_contact_ros.foot.metrics import jsonable, run_metrics
from hadamard_contact_ros.foot.simulate import FootResult


def label_of(r: FootResult) -> str:
    return 'icem' if r.config.controller.icem else 'baseline'


def write_json(path: Path, data: Any) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(jsonable(data), indent=2, allow_nan=False) + '\n')


def report_result(r: FootResult, out: Path, label: str, extra: Mapping[str, Any] | None = None,
                  figures: bool = True) -> dict[str, Any]:
    """``out/metrics.json`` and the run's figures; returns the metrics."""
    metrics: dict[str, Any] = {'label': label, **dict(extra or {}), **run_metrics(r),
                               'parameters': flat_parameters(r.config)}
    write_json(out / 'metrics.json', metrics)
    if figures:
        plot_walk(r, out / 'figures' / f'walk_{label}.png')
        plot_modes(r, out / 'figures' / f'modes_{label}.png')
    return metrics


def report_comparison(results: Mapping[str, FootResult], metrics: Mapping[str, Mapping[str, Any]], out: Path,
                      landings: int = 2, figures: bool = True) -> list[Path]:
    """``out/metrics.json`` with every run's metrics; landing figures for a baseline/ICEM pair."""
    write_json(out / 'metrics.json', {name: dict(m) for name, m in metrics.items()})
    if not figures:
        return []
    base = [r for r in results.values() if not r.config.controller.icem]
    icem = [r for r in results.values() if r.config.controller.icem]
    written = []
    if base and icem:
        b, i = base[0], icem[0]
        for j in range(1, min(landings, b.config.walking.steps, i.config.walking.steps) + 1):
            written.append(plot_landing_compare(b, i, out / 'figures' / f'landing{j}_compare.png', j))
    return written


def summary_line(name: str, s: Mapping[str, Any]) -> str:
    """One line of a run's summary metrics (``n/a`` where a metric is undefined, e.g. no landing)."""
    def num(key: str, fmt: str, scale: float = 1.0) -> str:
        v = s.get(key)
        return 'n/a' if v is None or v != v else format(scale * v, fmt)
    return (f"{name:8s} {s['terrain']:18s} peak {num('peak_force_bw', '.2f')} BW  impact "
            f"{num('impact_force_bw', '.2f')} BW  corner {num('max_corner_force', '.0f')} N  lift-offs "
            f"{s['liftoffs']}  CoP {num('cop_excursion', '.2f')}  tipped {s['tipped']}  align "
            f"{num('alignment_error', '.1f', 1e3)} mrad  diverged {s['diverged']}")


def analyze_foot_bag(bag: Path, out: Path, label: str, compare: list[Path]) -> dict[str, Any]:
    """Read a paddle-foot bag by header stamps, rebuild the run, write its metrics and figures (and, with
    ``compare``, each other bag's under ``out/compare/<name>`` plus the comparison there). Returns the
    run's summary with its label."""
    from hadamard_contact_ros.foot.bag_io import result_from_bag
    from hadamard_contact_ros.lockstep.coverage import metrics_fields

    seen: dict[str, int] = {}
    r = result_from_bag(bag, conflicts='first', report=seen)
    metrics = report_result(r, out, label, {'source': str(bag), **metrics_fields(seen)})
    if compare:
        results, allm = {label: r}, {label: metrics}
        for i, other in enumerate(compare):
            name = other.parent.name if other.name == 'bag' else other.name
            name = name if name not in results else f'{name}_{i + 1}'
            results[name] = result_from_bag(other, conflicts='first')
            allm[name] = report_result(results[name], out / 'compare' / name, name, {'source': str(other)})
        report_comparison(results, allm, out / 'compare')
    return {'label': label, **metrics['summary']}
