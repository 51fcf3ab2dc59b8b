"""``runtime.teardown_deadline``: a node process whose teardown hangs in C, holding the GIL (Fast DDS 2.14
destroying its participant while a discovery callback waits for it), ends itself with exit 1."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

HANG = """
import ctypes, sys
from hadamard_contact_ros.ros import runtime
runtime.TEARDOWN_S = 0.5
runtime.teardown_deadline.arm('hang')
print(runtime.teardown_deadline.path, flush=True)
if sys.argv[1] == 'hang':
    ctypes.PyDLL(None).sleep(120)  # a C call that keeps the GIL, as rcl_node_fini does
runtime.teardown_deadline.disarm()
"""


def _run(mode: str) -> tuple[subprocess.CompletedProcess, Path]:
    r = subprocess.run([sys.executable, '-c', HANG, mode], capture_output=True, text=True, timeout=100)
    return r, Path(r.stdout.strip())


def test_a_teardown_stuck_in_c_with_the_gil_ends_with_exit_1_and_a_dump_in_tmp():
    r, dump = _run('hang')
    try:
        assert r.returncode == 1, r.stderr
        assert r.stderr == ''  # the stack dump goes to the file, not to the terminal
        assert dump.parent == Path(tempfile.gettempdir()) and dump.name == f'hcr-teardown-hang-{_pid(dump)}.txt'
        assert 'Timeout' in dump.read_text()
    finally:
        dump.unlink(missing_ok=True)


def test_a_teardown_in_time_leaves_no_file():
    r, dump = _run('quick')
    assert r.returncode == 0, r.stderr
    assert not dump.exists() and not os.path.exists(str(dump))


def _pid(p: Path) -> str:
    return p.stem.rsplit('-', 1)[1]
