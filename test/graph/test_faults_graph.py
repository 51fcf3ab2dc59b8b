"""Faults injected into the real bilateral graph (node processes over DDS): bad parameters at
start-up and at run time, a rogue publisher, a paused controller in free-running and in lockstep mode, and
two experiments at once. Every process runs in a leased ROS domain with localhost discovery; no assertion
depends on how fast anything runs (waits are generous bounds, not measurements).
"""

from __future__ import annotations

import json
import math
import re
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from fault_helpers import (
    DomainClient,
    domain_of,
    fault_counters,
    joined_run,
    read_text,
    signal_mid_run,
    signal_pid,
    stop_runner,
    wait_for,
    wait_started,
)
from geometry_msgs.msg import WrenchStamped
from graph_helpers import REPO, no_process_left, start_experiment
from sensor_msgs.msg import JointState

from hadamard_contact_ros.bag.reader import open_bag
from hadamard_contact_ros.bilateral import topics as T
from hadamard_contact_ros.bilateral.bag_io import run_from_bag
from hadamard_contact_ros.bilateral.config import load_config, with_values
from hadamard_contact_ros.bilateral.simulate import simulate
from hadamard_contact_ros.experiment.domain import DomainLease
from hadamard_contact_ros.ros import qos
from hadamard_contact_ros.ros.stamps import set_stamp

pytestmark = pytest.mark.graph
RUNNER = 'hadamard_contact_ros.experiment.bilateral'
TS_NS = 1_000_000


def assert_equals_simulate(run, offline, atol=1e-9):
    assert run.steps == offline.steps
    for name, g in run.arrays().items():
        o = getattr(offline, name)
        assert np.all(np.isfinite(g)), f'{name} has gaps'
        np.testing.assert_allclose(g, o, rtol=0, atol=atol, err_msg=name)


# --- parameters --------------------------------------------------------------------------------------------

BAD_STARTUP = {
    'master_plant': ('mass', '-1.0'),
    'slave_plant': ('force_limit', '-5.0'),
    'operator': ('profile', 'wobble'),
    'environment': ('stiffness', '1'),  # an integer for a float parameter
    'bilateral_controller': ('channel_loss', '2.0'),
    'bilateral_graph': ('kp', '-900.0'),
    'bag_recorder': ('storage', 'bogus'),
    'paddle_foot_plant': ('terrain.terrain', 'lava'),
    'icem_controller': ('controller.kp', '-1.0'),
}


def test_every_executable_refuses_a_bad_startup_parameter():
    """One bad value each: exit code 2 and one line on stderr naming the parameter and what it accepts."""
    with DomainLease() as lease:
        env = lease.env()

        def run(item):
            exe, (name, value) = item
            # (autostart: the managed nodes configure at once, as when started by hand)
            return exe, name, subprocess.run([str(Path(sys.executable).parent / exe), '--ros-args', '-p',
                                              f'{name}:={value}', '-p', 'autostart:=true'], capture_output=True,
                                             text=True, env=env, timeout=60, cwd=REPO)

        with ThreadPoolExecutor(4) as pool:
            results = list(pool.map(run, BAD_STARTUP.items()))
    for exe, name, r in results:
        lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
        assert r.returncode == 2, (exe, r.returncode, r.stderr)
        assert len(lines) == 1, (exe, lines)
        assert lines[0].startswith(f'{exe}: parameter error: {name}') and 'expected' in lines[0], lines[0]


