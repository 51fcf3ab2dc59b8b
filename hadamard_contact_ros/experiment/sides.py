"""One side of the bilateral graph, for a run whose other side is on another host (``--side``).

The master-slave link of :mod:`hadamard_contact_ros.bilateral.channel` is the line between the hosts: the
**master side** runs ``master_plant`` and ``operator``, the **slave side** ``slave_plant``,
``environment``, ``bilateral_controller`` and ``bag_recorder`` (it records and writes the metrics).
Across the link go ``/master/joint_states``, ``/master/external_force`` and ``/clock`` one way and
``/master/effort_command`` the other. Both sides run in the ROS domain the user gives (``--domain-id``:
a :class:`~.domain.DomainLease` holds only on its own host). The slave side's runner conducts the
managed start of both hosts through the lifecycle services across the link (:func:`conduct`), so both
plants start at one ``start_time``. A side whose link was lost ends with exit 1 naming it (``no
/master/effort_command from the slave side since step k: link lost?``) and keeps the bag; a watchdog trip
that recovered is a warning and ``valid: false`` in ``run.json``. The steps, the network and what was
measured: docs/two_hosts.md.
"""

from __future__ import annotations

import dataclasses
import json
import os
import re
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hadamard_contact_ros.bilateral import topics as T
from hadamard_contact_ros.experiment import runner
from hadamard_contact_ros.experiment.domain import domain_env
from hadamard_contact_ros.experiment.errors import ExperimentError
from hadamard_contact_ros.experiment.graph import NodeSpec
from hadamard_contact_ros.experiment.lifecycle_client import LifecycleClient, managed_start
from hadamard_contact_ros.experiment.processes import side_process
from hadamard_contact_ros.experiment.supervisor import Supervisor
from hadamard_contact_ros.files import write_atomic

SIDES = ('master', 'slave')
NODES = {'master': ('operator', 'master_plant'),
         'slave': ('environment', 'slave_plant', 'bilateral_controller', runner.RECORDER)}
"""Side -> its nodes, in start order."""
PLANT = {'master': 'master_plant', 'slave': 'slave_plant'}
OTHER = {'master': 'slave', 'slave': 'master'}
FROM_MASTER_SIDE = (T.MASTER_STATE, T.MASTER_FORCE, T.CLOCK_TOPIC)
FROM_SLAVE_SIDE = (T.MASTER_COMMAND,)
RECORDER_WAITS = (T.MASTER_STATE, T.MASTER_FORCE, T.SLAVE_FORCE)
"""The slave side's recorder is ready once the master side's publishers (and the environment's) are seen."""
DISCOVERY = {'subnet': 'SUBNET', 'localhost': 'LOCALHOST'}


@dataclass(frozen=True)
class Side:
    """Which side this host runs, and how it finds the other one."""

    side: str
    domain_id: int
    discovery: str
    """A ``ROS_AUTOMATIC_DISCOVERY_RANGE`` value (SUBNET, LOCALHOST, ...)."""
    peer_timeout: float = 120.0
    """Wall seconds to wait for the other side to appear."""

    def env(self) -> dict[str, str]:
        return domain_env(self.domain_id, self.discovery)

    def describe(self) -> dict[str, Any]:
        return {'side': self.side, 'nodes': list(NODES[self.side]), 'domain_id': self.domain_id,
                'discovery_range': self.discovery, 'static_peers': os.environ.get('ROS_STATIC_PEERS') or None}


def resolve(side: str, domain_id: int | None, discovery: str | None, peer_timeout: float,
            environ: dict[str, str]) -> Side:
    """The :class:`Side` of the command line; the domain from ``--domain-id`` or ``ROS_DOMAIN_ID``, the
    range from ``--discovery`` or ``ROS_AUTOMATIC_DISCOVERY_RANGE`` (SUBNET if neither). Raises
    ``ValueError`` with the line to print when no domain is given."""
    if domain_id is None:
        text = environ.get('ROS_DOMAIN_ID', '').strip()
        if not text.isdigit():
            raise ValueError('--side needs the ROS domain both hosts use: --domain-id N (or ROS_DOMAIN_ID); '
                             'a side run cannot lease one, the other host would not know it')
        domain_id = int(text)
    if not 0 <= domain_id <= 232:
        raise ValueError(f'--domain-id {domain_id}: a ROS domain id is 0-232 (0-101 for many participants)')
    if discovery is not None:
        rng = DISCOVERY[discovery]
    else:
        rng = environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE') or 'SUBNET'
    return Side(side, domain_id, rng, peer_timeout)


