"""The managed start, node by node: real node processes driven through their lifecycle services by the
runner's own client (:mod:`hadamard_contact_ros.experiment.lifecycle_client`), in a ROS domain of the test's.

No test waits for "nothing to happen": an inactive node's refusal is shown by its own log line, and what it
would have answered is told apart from a later answer by the stamp (one writer, reliable: in order)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from nodes_util import PY, ROOT, Proc, ros_env

from hadamard_contact_ros.bilateral import topics as T
from hadamard_contact_ros.experiment.errors import ExperimentError

rclpy = pytest.importorskip('rclpy')
from geometry_msgs.msg import WrenchStamped  # noqa: E402
from lifecycle_msgs.srv import ChangeState, GetState  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from hadamard_contact_ros.experiment.lifecycle_client import LifecycleClient  # noqa: E402
from hadamard_contact_ros.ros import qos  # noqa: E402
from hadamard_contact_ros.ros.stamps import set_stamp  # noqa: E402

pytestmark = pytest.mark.graph
TS_NS = 1_000_000


def _node(module: str, domain: int, *params: str) -> Proc:
    args = [PY, '-m', module, '--ros-args']
    for p in params:
        args += ['-p', p]
    return Proc(args, ros_env(domain))


def _js(k: int, joint: str, position: float = 0.0, effort: float = 0.0) -> JointState:
    m = JointState()
    set_stamp(m.header.stamp, k, TS_NS)
    m.name, m.position, m.velocity, m.effort = [joint], [position], [0.0], [effort]
    return m


def _step(msg) -> int:
    return (msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec) // TS_NS


def _spin_until(client: LifecycleClient, done, what: str, timeout: float = 60.0, each=None):
    end = time.monotonic() + timeout
    while not done():
        assert time.monotonic() < end, f'gave up waiting for {what}'
        if each is not None:
            each()
        client.executor.spin_once(timeout_sec=0.02)


def test_an_inactive_node_answers_nothing_until_activated(domain):
    env = _node('hadamard_contact_ros.sim_nodes.environment_node', domain)
    client = LifecycleClient(domain, 'lifecycle_test')
    try:
        answers: list[int] = []
        client.node.create_subscription(WrenchStamped, T.SLAVE_FORCE, lambda m: answers.append(_step(m)), qos.LOOP)
        pub = client.node.create_publisher(JointState, T.SLAVE_STATE, qos.LOOP)
        assert client.states(['environment'], 60) == {'environment': 'unconfigured'}
        client.change_state(['environment'], 'configure', 60)
        _spin_until(client, lambda: pub.get_subscription_count() >= 1, 'the environment to subscribe')
        pub.publish(_js(5, T.SLAVE_JOINT, position=0.05))  # inside the wall: it would answer a force
        _spin_until(client, lambda: any('input while inactive; dropped' in x for x in env.err), 'the drop line')
        client.change_state(['environment'], 'activate', 60)
        pub.publish(_js(7, T.SLAVE_JOINT, position=0.05))
        _spin_until(client, lambda: answers, 'an answer once active')
        client.executor.spin_once(timeout_sec=0.1)
        assert answers[0] == 7, answers  # the input of step 5, taken while inactive, was never answered
    finally:
        client.close()
        assert env.stop() == 0, env.err[-5:]


def test_deactivate_drops_the_held_command_the_plant_applies_zero_force(domain):
    plant = _node('hadamard_contact_ros.sim_nodes.plant_node', domain, 'timing:=free_running', 'real_time_factor:=0.1',
                  'command_timeout:=0.0', 'duration:=1000.0')
    client = LifecycleClient(domain, 'lifecycle_test')
    states: list[tuple[int, float]] = []
    try:
        client.node.create_subscription(JointState, T.MASTER_STATE,
                                        lambda m: states.append((_step(m), float(m.effort[0]))), qos.LOOP)
        cmd = client.node.create_publisher(JointState, T.MASTER_COMMAND, qos.LOOP)
        force = client.node.create_publisher(WrenchStamped, T.MASTER_FORCE, qos.LOOP)  # the start gate's
        assert force is not None
        client.change_state(['master_plant'], 'configure', 60)
        client.wait_ready(['master_plant'], 60)
        client.change_state(['master_plant'], 'activate', 60)

        def command() -> None:
            cmd.publish(_js(0, T.MASTER_JOINT, effort=2.0))
        _spin_until(client, lambda: any(e == 2.0 for _, e in states), 'the command applied', each=command)
        client.change_state(['master_plant'], 'deactivate', 60)  # no command is published from here on
        _spin_until(client, lambda: any('deactivated at step' in x for x in plant.err), 'the deactivate line')
        stopped = int(next(x for x in plant.err if 'deactivated at step' in x).split('deactivated at step ')[1]
                      .split(':')[0])
        client.change_state(['master_plant'], 'activate', 60)
        _spin_until(client, lambda: any(k > stopped + 5 for k, _ in states), 'steps after the re-activation')
        applied = dict(states)
        assert applied[stopped] == 2.0, (stopped, states[-20:])  # the held command, up to the deactivation
        after = [e for k, e in states if k > stopped]
        assert after and all(e == 0.0 for e in after), (stopped, after)  # zero force, not the stale 2 N
    finally:
        client.close()
        assert plant.stop() == 0, plant.err[-5:]


def _runner_script(out: Path, body: str) -> subprocess.CompletedProcess:
    """Run ``body`` (Python using ``runner``, ``NodeSpec`` and ``out``) under the experiments' CLI contract."""
    code = ('import sys\nfrom pathlib import Path\nfrom hadamard_contact_ros.experiment import runner\n'
            'from hadamard_contact_ros.experiment.graph import NodeSpec\n'
            f'out = Path({str(out)!r})\n' + body)
    return subprocess.run([sys.executable, '-c', code], cwd=ROOT, capture_output=True, text=True, timeout=300,
                          env=dict(os.environ))


