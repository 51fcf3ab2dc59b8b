"""Fixtures shared by the test modules."""

from __future__ import annotations

import re
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from hadamard_contact_ros.experiment.domain import DomainLease

REPO = Path(__file__).resolve().parents[1]
TEST = Path(__file__).resolve().parent
# The tests live in unit/ (no ROS), ros/ (rclpy in the test's own process) and graph/ (node processes over
# DDS); the helpers they share (nodes_util, graph_helpers, fault_helpers, ...) stay here, importable by name.
if str(TEST) not in sys.path:
    sys.path.insert(0, str(TEST))


@pytest.fixture
def domain() -> Iterator[int]:
    """A ROS domain id of this test's own (leased for the test, released after it)."""
    with DomainLease() as lease:
        yield lease.domain_id


@pytest.fixture(scope='session')
def ruff_findings() -> list[str]:
    """``ruff check`` of the whole repository as ``ruff.toml`` configures it: one line per finding
    (``path:line:col: CODE message``)."""
    r = subprocess.run([sys.executable, '-m', 'ruff', 'check', '--no-cache', '--output-format', 'concise',
                        str(REPO)], cwd=REPO, capture_output=True, text=True, timeout=300)
    if 'No module named ruff' in r.stderr:
        pytest.fail('ruff is not installed; scripts/setup_env.sh --test installs requirements-test.txt')
    if r.returncode not in (0, 1):
        pytest.fail(f'ruff failed (exit {r.returncode}): {r.stderr.strip()}')
    return [line for line in r.stdout.splitlines() if re.match(r'^\S+:\d+:\d+: [A-Z]+\d+ ', line)]