def side_params(side: Side) -> list[str]:
    """``--set`` overrides of a side run: its plant waits for the other side up to ``peer_timeout``."""
    return [f'{PLANT[side.side]}.start_timeout={side.peer_timeout!r}']


# -- what the logs and the bag say about the link (pure) --------------------------------------------------

_TRIP = re.compile(r'watchdog: no (\S+) for ([0-9.]+) s \(> command_timeout ([0-9.eE+-]+) s\) at step (\d+)')
_FRESH = re.compile(r'watchdog: fresh (\S+) again at step (\d+)')
_STALL = re.compile(r'stalled at step (\d+) for [0-9.]+ s, waiting for (.*)$')


@dataclass(frozen=True)
class Trip:
    """A watchdog trip in a plant's log: no ``topic`` for ``age`` s at ``step`` (recovered at ``resumed``)."""

    topic: str
    step: int
    age: float
    timeout: float
    resumed: int | None

    def since(self, ts: float) -> int:
        """The step of the plant's clock at which the last input arrived: ``step - age / Ts``."""
        return max(0, self.step - int(round(self.age / ts)))

    def as_dict(self) -> dict[str, Any]:
        return {'topic': self.topic, 'step': self.step, 'age_s': self.age, 'command_timeout_s': self.timeout,
                'resumed_at_step': self.resumed}


def watchdog_trips(log: str) -> list[Trip]:
    """The trips of a plant's log in order, each with the step it recovered at (None: it never did)."""
    trips: list[Trip] = []
    for line in log.splitlines():
        m = _TRIP.search(line)
        if m:
            trips.append(Trip(m[1], int(m[4]), float(m[2]), float(m[3]), None))
            continue
        m = _FRESH.search(line)
        if m:
            for i in range(len(trips) - 1, -1, -1):
                if trips[i].topic == m[1] and trips[i].resumed is None:
                    t = trips[i]
                    trips[i] = Trip(t.topic, t.step, t.age, t.timeout, int(m[2]))
                    break
    return trips


def stalled_at(log: str) -> tuple[int, str] | None:
    """Lockstep: ``(step, inputs)`` of a plant's 'stalled at step k ... waiting for X' line, if any."""
    for line in reversed(log.splitlines()):
        m = _STALL.search(line)
        if m:
            return int(m[1]), m[2].strip()
    return None


def lost_link(side: str, trips: list[Trip], ts: float) -> str | None:
    """The master side's verdict from its plant's trips: a command watchdog that never recovered."""
    if side != 'master':
        return None
    for t in trips:
        if t.topic in FROM_SLAVE_SIDE and t.resumed is None:
            return (f'no {t.topic} from the slave side since step {t.since(ts)}: link lost? (master_plant\'s '
                    f'watchdog applies zero force from step {t.step}, {t.age:.3f} s without a command > '
                    f'command_timeout {t.timeout:g} s, to the end)')
    return None


def missing_master_state(last: int | None, steps: int) -> str | None:
    """The slave side's verdict from its bag: the master's state must reach step ``steps``."""
    if last is not None and last >= steps:
        return None
    since = 'its start' if last is None else f'step {last}'
    return f'no {T.MASTER_STATE} from the master side since {since} (of {steps}): link lost?'


def last_step(bag: Path, topic: str, ts: float) -> int | None:
    """The highest step stamped on ``topic`` in the bag (None: none recorded)."""
    from hadamard_contact_ros.bag.reader import open_bag
    ts_ns = int(round(ts * 1e9))
    last = None
    with open_bag(bag) as b:
        for m in b.messages([topic]):
            st = b.deserialize(m).header.stamp
            k = int(round((st.sec * 1_000_000_000 + st.nanosec) / ts_ns))
            last = k if last is None else max(last, k)
    return last


# -- the run ---------------------------------------------------------------------------------------------

