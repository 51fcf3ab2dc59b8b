"""What every experiment runner shares: one graph run as processes, and the command-line contract.

:func:`run_processes` runs one graph in a ROS domain of its own (:class:`DomainLease`, localhost
discovery) and starts it as managed nodes (:mod:`.lifecycle_client`): every process at once (``bag_recorder``,
unmanaged, records from its start), then through the nodes' lifecycle services: configure every node;
wait until the recorder reports ``recording`` (it is matched to the answering nodes' outputs) and every
plant's inputs have publishers and its state its subscribers (``~/ready``); activate the answering nodes
(controllers, operator, environment); set one ``start_time`` on the plants, activate them: they take step
0 at that instant together. A node that fails a transition, or does not reach it within ``start_timeout``,
stops the run naming the node (and the reason its log gives). When every finishing node (the plants) has
exited 0, the answering nodes get SIGINT, then the recorder, so it drains and closes the bag. Any node
exiting non-zero (or early), or no finish within ``timeout``, stops the run: :class:`ExperimentError`
naming the node and its log; the bag recorded so far is kept. Logs go to ``DIR/logs/<node>.log``,
``DIR/logs/pids.json`` and ``DIR/logs/domain_id`` (for tools that join the run while it goes); the
nodes' ``timing {...}`` and ``counters {...}`` lines are returned by node.

:func:`cli_main` is the shell contract of ``experiments/*.sh``: exit 0, 1 with ``FAILED:`` and the node's
name on stderr (also for a bag or file error: one line, never a traceback), 2 on a bad parameter, 130 when
interrupted (every node stopped either way).
"""

from __future__ import annotations

import json
import re
import signal
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hadamard_contact_ros.bag.errors import BagError
from hadamard_contact_ros.experiment import shm
from hadamard_contact_ros.experiment.domain import DomainLease
from hadamard_contact_ros.experiment.errors import ExperimentError
from hadamard_contact_ros.experiment.graph import NodeSpec, under_fifo
from hadamard_contact_ros.experiment.lifecycle_client import LifecycleClient, managed_start
from hadamard_contact_ros.experiment.supervisor import Supervisor
from hadamard_contact_ros.experiment.validity import MAX_STALE_SHARE, judge, start_spread
from hadamard_contact_ros.experiment.verdict import failure_reason
from hadamard_contact_ros.files import write_atomic
from hadamard_contact_ros.params.errors import ParameterError

RECORDER = 'bag_recorder'
START_TIMEOUT = 60.0
"""Seconds each step of the managed start may take (configure, connections, activate)."""


def recorder_spec(bag: Path, storage: str, topics: Sequence[str], wait_for: Sequence[str],
                  realtime: int = 0) -> NodeSpec:
    """The recorder of ``topics``; ready once it is matched to the publishers of ``wait_for`` (the
    answering nodes' outputs: the plants' states follow when the plants start, and transient-local QoS
    covers their first samples). With ``realtime`` (the loop's ``SCHED_FIFO`` priority) the recorder runs
    under ``SCHED_FIFO`` ten below the loop: above every normal process, so it keeps up, below the loop."""
    exe, pre = under_fifo(max(1, realtime - 10), 'bag_recorder', []) if realtime else ('bag_recorder', [])
    return NodeSpec(RECORDER, exe, pre_args=pre, params={
        'use_sim_time': True, 'output_dir': str(bag.parent), 'bag_name': bag.name, 'storage': storage,
        'topics': list(topics), 'ready_timeout': 60.0, 'wait_for_topics': list(wait_for), 'bag_time': 'header',
        'nice': -10})


@dataclass
class Graph:
    """One run's processes: the recorder, the nodes that answer, the nodes whose exit ends the run; and the
    managed (lifecycle) nodes they hold, by ROS node name: ``responders`` and ``plants`` (default: the
    processes' names, one node each)."""

    recorder: NodeSpec
    answering: list[NodeSpec]
    finishing: list[NodeSpec]
    responders: list[str] | None = None
    plants: list[str] | None = None

    def managed(self) -> tuple[list[str], list[str]]:
        return (self.responders if self.responders is not None else [s.name for s in self.answering],
                self.plants if self.plants is not None else [s.name for s in self.finishing])


