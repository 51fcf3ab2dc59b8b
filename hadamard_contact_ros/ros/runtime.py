"""One process main for one node or several (``--all-in-one``): init, executor, spin, clean exit.

``--ros-args`` go to rclpy; the process's own options (``--executor events|single``, default
``$HCR_EXECUTOR`` or ``events``, and a node's ``extra`` ones) come before them. Fast DDS starts with the
package's profiles (:mod:`.middleware`) unless ``FASTRTPS_DEFAULT_PROFILES_FILE`` names another file. The
EventsExecutor is driven by ``spin_once(timeout_sec)``: in this rclpy build it dispatches only that way.
Managed nodes (:mod:`.managed`) wait unconfigured for their transitions unless ``autostart:=true``, and
take the shutdown transition on the way out. Exit codes: the node's own (``done``, ``exit_code``); 0 on
SIGINT/SIGTERM; 2, with one line on stderr, for a parameter error or bad ``--ros-args``; a
:class:`StartupError`'s ``exit_code`` (default 1). On a signal the executor spins on until every node
with a ``drained()`` method has drained (a second signal stops at once), and before the exit every
publisher with a matched reader waits for its acknowledgements, all of them within one
:data:`ACK_TIMEOUT`. A node started by the runner stops when the runner is gone (:mod:`.lifeline`).
Why each of these: docs/lifecycle.md ("A node process").
"""

from __future__ import annotations

import argparse
import contextlib
import faulthandler
import os
import re
import signal
import sys
import tempfile
import time
import types
from collections.abc import Callable, Sequence

import rclpy
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation
from rclpy.node import Node
from rclpy.utilities import remove_ros_args

from hadamard_contact_ros.params.errors import ParameterError
from hadamard_contact_ros.params.spec import help_text
from hadamard_contact_ros.ros import lifeline, managed
from hadamard_contact_ros.ros.middleware import participant_threads, use_profiles

NodeFactory = Callable[..., Node]


ACK_TIMEOUT = 5.0
"""Seconds the publishers of a process may wait, all together, on the way out for their reliable samples to
be acknowledged (the runner's grace is 45 s, ``experiment.runner.NODE_GRACE``). A sample a busy reader's
shared-memory port dropped is repaired at the writer's next heartbeat: every 100 ms with the package's
profile (``fastdds_profiles.xml``), every 3 s by Fast DDS's default, with which a 1 s wait lost the tail of
a run for a recorder that fell behind (measured: a recorder got 103 of 601 states)."""


TEARDOWN_S = 30.0
"""Seconds a node process may take, from the end of its acknowledgements, to tear its nodes and the
middleware down and exit; then it ends itself with exit 1 and a stack dump on stderr (``Timeout ...``).
Fast DDS 2.14 can deadlock there: destroying the last participant waits, holding Python's GIL, for a
discovery callback that waits for a lock the destroying thread holds (a bag_player spun at 100 % CPU for
minutes so). A Python timer cannot run then; faulthandler's watchdog is a C thread that needs no GIL. With
the drain (2 s), :data:`ACK_TIMEOUT` and this, a node process ends within the runner's grace
(``experiment.runner.NODE_GRACE``) by itself."""


ACK_POLL = 0.1
"""Seconds of one turn of :func:`wait_for_acks` (a reader that left is noticed, a second signal obeyed)."""


class StartupError(Exception):
    """A node cannot start; the message is the one line printed, ``exit_code`` the process's code."""

    def __init__(self, message: str, exit_code: int = 1) -> None:
        super().__init__(message)
        self.exit_code = exit_code


class _SignalLatch:
    """Records SIGINT/SIGTERM instead of raising, for a draining shutdown."""

    def __init__(self) -> None:
        self.count = 0
        self._old = {sig: signal.signal(sig, self._on) for sig in (signal.SIGINT, signal.SIGTERM)}

    def _on(self, signum: int, frame: object) -> None:
        self.count += 1

    def restore(self) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)


def make_executor(kind: str):
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    if kind == 'single':
        return SingleThreadedExecutor()
    raise ValueError(f'unknown executor {kind!r}; use events or single')


ParamGroups = Sequence[tuple[str, type]]
"""What a node declares, ``(prefix, parameter dataclass)`` per group, for its ``--help``."""