def side_recorder(recorder: NodeSpec, peer_timeout: float) -> NodeSpec:
    """The slave side's recorder: the run's own (its command prefix too, e.g. ``chrt`` under
    ``--realtime``), ready once the master side's publishers are seen, within ``peer_timeout``."""
    return dataclasses.replace(recorder, params={**recorder.params, 'wait_for_topics': list(RECORDER_WAITS),
                                                 'ready_timeout': peer_timeout})


def run_side(side: Side, specs: list[NodeSpec], recorder: NodeSpec, out: Path, timeout: float, steps: int,
             ts: float) -> dict[str, Any]:
    """Run this host's side to its end (see the module doc); returns what :func:`runner.run_processes`
    returns, plus ``side`` and ``watchdog`` (the plant's trips). Raises :class:`ExperimentError`."""
    by_name = {s.name: s for s in specs}
    composed = side_process(side.side) in by_name  # --processes per-side: this side is one process
    own = [side_process(side.side)] if composed else [n for n in NODES[side.side] if n != runner.RECORDER]
    plant = side_process(side.side) if composed else PLANT[side.side]  # the process that ends the run
    sup = Supervisor(out / 'logs', side.env())
    runner.begin(sup)
    write_atomic(out / 'logs' / 'domain_id', f'{side.domain_id}\n')
    t_start = time.monotonic()
    try:
        if side.side == 'slave':
            rec = side_recorder(recorder, side.peer_timeout)
            sup.start(rec.name, rec.argv())
            for name in own:
                sup.start(name, by_name[name].argv())
            conduct(side, sup)
        else:  # managed nodes: the slave side's runner configures and activates them across the link
            for name in own:
                sup.start(name, by_name[name].argv())
        t_loop = time.monotonic()
        runner.watch(sup, (plant,), timeout)
        t_done = time.monotonic()
        if side.side == 'slave':
            _wait_recorded(out / 'bag', T.MASTER_STATE, steps + 1, sup)
    except ExperimentError as e:
        _stop(sup, plant, failed=True)
        runner.end(sup)
        raise ExperimentError(_diagnose(side, sup, out, plant, steps, ts) or str(e)) from None
    except BaseException:
        _stop(sup, plant, failed=True)
        runner.end(sup)
        raise
    try:
        _stop(sup, plant, failed=False)
    finally:
        runner.end(sup)
    trips = watchdog_trips(sup.procs[plant].log.read_text(errors='replace'))
    ran = {'domain_id': side.domain_id, 'wall_s_from_start': t_done - t_loop, 'total_wall_time_s': t_done - t_start,
           'commands': {n: p.argv for n, p in sup.procs.items()},
           'loop_timing': runner.loop_timing([sup.procs[plant].log]),
           'side': side.describe(), 'watchdog': [t.as_dict() for t in trips]}
    verdict = lost_link(side.side, trips, ts)
    if verdict is None and side.side == 'slave':
        verdict = missing_master_state(last_step(out / 'bag', T.MASTER_STATE, ts), steps)
    if verdict is not None:
        write_atomic(out / 'run.json', json.dumps({**ran, 'valid': False, 'reasons': [verdict]}, indent=2) + '\n')
        raise ExperimentError(verdict)
    faults = [f'{plant}\'s watchdog zeroed {t.topic} from step {t.step} to '
              f'{"the end" if t.resumed is None else t.resumed}' for t in trips]
    for f in faults:
        print(f'bilateral: warning: {f}', file=sys.stderr, flush=True)
    ran.update(valid=not faults, reasons=faults)
    return ran


START_LEAD = 2.0
"""Seconds between setting the plants' common ``start_time`` and that instant: room for the activations to
cross the link first."""


