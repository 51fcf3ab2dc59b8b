"""The runner's process supervision, with plain Python child processes (no ROS needed)."""

from __future__ import annotations

import signal
import sys
import time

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
    while open(f'/proc/{proc.pid}/stat').read().split(') ')[1][0] != 'T':  # until the kernel has it stopped
        time.sleep(0.01)
    assert sup.stop(['node'], grace=20.0) == {'node': 7}


def test_wait_for_line_does_not_take_the_command_line_for_the_node_s_output(tmp_path):
    """The log starts with the command; a path in it that contains the awaited text (``--out
    runs/recording1`` while waiting for ``recording``) must not count as the node saying it."""
    sup = Supervisor(tmp_path / 'logs', {})
    sup.start('node', [sys.executable, '-c', 'import sys; sys.exit(3)', '--out', 'runs/recording1'])
    with pytest.raises(ExperimentError, match='exited with code 3 before it was ready'):
        sup.wait_for_line('node', 'recording', timeout=60.0)
