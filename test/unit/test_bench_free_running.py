"""The CPU figure of ``bench.free_running``: the CPU seconds of the children the run waited for."""

from __future__ import annotations

import subprocess
import sys

from bench.free_running import children_cpu_s, fmt

BURN = 'import time\nwhile time.process_time() < 0.3:\n    pass\n'


def test_a_child_s_cpu_counts_once_it_was_waited_for():
    """A child that burns 0.3 s of its own CPU adds at least that, whatever the machine's speed."""
    before = children_cpu_s()
    subprocess.run([sys.executable, '-c', BURN], check=True)
    assert children_cpu_s() - before >= 0.3


def test_fmt_gives_n_a_for_a_missing_figure():
    assert fmt(None) == 'n/a' and fmt(1.5649) == '1.56' and fmt(0.98512, '.3f') == '0.985'
