"""Master and slave on two hosts: ``bilateral --side master|slave`` in two network namespaces joined by a
veth pair, DDS over that link only.

Every side process runs with ``FASTDDS_BUILTIN_TRANSPORTS=UDPv4``: Fast DDS's shared-memory transport
works between any two processes of one machine (``/dev/shm`` is not per namespace), so without it the
test could pass with nothing on the link. The veth's byte counters and the cut show that the loop's
traffic goes over the pair.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from fault_helpers import fault_counters, read_text, wait_for
from graph_helpers import REPO, assert_bag_equals_simulate, fifo_allowed
from netns_helpers import NetnsRefused, TwoHosts, make_two_hosts

from hadamard_contact_ros.bag.reader import open_bag
from hadamard_contact_ros.bilateral import topics as T
from hadamard_contact_ros.bilateral.config import load_config
from hadamard_contact_ros.experiment.domain import DomainLease
from hadamard_contact_ros.experiment.sides import (
    lost_link,
    missing_master_state,
    recorded_count,
    resolve,
    watchdog_trips,
)

RUNNER = 'hadamard_contact_ros.experiment.bilateral'
TS = 0.001


@pytest.fixture
def hosts():
    try:
        h = make_two_hosts()
    except NetnsRefused as e:
        pytest.skip(str(e))
    except FileNotFoundError:
        pytest.skip('no `ip` command (iproute2) here')
    try:
        yield h
    finally:
        h.delete()


@pytest.fixture
def domain():
    with DomainLease() as lease:
        yield lease.domain_id


def wait_loop_closed(out: Path, count: int, procs: dict[str, subprocess.Popen], timeout: float = 300.0) -> None:
    """Until the slave side's bag holds ``count`` states of each plant (its ``metadata.yaml``, re-written at
    every flush; a reliable reader takes them in order, so these are steps ``0..count-1``) and the master
    plant gets commands (no watchdog trip open in its log): both plants have passed step ``count - 1``, the
    bag has them, and the loop is closed over the link. Fails if a side ends first."""
    bag, master_log = out / 'slave' / 'bag', out / 'master' / 'logs' / 'master_plant.log'

    def closed() -> bool:
        for side, p in procs.items():
            assert p.poll() is None, f'the {side} side ended ({p.returncode}) before the cut:\n{p.communicate()}'
        return (all(recorded_count(bag, t) >= count for t in (T.MASTER_STATE, T.SLAVE_STATE))
                and all(t.resumed is not None for t in watchdog_trips(read_text(master_log))))
    wait_for(closed, timeout, f'{count} states of each plant in {bag}, commands reaching the master')


def finish(procs: dict[str, subprocess.Popen], timeout: float = 600.0) -> dict[str, tuple[int, str]]:
    """Each side's (exit code, stdout + stderr) once it ended."""
    done = {}
    for side, p in procs.items():
        stdout, stderr = p.communicate(timeout=timeout)
        done[side] = (p.returncode, stdout + stderr)
    return done


def run_both(h: TwoHosts, domain: int, out: Path, *args: str) -> dict[str, tuple[int, str]]:
    """The slave side first (it waits for the master side), then the master side; both to their end."""
    procs = {'slave': h.start_side('slave', domain, out, *args)}
    procs['master'] = h.start_side('master', domain, out, *args)
    return finish(procs)


def run_both_to_a_complete_bag(h: TwoHosts, domain: int, out: Path, *args: str) -> dict[str, tuple[int, str]]:
    """:func:`run_both`; both sides end with 0 and the slave side's bag holds every step of both plants."""
    done = run_both(h, domain, out, *args)
    for side, (rc, text) in done.items():
        assert rc == 0, f'{side} side:\n{text}'
    steps = load_config(out / 'slave' / 'params.yaml').steps
    for topic in (T.MASTER_STATE, T.SLAVE_STATE):
        assert steps_in_bag(out / 'slave' / 'bag', topic) == list(range(steps + 1)), topic
    return done


def steps_in_bag(bag: Path, topic: str) -> list[int]:
    with open_bag(bag) as b:
        out = set()
        for m in b.messages([topic]):
            st = b.deserialize(m).header.stamp
            out.add(int(round((st.sec * 1_000_000_000 + st.nanosec) / (TS * 1e9))))
    return sorted(out)


def started_at(log: Path) -> float:
    """The wall time (rcutils log stamp, s) of a plant's 'starting:' line."""
    m = re.search(r'\[(\d+\.\d+)\] \[\w+\]: starting:', read_text(log))
    assert m, f'no start in {log}'
    return float(m[1])