def parse_own_args(argv: Sequence[str], prog: str, extra: Callable[[argparse.ArgumentParser], None] | None = None,
                   params: ParamGroups = ()) -> argparse.Namespace:
    epilog = help_text(params) + f'\n  {managed.AUTOSTART} (default False, read-only): true or false\n      ' \
        'configure and activate at once (else wait for ~/change_state)' if params else None
    parser = argparse.ArgumentParser(prog=prog, description='ROS 2 node of hadamard_contact_ros; '
                                     'parameters go after --ros-args (see config/*.yaml).', epilog=epilog,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--executor', choices=('events', 'single'),
                        default=os.environ.get('HCR_EXECUTOR', 'events'),
                        help='rclpy executor (default: events, or $HCR_EXECUTOR)')
    if extra is not None:
        extra(parser)
    return parser.parse_args(list(remove_ros_args(list(argv)))[1:])


CHECK_EVERY_S = 0.002
"""How often the spin loop asks ``rclpy.ok()`` and the nodes' ``done`` / ``failed``: at most every 2 ms
(and after every ``spin_once`` timeout) instead of before every callback. In lockstep a step is 8-11
callbacks, and these checks were 8 % of the composed graph's samples (py-spy); a node that finishes or
fails is seen at most 2 ms later."""


def spin_nodes(nodes: Sequence[Node], executor_kind: str, spin_timeout: float = 0.1,
               latch: _SignalLatch | None = None, drain_timeout: float = 2.0, deadline: bool = False) -> int:
    """Spin until every node that can finish is done, or until shutdown. Returns the exit code. With
    ``deadline`` (a node process's own main), the teardown after the acknowledgements has :data:`TEARDOWN_S`,
    and a DDS participant still alive after it is named on stderr (:func:`.middleware.participant_threads`)."""
    executor = make_executor(executor_kind)
    for n in nodes:
        executor.add_node(n)
    finishing = [n for n in nodes if hasattr(n, 'done')]
    next_check = 0.0
    try:
        while True:
            now = time.monotonic()
            if now >= next_check:
                if not rclpy.ok() or (finishing and all(n.done for n in finishing)
                                      or any(getattr(n, 'failed', False) for n in nodes)):
                    break
                next_check = now + CHECK_EVERY_S
            if latch is not None and latch.count:
                _drain(executor, nodes, latch, drain_timeout)
                break
            executor.spin_once(timeout_sec=spin_timeout if latch is None else min(spin_timeout, 0.05))
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    code = max([int(getattr(n, 'exit_code', 0)) for n in nodes] + [0])
    for n in nodes:
        close = getattr(n, 'close', None)
        if close is not None:
            try:
                close()
            except Exception as e:  # noqa: BLE001 - report and go on closing the others
                print(f'{n.get_name()}: error while closing: {e}', file=sys.stderr)
                code = code or 1
    wait_for_acks([pub for n in nodes for pub in n.publishers], ACK_TIMEOUT,
                  lambda: latch is not None and latch.count >= 2)
    if latch is not None:
        latch.restore()  # only now: a second signal while acknowledging only cuts the wait short
    if deadline:
        teardown_deadline.arm()
    try:
        executor.shutdown(timeout_sec=1.0)
    except Exception:  # noqa: BLE001
        pass
    for n in nodes:
        if managed.is_managed(n):
            managed.finalize(n)
    for n in nodes:
        n.destroy_node()
    rclpy.try_shutdown()
    left = participant_threads() if deadline else []  # (a process's own main: its only participant)
    if left:
        print(f'warning: the DDS participant outlived rclpy.shutdown ({", ".join(left)} still running): a node '
              f'was not destroyed, and the exit destroys the participant without a teardown deadline',
              file=sys.stderr, flush=True)
    return code


class _TeardownDeadline:
    """From the first :meth:`arm` on, :data:`TEARDOWN_S` until the process ends itself (exit 1) unless
    :meth:`disarm` comes first; arming again keeps the first deadline."""

    def __init__(self) -> None:
        self.deadline: float | None = None

    def arm(self) -> None:
        if self.deadline is None:
            self.deadline = time.monotonic() + TEARDOWN_S
        faulthandler.dump_traceback_later(max(self.deadline - time.monotonic(), 0.001), exit=True)

    def disarm(self) -> None:
        faulthandler.cancel_dump_traceback_later()
        self.deadline = None


teardown_deadline = _TeardownDeadline()
"""The process's one teardown deadline, armed by :func:`run` on its way out (and in :func:`spin_nodes`).
It holds until Python's own finalization, which stops faulthandler and with it the watchdog; nothing bounds
C++'s exit handlers after that, so the DDS participant is gone before (:meth:`.managed.ManagedNode.destroy_node`,
checked by :func:`.middleware.participant_threads`)."""