def run_processes(graph: Graph, out: Path, timeout: float, start_timeout: float = START_TIMEOUT
                  ) -> dict[str, Any]:
    """Run ``graph`` to its end (see the module doc); returns domain, wall times, the command lines, the
    plants' timing summaries and every node's fault counters."""
    finishing = tuple(s.name for s in graph.finishing)
    responders, plants = graph.managed()
    with DomainLease() as lease:
        sup = Supervisor(out / 'logs', lease.env(), keep_fds=[lease.fd])
        begin(sup)
        write_atomic(out / 'logs' / 'domain_id', f'{lease.domain_id}\n')
        t_start = time.monotonic()
        try:
            sup.start(RECORDER, graph.recorder.argv())
            for s in graph.answering + graph.finishing:
                sup.start(s.name, s.argv())
            with LifecycleClient(lease.domain_id, check=lambda: _check_alive(sup),
                                 reason=lambda node: configure_failure(sup, node)) as lc:
                managed_start(lc, responders, plants, start_timeout,
                              wait=lambda: sup.wait_for_line(RECORDER, 'recording', timeout=start_timeout))
            t_loop = time.monotonic()
            watch(sup, finishing, timeout)
            t_done = time.monotonic()
            codes, rec = _stop_surely(sup, lambda: stop_graph(sup, finishing))
        except BaseException:
            _stop_surely(sup, lambda: (sup.stop([n for n in sup.procs if n != RECORDER]),
                                       sup.stop([RECORDER], grace=10.0)))
            raise
        finally:
            end(sup)
        check_stopped(sup, codes, rec)
        logs = [p.log for n, p in sup.procs.items() if n != RECORDER]
        return {'domain_id': lease.domain_id, 'wall_s_from_start': t_done - t_loop,
                'total_wall_time_s': t_done - t_start, 'commands': {n: p.argv for n, p in sup.procs.items()},
                'loop_timing': loop_timing([sup.procs[n].log for n in finishing]),
                'plant_timing': node_lines(logs, 'timing'), 'counters': node_lines(logs, 'counters')}


def _check_alive(sup: Supervisor) -> None:
    """During the managed start: any node process that has exited ends it, named."""
    for p in sup.exited():
        raise ExperimentError(f'node {p.name} exited (code {p.poll()}) during the managed start; log '
                              f'{p.log}:\n{p.log_tail()}')


def configure_failure(sup: Supervisor, node: str) -> str:
    """The reason a node gave for a failed configure (its ``configure failed: ...`` log line), if any."""
    marker = f'[{node}]: configure failed: '
    for p in sup.procs.values():
        try:
            text = p.log.read_text(errors='replace')
        except OSError:
            continue
        found = [line.split(marker, 1)[1] for line in text.splitlines() if marker in line]
        if found:
            return found[-1].strip()
    return ''


def node_lines(logs: list[Path], key: str) -> dict[str, dict[str, Any]]:
    """The last ``<key> {json}`` line of each node in ``logs`` (rclpy's ``[level] [time] [node]: ...``
    format), by node name."""
    out: dict[str, dict[str, Any]] = {}
    pattern = re.compile(r'\[([^\]\[]+)\]: ' + re.escape(key) + r' (\{.*\})\s*$')
    for log in logs:
        try:
            lines = log.read_text(errors='replace').splitlines()
        except OSError:
            continue
        for line in lines:
            m = pattern.search(line)
            if m:
                try:
                    out[m.group(1)] = json.loads(m.group(2))
                except ValueError:
                    pass
    return out


def validity_of(ran: dict[str, Any], plants: Sequence[str], period: float, free_running: bool,
                max_stale_share: float = MAX_STALE_SHARE) -> dict[str, Any]:
    """``valid``, ``reasons`` (:func:`validity.judge`; ``period``: wall seconds per step) and the plants'
    start spread of a run."""
    v = judge(plants, ran.get('counters', {}), ran.get('plant_timing', {}), period, free_running,
              max_stale_share)
    spread = start_spread(plants, ran.get('plant_timing', {}))
    return {**v.as_dict(), 'max_stale_share': max_stale_share,
            'start_spread_ms': None if spread is None else spread * 1e3}


def check_valid(summary: dict[str, Any], allow_faults: bool, prog: str) -> None:
    """Raise :class:`ExperimentError` (exit 1, ``FAILED:``) for an invalid run unless faults are allowed;
    then warn on stderr instead."""
    if summary['valid']:
        return
    text = '; '.join(summary['reasons'])
    if not allow_faults:
        raise ExperimentError(f'invalid run: {text} (--allow-faults keeps such a run; metrics.json says '
                              f'valid: false)')
    print(f'{prog}: warning: invalid run kept (--allow-faults): {text}', file=sys.stderr, flush=True)


def add_start_options(ap: Any) -> None:
    """The managed start's and the validity's command-line options, the same in every experiment script."""
    ap.add_argument('--start-timeout', type=float, default=START_TIMEOUT,
                    help='seconds each step of the managed start may take (configure, connect, activate)')
    ap.add_argument('--allow-faults', action='store_true',
                    help='keep a run whose watchdog tripped or whose steps ran on stale input (exit 0, '
                         'valid: false in metrics.json) instead of failing it')
    ap.add_argument('--max-stale-share', type=float, default=MAX_STALE_SHARE,
                    help='share of a plant\'s steps that may run on stale input before the run is invalid '
                         f'(default {MAX_STALE_SHARE:g})')


def begin(sup: Supervisor) -> None:
    """Before a run's first node: a second signal now hurries ``sup``'s stop, and stale Fast DDS
    shared-memory files (no live holder) are removed, so no new participant hangs on a dead one's lock."""
    _stopping.supervisor = sup
    cleaned = shm.clean()
    if cleaned:
        print(f'runner: removed {len(cleaned)} stale Fast DDS shared-memory files (no live holder): '
              f'{", ".join(cleaned[:6])}{" ..." if len(cleaned) > 6 else ""}', file=sys.stderr, flush=True)


