"""One publisher per loop input, in real graphs: a second controller started by mistake in a run's domain
fails the run loudly, naming it, instead of mixing its commands in; a node started by hand takes each
input from the first publisher it hears and refuses, counts and names any other."""

from __future__ import annotations

import re
import subprocess

import pytest
from fault_helpers import domain_of, read_text, stop_runner, wait_started
from graph_helpers import start_experiment
from nodes_util import PUBLISHER, PY, ROOT, Proc, ros_env

from hadamard_contact_ros.bilateral import topics as T

pytestmark = pytest.mark.graph
RUNNER = 'hadamard_contact_ros.experiment.bilateral'


def test_a_second_controller_in_the_domain_fails_the_run_naming_it(tmp_path):
    """Lockstep, paced to real time: once the plants run, a second ``bilateral_controller`` (the run's own
    params file, started by hand) joins the run's domain. The plants stop with exit 4 naming the foreign
    publisher on their command topic, and the runner exits 1 naming the plant."""
    out = tmp_path / 'run'
    p = start_experiment(RUNNER, '--duration', '30', '--real-time-factor', '1.0', '--out', str(out))
    second = None
    try:
        wait_started(out, p)
        second = Proc([PY, '-m', 'hadamard_contact_ros.nodes.bilateral_controller', '--ros-args',
                       '--params-file', str(out / 'params.yaml'), '-p', 'autostart:=true'], ros_env(domain_of(out, p)))
        stdout, stderr = p.communicate(timeout=300)
    finally:
        if second is not None:
            second.stop()
        stop_runner(p)
    assert p.returncode == 1, stdout + stderr
    logs = {n: read_text(out / 'logs' / f'{n}.log') for n in ('master_plant', 'slave_plant')}
    failed = [n for n, text in logs.items() if 'FAILED: foreign publisher /bilateral_controller (gid' in text]
    assert failed, logs
    for n in failed:
        line = next(x for x in logs[n].splitlines() if 'FAILED: foreign publisher' in x)
        assert re.search(r'on /(master|slave)/effort_command \(the run names /bilateral_controller\)', line), line
    assert any(n in stderr for n in failed), stderr
    print('\n' + next(x for x in logs[failed[0]].splitlines() if 'FAILED' in x))


def test_a_hand_started_node_takes_the_first_publisher_and_refuses_another(tmp_path, domain):
    """``operator`` started by hand (no ``expected_publishers``): a first publisher's 20 master states are
    answered; a second publisher's 20 well-formed states, stamped for the steps that follow, are refused as
    ``foreign_publisher``, counted one by one and logged with the node's name, also after the first one
    has left."""
    env = ros_env(domain)
    op = Proc([PY, '-m', 'hadamard_contact_ros.sim_nodes.operator_node', '--ros-args', '-p', 'duration:=100.0',
               '-p', 'autostart:=true'],
              env)

    def publish(name: str, first: int) -> None:
        r = subprocess.run([PY, PUBLISHER, '--topics', T.MASTER_STATE, '--count', '20', '--rate', '200',
                            '--node-name', name, '--joint', T.MASTER_JOINT, '--first', str(first)],
                           env=env, cwd=ROOT, capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr

    try:
        publish('first_player', 0)
        publish('rogue', 20)
    finally:
        code = op.stop()
    assert code == 0, op.err[-5:]
    log = '\n'.join(op.err)
    c = fault_counters_of(op.err)
    assert c.get('answered') == 20 and c.get('foreign_publisher') == 20, c
    assert 'refused while /rogue (gid' in log and 'taking /first_player only' in log, log[-2000:]


def fault_counters_of(lines: list[str]) -> dict[str, int]:
    line = next(x for x in reversed(lines) if 'fault counters:' in x)
    return {k: int(v) for k, v in re.findall(r'(\w+)=(\d+)', line.split('fault counters:', 1)[1])}