def test_runtime_parameters_through_the_set_parameters_service(tmp_path):
    """While the graph runs: bad values are refused with the reason, good ones (gains, force limit, the
    controller variant) are taken at the next step; the bag equals simulate with the change at that step."""
    out = tmp_path / 'params'
    # The loop is held (the master plant stopped) while the controller's changes are made, so they land at
    # the step after the hold whatever the service calls cost on a busy machine; the plants' stall limit is
    # raised so that the hold is not taken for a hung graph.
    p = start_experiment(RUNNER, '--duration', '3.0', '--real-time-factor', '1.0', '--out', str(out),
                         '--set', 'master_plant.stall_timeout=600.0', '--set', 'slave_plant.stall_timeout=600.0')
    with joined_run(p, out, after_step=100, services=('bilateral_controller', 'master_plant')) as (client, pids):
        t_set = time.monotonic()
        signal_pid(pids['master_plant'], signal.SIGSTOP)
        try:
            # One request, one result per parameter (rcl_interfaces/srv/SetParameters is not atomic).
            kp, variant, delay, kv = client.set_parameters('bilateral_controller', {
                'kp': -5.0, 'controller': 'bogus', 'channel_delay_steps': 3, 'kv': 60})  # kv: an int for a float
            assert not kp.successful and 'kp' in kp.reason and 'range' in kp.reason, kp.reason
            assert not variant.successful and 'modal' in variant.reason, variant.reason
            assert not delay.successful and 'read-only' in delay.reason, delay.reason
            assert not kv.successful and kv.reason, kv.reason
            good = client.set_parameters('bilateral_controller', {'kp': 400.0, 'force_limit': 5.0,
                                                                  'controller': 'position_symmetric_dob'})
            assert all(r.successful for r in good), [r.reason for r in good]
        finally:
            signal_pid(pids['master_plant'], signal.SIGCONT)
        t_set = time.monotonic() - t_set
        bad = client.set_parameters('master_plant', {'position_min': 5.0})[0]  # above position_max
        assert not bad.successful and 'position_max' in bad.reason, bad.reason
        stdout, stderr = p.communicate(timeout=120)
    assert p.returncode == 0, stdout + stderr
    log = read_text(out / 'logs' / 'bilateral_controller.log')
    assert 'parameters accepted, applied at the next step' in log
    found = re.findall(r'step (\d+): now running controller position_symmetric_dob \(kp 400, kv 60, '
                       r'force_limit 5\)', log)
    assert len(found) == 1, log[-2000:]
    k = int(found[0])
    cfg = load_config(out / 'params.yaml')
    changed = with_values(cfg, 'bilateral_controller', kp=400.0, force_limit=5.0,
                          controller='position_symmetric_dob')
    run = run_from_bag(out / 'bag')
    # While the devices still move (the push and the contact are over by about 2.5 s; after that, with
    # everything at rest, no change of gains shows).
    assert 100 < k < 2000, f'the change landed at step {k}; the service calls took {t_set:.2f} s'
    assert_equals_simulate(run, simulate(cfg, {k: changed.controller}))
    # Visible in the recording: from step k the commands stay within the new 5 N limit, before they did not
    # have to, and the run differs from the unchanged one from step k+1 on.
    assert np.max(np.abs(run.cmd_s[k:])) <= 5.0
    plain = simulate(cfg)
    assert np.array_equal(run.x_m[:k + 1], plain.x_m[:k + 1]) or np.allclose(run.x_m[:k + 1], plain.x_m[:k + 1],
                                                                             atol=1e-12)
    assert np.max(np.abs(run.cmd_m[k:] - plain.cmd_m[k:])) > 1e-3
    print(f'\nrun-time parameters: 5 refused, 3 taken at step {k} (the calls took {t_set:.2f} s)')


# --- a rogue publisher ---------------------------------------------------------------------------------

ROGUE = 'rogue'
"""frame_id of every rogue message: only this test's bag reader uses it (the nodes never look at it)."""

STATE_TOPICS = {T.MASTER_STATE: T.MASTER_JOINT, T.SLAVE_STATE: T.SLAVE_JOINT}
COMMAND_TOPICS = {T.MASTER_COMMAND: T.MASTER_JOINT, T.SLAVE_COMMAND: T.SLAVE_JOINT}
FORCE_TOPICS = (T.MASTER_FORCE, T.SLAVE_FORCE)
SUBSCRIBERS = {T.MASTER_STATE: 2, T.SLAVE_STATE: 2, T.MASTER_COMMAND: 1, T.SLAVE_COMMAND: 1,
               T.MASTER_FORCE: 1, T.SLAVE_FORCE: 1}
"""Loop nodes that check each topic (controller + operator or environment; a plant)."""

# (kind, counter it must land in): content faults are 'rejected'; stamps for a step that is not the one
# expected are 'future' (later, or beyond the run) or 'stale' (passed and no longer cached).
KINDS = [('nan', 'rejected'), ('inf', 'rejected'), ('huge', 'rejected'), ('length', 'rejected'),
         ('name', 'rejected'), ('off_grid', 'rejected'), ('negative', 'rejected'), ('past', 'stale'),
         ('future', 'future'), ('beyond_run', 'future')]