def report(out: Path) -> dict:
    """The free-running figures of a two-host run (printed; run pytest with -s to see them)."""
    figures = {}
    for side in ('master', 'slave'):
        timing = json.loads((out / side / 'run.json').read_text())['loop_timing']
        figures[side] = {'stale_share': timing['late_steps'] / timing['steps'], **timing['period_ms']}
    figures['start_skew_s'] = (started_at(out / 'slave' / 'logs' / 'slave_plant.log')
                               - started_at(out / 'master' / 'logs' / 'master_plant.log'))
    print(f'\ntwo hosts, free running: {json.dumps(figures)}')
    return figures


MASTER_LOG = '\n'.join((
    '[INFO] [1.0] [master_plant]: starting: 3000 steps of 0.001 s (free_running)',
    '[ERROR] [1.1] [master_plant]: watchdog: no /master/effort_command for 0.051 s (> command_timeout 0.05 s) '
    'at step 34; applying 0.0 (the safe state) until fresh inputs arrive',
    '[WARN] [1.2] [master_plant]: watchdog: fresh /master/effort_command again at step 110; resuming (76 steps '
    'at the safe value so far)',
    '[ERROR] [2.0] [master_plant]: watchdog: no /master/effort_command for 0.052 s (> command_timeout 0.05 s) '
    'at step 879; applying 0.0 (the safe state) until fresh inputs arrive'))


def test_watchdog_trips_and_the_lost_link_from_a_plant_log():
    trips = watchdog_trips(MASTER_LOG)
    assert [(t.topic, t.step, t.resumed) for t in trips] == [(T.MASTER_COMMAND, 34, 110),
                                                             (T.MASTER_COMMAND, 879, None)]
    assert trips[1].since(TS) == 827
    verdict = lost_link('master', trips, TS)
    assert verdict.startswith('no /master/effort_command from the slave side since step 827: link lost?')
    assert lost_link('master', trips[:1], TS) is None, 'a trip that recovered is not a lost link'
    assert lost_link('slave', trips, TS) is None
    assert missing_master_state(3000, 3000) is None
    assert missing_master_state(837, 3000) == ('no /master/joint_states from the master side since step 837 '
                                               '(of 3000): link lost?')
    assert 'since its start' in missing_master_state(None, 3000)


