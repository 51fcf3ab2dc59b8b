"""What every experiment runner shares: one graph run as processes, and the command-line contract.

:func:`run_processes` runs one graph in a ROS domain of its own (:class:`DomainLease`, localhost
discovery): ``bag_recorder`` first, then the answering nodes (controllers, operator, environment), then,
once the recorder reports ``recording`` (it is matched to the answering nodes' outputs), the finishing
nodes (the plants, which wait for their subscribers and inputs before step 0). When every finishing node
has exited 0, the answering nodes get SIGINT, then the recorder, so it drains and closes the bag. Any node
exiting non-zero (or early), or no finish within ``timeout``, stops the run: :class:`ExperimentError`
naming the node and its log; the bag recorded so far is kept. Logs go to ``DIR/logs/<node>.log``,
``DIR/logs/pids.json`` and ``DIR/logs/domain_id`` (for tools that join the run while it goes).

:func:`cli_main` is the shell contract of ``experiments/*.sh``: exit 0, 1 with ``FAILED:`` and the node's
name on stderr, 2 on a bad parameter, 130 when interrupted (every node stopped either way).
"""

from __future__ import annotations

import json
import signal
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hadamard_contact_ros.experiment.domain import DomainLease
from hadamard_contact_ros.experiment.errors import ExperimentError
from hadamard_contact_ros.files import write_atomic
from hadamard_contact_ros.experiment.graph import NodeSpec
from hadamard_contact_ros.experiment.supervisor import Supervisor
from hadamard_contact_ros.params.errors import ParameterError

RECORDER = 'bag_recorder'


def recorder_spec(bag: Path, storage: str, topics: Sequence[str], wait_for: Sequence[str]) -> NodeSpec:
    """The recorder of ``topics``; ready once it is matched to the publishers of ``wait_for`` (the
    answering nodes' outputs: the plants' states follow when the plants start, and transient-local QoS
    covers their first samples)."""
    return NodeSpec(RECORDER, 'bag_recorder', params={
        'use_sim_time': True, 'output_dir': str(bag.parent), 'bag_name': bag.name, 'storage': storage,
        'topics': list(topics), 'ready_timeout': 60.0, 'wait_for_topics': list(wait_for)})


@dataclass
class Graph:
    """One run's processes: the recorder, the nodes that answer, the nodes whose exit ends the run."""

    recorder: NodeSpec
    answering: list[NodeSpec]
    finishing: list[NodeSpec]


def run_processes(graph: Graph, out: Path, timeout: float) -> dict[str, Any]:
    """Run ``graph`` to its end (see the module doc); returns domain, wall times and the command lines."""
    finishing = tuple(s.name for s in graph.finishing)
    with DomainLease() as lease:
        sup = Supervisor(out / 'logs', lease.env())
        write_atomic(out / 'logs' / 'domain_id', f'{lease.domain_id}\n')
        t_start = time.monotonic()
        try:
            sup.start(RECORDER, graph.recorder.argv())
            for s in graph.answering:
                sup.start(s.name, s.argv())
            if graph.answering:
                sup.wait_for_line(RECORDER, 'recording', timeout=60.0)
            for s in graph.finishing:
                sup.start(s.name, s.argv())
            t_loop = time.monotonic()
            watch(sup, finishing, timeout)
            t_done = time.monotonic()
        except BaseException:
            sup.stop([n for n in sup.procs if n != RECORDER])
            sup.stop([RECORDER], grace=10.0)
            raise
        codes = sup.stop([n for n in sup.procs if n not in finishing and n != RECORDER])
        rec = sup.stop([RECORDER], grace=20.0)
        if rec[RECORDER] != 0:
            raise ExperimentError(f'{RECORDER} exited with code {rec[RECORDER]} while closing the bag; log '
                                  f'{sup.procs[RECORDER].log}:\n{sup.procs[RECORDER].log_tail()}')
        bad = {n: c for n, c in codes.items() if c not in (0, -signal.SIGINT)}
        if bad:
            raise ExperimentError('nodes did not stop cleanly on SIGINT: ' +
                                  ', '.join(f'{n} (exit {c}, log {sup.procs[n].log})' for n, c in bad.items()))
        return {'domain_id': lease.domain_id, 'loop_wall_time_s': t_done - t_loop,
                'total_wall_time_s': t_done - t_start, 'commands': {n: p.argv for n, p in sup.procs.items()},
                'loop_timing': loop_timing([sup.procs[n].log for n in finishing])}