WRENCH_KINDS = [('nan', 'rejected'), ('inf', 'rejected'), ('huge', 'rejected'), ('torque', 'rejected'),
                ('off_grid', 'rejected'), ('negative', 'rejected'), ('past', 'stale'), ('future', 'future'),
                ('beyond_run', 'future')]


def _stamp(msg, k: int, kind: str) -> None:
    set_stamp(msg.header.stamp, k, TS_NS)
    if kind == 'off_grid':
        msg.header.stamp.nanosec += TS_NS // 3
    elif kind == 'negative':
        msg.header.stamp.sec = -5


def rogue_message(topic: str, kind: str, k_now: int, steps: int):
    k = {'past': max(0, k_now - 500), 'future': k_now + 1000, 'beyond_run': steps + 1000}.get(kind, k_now)
    if k == steps:  # the plants' last state: not answered, but not an error either
        k += 1
    bad = {'nan': math.nan, 'inf': -math.inf, 'huge': 1e12}.get(kind, 0.01)
    if topic in FORCE_TOPICS:
        m = WrenchStamped()
        m.header.frame_id = ROGUE
        _stamp(m, k, kind)
        m.wrench.force.x = bad
        if kind == 'torque':
            m.wrench.torque.y = math.nan
        return m
    m = JointState()
    m.header.frame_id = ROGUE
    _stamp(m, k, kind)
    joint = STATE_TOPICS.get(topic) or COMMAND_TOPICS[topic]
    m.name = ['elbow'] if kind == 'name' else [joint]
    n = 2 if kind == 'length' else 1
    if topic in STATE_TOPICS:
        m.position, m.velocity, m.effort = [bad] * n, [0.0] * n, [0.0] * n
    else:
        m.effort = [bad] * n
    return m


def test_rogue_publisher_fails_the_run_naming_it(tmp_path):
    """A node in the run's domain publishes malformed messages, and well-formed ones stamped for steps
    that are not the current one, on every input topic of every loop node while a lockstep run goes. A
    sample does not say which writer sent it, so the loop nodes take no message of a topic that has a
    publisher other than the one the run names: they stop with exit 4 naming the rogue, and the runner
    exits 1 naming the node (docs/reliability.md, one publisher per input topic)."""
    out = tmp_path / 'rogue'
    p = start_experiment(RUNNER, '--duration', '5.0', '--real-time-factor', '1.0', '--out', str(out))
    client = None
    try:
        wait_started(out, p)
        client = DomainClient(domain_of(out, p), 'rogue')
        wait_for(lambda: client.spin(0.05) or client.step > 200, 60, 'the run to pass step 200', p)
        pubs = {t: client.node.create_publisher(WrenchStamped if t in FORCE_TOPICS else JointState, t, qos.LOOP)
                for t in SUBSCRIBERS}
        while p.poll() is None:
            for topic, pub in pubs.items():
                for kind, _ in (WRENCH_KINDS if topic in FORCE_TOPICS else KINDS):
                    pub.publish(rogue_message(topic, kind, client.step, 5000))
            client.spin(0.1)
        stdout, stderr = p.communicate(timeout=120)
    finally:
        if client is not None:
            client.close()
        stop_runner(p)
    assert p.returncode == 1, stdout + stderr
    assert 'FAILED' in stderr and '(exit code 4)' in stderr, stderr
    failed = [n for n in SUBSCRIBER_NODES if 'FAILED: foreign publisher /rogue (gid'
              in read_text(out / 'logs' / f'{n}.log')]
    assert failed and any(n in stderr for n in failed), (failed, stderr)


SUBSCRIBER_NODES = ('master_plant', 'slave_plant', 'bilateral_controller', 'operator', 'environment')


# --- a paused controller ----------------------------------------------------------------------------------

def _raw_states(bag_path, topic):
    """{step: (position, velocity, effort)} of a state topic, by stamp."""
    out = {}
    with open_bag(bag_path) as bag:
        for m in bag.messages([topic]):
            msg = bag.deserialize(m)
            k = (msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec) // TS_NS
            out[k] = (msg.position[0], msg.velocity[0], msg.effort[0])
    return out