def wait_for_acks(publishers: Sequence, timeout: float, cancelled: Callable[[], bool] = lambda: False) -> None:
    """Wait until the publishers' reliable samples are acknowledged, ``timeout`` s for all of them together,
    or until ``cancelled()`` (a second signal).

    A publisher without a matched subscription has no one to wait for and is skipped; the others are
    asked in turns of at most :data:`ACK_POLL` s, each with what is left of the shared time.
    """
    if not rclpy.ok():
        return
    end = time.monotonic() + timeout
    for pub in publishers:
        try:
            while not cancelled() and pub.get_subscription_count() > 0:
                left = end - time.monotonic()
                if pub.wait_for_all_acked(Duration(seconds=max(min(left, ACK_POLL), 0.005))) or left <= 0:
                    break
        except Exception:  # noqa: BLE001 - best effort on the way out
            pass


def _drain(executor, nodes: Sequence[Node], latch: _SignalLatch, timeout: float) -> None:
    """Spin until every node with ``drained()`` says so, the timeout passes, or a second signal comes."""
    draining = [n for n in nodes if hasattr(n, 'drained')]
    end = time.monotonic() + timeout
    while rclpy.ok() and latch.count < 2 and time.monotonic() < end:
        if all(n.drained() for n in draining):
            return
        executor.spin_once(timeout_sec=0.02)


@contextlib.contextmanager
def _stderr_held():
    """Hold back what is written to stderr, C code included (rcl logs a parse error before raising it),
    while the block runs; ``held.text`` is it afterwards, for the caller to pass on or drop."""
    held = types.SimpleNamespace(text='')
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield held
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            held.text = tmp.read().decode(errors='replace')


def _rcl_message(e: Exception) -> str:
    """Rcl's message without its source locations (``, at /project/src/parser.c:271``)."""
    text = ' '.join(str(e).split())
    return re.sub(r',? at /\S+:\d+', '', text).strip().rstrip(',')


def run(factories: Sequence[NodeFactory], argv: Sequence[str] | None = None, prog: str | None = None,
        extra: Callable[[argparse.ArgumentParser], None] | None = None, drain_on_signal: bool = True,
        params: ParamGroups = ()) -> int:
    """Create the nodes from ``factories`` in one process and spin them; see the module doc."""
    argv = list(sys.argv if argv is None else argv)
    prog = prog or os.path.basename(argv[0] if argv else 'node')
    faulthandler.enable()  # a crash in C code (rcl, Fast DDS) leaves every thread's Python stack in the log
    lifeline.watch()
    use_profiles()
    latch = None
    held = types.SimpleNamespace(text='')
    try:
        with _stderr_held() as held:
            opts = parse_own_args(argv, prog, extra, params)
            if drain_on_signal:
                from rclpy.signals import SignalHandlerOptions
                latch = _SignalLatch()  # before init: a SIGINT while Fast DDS sets up is taken after it
                rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
            else:
                rclpy.init(args=argv)
    except rclpy_implementation.RCLError as e:
        held.text = ''
        if latch is not None:
            latch.restore()
        print(f'{prog}: bad --ros-args: {_rcl_message(e)}', file=sys.stderr)
        return 2
    finally:
        sys.stderr.write(held.text)
        sys.stderr.flush()
    nodes: list[Node] = []
    try:
        for f in factories:
            nodes.append(f(opts) if extra is not None else f())
        for n in nodes:
            if managed.is_managed(n):
                n.warn_unknown_parameters = len(nodes) == 1
        managed.autostart([n for n in nodes if managed.is_managed(n) and n.autostart])
    except (ParameterError, StartupError, managed.StartFailed) as e:
        if isinstance(e, ParameterError):
            print(f'{prog}: parameter error: {e}', file=sys.stderr)
            code = 2
        elif isinstance(e, managed.StartFailed):
            print(f'{prog}: {e}', file=sys.stderr)
            code = 1
        else:
            print(f'{prog}: {e}', file=sys.stderr)
            code = e.exit_code
        teardown_deadline.arm()  # (a node half made is freed with this exception, at the block's end)
        for n in nodes:
            n.destroy_node()
        if latch is not None:
            latch.restore()
        rclpy.try_shutdown()
        return code
    return spin_nodes(nodes, opts.executor, latch=latch, deadline=True)


def main_of(factory: NodeFactory, extra: Callable[[argparse.ArgumentParser], None] | None = None,
            drain_on_signal: bool = True, prog: str | None = None, params: ParamGroups = ()) -> Callable[[], None]:
    """A console-script entry point for one node (see :func:`run` for ``extra`` and ``drain_on_signal``;
    ``prog`` names the program in messages, also when run as ``python -m``; ``params``, what the node
    declares, is listed by ``--help``)."""
    def main() -> None:
        sys.exit(run([factory], prog=prog, extra=extra, drain_on_signal=drain_on_signal, params=params))
    return main
