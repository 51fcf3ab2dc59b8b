"""No process outlives its run, whatever stops the runner: a second Ctrl-C, a closed terminal (SIGHUP),
SIGKILL of the runner itself; the run's domain id stays leased while any process of it lives; a dead
recorder does not make the others overrun the grace; nodes killed at any moment of their start leave
nothing that stops the next run. Real node processes over DDS (the bilateral graph, paced lockstep runs);
every wait is a generous bound, never the thing asserted."""

from __future__ import annotations

import json
import os
import random
import signal
import time
from pathlib import Path

import pytest
from fault_helpers import domain_of, read_text, signal_pid, stop_runner, wait_for, wait_started
from graph_helpers import no_process_left, run_experiment, start_experiment

from hadamard_contact_ros.bag.reader import open_bag
from hadamard_contact_ros.experiment import shm
from hadamard_contact_ros.experiment.domain import DomainLease
from hadamard_contact_ros.experiment.graph import executable
from hadamard_contact_ros.experiment.supervisor import Supervisor

pytestmark = pytest.mark.graph
RUNNER = 'hadamard_contact_ros.experiment.bilateral'
LONG = ('--duration', '60', '--real-time-factor', '1.0')


def _started(tmp_path, *extra):
    out = tmp_path / 'run'
    p = start_experiment(RUNNER, *LONG, '--out', str(out), *extra)
    pids = wait_started(out, p)
    wait_for(lambda: 'recording' in read_text(out / 'logs' / 'bag_recorder.log').partition('\n')[2], 60,
             'the recorder', p)
    return p, out, pids


def _exits(out):
    return json.loads(read_text(out / 'logs' / 'exits.json') or '{}')


def _leased_elsewhere(domain: int) -> bool:
    """Whether a new lease that prefers ``domain`` gets another id (the lock of ``domain`` is held)."""
    with DomainLease(preferred=domain) as lease:
        return lease.domain_id != domain


def _holders(domain: int) -> set[int]:
    """Processes that have the lock file of ``domain`` open (other tests on the machine may lease the id
    again as soon as it is free, so "free" is checked as "held by no process of this run")."""
    lock = f'hadamard_contact_ros-domain-{domain}.lock'
    out = set()
    for fd_dir in Path('/proc').glob('[0-9]*/fd'):
        try:
            if any(os.readlink(fd).endswith(lock) for fd in fd_dir.iterdir()):
                out.add(int(fd_dir.parent.name))
        except OSError:
            continue
    return out


@pytest.mark.parametrize('sigs', [(signal.SIGINT, signal.SIGINT), (signal.SIGHUP,), (signal.SIGTERM, signal.SIGHUP)],
                         ids=['second-ctrl-c', 'sighup', 'sigterm-then-sighup'])
def test_an_interrupted_run_stops_every_node_before_it_says_so(tmp_path, sigs):
    """The second signal (0.2 s after the first) may hurry the stop but never skips it: when the runner has
    exited saying every node was stopped, no process of the run is left, and the id is free again."""
    p, out, pids = _started(tmp_path)
    domain = domain_of(out)
    try:
        for i, sig in enumerate(sigs):
            if i:
                time.sleep(0.2)
            p.send_signal(sig)
        _, err = p.communicate(timeout=120)
    finally:
        stop_runner(p)
    assert p.returncode == 130, err
    assert err.strip().splitlines()[-1] == 'bilateral: interrupted; every node was stopped'
    assert no_process_left(pids) == []
    assert set(_exits(out)) == set(pids)
    wait_for(lambda: not _holders(domain) & set(pids.values()), 60, 'the last thread of the run to exit')


def test_a_killed_runner_takes_its_nodes_and_holds_the_domain_until_the_last_is_gone(tmp_path):
    """SIGKILL of the runner: every node gets SIGTERM from the kernel (PR_SET_PDEATHSIG) and its lifeline
    reads end-of-file; the recorder drains and closes the bag. One node is held stopped (SIGSTOP) first, so
    the run surely has a live process after its runner is gone: while it lives the id is not leased again;
    continued, it acts on the pending SIGTERM, and then the id is free."""
    p, out, pids = _started(tmp_path)
    domain = domain_of(out)
    held = pids['operator']
    signal_pid(held, signal.SIGSTOP)
    try:
        p.kill()
        p.communicate(timeout=60)
        others = {n: q for n, q in pids.items() if q != held}
        wait_for(lambda: no_process_left(others) == [], 120, 'the other nodes to exit')
        assert no_process_left({'operator': held}) == ['operator']
        assert held in _holders(domain) and _leased_elsewhere(domain)
    finally:
        signal_pid(held, signal.SIGCONT)
    wait_for(lambda: no_process_left(pids) == [], 120, 'the held node to exit')
    wait_for(lambda: not _holders(domain) & set(pids.values()), 60, 'the last thread of the run to exit')
    with open_bag(out / 'bag') as bag:  # closed by the recorder itself, not by reindex
        assert bag.info.message_count > 0


def test_a_dead_recorder_costs_the_others_no_sigkill(tmp_path):
    """The recorder SIGKILLed mid-run stays matched to every publisher until its lease runs out; each node
    shares one acknowledgement bound among its publishers, so all stop on SIGINT within the grace."""
    p, out, pids = _started(tmp_path)
    try:
        signal_pid(pids['bag_recorder'], signal.SIGKILL)
        t0 = time.monotonic()
        _, err = p.communicate(timeout=120)
        took = time.monotonic() - t0
    finally:
        stop_runner(p)
    assert p.returncode == 1 and 'bag_recorder' in err, err
    exits = _exits(out)
    assert exits.pop('bag_recorder') == -signal.SIGKILL
    assert all(code != -signal.SIGKILL for code in exits.values()), exits
    print(f'runner ended {took:.1f} s after the recorder was killed; exit codes {exits}')


def test_nodes_killed_while_starting_leave_nothing_that_stops_the_next_run(tmp_path):
    """SIGKILL of node processes at random moments of their start-up (rclpy init, Fast DDS participant and
    shared-memory set-up, discovery), in a domain of the test's own; then a fresh run works. The runner
    removes the stale shared-memory files of the dead before it starts its nodes."""
    rng = random.Random(12)
    delays = sorted(rng.uniform(0.0, 3.0) for _ in range(8))
    with DomainLease() as lease:
        sup = Supervisor(tmp_path / 'killed', lease.env(), keep_fds=[lease.fd])
        for i, delay in enumerate(delays):
            sup.start(f'n{i}a', [executable('operator'), '--ros-args', '-r', f'__node:=op{i}'])
            sup.start(f'n{i}b', [executable('environment'), '--ros-args', '-r', f'__node:=env{i}'])
            time.sleep(delay)
            sup.kill(f'n{i}a')
            sup.kill(f'n{i}b')
            for n in (f'n{i}a', f'n{i}b'):
                sup.procs[n].popen.wait(timeout=60)
        sup.close()
    print(f'killed after {", ".join(f"{d:.2f}" for d in delays)} s')
    time.sleep(shm.MIN_AGE)  # so the runner counts the dead ones' files as stale (younger may be in creation)
    r = run_experiment(RUNNER, '--duration', '0.3', '--out', str(tmp_path / 'fresh'), timeout=300)
    assert r.returncode == 0, r.stderr
    print(r.stderr)