def test_a_failing_configure_is_named_by_the_runner_with_its_reason(tmp_path):
    r = _runner_script(tmp_path / 'run', '''
rec = runner.recorder_spec(out / 'bag', 'mcap', ['/slave/external_force'], [])
env = NodeSpec('environment', 'environment', params={'stiffness': -1.0})
runner.cli_main('graph', lambda: runner.run_processes(runner.Graph(rec, [env], []), out, 60.0, 60.0) and 0)
''')
    assert r.returncode == 1, r.stdout + r.stderr
    assert 'FAILED: node environment failed to configure: parameter error: stiffness=-1.0: out of range' in r.stderr, \
        r.stderr


def test_a_node_that_does_not_reach_its_state_in_start_timeout_is_named(tmp_path):
    out = tmp_path / 'run'
    p = subprocess.Popen([sys.executable, '-m', 'hadamard_contact_ros.experiment.bilateral', '--duration', '0.2',
                          '--start-timeout', '20', '--out', str(out)], cwd=ROOT, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, env=dict(os.environ))
    from fault_helpers import pids_of, signal_pid, wait_for
    pid = wait_for(lambda: pids_of(out).get('operator'), 120, 'the operator process', p)
    signal_pid(pid, signal.SIGSTOP)  # it can never answer a transition now
    try:
        stdout, stderr = p.communicate(timeout=300)
    finally:
        signal_pid(pid, signal.SIGCONT)
    assert p.returncode == 1, stdout + stderr
    assert 'FAILED: node operator did not' in stderr and 'within start_timeout 20 s' in stderr, stderr


def test_client_errors_name_the_node(domain):
    """A node that is not there at all: the client names it, it does not hang."""
    with LifecycleClient(domain, 'lifecycle_test') as client:
        with pytest.raises(ExperimentError, match='node nobody did not configure .* within start_timeout 1 s'):
            client.change_state(['nobody'], 'configure', 1.0)


def _lossy(domain: int, *args: str) -> Proc:
    node = Proc([PY, str(ROOT / 'test' / 'helpers' / 'lossy_lifecycle.py'), *args], ros_env(domain))
    node.wait_line('ready')
    return node


def test_a_lost_transition_response_is_checked_with_get_state(domain):
    """The node configures but its ``change_state`` response never comes (nor the first ``get_state``
    response after it): the client asks ``get_state`` again until it answers, sees the node inactive, and
    the transition succeeds (without asking again, the client waits for the lost response until
    ``start_timeout`` and names the node)."""
    node = _lossy(domain, '--lose', 'change_state', 'get_state')
    try:
        with LifecycleClient(domain, 'lifecycle_test') as client:
            client.connect(['lossy'], [('change_state', ChangeState), ('get_state', GetState)], 60)
            client.change_state(['lossy'], 'configure', 60)
            assert client.states(['lossy'], 60) == {'lossy': 'inactive'}
        node.wait_line('lost the response of change_state')
        node.wait_line('lost the response of get_state')
    finally:
        assert node.stop() == 0, node.err[-5:]


