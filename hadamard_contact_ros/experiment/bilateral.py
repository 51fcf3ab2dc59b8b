"""The bilateral experiment as a graph of processes (``experiments/bilateral.sh`` calls this).

Per controller (``--controller modal[,position_symmetric,...]``) a run of its own: a leased ROS domain,
``bag_recorder`` and every node started in the process layout of ``--processes``
(:mod:`hadamard_contact_ros.experiment.processes`, :data:`SIDES`), the managed start of
:mod:`hadamard_contact_ros.experiment.runner`, and once both plants have published their last state the
responders and then the recorder stopped with SIGINT, so the bag is closed. A node that fails, or a run
that is invalid (:mod:`hadamard_contact_ros.experiment.validity`), ends it with exit 1 and a ``FAILED``
line naming the node; the bag recorded so far is kept. Outputs: ``DIR/bag``, ``DIR/metrics.json``,
``DIR/figures/*.png``, ``DIR/logs/*.log``, ``DIR/run.json``; ``--offline`` runs ``simulate`` instead.
``--side`` runs one side of a run whose other side is on another host (:mod:`.sides`). The options:
``bilateral.sh --help``; the run and its outputs: docs/bilateral.md, docs/lifecycle.md.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
from typing import Any

import yaml

from hadamard_contact_ros.bilateral import topics as T
from hadamard_contact_ros.bilateral.bag_io import run_from_bag
from hadamard_contact_ros.bilateral.config import DEFAULT_CONFIG, NODES, load_config, parse_overrides
from hadamard_contact_ros.bilateral.offline import check_steps, run_offline
from hadamard_contact_ros.bilateral.params import CONTROLLERS
from hadamard_contact_ros.bilateral.report import report_comparison, report_run
from hadamard_contact_ros.bilateral.simulate import BilateralRun
from hadamard_contact_ros.experiment import processes as P
from hadamard_contact_ros.experiment import runner, sides, verdict
from hadamard_contact_ros.experiment.cli_args import (
    Parser,
    add_common_args,
    controllers_arg,
    default_out,
    out_problem,
    positive_float,
    usage_error,
)
from hadamard_contact_ros.experiment.errors import ExperimentError
from hadamard_contact_ros.experiment.graph import NodeSpec
from hadamard_contact_ros.experiment.progress import Progress
from hadamard_contact_ros.files import write_atomic
from hadamard_contact_ros.params.yaml_file import load_params_file

PLANTS = ('master_plant', 'slave_plant')
RESPONDERS = ('bilateral_controller', 'operator', 'environment')
RECORDER = runner.RECORDER
EXECUTABLES = {'master_plant': 'master_plant', 'slave_plant': 'slave_plant', 'operator': 'operator',
               'environment': 'environment', 'bilateral_controller': 'bilateral_controller'}
SIDES = {'master': ('master_plant', 'operator'),
         'slave': ('bilateral_controller', 'environment', 'slave_plant')}
"""Side -> its nodes in start order: the master with the operator's hand; the slave with the environment and
the controller (the channel's delays are between the master side and the controller)."""
ONE = 'bilateral_graph'
EXPECTED_PUBLISHERS = tuple(f'{topic}={node}' for topic, node in (
    (T.MASTER_STATE, 'master_plant'), (T.SLAVE_STATE, 'slave_plant'), (T.MASTER_FORCE, 'operator'),
    (T.SLAVE_FORCE, 'environment'), (T.MASTER_COMMAND, 'bilateral_controller'),
    (T.SLAVE_COMMAND, 'bilateral_controller')))
"""Every loop input's one publisher (each node's ``expected_publishers``: a foreign one fails the run)."""


def effective_params(config: Path, sets: list[str]) -> dict[str, Any]:
    """The params file of the run: ``config`` with the overrides and the graph's own settings merged in.

    Written to ``DIR/params.yaml`` and given to every node, so the run's parameters are on record and the
    offline ``simulate`` can be run on exactly the same file.
    """
    sections = load_params_file(config)
    for node, vals in parse_overrides(sets).items():
        sections.setdefault(node, {}).update(vals)
    for node in NODES:
        sec = sections.setdefault(node, {})
        # No node of the graph reads the ROS clock: answers are stamped with the step of their inputs and the
        # plants count steps themselves. With use_sim_time each answering node would subscribe to /clock
        # (rclpy's TimeSource), one more delivery per node and step for nothing.
        sec['use_sim_time'] = False
        sec.setdefault('expected_publishers', list(EXPECTED_PUBLISHERS))
        if node in PLANTS:
            sec.setdefault('min_subscribers', 3)  # controller, operator or environment, recorder
    return {name: {'ros__parameters': vals} for name, vals in sections.items()}


def recorder_spec(bag: Path, storage: str, realtime: int = 0) -> NodeSpec:
    """The recorder: every topic of the graph; ready once it is matched to the answering nodes' outputs
    (the plants' states follow when the plants start; transient-local QoS covers their first samples)."""
    return runner.recorder_spec(bag, storage, list(T.TYPES),
                                [t for t in T.TYPES if t not in (T.MASTER_STATE, T.SLAVE_STATE, T.CLOCK_TOPIC)],
                                realtime)


def graph_specs(params_file: Path, processes: str, executor: str, nice: int = 0, realtime: int = 0
                ) -> tuple[list[NodeSpec], list[NodeSpec]]:
    """(answering, finishing) processes of the graph, in start order (see the module doc)."""
    groups = P.groups(processes, SIDES, ONE)
    specs = [P.spec_of(g, params_file, executor, EXECUTABLES, nice, realtime) for g in groups]
    return P.split(specs, groups, PLANTS)


def run_graph(config: Path, controller: str, sets: list[str], out: Path, storage: str, processes: str,
              executor: str, timeout: float, start_timeout: float = runner.START_TIMEOUT,
              max_stale_share: float = runner.MAX_STALE_SHARE, side: sides.Side | None = None,
              nice: int = 0, realtime: int = 0) -> dict[str, Any]:
    """One run of the graph; returns the run summary (raises :class:`ExperimentError`)."""
    sets = sets + [f'bilateral_controller.controller={controller}']
    cfg = load_config(config, parse_overrides(sets))
    out.mkdir(parents=True, exist_ok=True)
    bag = out / 'bag'
    if bag.exists():
        raise ExperimentError(f'{bag} exists already; choose another --out')
    params_file = out / 'params.yaml'
    params = effective_params(config, sets)
    params_file.write_text(yaml.safe_dump(params, sort_keys=False))
    plant = params['master_plant']['ros__parameters']
    free = plant.get('timing') == 'free_running'
    period = cfg.master.ts / (plant.get('real_time_factor') or 1.0)
    answering, finishing = graph_specs(params_file, processes, executor, nice, realtime)
    if side is not None:  # (sides.run_side starts this side's processes)
        ran = sides.run_side(side, answering + finishing, recorder_spec(bag, storage, realtime), out, timeout,
                             cfg.steps, cfg.master.ts)
    else:
        graph = runner.Graph(recorder_spec(bag, storage, realtime), answering, finishing, responders=list(RESPONDERS),
                             plants=list(PLANTS))
        ran = runner.run_processes(graph, out, timeout, start_timeout)
    loop = ran['wall_s_from_start']
    return {'controller': controller, 'domain_id': ran['domain_id'], 'steps': cfg.steps,
            **{k: ran[k] for k in ('side', 'watchdog', 'valid', 'reasons') if k in ran},
            'wall_s_from_start': loop, 'total_wall_time_s': ran['total_wall_time_s'],
            **runner.rates(ran, cfg.steps, cfg.master.ts),
            # (a side run judges its own link and watchdog: sides.run_side)
            **(runner.validity_of(ran, PLANTS, period, free, max_stale_share) if side is None else {}),
            'counters': ran.get('counters', {}), 'processes': processes, 'nice': nice, 'realtime': realtime,
            'executor': executor,
            'storage': storage, 'commands': ran['commands']}


def main(argv: list[str] | None = None) -> None:
    ap = Parser(prog='bilateral.sh', description=__doc__.split('\n\n')[0])
    ap.add_argument('--controller', type=controllers_arg, default=['modal'],
                    help=f'controller(s), comma separated: {", ".join(CONTROLLERS)}')
    ap.add_argument('--duration', type=float, default=None, help='simulated seconds (default: params file)')
    ap.add_argument('--timing', choices=('lockstep', 'free_running'), default=None)
    add_common_args(ap, config=DEFAULT_CONFIG, set_metavar='NODE.PARAM=VALUE',
                    set_help='any parameter, e.g. environment.stiffness=8000',
                    offline_help='run `simulate` instead of the node graph',
                    real_time_help='pace to the wall clock (lockstep) or the timer speed-up (free running)')
    ap.add_argument('--side', choices=sides.SIDES, default=None,
                    help='run one side only; the other runs on another host (docs/two_hosts.md)')
    ap.add_argument('--domain-id', type=int, default=None, help='with --side: the ROS domain of both hosts '
                    '(default: ROS_DOMAIN_ID)')
    ap.add_argument('--discovery', choices=tuple(sides.DISCOVERY), default=None,
                    help='with --side: discovery range (default: ROS_AUTOMATIC_DISCOVERY_RANGE, else subnet)')
    ap.add_argument('--peer-timeout', type=positive_float, default=120.0,
                    help='with --side: wall seconds to wait for the other side')
    P.add_arguments(ap, SIDES)
    runner.add_start_options(ap)
    a = ap.parse_args(argv)
    a.side_run = None
    if a.side is None and (a.domain_id is not None or a.discovery is not None):
        ap.error('--domain-id and --discovery are for a --side run (a normal run leases a domain of its own)')
    if a.side is not None:
        if a.offline or a.processes == 'one' or len(a.controller) > 1:
            ap.error('--side runs one controller, every node its own process or one process for the side '
                     '(no --offline, --processes one)')
        try:
            a.side_run = sides.resolve(a.side, a.domain_id, a.discovery, a.peer_timeout, dict(os.environ))
        except ValueError as e:
            ap.error(str(e))
    problem = out_problem(a.out, a.controller)
    if problem:
        usage_error(ap.prog, problem)
    runner.cli_main('bilateral', lambda: _run(a))


def _run(a: argparse.Namespace) -> int | None:
    sets = list(a.set)
    if a.duration is not None:
        sets.append(f'**.duration={a.duration!r}')
    for plant in PLANTS:
        if a.timing is not None:
            sets.append(f'{plant}.timing={a.timing}')
        if a.real_time_factor is not None:
            sets.append(f'{plant}.real_time_factor={a.real_time_factor!r}')
    if a.timing is not None:
        sets += [f'{n}.timing={a.timing}' for n in RESPONDERS]
    if a.side_run is not None:
        sets += sides.side_params(a.side_run)
    out = a.out or default_out('-'.join(a.controller) + ('-offline' if a.offline else ''))
    check_steps(load_config(a.config, parse_overrides(sets)))  # fail fast, before any process starts
    if a.offline:
        return run_offline(a.config, a.controller, sets, out, a.storage, True, prog='bilateral')
    runs, metrics = {}, {}
    progress = Progress(len(a.controller), 'bilateral')
    for name in a.controller:
        progress.start(name)
        where = out if len(a.controller) == 1 else out / name
        print(f'bilateral: running {name} graph -> {where}', flush=True)
        summary = run_graph(a.config, name, sets, where, a.storage, a.processes, a.executor, a.timeout,
                            a.start_timeout, a.max_stale_share, a.side_run, a.nice, a.realtime)
        write_atomic(where / 'run.json', json.dumps(summary, indent=2) + '\n')
        if a.side == 'master':
            print(f'bilateral: master side: {summary["steps"]} steps at {summary["steps_per_second"]:.0f} '
                  f'steps/s; the slave side records the bag; wrote {where}', flush=True)
            runner.check_valid(summary, a.allow_faults, 'bilateral')
            return 0
        cfg = load_config(a.config, parse_overrides(sets))

        def read(rep: dict[str, Any], where: Path = where, ts: float = cfg.master.ts,
                 steps: int = summary['steps']) -> BilateralRun:
            return run_from_bag(where / 'bag', ts, hold=a.timing == 'free_running', conflicts='first', report=rep,
                                steps=steps)
        run, seen = verdict.read_run('bilateral', where, read)
        m = report_run(run, where, name, cfg.wall.position if cfg.wall.enabled else None,
                       {'source': 'graph', 'steps_per_second': summary['steps_per_second'],
                        'real_time_factor': summary['real_time_factor'], 'valid': summary['valid'],
                        'reasons': summary['reasons'], **verdict.metrics_fields(seen)}, cfg=cfg)
        verdict.check(where, seen)
        runner.check_valid(summary, a.allow_faults, 'bilateral')
        runs[name], metrics[name] = run, m
        progress.finish_one()
        print(f'bilateral: {name}: {summary["steps"]} steps at {summary["steps_per_second"]:.0f} steps/s '
              f'(real-time factor {summary["real_time_factor"]:.2f}); bag {where / "bag"}', flush=True)
    if len(a.controller) > 1:
        report_comparison(runs, metrics, out)
    print(f'bilateral: wrote {out}')
    return 0


if __name__ == '__main__':
    main()