def test_a_side_takes_its_domain_and_discovery_range_from_the_user():
    assert resolve('slave', 7, 'localhost', 30.0, {}).discovery == 'LOCALHOST'
    s = resolve('master', None, None, 30.0, {'ROS_DOMAIN_ID': '12', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'})
    assert (s.domain_id, s.discovery) == (12, 'SUBNET')
    assert resolve('master', 3, None, 30.0, {}).discovery == 'SUBNET'
    assert s.env()['ROS_DOMAIN_ID'] == '12'
    with pytest.raises(ValueError, match='--domain-id'):
        resolve('master', None, None, 30.0, {})


@pytest.mark.parametrize('args, message', [
    (['--side', 'master'], '--side needs the ROS domain both hosts use'),
    (['--side', 'slave', '--domain-id', '5', '--all-in-one'], '--side runs one controller'),
    (['--side', 'slave', '--domain-id', '5', '--controller', 'modal,position_symmetric'], '--side runs one'),
    (['--side', 'slave', '--domain-id', '300'], 'a ROS domain id is 0-232'),
    (['--domain-id', '5'], '--domain-id and --discovery are for a --side run'),
])
def test_a_side_run_without_a_usable_domain_is_a_usage_error(args, message):
    env = {k: v for k, v in os.environ.items() if k != 'ROS_DOMAIN_ID'}
    r = subprocess.run([sys.executable, '-m', RUNNER, *args], cwd=REPO, env=env, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2 and message in r.stderr and 'Traceback' not in r.stderr, r.stderr


@pytest.mark.graph
@pytest.mark.parametrize('processes', ['per-node', 'per-side'])
def test_lockstep_across_two_hosts_equals_simulate(hosts, domain, tmp_path, processes):
    """Every node its own process on each host, or one process per host (``--processes per-side``)."""
    sent0 = hosts.bytes_sent(hosts.master_ns, hosts.master_if), hosts.bytes_sent(hosts.slave_ns, hosts.slave_if)
    done = run_both(hosts, domain, tmp_path, '--duration', '0.6', '--processes', processes)
    for side, (rc, text) in done.items():
        assert rc == 0, f'{side} side:\n{text}'
    sent = (hosts.bytes_sent(hosts.master_ns, hosts.master_if) - sent0[0],
            hosts.bytes_sent(hosts.slave_ns, hosts.slave_if) - sent0[1])
    # 601 master states (a JointState is > 100 bytes of CDR) one way, 600 commands the other: over the pair.
    assert sent[0] > 601 * 100 and sent[1] > 600 * 100, f'bytes sent over the veth (master, slave): {sent}'
    assert_bag_equals_simulate(tmp_path / 'slave', 600)
    master = json.loads((tmp_path / 'master' / 'run.json').read_text())
    assert master['side']['nodes'] == ['operator', 'master_plant'] and master['domain_id'] == domain
    assert master['side']['discovery_range'] == 'SUBNET' and master['valid']
    assert not (tmp_path / 'master' / 'bag').exists(), 'the master side records nothing'
    slave = tmp_path / 'slave'
    assert (slave / 'metrics.json').exists() and (slave / 'run.json').exists()
    procs = {'per-node': (['operator', 'master_plant'], ['environment', 'slave_plant', 'bilateral_controller']),
             'per-side': (['master_side'], ['slave_side'])}[processes]
    for side, names in zip(('master', 'slave'), procs):
        started = set(json.loads((tmp_path / side / 'run.json').read_text())['commands'])
        assert started - {'bag_recorder'} == set(names), (side, started)


@pytest.mark.graph
def test_free_running_across_two_hosts_reports_its_faults(hosts, domain, tmp_path):
    """Free-running over the link (``--allow-faults``: a run with faults still ends with 0): both sides end,
    the bag holds every step of both plants, and every watchdog trip of a plant is in its side's run.json
    (``valid: false``) and on stderr, never silent."""
    done = run_both_to_a_complete_bag(hosts, domain, tmp_path, '--timing', 'free_running', '--allow-faults')
    for side, plant in (('master', 'master_plant'), ('slave', 'slave_plant')):
        run = json.loads((tmp_path / side / 'run.json').read_text())
        trips = watchdog_trips(read_text(tmp_path / side / 'logs' / f'{plant}.log'))
        assert [t['step'] for t in run['watchdog']] == [t.step for t in trips]
        assert run['valid'] == (not trips) and len(run['reasons']) == len(trips)
        assert done[side][1].count('warning: ' + plant) == len(trips)
    report(tmp_path)


def test_the_slave_sides_recorder_keeps_the_runs_command_prefix():
    from hadamard_contact_ros.experiment import bilateral as B
    from hadamard_contact_ros.experiment.sides import RECORDER_WAITS, side_recorder
    rec = side_recorder(B.recorder_spec(Path('/tmp/bag'), 'mcap', realtime=50), 120.0)
    argv = rec.argv()
    assert Path(argv[0]).name == 'chrt' and argv[1:3] == ['-f', '40'] and Path(argv[3]).name == 'bag_recorder'
    assert rec.params['ready_timeout'] == 120.0 and rec.params['wait_for_topics'] == list(RECORDER_WAITS)


@pytest.mark.graph
@pytest.mark.skipif(not fifo_allowed(), reason='SCHED_FIFO is not allowed here (chrt -f refused)')
@pytest.mark.skipif(os.environ.get('HCR_MEASURE') != '1', reason='a measurement (HCR_MEASURE=1): over UDP '
                    'the recorder may lose samples on a loaded machine, docs/two_hosts.md')
def test_free_running_across_two_hosts_under_sched_fifo(hosts, domain, tmp_path):
    """``--realtime`` on both sides: every node process of each host under SCHED_FIFO, the bag of the slave
    side holds every step of both plants, both sides end; the rate it holds is printed (docs/two_hosts.md).
    Opt-in: on a loaded machine the recorder (SCHED_FIFO below the loop, over UDP) has lost samples."""
    run_both_to_a_complete_bag(hosts, domain, tmp_path, '--timing', 'free_running', '--realtime', '50',
                               '--allow-faults', '--duration', '5')
    for side, plant in (('master', 'master_plant'), ('slave', 'slave_plant')):
        assert 'SCHED_FIFO 50' in read_text(tmp_path / side / 'logs' / f'{plant}.log')
        assert json.loads((tmp_path / side / 'run.json').read_text())['realtime'] == 50
    report(tmp_path)


@pytest.mark.graph
def test_cutting_the_link_zeroes_the_master_and_fails_naming_the_link(hosts, domain, tmp_path):
    cut_after = 500
    # 5 s: the cut lands mid-run even when one plant starts a second or two before the other.
    args = ('--timing', 'free_running', '--duration', '5')
    procs = {'slave': hosts.start_side('slave', domain, tmp_path, *args)}
    procs['master'] = hosts.start_side('master', domain, tmp_path, *args)
    wait_loop_closed(tmp_path, cut_after + 1, procs)
    hosts.cut()
    assert not hosts.link_up(hosts.slave_ns, hosts.slave_if)
    done = finish(procs)
    (m_rc, m_text), (s_rc, s_text) = done['master'], done['slave']
    assert m_rc == 1 and 'FAILED: no /master/effort_command from the slave side since step' in m_text, m_text
    assert s_rc == 1 and 'FAILED: no /master/joint_states from the master side since step' in s_text, s_text

    # The master: its command watchdog tripped after the cut and held zero force to the end.
    master_log = tmp_path / 'master' / 'logs' / 'master_plant.log'
    lost = [t for t in watchdog_trips(read_text(master_log)) if t.topic == T.MASTER_COMMAND and t.resumed is None]
    assert len(lost) == 1, read_text(master_log)
    trip = lost[0]
    assert trip.step > cut_after and trip.age >= trip.timeout  # (> timeout, logged to the ms)
    steps = load_config(tmp_path / 'slave' / 'params.yaml').steps
    assert fault_counters(master_log)['watchdog_steps'] >= steps - trip.step
    assert f'since step {trip.since(TS)}:' in m_text

    # The slave holds: no master state reaches the controller, so no command reaches the slave plant, whose
    # own watchdog zeroes its command to the end; the plant steps on (with the environment's force).
    slave_log = tmp_path / 'slave' / 'logs' / 'slave_plant.log'
    held = [t for t in watchdog_trips(read_text(slave_log)) if t.topic == T.SLAVE_COMMAND and t.resumed is None]
    assert len(held) == 1, read_text(slave_log)

    # The bag: readable, the master's state without a gap up to the cut, the slave's to the end.
    bag = tmp_path / 'slave' / 'bag'
    master_steps = steps_in_bag(bag, T.MASTER_STATE)
    k_last = master_steps[-1]
    assert master_steps == list(range(k_last + 1)) and cut_after <= k_last < steps
    assert f'since step {k_last} (of {steps})' in s_text
    assert steps_in_bag(bag, T.SLAVE_STATE) == list(range(steps + 1))
    for side in ('master', 'slave'):
        run = json.loads((tmp_path / side / 'run.json').read_text())
        assert run['valid'] is False and 'link lost?' in run['reasons'][0]
    print(f'\ntwo hosts, link cut once the bag held step {cut_after} of both plants: master watchdog at '
          f'step {trip.step} ({trip.age:.3f} s without a command, timeout {trip.timeout:g} s; last command at '
          f'step {trip.since(TS)}), slave watchdog at its step {held[0].step} ({held[0].age:.3f} s), bag: master '
          f'state to step {k_last}')


@pytest.mark.graph
def test_cutting_the_link_in_lockstep_stalls_both_sides_naming_the_link(hosts, domain, tmp_path):
    """Lockstep: the plant waiting for the other host's input stalls (``stall_timeout``) and each side ends
    with exit 1 naming the link; the bag holds every step up to the cut."""
    cut_after = 300
    # Paced to the wall clock, so that the run is still going when the bag holds the step.
    args = ('--duration', '3', '--real-time-factor', '1', '--set', 'master_plant.stall_timeout=5.0',
            '--set', 'slave_plant.stall_timeout=5.0')
    procs = {'slave': hosts.start_side('slave', domain, tmp_path, *args)}
    procs['master'] = hosts.start_side('master', domain, tmp_path, *args)
    wait_loop_closed(tmp_path, cut_after + 1, procs)
    hosts.cut()
    done = finish(procs)
    (m_rc, m_text), (s_rc, s_text) = done['master'], done['slave']
    m = re.search(r'FAILED: no /master/effort_command from the slave side since step (\d+): link lost\? '
                  r'\(master_plant stalled', m_text)
    assert m_rc == 1 and m, m_text
    s = re.search(r'FAILED: no /master/joint_states from the master side since step (\d+) \(of 3000\): link lost\? '
                  r'\(slave_plant stalled', s_text)
    assert s_rc == 1 and s, s_text
    master_steps = steps_in_bag(tmp_path / 'slave' / 'bag', T.MASTER_STATE)
    assert master_steps == list(range(int(s[1]) + 1)) and cut_after <= int(s[1]) < 3000
    print(f'\ntwo hosts, lockstep, link cut once the bag held step {cut_after} of both plants: master stalled at '
          f'step {m[1]}, the bag holds the master state to step {s[1]}')


def test_namespaces_of_a_dead_test_are_swept_and_a_live_one_s_are_kept(hosts):
    """A test killed before its clean-up leaves its two namespaces; the next :func:`make_two_hosts` deletes
    those of a creator that is gone and nothing runs in, never those of a live one (this test's own)."""
    from netns_helpers import ip, sweep_dead
    dead = subprocess.Popen([sys.executable, '-c', 'pass'])
    dead.wait()
    stale = f'hcr-m-{dead.pid}x0000'
    ip('netns', 'add', stale)
    try:
        assert stale in sweep_dead()
        assert stale not in ip('netns', 'list').stdout.split()
        assert {hosts.master_ns, hosts.slave_ns} <= set(ip('netns', 'list').stdout.split())
    finally:
        ip('netns', 'del', stale, check=False)
