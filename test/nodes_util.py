"""Running our nodes as real processes in tests: environment, readiness, clean stops.

Each test takes the ``domain`` fixture (``test/conftest.py``): a ROS domain id held by a
:class:`~hadamard_contact_ros.experiment.domain.DomainLease` for the test's duration, so two copies of the
suite running at once on this machine (other worktrees, CI) never see each other's nodes.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable
PUBLISHER = str(ROOT / 'test' / 'helpers' / 'publisher.py')




def ros_env(domain: int) -> dict[str, str]:
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1')
    return env


class Proc:
    """A node process whose stdout is collected line by line (so a test can wait for a line)."""

    def __init__(self, args: list[str], env: dict[str, str]) -> None:
        self.p = subprocess.Popen(args, env=env, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                  text=True)
        self.lines: list[str] = []
        self.err: list[str] = []
        self._cv = threading.Condition()
        threading.Thread(target=self._pump, args=(self.p.stdout, self.lines), daemon=True).start()
        threading.Thread(target=self._pump, args=(self.p.stderr, self.err), daemon=True).start()

    def _pump(self, stream, sink: list[str]) -> None:
        for line in stream:
            with self._cv:
                sink.append(line.rstrip('\n'))
                self._cv.notify_all()

    def wait_line(self, prefix: str, timeout: float = 20.0) -> str:
        end = time.monotonic() + timeout
        with self._cv:
            while True:
                for line in self.lines:
                    if line.startswith(prefix):
                        return line
                if self.p.poll() is not None or time.monotonic() > end:
                    raise AssertionError(f'no line {prefix!r}; rc={self.p.poll()} stdout={self.lines} '
                                         f'stderr={self.err[-20:]}')
                self._cv.wait(0.05)

    def stop(self, grace: float = 15.0) -> int:
        """SIGINT, then SIGKILL after ``grace`` s; returns the exit code."""
        if self.p.poll() is None:
            self.p.send_signal(signal.SIGINT)
            try:
                self.p.wait(grace)
            except subprocess.TimeoutExpired:
                self.p.kill()
                self.p.wait()
        time.sleep(0.05)  # let the pump threads take the last lines
        return self.p.returncode

    def kill(self) -> None:
        if self.p.poll() is None:
            self.p.kill()
        self.p.wait()


def recorder(out: Path, name: str, domain: int, *params: str) -> Proc:
    args = [PY, '-m', 'hadamard_contact_ros.bag.recorder_node', '--ros-args', '-p', f'output_dir:={out}',
            '-p', f'bag_name:={name}']
    for p in params:
        args += ['-p', p]
    return Proc(args, ros_env(domain))


def publish(domain: int, topics: list[str], count: int, rate: float, *extra: str, timeout: float = 60.0
            ) -> subprocess.CompletedProcess:
    return subprocess.run([PY, PUBLISHER, '--topics', *topics, '--count', str(count), '--rate', str(rate), *extra],
                          env=ros_env(domain), cwd=ROOT, capture_output=True, text=True, timeout=timeout)
