"""``runtime.teardown_deadline``: a node process whose teardown hangs in C, holding the GIL (Fast DDS 2.14
destroying its participant while a discovery callback waits for it), ends itself with exit 1."""

from __future__ import annotations

import subprocess
import sys

HANG = """
import ctypes, sys, time
from hadamard_contact_ros.ros import runtime
runtime.TEARDOWN_S = 1.0
runtime.teardown_deadline.arm()
time.sleep(0.5)
runtime.teardown_deadline.arm()  # again: the first deadline holds, not a new one
print('armed', flush=True)
if sys.argv[1] == 'hang':
    ctypes.PyDLL(None).sleep(120)  # a C call that keeps the GIL, as rcl_node_fini does
runtime.teardown_deadline.disarm()
print('done', flush=True)
"""


def _run(mode: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-c', HANG, mode], capture_output=True, text=True, timeout=100)


def test_a_teardown_stuck_in_c_with_the_gil_ends_with_exit_1_and_a_stack_dump():
    r = _run('hang')
    assert r.returncode == 1, r.stderr
    assert r.stdout == 'armed\n'
    assert r.stderr.startswith('Timeout (0:00:00.'), r.stderr  # what was left of the first deadline (< 1 s)


def test_a_teardown_in_time_exits_as_it_would():
    r = _run('quick')
    assert r.returncode == 0 and r.stdout == 'armed\ndone\n' and r.stderr == '', r.stderr