def test_free_running_watchdog_zeroes_the_actuators_and_resumes(tmp_path):
    """Free-running, the controller is paused (SIGSTOP) for a while: after command_timeout the plants apply
    zero force (logged), and when it continues (SIGCONT) the commands are taken again and tracking recovers.
    The run is invalid, and says so: exit 1, ``FAILED`` naming the plant and the watchdog counter, and
    ``valid: false`` with the reasons in metrics.json (the bag and the metrics are written all the same)."""
    out = tmp_path / 'free'
    # 3 s simulated at a quarter of real time: the pause comes early, and the run goes on long enough after
    # it for the tracking to settle again even when timers slip on a busy machine.
    p = start_experiment(RUNNER, '--timing', 'free_running', '--real-time-factor', '0.25', '--duration', '3.0',
                         '--out', str(out))
    pids = {}
    try:
        pids = wait_started(out, p)
        time.sleep(1.0)
        signal_pid(pids['bilateral_controller'], signal.SIGSTOP)
        master_log = out / 'logs' / 'master_plant.log'
        wait_for(lambda: 'watchdog: no /master/effort_command' in read_text(master_log), 60,
                 'the master watchdog to trip', p)
        time.sleep(0.5)
        signal_pid(pids['bilateral_controller'], signal.SIGCONT)
        stdout, stderr = p.communicate(timeout=180)
    finally:
        if pids:
            signal_pid(pids['bilateral_controller'], signal.SIGCONT)
        stop_runner(p)
    assert p.returncode == 1, stdout + stderr
    assert re.search(r'bilateral: FAILED: invalid run: .*master_plant: watchdog_steps=\d+', stderr), stderr
    metrics = json.loads((out / 'metrics.json').read_text())
    assert metrics['valid'] is False and any('master_plant: watchdog_steps=' in r for r in metrics['reasons'])
    for plant, topic in (('master_plant', T.MASTER_COMMAND), ('slave_plant', T.SLAVE_COMMAND)):
        log = read_text(out / 'logs' / f'{plant}.log')
        assert f'watchdog: no {topic}' in log and 'applying 0.0 (the safe state)' in log, plant
        assert f'watchdog: fresh {topic} again' in log, plant
        c = fault_counters(out / 'logs' / f'{plant}.log')
        assert c['watchdog_trips'] >= 1 and c['watchdog_steps'] > 10, c
    m = _raw_states(out / 'bag', T.MASTER_STATE)
    s = _raw_states(out / 'bag', T.SLAVE_STATE)
    steps = sorted(set(m) & set(s))
    assert steps[-1] == 3000
    x_m = np.array([m[k][0] for k in steps])
    x_s = np.array([s[k][0] for k in steps])
    eff = np.array([m[k][2] for k in steps])
    assert np.all(np.isfinite(x_m)) and np.all(np.isfinite(x_s))
    # A stretch of zero applied force while paused, with force again after it.
    zero = np.flatnonzero(eff == 0.0)
    zero = zero[zero > 50]
    assert zero.size > 10
    assert np.any(eff[zero[-1] + 1:] != 0.0)
    # Recovered: after the stretch at zero force the slave tracks the master again (to 1 mm over 0.1 s;
    # free-running on a loaded machine may trip again later, which the watchdog is there for).
    err = np.abs(x_m - x_s)
    after = zero[-1] + 1
    assert any(err[a:a + 100].max() < 1e-3 for a in range(after, len(err) - 100, 10)), err[after::50]
    assert no_process_left(pids) == []


def test_lockstep_stalled_controller_names_the_missing_input(tmp_path):
    """Lockstep, the controller hangs (SIGSTOP): the plants wait, saying which inputs of which step they
    wait for; after stall_timeout they give up (exit 3) and the runner stops the run with exit 1 naming the
    node and the missing inputs; the bag up to there is kept and readable."""
    out = tmp_path / 'stall'
    p = start_experiment(RUNNER, '--duration', '30', '--real-time-factor', '1.0', '--out', str(out),
                         '--set', 'master_plant.stall_timeout=3.0', '--set', 'slave_plant.stall_timeout=3.0')
    stdout, stderr, pids = signal_mid_run(p, out, 'bilateral_controller', signal.SIGSTOP, after_step=200)
    assert p.returncode == 1, stdout + stderr
    assert 'FAILED' in stderr and ('master_plant' in stderr or 'slave_plant' in stderr), stderr
    assert 'exit code 3' in stderr and 'waiting for /' in stderr and '_command' in stderr, stderr
    log = read_text(out / 'logs' / 'master_plant.log')
    assert re.search(r'step \d+: waiting [\d.]+ s for /master/effort_command', log), log[-1500:]
    assert 'stalled at step' in log and 'waiting for /master/effort_command' in log
    assert no_process_left(pids) == []
    run = run_from_bag(out / 'bag')
    assert 100 < run.steps < 30000
    # Up to where it stopped, the run is the one simulate gives (the controller may have been stopped
    # between its publications of the last step, so that step is left out).
    offline = simulate(load_config(out / 'params.yaml', {'**': {'duration': run.steps * 1e-3}}))
    for name, g in run.arrays().items():
        np.testing.assert_allclose(g[:-1], getattr(offline, name)[:-1], rtol=0, atol=1e-9, err_msg=name)


