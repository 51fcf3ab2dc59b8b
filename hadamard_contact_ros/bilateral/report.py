"""Metrics and figures of bilateral runs into an output folder (shared by ``simulate`` and ``analyze``)."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from hadamard_contact_ros.bilateral.figures import TITLES, plot_comparison, plot_run
from hadamard_contact_ros.bilateral.metrics import bilateral_metrics
from hadamard_contact_ros.bilateral.simulate import BilateralRun

FIGURE_NAMES = {'modal': 'fig3_modal.png', 'position_symmetric': 'fig2_position_symmetric.png',
                'position_symmetric_dob': 'position_symmetric_dob.png'}


def _clean(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def write_json(path: Path, data: Mapping[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({k: (_clean(v) if not isinstance(v, Mapping) else
                                    {kk: _clean(vv) for kk, vv in v.items()}) for k, v in data.items()},
                               indent=2, sort_keys=False) + '\n')


def report_run(run: BilateralRun, out: Path, label: str, wall: float | None = None,
               extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """``out/metrics.json`` and ``out/figures/<fig>.png`` for one run; returns the metrics."""
    metrics: dict[str, Any] = {'label': label, **bilateral_metrics(run)}
    if extra:
        metrics.update(extra)
    write_json(out / 'metrics.json', metrics)
    plot_run(run, out / 'figures' / FIGURE_NAMES.get(label, f'{label}.png'), TITLES.get(label, label), wall)
    return metrics


def report_comparison(runs: Mapping[str, BilateralRun], metrics: Mapping[str, Mapping[str, Any]], out: Path
                      ) -> Path:
    """``out/figures/comparison.png`` and ``out/metrics.json`` holding every run's metrics."""
    write_json(out / 'metrics.json', {name: dict(m) for name, m in metrics.items()})
    return plot_comparison(runs, out / 'figures' / 'comparison.png')
