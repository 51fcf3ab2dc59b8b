"""The ICEM paddle-foot experiment as a graph of processes (``experiments/paddle_foot.sh`` calls this).

    python -m hadamard_contact_ros.experiment.paddle_foot [--icem true|false|both]
        [--terrain flat|height_error|slope_lateral|slope_longitudinal|bump|random] [--steps N] [--seed S]
        [--out DIR] [--storage mcap|sqlite3] [--offline] [--processes per-node|per-side|one]
        [--executor events|single]
        [--real-time-factor R] [--config FILE] [--set [NODE.]GROUP.NAME=VALUE ...] [--timeout SEC]

Per run (``--icem both``: the baseline into ``DIR/baseline`` and ICEM into ``DIR/icem``): a ROS domain of
its own, ``bag_recorder`` first, then ``icem_controller``, then ``paddle_foot_plant`` (which waits for its
subscribers and its command's publisher before step 0); when the plant has published the last state of the
walk and exited 0, the controller gets SIGINT, then the recorder, so it drains and closes the bag
(:mod:`hadamard_contact_ros.experiment.runner`). Any node exiting non-zero (or early), or no finish within
``--timeout``, stops the run: exit 1 naming the node; the bag recorded so far is kept.

Processes (``--processes``, :mod:`hadamard_contact_ros.experiment.processes`): the paddle foot's two sides
(:data:`SIDES`) are the controller (``icem_controller``, the robot's computer) and the robot
(``paddle_foot_plant``: both feet, their sensors and the ground), one node each, so ``per-side`` is
``per-node`` with the processes named by side; ``one`` (``--all-in-one``): both in ``paddle_foot_graph``.

Outputs: ``DIR/params.yaml`` (the effective params file every node was given), ``DIR/bag``,
``DIR/metrics.json``, ``DIR/figures/walk_<icem|baseline>.png`` (Fig. 6) and ``modes_<...>.png`` (Figs. 7/8),
``DIR/logs/*.log``, ``DIR/run.json``; with ``--icem both`` also ``DIR/metrics.json`` with both runs and
``DIR/figures/landing<j>_compare.png``. ``--offline`` runs ``simulate --system paddle_foot`` instead, with
the same outputs (its bag written from the offline run).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import yaml

from hadamard_contact_ros.cli.simulate import default_out
from hadamard_contact_ros.experiment import processes as P
from hadamard_contact_ros.experiment import runner
from hadamard_contact_ros.experiment.errors import ExperimentError
from hadamard_contact_ros.foot import topics as T
from hadamard_contact_ros.foot.config import (CONTROLLER, DEFAULT_CONFIG, PLANT, GROUP_TYPES, config_of,
                                              load_sections, params_document, parse_overrides)
from hadamard_contact_ros.foot.params import TERRAINS
from hadamard_contact_ros.foot.walking import WalkingPattern
from hadamard_contact_ros.lockstep.params import LoopParams, ResponderParams
from hadamard_contact_ros.params.spec import specs

ALL_IN_ONE = 'paddle_foot_graph'
SIDES = {'controller': (CONTROLLER,), 'robot': (PLANT,)}
"""Side -> its nodes in start order (see the module doc)."""
MODES = {'true': (True,), 'false': (False,), 'both': (False, True)}


def run_sets(a: argparse.Namespace, icem: bool) -> list[str]:
    """The ``--set`` items of one run: the script's options, then the user's own ``--set``."""
    sets = [f'controller.icem={"true" if icem else "false"}']
    if a.terrain is not None:
        sets.append(f'terrain.terrain={a.terrain}')
    if a.steps is not None:
        sets.append(f'walking.steps={a.steps}')
    if a.seed is not None:
        sets.append(f'terrain.seed={a.seed}')
    if a.real_time_factor is not None:
        sets.append(f'{PLANT}.real_time_factor={a.real_time_factor!r}')
    return sets + list(a.set)


def _typed(name: str, value: Any) -> Any:
    """A value as its parameter declares it (a YAML ``3000`` for a float parameter becomes ``3000.0``, which
    rclpy needs; the offline code accepts both)."""
    group, dot, field = name.partition('.')
    cls = GROUP_TYPES.get(group) if dot else None
    pool = specs(cls) if cls is not None else specs(LoopParams) + specs(ResponderParams)
    key = field if cls is not None else name
    for s in pool:
        if s.name == key:
            return s.check(value)
    return value


def effective_sections(config: Path, sets: list[str]) -> dict[str, dict[str, Any]]:
    """The run's params file (flat names per section): ``config`` with the overrides and the graph's own
    settings merged in, every value typed as declared. Checked like the nodes check it."""
    sections = load_sections(config, parse_overrides(sets))
    config_of(sections)  # a bad value fails here, before any process starts
    sections.setdefault(PLANT, {})
    sections.setdefault(CONTROLLER, {})
    sections[PLANT]['use_sim_time'] = False
    sections[PLANT].setdefault('min_subscribers', 2)  # the controller and the recorder
    sections[CONTROLLER]['use_sim_time'] = False  # it never reads the ROS clock (see bilateral.effective_params)
    return {sec: {k: _typed(k, v) for k, v in vals.items()} for sec, vals in sections.items()}


def graph_of(params_file: Path, bag: Path, storage: str, processes: str, executor: str,
             nice: int = 0) -> runner.Graph:
    groups = P.groups(processes, SIDES, ALL_IN_ONE)
    specs = [P.spec_of(g, params_file, executor, {CONTROLLER: CONTROLLER, PLANT: PLANT}, nice)
             for g in groups]
    answering, finishing = P.split(specs, groups, (PLANT,))
    # The recorder waits for the controller's outputs only when the controller runs before the plant.
    rec = runner.recorder_spec(bag, storage, list(T.TYPES), list(T.CONTROLLER_TOPICS) if answering else [])
    return runner.Graph(rec, answering, finishing)


def run_graph(config: Path, sets: list[str], out: Path, storage: str, processes: str, executor: str,
              timeout: float, nice: int = 0) -> dict[str, Any]:
    """One run of the graph into ``out``; returns the run summary (raises :class:`ExperimentError`)."""
    sections = effective_sections(config, sets)
    cfg = config_of(sections)
    out.mkdir(parents=True, exist_ok=True)
    bag = out / 'bag'
    if bag.exists():
        raise ExperimentError(f'{bag} exists already; choose another --out')
    params_file = out / 'params.yaml'
    params_file.write_text(yaml.safe_dump(params_document(sections), sort_keys=False))
    ran = runner.run_processes(graph_of(params_file, bag, storage, processes, executor, nice), out, timeout)
    steps = int(round(WalkingPattern(cfg.walking).duration / cfg.plant.control_period))
    loop = ran['loop_wall_time_s']
    return {'icem': cfg.controller.icem, 'terrain': cfg.terrain.terrain, 'domain_id': ran['domain_id'],
            'steps': steps, 'loop_wall_time_s': loop, 'total_wall_time_s': ran['total_wall_time_s'],
            **runner.rates(ran, steps, cfg.plant.control_period),
            'processes': processes, 'nice': nice, 'executor': executor, 'storage': storage, 'commands': ran['commands']}


def summary_line(name: str, s: dict[str, Any]) -> str:
    def num(key: str, fmt: str, scale: float = 1.0) -> str:
        v = s.get(key)
        return 'n/a' if v is None or v != v else format(scale * v, fmt)
    return (f"{name:8s} {s['terrain']:18s} peak {num('peak_force_bw', '.2f')} BW  impact "
            f"{num('impact_force_bw', '.2f')} BW  corner {num('max_corner_force', '.0f')} N  lift-offs "
            f"{s['liftoffs']}  CoP {num('cop_excursion', '.2f')}  tipped {s['tipped']}  align "
            f"{num('alignment_error', '.1f', 1e3)} mrad  diverged {s['diverged']}")


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog='paddle_foot.sh', description=__doc__.split('\n\n')[0])
    ap.add_argument('--icem', choices=tuple(MODES), default='true',
                    help='true: ICEM, false: the position-controlled baseline, both: one run of each')
    ap.add_argument('--terrain', choices=TERRAINS, default=None, help='terrain of every landing '
                    '(default: the params file\'s, height_error)')
    ap.add_argument('--steps', type=int, default=None, help='landings (default: the params file\'s, 4)')
    ap.add_argument('--seed', type=int, default=None, help='seed of the random terrain (default: 0)')
    ap.add_argument('--out', type=Path, default=None, help='output folder (default: a new one under runs/)')
    ap.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap')
    ap.add_argument('--offline', action='store_true', help='run `simulate --system paddle_foot` instead')
    P.add_arguments(ap, SIDES)
    ap.add_argument('--executor', choices=('events', 'single'), default='events')
    ap.add_argument('--real-time-factor', type=float, default=None, help='pace the plant to the wall clock')
    ap.add_argument('--config', type=Path, default=DEFAULT_CONFIG)
    ap.add_argument('--set', action='append', default=[], metavar='[NODE.]GROUP.NAME=VALUE',
                    help='any parameter, e.g. controller.kp=3000 or paddle_foot_plant.stall_timeout=60.0')
    ap.add_argument('--timeout', type=float, default=600.0, help='wall seconds allowed per run')
    ap.add_argument('--no-figures', action='store_true', help='only the bag and metrics.json')
    return ap


def main(argv: list[str] | None = None) -> None:
    a = parser().parse_args(argv)
    runner.cli_main('paddle_foot', lambda: _run(a))


def _run(a: argparse.Namespace) -> int:
    modes = MODES[a.icem]
    for icem in modes:  # fail fast on a bad value, before any process starts
        config_of(load_sections(a.config, parse_overrides(run_sets(a, icem))))
    tag = f'paddle_foot-{a.terrain or "default"}-{a.icem}'
    out = a.out or default_out(tag + ('-offline' if a.offline else ''))
    if a.offline:
        from hadamard_contact_ros.cli.simulate import run_paddle_foot
        return run_paddle_foot(a.config, {icem: run_sets(a, icem) for icem in modes}, out, a.storage, True,
                               not a.no_figures)
    from hadamard_contact_ros.foot.analysis import label_of, report_comparison, report_result
    from hadamard_contact_ros.foot.bag_io import result_from_bag
    results, metrics = {}, {}
    for icem in modes:
        sets = run_sets(a, icem)
        name = 'icem' if icem else 'baseline'
        where = out if len(modes) == 1 else out / name
        print(f'paddle_foot: running the {name} graph -> {where}', flush=True)
        summary = run_graph(a.config, sets, where, a.storage, a.processes, a.executor, a.timeout,
                             a.nice)
        (where / 'run.json').write_text(json.dumps(summary, indent=2) + '\n')
        seen: dict[str, int] = {}
        r = result_from_bag(where / 'bag', conflicts='first', report=seen)
        if seen['malformed'] or seen['conflicts']:
            print(f'paddle_foot: warning: the bag holds {seen["malformed"]} malformed messages (left out) and '
                  f'{seen["conflicts"]} that contradict an earlier one for the same step (the first kept): '
                  f'something else published on the graph\'s topics', file=sys.stderr, flush=True)
        m = report_result(r, where, label_of(r), {'source': 'graph', 'steps_per_second': summary['steps_per_second'],
                                                  'real_time_factor': summary['real_time_factor'], 'bag': seen},
                          figures=not a.no_figures)
        results[name], metrics[name] = r, m
        print(f'paddle_foot: {name}: {summary["steps"]} steps at {summary["steps_per_second"]:.0f} steps/s '
              f'(real-time factor {summary["real_time_factor"]:.2f}); bag {where / "bag"}', flush=True)
    if len(modes) > 1:
        report_comparison(results, metrics, out, figures=not a.no_figures)
    for name, m in metrics.items():
        print(summary_line(name, m['summary']))
    print(f'paddle_foot: wrote {out}')
    return 0


if __name__ == '__main__':
    main()