def conduct(side: Side, sup: Supervisor) -> None:
    """The managed start of both sides, from the slave side (the one that records): one lifecycle client in
    the run's domain configures the nodes of both hosts, waits for the recorder and the plants' connections,
    activates the responders, then both plants for one ``start_time`` (so free-running steps count alike on
    both hosts; the hosts' clocks must agree, docs/two_hosts.md)."""
    for key, value in side.env().items():  # this process's own participant discovers like its nodes
        if key.startswith('ROS_'):
            os.environ[key] = value
    responders = ['operator', 'environment', 'bilateral_controller']
    with LifecycleClient(side.domain_id, check=lambda: _check_alive(sup),
                         reason=lambda node: runner.configure_failure(sup, node)) as lc:
        try:
            managed_start(lc, responders, ['master_plant', 'slave_plant'], side.peer_timeout,
                          wait=lambda: _wait_peer(sup, side), lead=START_LEAD)
        except ExperimentError as e:
            if 'master_plant' in str(e) or 'operator' in str(e):
                raise ExperimentError(
                    f'the master side did not take part in the start within {side.peer_timeout:g} s ({e}); start '
                    f'`bilateral.sh --side master --domain-id {side.domain_id}` on the other host, and see '
                    f'docs/two_hosts.md for the network') from None
            raise


def _check_alive(sup: Supervisor) -> None:
    for p in sup.exited():
        raise ExperimentError(f'node {p.name} exited (code {p.poll()}) during the start; log {p.log}:\n'
                              f'{p.log_tail()}')


def _wait_peer(sup: Supervisor, side: Side) -> None:
    try:
        sup.wait_for_line(runner.RECORDER, 'recording', timeout=side.peer_timeout + 5.0)
    except ExperimentError as e:
        raise ExperimentError(
            f'the master side did not appear within {side.peer_timeout:g} s: no publisher of '
            f'{", ".join(RECORDER_WAITS[:2])} seen from this host (domain {side.domain_id}, discovery '
            f'{side.discovery}); start `bilateral.sh --side master --domain-id {side.domain_id}` on the other '
            f'host, and see docs/two_hosts.md for the network ({e})') from None


def recorded_count(bag: Path, topic: str) -> int:
    """Messages of ``topic`` in the bag so far, from the ``metadata.yaml`` the recorder re-writes at every
    flush (0 before the first)."""
    import yaml
    try:
        meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    except (OSError, KeyError, TypeError, yaml.YAMLError):
        return 0
    for t in meta.get('topics_with_message_count') or ():
        if t['topic_metadata']['name'] == topic:
            return int(t['message_count'])
    return 0


def _wait_recorded(bag: Path, topic: str, count: int, sup: Supervisor, quiet: float = 10.0) -> None:
    """After the slave plant's end: until the recorder holds ``count`` messages of the master's state (the
    master plant, started a little later, ends a little later), or nothing more arrived for ``quiet`` s (the
    link is gone: the verdict on the bag says so) or the recorder exited. ``quiet`` is well beyond a reliable
    repair (a lost sample holds the later ones back until the writer's next heartbeat, 3 s by default)."""
    seen, since = -1, time.monotonic()
    while sup.procs[runner.RECORDER].poll() is None:
        n = recorded_count(bag, topic)
        if n >= count:
            return
        if n != seen:
            seen, since = n, time.monotonic()
        elif time.monotonic() - since > quiet:
            return
        time.sleep(0.05)


def _stop(sup: Supervisor, plant: str, failed: bool) -> None:
    """The nodes stopped as :func:`runner.run_processes` stops them (checked unless the run failed)."""
    if failed:
        sup.stop([n for n in sup.procs if n != runner.RECORDER])
        sup.stop([runner.RECORDER], grace=10.0)
    else:
        runner.stop_cleanly(sup, (plant,))


def _diagnose(side: Side, sup: Supervisor, out: Path, plant: str, steps: int, ts: float) -> str | None:
    """A failed side run that the link explains (a lockstep plant stalled waiting for the other side): the
    message naming the link, with the node's own line; None if the link is not the cause."""
    proc = sup.procs.get(plant)
    if proc is None:
        return None
    stall = stalled_at(proc.log.read_text(errors='replace'))
    if stall is None:
        return None
    k, waiting = stall
    if side.side == 'master' and T.MASTER_COMMAND in waiting:
        return (f'no {T.MASTER_COMMAND} from the slave side since step {k}: link lost? ({plant} stalled at step '
                f'{k}; log {proc.log})')
    if side.side == 'slave' and (out / 'bag' / 'metadata.yaml').exists():
        verdict = missing_master_state(last_step(out / 'bag', T.MASTER_STATE, ts), steps)
        if verdict is not None:
            return f'{verdict} ({plant} stalled at step {k} waiting for {waiting}; log {proc.log})'
    return None
