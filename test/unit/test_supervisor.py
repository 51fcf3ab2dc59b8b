"""The runner's process supervision, with plain Python child processes (no ROS needed)."""

from __future__ import annotations

import signal
import sys
import time
from pathlib import Path

import pytest

from hadamard_contact_ros.experiment.errors import ExperimentError
from hadamard_contact_ros.experiment.supervisor import Supervisor

CHILD = """
import signal, sys, time
signal.signal(signal.SIGINT, lambda *a: sys.exit(7))
print('handler' + ' installed', flush=True)  # (the log's first line is this command)
while True:
    time.sleep(0.05)
"""


def test_a_stopped_node_acts_on_sigint_instead_of_being_killed(tmp_path):
    """A node halted by SIGSTOP (a hung controller in the fault tests, ^Z) holds SIGINT pending; stop()
    continues it, so it exits through its SIGINT handler (code 7), not by the SIGKILL after the grace."""
    sup = Supervisor(tmp_path / 'logs', {})
    proc = sup.start('node', [sys.executable, '-c', CHILD])
    sup.wait_for_line('node', 'handler installed', timeout=60.0)
    proc.popen.send_signal(signal.SIGSTOP)
    while Path(f'/proc/{proc.pid}/stat').read_text().split(') ')[1][0] != 'T':  # until the kernel has it stopped
        time.sleep(0.01)
    assert sup.stop(['node'], grace=20.0) == {'node': 7}


def test_wait_for_line_does_not_take_the_command_line_for_the_node_s_output(tmp_path):
    """The log starts with the command; a path in it that contains the awaited text (``--out
    runs/recording1`` while waiting for ``recording``) must not count as the node saying it."""
    sup = Supervisor(tmp_path / 'logs', {})
    sup.start('node', [sys.executable, '-c', 'import sys; sys.exit(3)', '--out', 'runs/recording1'])
    with pytest.raises(ExperimentError, match='exited with code 3 before it was ready'):
        sup.wait_for_line('node', 'recording', timeout=60.0)


def test_a_stop_whose_bookkeeping_cannot_be_written_still_stops_and_does_not_raise(tmp_path, capsys):
    """``stop`` runs in the run's ``finally``; a full disk at its ``exits.json`` must not replace the run's
    own failure (the recorder's full disk): one warning line naming the file, and the exit codes."""
    import shutil
    sup = Supervisor(tmp_path / 'logs', {})
    sup.start('node', [sys.executable, '-c', CHILD])
    sup.wait_for_line('node', 'handler installed', timeout=60.0)
    shutil.rmtree(tmp_path / 'logs')  # the log stays open in the child; exits.json cannot be written
    assert sup.stop(['node'], grace=20.0) == {'node': 7}
    err = capsys.readouterr().err
    assert f'warning: cannot write {tmp_path / "logs" / "exits.json"}: No such file or directory' in err, err


HOST = """
import sys, threading, time
from pathlib import Path
from hadamard_contact_ros.experiment.domain import DomainLease
from hadamard_contact_ros.experiment.supervisor import Supervisor
lease = DomainLease()
sup = Supervisor(Path(sys.argv[1]), {'PYTHONPATH': sys.argv[3]}, keep_fds=[lease.fd])
child = [sys.executable, '-c', sys.argv[2]]
if sys.argv[4] == 'thread':  # no PR_SET_PDEATHSIG from a thread that is not the process's: the lifeline only
    t = threading.Thread(target=sup.start, args=('node', child)); t.start(); t.join()
else:
    sup.start('node', child)
lease.release()  # the runner's own descriptor: the child's keeps the id
print(lease.domain_id, flush=True)
time.sleep(600)
"""

LIFELINE_CHILD = """
import signal, sys, time
from hadamard_contact_ros.ros import lifeline
signal.signal(signal.SIGTERM, lambda *a: (print('got SIGTERM', flush=True), sys.exit(5)))
lifeline.watch()
print('handler' + ' installed', flush=True)
while True:
    time.sleep(0.05)
"""


def _alive(pid: int) -> bool:
    """Whether any thread of ``pid`` still runs (a group leader is a zombie while its other threads exit,
    and those still hold the process's descriptors)."""
    import glob
    for stat in glob.glob(f'/proc/{pid}/task/*/stat'):
        try:
            if Path(stat).read_text().rsplit(') ', 1)[1][0] not in 'ZX':
                return True
        except OSError:
            continue
    return False


@pytest.mark.parametrize('how', ['main', 'thread'])
def test_a_child_dies_with_its_supervisor_and_holds_the_domain_until_then(tmp_path, how):
    """SIGKILL of the supervising process: its child gets SIGTERM (PR_SET_PDEATHSIG from the main thread;
    the lifeline's end-of-file from any thread). The child held stopped until then proves the id stays
    leased while it lives, whoever released the runner's descriptor."""
    import json
    import os
    import subprocess

    from hadamard_contact_ros.experiment.domain import DomainLease

    logs = tmp_path / 'logs'
    repo = str(__import__('pathlib').Path(__file__).resolve().parents[2])
    host = subprocess.Popen([sys.executable, '-c', HOST, str(logs), LIFELINE_CHILD, repo, how],
                            stdout=subprocess.PIPE, text=True)
    domain = int(host.stdout.readline())
    pid = json.loads((logs / 'pids.json').read_text())['node']
    deadline = time.monotonic() + 60
    while 'handler installed' not in (logs / 'node.log').read_text() and time.monotonic() < deadline:
        time.sleep(0.02)
    os.kill(pid, signal.SIGSTOP)
    host.kill()
    host.wait()
    with DomainLease(preferred=domain) as other:
        assert other.domain_id != domain  # the stopped child still holds it
    os.kill(pid, signal.SIGCONT)
    deadline = time.monotonic() + 60
    while _alive(pid) and time.monotonic() < deadline:
        time.sleep(0.02)
    assert not _alive(pid)
    assert 'got SIGTERM' in (logs / 'node.log').read_text()
    with DomainLease(preferred=domain) as again:
        assert again.domain_id == domain