# --- isolation ---------------------------------------------------------------------------------------------

def test_two_experiments_at_once_do_not_interfere(tmp_path):
    """Two runners at the same time: one plain, one over a delayed, jittery, lossy master-slave link (so
    this also shows the controller node's channel equal to simulate's). Each bag equals its simulate.

    That they overlap is made, not hoped for: run ``a`` is held mid-run (its master plant stopped with
    SIGSTOP once both plants started; lockstep waits, and the plants' stall timeout is long) while run
    ``b`` runs from start to end, then ``a`` goes on. Two graphs started side by side on a busy machine
    did not always overlap: one could end before the other's controller was up."""
    a, b = tmp_path / 'a', tmp_path / 'b'
    hold = ('--set', 'master_plant.stall_timeout=600.0', '--set', 'slave_plant.stall_timeout=600.0')
    pa = start_experiment(RUNNER, '--duration', '2', '--real-time-factor', '1.0', '--out', str(a), *hold)
    pids = {}
    try:
        pids = wait_started(a, pa)
        signal_pid(pids['master_plant'], signal.SIGSTOP)
        pb = start_experiment(RUNNER, '--duration', '0.4', '--out', str(b),
                              '--set', 'bilateral_controller.channel_delay_steps=20',
                              '--set', 'bilateral_controller.channel_jitter_steps=3',
                              '--set', 'bilateral_controller.channel_loss=0.1',
                              '--set', 'bilateral_controller.channel_seed=5')
        try:
            rb = pb.communicate(timeout=240)
        finally:
            stop_runner(pb)
        signal_pid(pids['master_plant'], signal.SIGCONT)
        ra = pa.communicate(timeout=240)
    finally:
        if 'master_plant' in pids:
            signal_pid(pids['master_plant'], signal.SIGCONT)
        stop_runner(pa)
    assert pa.returncode == 0 and pb.returncode == 0, (ra, rb)
    ja, jb = (json.loads((d / 'run.json').read_text()) for d in (a, b))
    assert ja['domain_id'] != jb['domain_id']
    # They did run at once: a's nodes were up while b's plants were stepping.
    def span(d, node, first, last):
        """Wall times (from the ROS log lines) of the first line with ``first`` and the last with ``last``."""
        stamps = re.findall(r'\[(\d+\.\d+)\] \[[^\]]+\]: (.*)', read_text(d / 'logs' / f'{node}.log'))
        return (next(float(t) for t, msg in stamps if first in msg),
                next(float(t) for t, msg in reversed(stamps) if last in msg))
    loop0, loop1 = span(b, 'master_plant', 'starting:', 'finished at step')
    up0, up1 = span(a, 'bilateral_controller', 'controller ', 'fault counters')
    assert up0 < loop0 and loop1 < up1, ((loop0, loop1), (up0, up1))
    for d in (a, b):
        assert_equals_simulate(run_from_bag(d / 'bag'), simulate(load_config(d / 'params.yaml')))
    # Different runs, so a crossed message would have shown as a mismatch above.
    ra, rb = run_from_bag(a / 'bag'), run_from_bag(b / 'bag')
    n = min(len(ra.cmd_m), len(rb.cmd_m))
    assert not np.allclose(ra.cmd_m[:n], rb.cmd_m[:n])
    assert 'delay 20 steps, jitter 3, loss 0.1, seed 5' in read_text(b / 'logs' / 'bilateral_controller.log')
