"""Running our nodes in tests: as real processes (environment, readiness, clean stops, a recorder's
verdict, a replay into a responder), or built in this process (:func:`in_process_nodes`).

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
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest

from hadamard_contact_ros.experiment.domain import DomainLease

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

    def _wait(self, sink: list[str], match: Callable[[str], bool], what: str, timeout: float) -> str:
        end = time.monotonic() + timeout
        with self._cv:
            while True:
                for line in sink:
                    if match(line):
                        return line
                if self.p.poll() is not None or time.monotonic() > end:
                    raise AssertionError(f'no {what}; rc={self.p.poll()} stdout={self.lines[-20:]} '
                                         f'stderr={self.err[-20:]}')
                self._cv.wait(0.05)

    def wait_line(self, prefix: str, timeout: float = 60.0) -> str:
        """The first line of stdout that starts with ``prefix``; ``timeout`` is a guard for a loaded machine."""
        return self._wait(self.lines, lambda line: line.startswith(prefix), f'line {prefix!r}', timeout)

    def wait_log(self, text: str, timeout: float = 60.0) -> str:
        """The first line of stderr (a node's log) that contains ``text``; ``timeout`` is a guard."""
        return self._wait(self.err, lambda line: text in line, f'log line with {text!r}', timeout)

    def stop(self, grace: float = 60.0) -> int:
        """SIGINT, then SIGKILL after ``grace`` s (a guard for a loaded machine); returns the exit code."""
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


def stop_gently(p: subprocess.Popen, grace: float = 10.0) -> None:
    """SIGINT to a plain child process (a publisher), SIGKILL if it is still there after ``grace`` s."""
    if p.poll() is None:
        p.send_signal(signal.SIGINT)
    try:
        p.wait(grace)
    except subprocess.TimeoutExpired:
        p.kill()
        p.wait()


def assert_recorder_stopped_cleanly(rec: Proc, code: int) -> None:
    """A recorder stopped with exit 0 and no traceback on stderr."""
    assert code == 0 and not any('Traceback' in line for line in rec.err), rec.err[-5:]


def recorder_lost(rec: Proc) -> int:
    """The ``L`` of the recorder's last line, ``recorded M messages on N topics to PATH (lost L)``."""
    return int(rec.lines[-1].rsplit('(lost ', 1)[1].rstrip(')'))


def message_count(bag: Path) -> int:
    """Messages in a bag being recorded (flushed every 0.25 s; a read during a flush may see a torn tail: 0)."""
    from hadamard_contact_ros.bag.errors import BagError
    from hadamard_contact_ros.bag.reader import bag_info
    try:
        return bag_info(bag).message_count
    except BagError:
        return 0


def replay_into(node: Sequence[str], player: Sequence[str], commands: Sequence[str], out: Path, domain: int,
                expect: int, timeout: float = 120.0, resume_file: Path | None = None) -> tuple[Proc, Proc]:
    """Start a responder (``node``, its command line) and a recorder of its ``commands`` into ``out``; once
    the recorder records, play a bag with ``player`` (its command line; it must exit 0), and wait until the
    recorder holds ``expect`` messages or the responder has ended (a player does not wait for answers;
    ``timeout`` is a generous guard, not a timing assertion); then stop all three, asserting that responder
    and recorder exit 0. With ``resume_file`` (a player started paused, resumed when that file exists), the
    file is made once the responder logs ``replay: inputs matched``: nothing is sent before the responder's
    subscriptions know the player. Returns the responder and the player (their collected output)."""
    env = ros_env(domain)
    ctrl = Proc(list(node), env)
    listed = ', '.join(f"'{t}'" for t in commands)
    rec = recorder(out.parent, out.name, domain, f'topics:=[{listed}]', f'wait_for_topics:=[{listed}]')
    play = None
    try:
        rec.wait_line('recording ', timeout=timeout)
        play = Proc(list(player), env)
        if resume_file is not None:
            ctrl.wait_log('replay: inputs matched', timeout=timeout)
            resume_file.touch()
        assert play.p.wait(2.5 * timeout) == 0, play.err
        deadline = time.monotonic() + timeout
        while ctrl.p.poll() is None and time.monotonic() < deadline and message_count(out) < expect:
            time.sleep(0.2)
    finally:
        if play is not None:
            play.stop()
        ctrl_code = ctrl.stop()
        rec_code = rec.stop()
    assert ctrl_code == 0 and rec_code == 0, (ctrl.err[-5:], rec.err[-5:])
    return ctrl, play


@contextmanager
def in_process_nodes(ros_args: Sequence[str], make: Callable[[], dict[str, Any]],
                     configured: Callable[[Any, list[Any]], list[Any]] | None = None) -> Iterator[dict[str, Any]]:
    """Nodes built in this process, configured and activated as a runner would, plants past their start gate.

    One rclpy context (``rclpy.init`` with ``ros_args``, e.g. a ``--params-file``) in a leased ROS domain
    with localhost discovery; ``make`` builds the nodes (by name) in it, and the node classes, which take only
    their name, get that context. ``configured(context, nodes)``, called between configure and activate,
    may add helper nodes (returned, destroyed with the others). On the way out the nodes are destroyed, the
    context shut down, the environment restored and the domain released."""
    rclpy = pytest.importorskip('rclpy')
    import rclpy.node as rn

    from hadamard_contact_ros.ros.plant_base import SteppedPlantNode
    with DomainLease() as lease, pytest.MonkeyPatch.context() as mp:
        mp.setenv('ROS_DOMAIN_ID', str(lease.domain_id))
        mp.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        ctx = rclpy.Context()
        rclpy.init(args=['--ros-args', *ros_args], context=ctx)
        orig_init = rn.Node.__init__

        def init_in_ctx(self, name, *a, **kw):
            kw.setdefault('context', ctx)
            orig_init(self, name, *a, **kw)

        with pytest.MonkeyPatch.context() as node_mp:
            node_mp.setattr(rn.Node, '__init__', init_in_ctx)
            made = make()
        extra: list[Any] = []
        try:
            for n in made.values():
                n.trigger_configure()
            if configured is not None:
                extra = configured(ctx, list(made.values()))
            for n in made.values():
                n.trigger_activate()
            for n in made.values():
                if isinstance(n, SteppedPlantNode):
                    n._ready_to_start = lambda: []
                    n._start_gate()
            yield made
        finally:
            for n in [*made.values(), *extra]:
                n.destroy_node()
            rclpy.shutdown(context=ctx)
