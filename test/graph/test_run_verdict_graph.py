"""The runner's verdict on real runs: a recorder that misses loop messages makes the run fail loudly, and
garbage bytes on loop topics are recorded, skipped, counted and reported while the run completes."""

from __future__ import annotations

import json
import signal

import pytest
from fault_helpers import DomainClient, domain_of, read_text, signal_pid, stop_runner, wait_for, wait_started
from graph_helpers import start_experiment
from sensor_msgs.msg import JointState

from hadamard_contact_ros.bag import MessageDecodeError, open_bag
from hadamard_contact_ros.bilateral import topics as T
from hadamard_contact_ros.ros import qos

pytestmark = pytest.mark.graph
RUNNER = 'hadamard_contact_ros.experiment.bilateral'
GARBAGE = b'\x07\x07garbage, not CDR at all'


def test_a_recorder_that_misses_steps_fails_the_run(tmp_path):
    """The recorder is stopped (SIGSTOP) from the plants' start until they have finished: with keep-last
    1000 on the publishers, the steps older than the last 1000 never reach it. The run must fail naming
    the topics, the missing steps and the recorder's loss count; metrics.json says complete: false."""
    out = tmp_path / 'run'
    p = start_experiment(RUNNER, '--duration', '3.0', '--out', str(out))
    pids = {}
    try:
        pids = wait_started(out, p)
        signal_pid(pids['bag_recorder'], signal.SIGSTOP)
        wait_for(lambda: all('finished at step 3000' in read_text(out / 'logs' / f'{n}.log')
                             for n in ('master_plant', 'slave_plant')), 240, 'the plants to finish', p)
        signal_pid(pids['bag_recorder'], signal.SIGCONT)
        stdout, stderr = p.communicate(timeout=120)
    finally:
        if pids:
            signal_pid(pids['bag_recorder'], signal.SIGCONT)
        stop_runner(p)
    assert p.returncode == 1, stdout + stderr
    assert 'bilateral: wrote' not in stdout
    failed = [line for line in stderr.splitlines() if 'FAILED:' in line]
    assert len(failed) == 1, stderr
    line = failed[0]
    assert f'{T.MASTER_STATE} misses' in line, line
    lost = read_text(out / 'logs' / 'bag_recorder.log').rsplit('(lost ', 1)[1].split(')')[0]
    assert f'the recorder reports {lost} message(s) lost' in line
    if 'no metrics written' in line:  # the recorder got no state of step 0 before it was stopped
        assert 'states do not start at t = 0' in line and not (out / 'metrics.json').exists()
    else:
        assert 'of 3000 steps' in line and 'marked complete: false' in line
        m = json.loads((out / 'metrics.json').read_text())
        assert m['complete'] is False and m['steps_expected'] == 3000 and m['steps_covered'] < 3000
        assert m['missing_steps'][T.MASTER_STATE]['count'] > 0 and m['recorder_lost'] == int(lost)
    print(f'\nrecorder stopped: {line}')


def test_garbage_on_loop_topics_is_counted_and_the_run_completes(tmp_path):
    """A foreign publisher sends bytes that are no CDR on a command and a state topic mid-run, in a run whose
    nodes take each input from the first publisher they hear (``expected_publishers`` cleared; with it set,
    as by default, the foreign publisher fails the run: test_foreign_publisher.py): the nodes refuse them,
    the recorder records them, the runner skips and counts them (a warning line naming topics and counts,
    and metrics.json) and the run's metrics are whole."""
    out = tmp_path / 'run'
    clear = [a for node in ('master_plant', 'slave_plant', 'operator', 'environment', 'bilateral_controller')
             for a in ('--set', f'{node}.expected_publishers=[]')]
    p = start_experiment(RUNNER, '--duration', '2.0', '--real-time-factor', '1.0', '--out', str(out), *clear)
    client = None
    sent = {T.MASTER_COMMAND: 6, T.SLAVE_STATE: 4}
    try:
        client = DomainClient(domain_of(out, p), 'garbage_publisher')
        wait_started(out, p)
        wait_for(lambda: client.spin(0.05) or client.step > 300, 120, 'the run to pass step 300', p)
        pubs = {t: client.node.create_publisher(JointState, t, qos.LOOP) for t in sent}
        for topic, n in sent.items():
            for _ in range(n):
                pubs[topic].publish(GARBAGE)
        client.spin(0.5)
        for pub in pubs.values():  # (while it is there, the nodes take nothing on those topics)
            client.node.destroy_publisher(pub)
        stdout, stderr = p.communicate(timeout=180)
    finally:
        if client is not None:
            client.close()
        stop_runner(p)
    assert p.returncode == 0, stdout + stderr
    in_bag: dict[str, int] = {}
    with open_bag(out / 'bag') as bag:
        for m in bag.messages(list(sent)):
            try:
                bag.deserialize(m)
            except MessageDecodeError:
                in_bag[m.topic] = in_bag.get(m.topic, 0) + 1
    assert in_bag and all(0 < in_bag[t] <= sent[t] for t in in_bag), in_bag
    m = json.loads((out / 'metrics.json').read_text())
    assert m['undecodable'] == in_bag and m['complete'] is True and m['steps_covered'] == 2000
    warn = [line for line in stderr.splitlines() if 'do not decode' in line]
    assert len(warn) == 1 and all(f'{n} on {t}' in warn[0] for t, n in in_bag.items()), stderr
    print(f'\ngarbage: {warn[0]}')


def test_disk_full_names_the_recorder_and_the_bag_opens(tmp_path):
    """The run's folder on a 1 MiB tmpfs: the recorder's flush finds no room; the run fails in one line
    naming the recorder and ``No space left on device``, and the bag opens as it is (no reindex)."""
    import subprocess

    from hadamard_contact_ros.bag import read_messages
    mnt = tmp_path / 'disk'
    mnt.mkdir()
    r = subprocess.run(['mount', '-t', 'tmpfs', '-o', 'size=1m', 'tmpfs', str(mnt)], capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f'cannot mount a tmpfs here: {r.stderr.strip() or r.returncode}')
    try:
        p = start_experiment(RUNNER, '--duration', '5.0', '--out', str(mnt / 'run'))
        try:
            stdout, stderr = p.communicate(timeout=300)
        finally:
            stop_runner(p)
        assert p.returncode == 1, stdout + stderr
        failed = [line for line in stderr.splitlines() if 'FAILED:' in line]
        assert len(failed) == 1 and 'node bag_recorder failed' in failed[0], stderr
        assert 'No space left on device' in failed[0], failed[0]
        n = sum(1 for _ in read_messages(mnt / 'run' / 'bag'))
        assert n > 1000
        print(f'\ndisk full: {failed[0]}\n  the bag opens: {n} messages')
    finally:
        subprocess.run(['umount', '-l', str(mnt)], check=False)
