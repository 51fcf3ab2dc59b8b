"""The ICEM paddle-foot experiment as a graph of processes (``experiments/paddle_foot.sh`` calls this).

Per run (``--icem both``: the baseline into ``DIR/baseline`` and ICEM into ``DIR/icem``) a ROS domain of
its own; ``bag_recorder``, ``icem_controller`` and ``paddle_foot_plant`` start in the layout of
``--processes`` (:data:`SIDES`: the controller is the robot's computer, the plant the robot with its feet,
sensors and ground, so ``per-side`` is ``per-node`` with the processes named by side; ``one`` runs both in
``paddle_foot_graph``). The managed start of :mod:`hadamard_contact_ros.experiment.runner` activates the
controller, then the plant; once the plant has published the last state of the walk, the controller and
then the recorder are stopped with SIGINT, so the bag is closed. A failing node or an invalid run ends it
with exit 1 naming the node or the counter (unless ``--allow-faults``); the bag recorded so far is kept.
``--offline`` runs ``simulate --system paddle_foot`` with the same outputs. The options:
``paddle_foot.sh --help``; the outputs: docs/paddle_foot.md.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import yaml

from hadamard_contact_ros.experiment import processes as P
from hadamard_contact_ros.experiment import runner, verdict
from hadamard_contact_ros.experiment.cli_args import Parser, add_common_args, default_out, out_problem, usage_error
from hadamard_contact_ros.experiment.cli_args import foot_run_sets as run_sets
from hadamard_contact_ros.experiment.errors import ExperimentError
from hadamard_contact_ros.experiment.progress import Progress
from hadamard_contact_ros.files import write_atomic
from hadamard_contact_ros.foot import topics as T
from hadamard_contact_ros.foot.analysis import label_of, report_comparison, report_result, summary_line
from hadamard_contact_ros.foot.bag_io import result_from_bag
from hadamard_contact_ros.foot.config import (
    CONTROLLER,
    DEFAULT_CONFIG,
    PLANT,
    config_of,
    effective_sections,
    load_sections,
    params_document,
    parse_overrides,
)
from hadamard_contact_ros.foot.offline import ICEM_CHOICES as MODES
from hadamard_contact_ros.foot.offline import run_offline
from hadamard_contact_ros.foot.params import TERRAINS
from hadamard_contact_ros.foot.simulate import FootResult
from hadamard_contact_ros.foot.walking import WalkingPattern

ALL_IN_ONE = 'paddle_foot_graph'
SIDES = {'controller': (CONTROLLER,), 'robot': (PLANT,)}
"""Side -> its nodes in start order (see the module doc)."""


def graph_of(params_file: Path, bag: Path, storage: str, processes: str, executor: str,
             nice: int = 0, realtime: int = 0) -> runner.Graph:
    groups = P.groups(processes, SIDES, ALL_IN_ONE)
    specs = [P.spec_of(g, params_file, executor, {CONTROLLER: CONTROLLER, PLANT: PLANT}, nice, realtime)
             for g in groups]
    answering, finishing = P.split(specs, groups, (PLANT,))
    # The recorder waits for the controller's outputs only when the controller runs before the plant.
    rec = runner.recorder_spec(bag, storage, list(T.TYPES), list(T.CONTROLLER_TOPICS) if answering else [],
                               realtime)
    return runner.Graph(rec, answering, finishing, responders=[CONTROLLER], plants=[PLANT])


def run_graph(config: Path, sets: list[str], out: Path, storage: str, processes: str, executor: str,
              timeout: float, start_timeout: float = runner.START_TIMEOUT,
              max_stale_share: float = runner.MAX_STALE_SHARE, nice: int = 0,
              realtime: int = 0) -> dict[str, Any]:
    """One run of the graph into ``out``; returns the run summary (raises :class:`ExperimentError`)."""
    sections = effective_sections(config, sets)
    cfg = config_of(sections)
    out.mkdir(parents=True, exist_ok=True)
    bag = out / 'bag'
    if bag.exists():
        raise ExperimentError(f'{bag} exists already; choose another --out')
    params_file = out / 'params.yaml'
    params_file.write_text(yaml.safe_dump(params_document(sections), sort_keys=False))
    ran = runner.run_processes(graph_of(params_file, bag, storage, processes, executor, nice, realtime), out, timeout,
                               start_timeout)
    steps = int(round(WalkingPattern(cfg.walking).duration / cfg.plant.control_period))
    period = cfg.plant.control_period / (sections[PLANT].get('real_time_factor') or 1.0)  # wall s per step
    loop = ran['wall_s_from_start']
    return {'icem': cfg.controller.icem, 'terrain': cfg.terrain.terrain, 'domain_id': ran['domain_id'],
            'steps': steps, 'wall_s_from_start': loop, 'total_wall_time_s': ran['total_wall_time_s'],
            **runner.rates(ran, steps, cfg.plant.control_period),
            **runner.validity_of(ran, [PLANT], period, sections[PLANT].get('timing') == 'free_running',
                                 max_stale_share),
            'counters': ran['counters'], 'processes': processes, 'nice': nice, 'realtime': realtime,
            'executor': executor,
            'storage': storage, 'commands': ran['commands']}


def parser() -> argparse.ArgumentParser:
    ap = Parser(prog='paddle_foot.sh', description=__doc__.split('\n\n')[0])
    ap.add_argument('--icem', choices=tuple(MODES), default='true',
                    help='true: ICEM, false: the position-controlled baseline, both: one run of each')
    ap.add_argument('--terrain', choices=TERRAINS, default=None, help='terrain of every landing '
                    '(default: the params file\'s, height_error)')
    ap.add_argument('--steps', type=int, default=None, help='landings (default: the params file\'s, 4)')
    ap.add_argument('--seed', type=int, default=None, help='seed of the random terrain (default: 0)')
    ap.add_argument('--timing', choices=('lockstep', 'free_running'), default=None,
                    help='lockstep (default: the params file\'s) or free_running (docs/lockstep.md)')
    add_common_args(ap, config=DEFAULT_CONFIG, set_metavar='[NODE.]GROUP.NAME=VALUE',
                    set_help='any parameter, e.g. controller.kp=3000 or paddle_foot_plant.stall_timeout=60.0',
                    offline_help='run `simulate --system paddle_foot` instead',
                    real_time_help='pace the plant to the wall clock')
    ap.add_argument('--no-figures', action='store_true', help='only the bag and metrics.json')
    P.add_arguments(ap, SIDES)
    runner.add_start_options(ap)
    return ap


def main(argv: list[str] | None = None) -> None:
    ap = parser()
    a = ap.parse_args(argv)
    problem = out_problem(a.out, [('icem' if icem else 'baseline') for icem in MODES[a.icem]])
    if problem:
        usage_error(ap.prog, problem)
    runner.cli_main('paddle_foot', lambda: _run(a))


def _run(a: argparse.Namespace) -> int:
    modes = MODES[a.icem]
    for icem in modes:  # fail fast on a bad value, before any process starts
        config_of(load_sections(a.config, parse_overrides(run_sets(a, icem))))
    tag = f'paddle_foot-{a.terrain or "default"}-{a.icem}'
    out = a.out or default_out(tag + ('-offline' if a.offline else ''))
    if a.offline:
        return run_offline(a.config, {icem: run_sets(a, icem) for icem in modes}, out, a.storage, True,
                           not a.no_figures, prog='paddle_foot')
    results, metrics = {}, {}
    progress = Progress(len(modes), 'paddle_foot')
    for icem in modes:
        sets = run_sets(a, icem)
        name = 'icem' if icem else 'baseline'
        where = out if len(modes) == 1 else out / name
        progress.start(name)
        print(f'paddle_foot: running the {name} graph -> {where}', flush=True)
        summary = run_graph(a.config, sets, where, a.storage, a.processes, a.executor, a.timeout,
                            a.start_timeout, a.max_stale_share, a.nice, a.realtime)
        write_atomic(where / 'run.json', json.dumps(summary, indent=2) + '\n')
        free = effective_sections(a.config, sets)[PLANT].get('timing') == 'free_running'

        def read(rep: dict[str, Any], where: Path = where, steps: int = summary['steps'],
                 free: bool = free) -> FootResult:
            return result_from_bag(where / 'bag', conflicts='first', report=rep, steps=steps, free_running=free)
        r, seen = verdict.read_run('paddle_foot', where, read)
        m = report_result(r, where, label_of(r), {'source': 'graph', 'steps_per_second': summary['steps_per_second'],
                                                  'real_time_factor': summary['real_time_factor'],
                                                  'valid': summary['valid'], 'reasons': summary['reasons'],
                                                  **verdict.metrics_fields(seen)}, figures=not a.no_figures)
        verdict.check(where, seen)
        runner.check_valid(summary, a.allow_faults, 'paddle_foot')
        results[name], metrics[name] = r, m
        progress.finish_one()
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