def rates(ran: dict[str, Any], steps: int, ts: float) -> dict[str, Any]:
    """Steps/s and real-time factor of the loop as the plants timed it (start-up excluded), and of the whole
    run from the plants' start (with discovery and the start gate)."""
    loop = ran['loop_wall_time_s']
    timing = ran.get('loop_timing') or {}
    rate = timing.get('steps_per_s') or steps / loop
    return {'steps_per_second': rate, 'real_time_factor': rate * ts, 'steps_per_second_with_startup': steps / loop,
            'loop_timing': timing or None}


def loop_timing(logs: list[Path]) -> dict[str, Any] | None:
    """The plants' own timing summary (the ``timing {...}`` line each logs when it finishes): steps/s of
    the loop itself, without start-up and discovery; the slowest plant's if there are several, with every
    plant's under ``plants`` (node name -> summary: free-running, its stale steps, step period and loop
    latency per input, :meth:`hadamard_contact_ros.ros.plant_base.SteppedPlantNode.timing_summary`). A log
    may hold several plants (nodes composed in one process)."""
    found: dict[str, dict[str, Any]] = {}
    for log in logs:
        try:
            lines = log.read_text(errors='replace').splitlines()
        except OSError:
            continue
        for line in lines:
            at = line.find(': timing {')
            if at < 0:
                continue
            try:
                summary = json.loads(line[at + len(': timing '):])
            except ValueError:
                continue
            node = line[:at].rsplit('[', 1)[-1].rstrip(']') if line[:at].endswith(']') else log.stem
            found[node] = summary
    rated = [t for t in found.values() if t.get('steps_per_s')]
    if not rated:
        return None
    return {**min(rated, key=lambda t: t['steps_per_s']), 'plants': found}


def watch(sup: Supervisor, finishing: tuple[str, ...], timeout: float) -> None:
    """Until every finishing node exited 0; raises naming the first node that failed or left early."""
    deadline = time.monotonic() + timeout
    while True:
        failed = sup.failed()
        if failed:
            p = failed[0]
            raise ExperimentError(f'node {p.name} failed (exit code {p.poll()}); log {p.log}:\n{p.log_tail()}')
        early = [p for p in sup.exited() if p.name not in finishing]
        if early:
            p = early[0]
            raise ExperimentError(f'node {p.name} exited (code {p.poll()}) before the run ended; log {p.log}')
        if all(sup.procs[n].poll() == 0 for n in finishing):
            return
        if time.monotonic() > deadline:
            raise ExperimentError(f'the run did not finish within {timeout:g} s; still running: ' +
                                  ', '.join(n for n in finishing if sup.procs[n].poll() is None) +
                                  f'; logs in {sup.logs}')
        time.sleep(0.05)


def _raise_interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def cli_main(prog: str, body: Callable[[], int | None]) -> None:
    """Run ``body`` under the experiment scripts' exit contract (see the module doc); SIGTERM stops the
    run like SIGINT (every node is stopped on the way out)."""
    signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        code = body()
    except KeyboardInterrupt:
        print(f'{prog}: interrupted; every node was stopped', file=sys.stderr)
        sys.exit(130)
    except ParameterError as e:
        print(f'{prog}: parameter error: {e}', file=sys.stderr)
        sys.exit(2)
    except ExperimentError as e:
        print(f'{prog}: FAILED: {e}', file=sys.stderr)
        sys.exit(1)
    sys.exit(code or 0)