def test_a_lost_response_of_a_failed_transition_is_not_taken_for_success(domain):
    """``configure`` fails and its response is lost: ``get_state`` keeps saying unconfigured, so the client
    names the node at ``start_timeout`` with the state it last heard, instead of taking it for configured."""
    node = _lossy(domain, '--lose', 'change_state', '--fail-configure')
    try:
        with LifecycleClient(domain, 'lifecycle_test') as client:
            client.connect(['lossy'], [('change_state', ChangeState), ('get_state', GetState)], 60)
            with pytest.raises(ExperimentError, match=r'node lossy did not configure \(reach inactive\) within '
                               r'start_timeout 15 s \(no answer from /lossy/change_state; its get_state says '
                               r'unconfigured\)'):
                client.change_state(['lossy'], 'configure', 15)
        node.wait_line('lost the response of change_state')
    finally:
        assert node.stop() == 0, node.err[-5:]


def test_a_lost_get_state_response_is_asked_for_again(domain):
    """An idempotent request (``get_state``) whose response is lost is sent again."""
    node = _lossy(domain, '--lose', 'get_state')
    try:
        with LifecycleClient(domain, 'lifecycle_test') as client:
            assert client.states(['lossy'], 60) == {'lossy': 'unconfigured'}
        node.wait_line('lost the response of get_state')
    finally:
        assert node.stop() == 0, node.err[-5:]


def test_free_running_plants_take_their_first_step_together(tmp_path):
    """Both free-running plants get one ``start_time`` before they are activated: their first steps (system
    time, from their timing summaries) lie within one period of each other. (At a twentieth of real time,
    one period is 20 ms of wall time: a loaded machine may wake a sleeping process some ms late.)"""
    import json
    out = tmp_path / 'free'
    r = subprocess.run([sys.executable, '-m', 'hadamard_contact_ros.experiment.bilateral', '--timing', 'free_running',
                        '--real-time-factor', '0.05', '--duration', '0.05', '--allow-faults', '--out', str(out)],
                       cwd=ROOT, capture_output=True, text=True, timeout=300, env=dict(os.environ))
    assert r.returncode == 0, r.stdout + r.stderr
    run = json.loads((out / 'run.json').read_text())
    assert run['start_spread_ms'] is not None and run['start_spread_ms'] < 20.0, run['start_spread_ms']
    assert not any('did not start together' in x for x in run['reasons']), run['reasons']
    from hadamard_contact_ros.experiment.runner import node_lines
    timing = node_lines([out / 'logs' / 'master_plant.log', out / 'logs' / 'slave_plant.log'], 'timing')
    assert set(timing) == {'master_plant', 'slave_plant'}
    assert timing['master_plant']['start_time'] == timing['slave_plant']['start_time'] > 0


def test_a_misspelt_parameter_is_named_and_help_lists_the_parameters(tmp_path, domain):
    """A node started by hand with a name it does not declare warns, naming it (the parameter meant keeps
    its default); ``--help`` lists every parameter with its default and range."""
    env = ros_env(domain)
    help_ = subprocess.run([PY, '-m', 'hadamard_contact_ros.sim_nodes.operator_node', '--help'], capture_output=True,
                           text=True,
                           env=env, timeout=60)
    assert help_.returncode == 0 and 'stiffness (default 300.0): float in' in help_.stdout, help_.stdout
    assert 'autostart (default False' in help_.stdout
    op = Proc([PY, '-m', 'hadamard_contact_ros.sim_nodes.operator_node', '--ros-args', '-p', 'autostart:=true',
               '-p', 'stifness:=5.0'],
              env)
    try:
        end = time.monotonic() + 60.0  # a bound for a stuck node, not a timing assertion
        while not any('unknown parameter(s) ignored' in line for line in op.err) and time.monotonic() < end:
            assert op.p.poll() is None, op.err
            time.sleep(0.05)
        warned = [line for line in op.err if 'unknown parameter(s) ignored' in line]
        assert len(warned) == 1 and 'stifness' in warned[0], op.err
    finally:
        op.stop()