def end(sup: Supervisor) -> None:
    """After a run's last node stopped (whatever stopped it)."""
    _stopping.supervisor = None
    sup.close()


NODE_GRACE = 45.0
"""Seconds an answering node has after SIGINT before SIGKILL. Its own way out takes up to the drain (2 s),
the acknowledgements (:data:`hadamard_contact_ros.ros.runtime.ACK_TIMEOUT`, 5 s) and then the teardown,
which ends itself after :data:`hadamard_contact_ros.ros.runtime.TEARDOWN_S` (30 s). The teardown is
normally well under a second, but with both cores busy and a dead recorder's participant being dropped
meanwhile, an environment node took more than 15 s of it and was killed at a 20 s grace."""


def stop_graph(sup: Supervisor, finishing: Sequence[str]) -> tuple[dict[str, int], dict[str, int]]:
    """After the finishing nodes' end: SIGINT the answering nodes, then the recorder (if any), so it drains
    and closes the bag; their exit codes and the recorder's."""
    codes = sup.stop([n for n in sup.procs if n not in finishing and n != RECORDER], grace=NODE_GRACE)
    rec = sup.stop([RECORDER], grace=20.0) if RECORDER in sup.procs else {}
    return codes, rec


def check_stopped(sup: Supervisor, codes: dict[str, int], rec: dict[str, int]) -> None:
    """Raise naming a node that did not stop cleanly (the recorder: did not close its bag)."""
    if rec.get(RECORDER, 0) != 0:
        raise ExperimentError(f'{RECORDER} exited with code {rec[RECORDER]} while closing the bag; log '
                              f'{sup.procs[RECORDER].log}:\n{sup.procs[RECORDER].log_tail()}')
    bad = {n: c for n, c in codes.items() if c not in (0, -signal.SIGINT)}
    if bad:
        raise ExperimentError('nodes did not stop cleanly on SIGINT: ' +
                              ', '.join(f'{n} (exit {c}, log {sup.procs[n].log})' for n, c in bad.items()))


def stop_cleanly(sup: Supervisor, finishing: Sequence[str]) -> None:
    """:func:`stop_graph`, surely (a second signal hurries it), then :func:`check_stopped`."""
    codes, rec = _stop_surely(sup, lambda: stop_graph(sup, finishing))
    check_stopped(sup, codes, rec)


def rates(ran: dict[str, Any], steps: int, ts: float) -> dict[str, Any]:
    """Steps/s and real-time factor of the loop as the plants timed it (start-up excluded), and of the whole
    run from the plants' start (with discovery and the start gate)."""
    loop = ran['wall_s_from_start']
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
    found = node_lines(logs, 'timing')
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
            raise ExperimentError(f'node {p.name} failed (exit code {p.poll()}){failure_reason(p.name, p.log)}; '
                                  f'log {p.log}:\n{p.log_tail()}')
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


class _Stopping:
    """The interrupt state of this process: signals seen, and the supervisor whose stop they may hurry."""

    def __init__(self) -> None:
        self.signals = 0
        self.supervisor: Supervisor | None = None

    def on_signal(self, signum: int, frame: object) -> None:
        """The first SIGINT/SIGTERM/SIGHUP interrupts the run (KeyboardInterrupt, once); a later one only
        shortens the grace of the stop under way (:attr:`Supervisor.hurry`), which still stops every node."""
        self.signals += 1
        if self.signals == 1:
            raise KeyboardInterrupt
        if self.supervisor is not None:
            self.supervisor.hurry = True


_stopping = _Stopping()


def _stop_surely(sup: Supervisor, stop: Callable[[], Any]) -> Any:
    """Run ``stop``; if the one KeyboardInterrupt of :class:`_Stopping` cuts it, run it again (a stop
    already done is quick: it signals only processes still running), hurried; re-raise afterwards."""
    try:
        return stop()
    except KeyboardInterrupt:
        sup.hurry = True
        stop()
        raise


def cli_main(prog: str, body: Callable[[], int | None]) -> None:
    """Run ``body`` under the experiment scripts' exit contract (see the module doc). SIGTERM and SIGHUP (a
    closed terminal) stop the run like SIGINT; a second one shortens the nodes' grace, never the stop."""
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, _stopping.on_signal)
    try:
        code = body()
    except KeyboardInterrupt:
        _say(f'{prog}: interrupted; every node was stopped')
        sys.exit(130)
    except ParameterError as e:
        _say(f'{prog}: parameter error: {e}')
        sys.exit(2)
    except (ExperimentError, BagError, OSError) as e:
        _say(f'{prog}: FAILED: {e}')
        sys.exit(1)
    sys.exit(code or 0)


def _say(line: str) -> None:
    """The last line on stderr, which may be a closed terminal by now (SIGHUP)."""
    try:
        print(line, file=sys.stderr, flush=True)
    except OSError:
        pass
