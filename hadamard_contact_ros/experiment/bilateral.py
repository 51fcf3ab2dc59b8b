"""The bilateral experiment as a graph of processes (``experiments/bilateral.sh`` calls this).

    python -m hadamard_contact_ros.experiment.bilateral [--controller modal[,position_symmetric,...]]
        [--out DIR] [--duration SEC] [--storage mcap|sqlite3] [--offline] [--processes per-node|per-side|one]
        [--executor events|single] [--timing lockstep|free_running] [--real-time-factor R]
        [--config FILE] [--set NODE.PARAM=VALUE ...] [--timeout SEC]

Processes (``--processes``, :mod:`hadamard_contact_ros.experiment.processes`): ``per-node`` (default), every
node its own; ``per-side``, the master side (``master_plant``, ``operator``) in one, the slave side
(``bilateral_controller``, which :mod:`hadamard_contact_ros.bilateral.channel` puts there, ``environment``,
``slave_plant``) in another (:data:`SIDES`); ``one`` (``--all-in-one``), every node in ``bilateral_graph``.
The recorder is always a process of its own.

Per controller: a domain of its own; ``bag_recorder`` first, then ``bilateral_controller``, ``operator``
and ``environment``, then the plants (which wait for their subscribers and inputs before step 0). When
both plants have published their last state and exited 0, the answering nodes get SIGINT, then the
recorder, so it drains and closes the bag. Any node exiting non-zero (or early), or no finish within
``--timeout``, stops the run: exit 1 with the node named; the bag recorded so far is kept.
Outputs: ``DIR/bag``, ``DIR/metrics.json``, ``DIR/figures/*.png``, ``DIR/logs/*.log``, ``DIR/run.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import yaml

from hadamard_contact_ros.bilateral import topics as T
from hadamard_contact_ros.bilateral.config import DEFAULT_CONFIG, NODES, load_config, parse_overrides
from hadamard_contact_ros.cli.simulate import controllers_arg, default_out
from hadamard_contact_ros.experiment import processes as P
from hadamard_contact_ros.experiment import runner
from hadamard_contact_ros.experiment.errors import ExperimentError
from hadamard_contact_ros.experiment.graph import NodeSpec
from hadamard_contact_ros.params.yaml_file import load_params_file

PLANTS = ('master_plant', 'slave_plant')
RESPONDERS = ('bilateral_controller', 'operator', 'environment')
RECORDER = runner.RECORDER
SIDES = {'master': ('master_plant', 'operator'),
         'slave': ('bilateral_controller', 'environment', 'slave_plant')}
"""Side -> its nodes in start order: the master with the operator's hand; the slave with the environment and
the controller (the channel's delays are between the master side and the controller)."""
ONE = 'bilateral_graph'
EXECUTABLES = {'master_plant': 'master_plant', 'slave_plant': 'slave_plant', 'operator': 'operator',
               'environment': 'environment', 'bilateral_controller': 'bilateral_controller'}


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
        if node in PLANTS:
            sec.setdefault('min_subscribers', 3)  # controller, operator or environment, recorder
    return {name: {'ros__parameters': vals} for name, vals in sections.items()}


def recorder_spec(bag: Path, storage: str) -> NodeSpec:
    """The recorder: every topic of the graph; ready once it is matched to the answering nodes' outputs
    (the plants' states follow when the plants start; transient-local QoS covers their first samples)."""
    return runner.recorder_spec(bag, storage, list(T.TYPES),
                                [t for t in T.TYPES if t not in (T.MASTER_STATE, T.SLAVE_STATE, T.CLOCK_TOPIC)])


def graph_specs(params_file: Path, processes: str, executor: str, nice: int = 0
                ) -> tuple[list[NodeSpec], list[NodeSpec]]:
    """(answering, finishing) processes of the graph, in start order (see the module doc)."""
    groups = P.groups(processes, SIDES, ONE)
    specs = [P.spec_of(g, params_file, executor, EXECUTABLES, nice) for g in groups]
    return P.split(specs, groups, PLANTS)


def run_graph(config: Path, controller: str, sets: list[str], out: Path, storage: str, processes: str,
              executor: str, timeout: float, nice: int = 0) -> dict[str, Any]:
    """One run of the graph; returns the run summary (raises :class:`ExperimentError`)."""
    sets = sets + [f'bilateral_controller.controller={controller}']
    cfg = load_config(config, parse_overrides(sets))
    out.mkdir(parents=True, exist_ok=True)
    bag = out / 'bag'
    if bag.exists():
        raise ExperimentError(f'{bag} exists already; choose another --out')
    params_file = out / 'params.yaml'
    params_file.write_text(yaml.safe_dump(effective_params(config, sets), sort_keys=False))
    answering, finishing = graph_specs(params_file, processes, executor, nice)
    ran = runner.run_processes(runner.Graph(recorder_spec(bag, storage), answering, finishing), out, timeout)
    loop = ran['loop_wall_time_s']
    return {'controller': controller, 'domain_id': ran['domain_id'], 'steps': cfg.steps,
            'loop_wall_time_s': loop, 'total_wall_time_s': ran['total_wall_time_s'],
            **runner.rates(ran, cfg.steps, cfg.master.ts),
            'processes': processes, 'nice': nice, 'executor': executor, 'storage': storage, 'commands': ran['commands']}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog='bilateral.sh', description=__doc__.split('\n\n')[0])
    ap.add_argument('--controller', type=controllers_arg, default=['modal'],
                    help='controller(s), comma separated: modal, position_symmetric, position_symmetric_dob')
    ap.add_argument('--out', type=Path, default=None, help='output folder (default: a new one under runs/)')
    ap.add_argument('--duration', type=float, default=None, help='simulated seconds (default: params file)')
    ap.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap')
    ap.add_argument('--offline', action='store_true', help='run `simulate` instead of the node graph')
    P.add_arguments(ap, SIDES)
    ap.add_argument('--executor', choices=('events', 'single'), default='events')
    ap.add_argument('--timing', choices=('lockstep', 'free_running'), default=None)
    ap.add_argument('--real-time-factor', type=float, default=None,
                    help='pace to the wall clock (lockstep) or the timer speed-up (free running)')
    ap.add_argument('--config', type=Path, default=DEFAULT_CONFIG)
    ap.add_argument('--set', action='append', default=[], metavar='NODE.PARAM=VALUE')
    ap.add_argument('--timeout', type=float, default=600.0, help='wall seconds allowed per run')
    a = ap.parse_args(argv)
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
    out = a.out or default_out('-'.join(a.controller) + ('-offline' if a.offline else ''))
    load_config(a.config, parse_overrides(sets))  # fail fast on a bad value, before any process starts
    if a.offline:
        from hadamard_contact_ros.cli.simulate import run_bilateral
        return run_bilateral(a.config, a.controller, sets, out, a.storage, True)
    from hadamard_contact_ros.bilateral.bag_io import run_from_bag
    from hadamard_contact_ros.bilateral.report import report_comparison, report_run
    runs, metrics = {}, {}
    for name in a.controller:
        where = out if len(a.controller) == 1 else out / name
        print(f'bilateral: running {name} graph -> {where}', flush=True)
        summary = run_graph(a.config, name, sets, where, a.storage, a.processes, a.executor, a.timeout,
                             a.nice)
        (where / 'run.json').write_text(json.dumps(summary, indent=2) + '\n')
        seen: dict[str, int] = {}
        run = run_from_bag(where / 'bag', hold=a.timing == 'free_running', conflicts='first', report=seen)
        if seen['malformed'] or seen['conflicts']:
            print(f'bilateral: warning: the bag holds {seen["malformed"]} malformed messages (left out) and '
                  f'{seen["conflicts"]} that contradict an earlier one for the same step (the first kept): '
                  f'something else published on the graph\'s topics', file=sys.stderr, flush=True)
        cfg = load_config(a.config, parse_overrides(sets))
        m = report_run(run, where, name, cfg.wall.position if cfg.wall.enabled else None,
                       {'source': 'graph', 'steps_per_second': summary['steps_per_second'],
                        'real_time_factor': summary['real_time_factor']})
        runs[name], metrics[name] = run, m
        print(f'bilateral: {name}: {summary["steps"]} steps at {summary["steps_per_second"]:.0f} steps/s '
              f'(real-time factor {summary["real_time_factor"]:.2f}); bag {where / "bag"}', flush=True)
    if len(a.controller) > 1:
        report_comparison(runs, metrics, out)
    print(f'bilateral: wrote {out}')
    return 0


if __name__ == '__main__':
    main()
