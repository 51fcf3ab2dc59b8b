"""Metrics and figures of bilateral runs into an output folder (shared by ``simulate`` and ``analyze``)."""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from hadamard_contact_ros.bilateral.config import DEFAULT_CONFIG, BilateralConfig, load_config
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


def settings_text(cfg: BilateralConfig, most: int = 6) -> str:
    """The run's parameters that differ from the default experiment (``config/bilateral.yaml`` with the
    same controller), ``node.name=value`` comma separated (at most ``most``, then ``...``); '' if none. A
    figure's title carries it, so a run with a delayed channel is not titled as the paper's figure alone."""
    base = load_config(DEFAULT_CONFIG, {'bilateral_controller': {'controller': cfg.controller.controller}})
    changed = []
    for node, ours in cfg.by_node().items():
        theirs = base.by_node()[node]
        for f in dataclasses.fields(ours):
            a, b = getattr(ours, f.name), getattr(theirs, f.name)
            if a != b:
                changed.append(f'{node}.{f.name}={a:g}' if isinstance(a, float) else f'{node}.{f.name}={a}')
    return ', '.join(changed[:most]) + (', ...' if len(changed) > most else '')


def report_run(run: BilateralRun, out: Path, label: str, wall: float | None = None,
               extra: Mapping[str, Any] | None = None, cfg: BilateralConfig | None = None) -> dict[str, Any]:
    """``out/metrics.json`` and ``out/figures/<fig>.png`` for one run; returns the metrics. With the run's
    ``cfg``, the figure shows its wall (unless ``wall`` is given) and its title its non-default settings."""
    metrics: dict[str, Any] = {'label': label, **bilateral_metrics(run)}
    if extra:
        metrics.update(extra)
    write_json(out / 'metrics.json', metrics)
    title = TITLES.get(label, label)
    if cfg is not None:
        if wall is None and cfg.wall.enabled:
            wall = cfg.wall.position
        settings = settings_text(cfg)
        title += f'\n({settings})' if settings else ''
    plot_run(run, out / 'figures' / FIGURE_NAMES.get(label, f'{label}.png'), title, wall)
    return metrics


def report_comparison(runs: Mapping[str, BilateralRun], metrics: Mapping[str, Mapping[str, Any]], out: Path
                      ) -> Path:
    """``out/figures/comparison.png`` and ``out/metrics.json`` holding every run's metrics."""
    write_json(out / 'metrics.json', {name: dict(m) for name, m in metrics.items()})
    return plot_comparison(runs, out / 'figures' / 'comparison.png')
