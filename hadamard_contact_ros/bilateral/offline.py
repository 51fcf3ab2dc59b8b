"""The bilateral experiment offline, in one process with the nodes' core code (``simulate``).

One controller: ``DIR/bag`` (written as the graph records it), ``DIR/metrics.json``, ``DIR/figures/``.
Several: the same per controller in ``DIR/<controller>/``, plus ``DIR/metrics.json`` with all of them and
``DIR/figures/comparison.png``.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import yaml

from hadamard_contact_ros.bilateral.bag_io import write_run_bag
from hadamard_contact_ros.bilateral.config import BilateralConfig, load_config, parse_overrides
from hadamard_contact_ros.bilateral.report import report_comparison, report_run
from hadamard_contact_ros.bilateral.simulate import BilateralRun, simulate
from hadamard_contact_ros.params.errors import ParameterError
from hadamard_contact_ros.params.yaml_file import load_params_file


def write_params(config: Path, overrides: dict[str, dict[str, Any]], path: Path) -> None:
    """The run's params file, ``config`` with ``overrides`` (as a graph run writes it, so ``analyze`` and
    ``simulate(load_config(path))`` read the same run from it)."""
    sections = load_params_file(config)
    for node, vals in overrides.items():
        sections.setdefault(node, {}).update(vals)
    path.write_text(yaml.safe_dump({n: {'ros__parameters': v} for n, v in sections.items()}, sort_keys=False))


def check_steps(cfg: BilateralConfig) -> None:
    """Refuse a run without a single control period (``duration`` below ``ts``): it could record nothing to
    analyse, and the error would come only after the run."""
    if cfg.steps < 1:
        raise ParameterError(f'duration={cfg.master.duration:g} s is shorter than one control period '
                             f'(ts={cfg.master.ts:g} s): the run would have no step')


def run_offline(config: Path, controllers: list[str], sets: list[str], out: Path, storage: str,
                bag: bool, prog: str = 'simulate') -> int:
    """One offline run per controller of ``config`` with the ``--set`` items ``sets``; returns 0."""
    overrides = parse_overrides(sets)
    runs: dict[str, BilateralRun] = {}
    metrics: dict[str, dict[str, Any]] = {}
    for name in controllers:
        ov = {k: dict(v) for k, v in overrides.items()}
        ov.setdefault('bilateral_controller', {})['controller'] = name
        cfg = load_config(config, ov)
        t0 = time.perf_counter()
        run = simulate(cfg)
        wall = time.perf_counter() - t0
        where = out if len(controllers) == 1 else out / name
        where.mkdir(parents=True, exist_ok=True)
        write_params(config, ov, where / 'params.yaml')
        if bag:
            write_run_bag(run, where / 'bag', storage)
        m = report_run(run, where, name, cfg.wall.position if cfg.wall.enabled else None,
                       {'source': 'simulate', 'wall_time_s': wall}, cfg=cfg)
        runs[name], metrics[name] = run, m
        print(f'{prog}: {name}: {cfg.steps} steps in {wall:.3f} s ({cfg.steps * cfg.master.ts / wall:.0f}x '
              f'real time) -> {where}')
    if len(controllers) > 1:
        report_comparison(runs, metrics, out)
    print(f'{prog}: wrote {out}')
    return 0
