"""One process main for one node or several (``--all-in-one``): init, executor, spin, clean exit.

* ``--ros-args`` go to rclpy (parameters, ``--params-file``, remapping, ``use_sim_time``).
* The executor defaults to :class:`rclpy.experimental.EventsExecutor` driven by ``spin_once(timeout_sec)``
  (in this rclpy build it dispatches only that way, never from ``spin()``); ``--executor single`` picks
  :class:`SingleThreadedExecutor`. The environment variable ``HCR_EXECUTOR`` sets the default.
* A node that raises :class:`ParameterError` while starting ends the process with exit code 2 and one
  line on stderr naming the parameter and the range.
* A node ends the process by setting ``done`` (and ``exit_code``); SIGINT/SIGTERM end it with code 0.
  Before exit, each publisher waits (bounded) until its reliable samples are acknowledged, so a plant's
  last state is delivered before the process goes.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Sequence

import rclpy
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.utilities import remove_ros_args

from hadamard_contact_ros.params.errors import ParameterError

NodeFactory = Callable[[], Node]


def make_executor(kind: str):
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    if kind == 'single':
        return SingleThreadedExecutor()
    raise ValueError(f'unknown executor {kind!r}; use events or single')


def parse_own_args(argv: Sequence[str], prog: str, extra: Callable[[argparse.ArgumentParser], None] | None = None
                   ) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog=prog, description='ROS 2 node of hadamard_contact_ros; '
                                     'parameters go after --ros-args (see config/*.yaml).')
    parser.add_argument('--executor', choices=('events', 'single'),
                        default=os.environ.get('HCR_EXECUTOR', 'events'),
                        help='rclpy executor (default: events, or $HCR_EXECUTOR)')
    if extra is not None:
        extra(parser)
    return parser.parse_args(list(remove_ros_args(list(argv)))[1:])


def spin_nodes(nodes: Sequence[Node], executor_kind: str, spin_timeout: float = 0.1) -> int:
    """Spin until every node that can finish is done, or until shutdown. Returns the exit code."""
    executor = make_executor(executor_kind)
    for n in nodes:
        executor.add_node(n)
    finishing = [n for n in nodes if hasattr(n, 'done')]
    try:
        while rclpy.ok():
            if finishing and all(n.done for n in finishing):
                break
            executor.spin_once(timeout_sec=spin_timeout)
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
        if rclpy.ok():
            for pub in list(n.publishers):
                try:
                    pub.wait_for_all_acked(Duration(seconds=1.0))
                except Exception:  # noqa: BLE001 - best effort on the way out
                    pass
    try:
        executor.shutdown(timeout_sec=1.0)
    except Exception:  # noqa: BLE001
        pass
    for n in nodes:
        n.destroy_node()
    rclpy.try_shutdown()
    return code


def run(factories: Sequence[NodeFactory], argv: Sequence[str] | None = None, prog: str | None = None) -> int:
    """Create the nodes from ``factories`` in one process and spin them; see the module doc."""
    argv = list(sys.argv if argv is None else argv)
    prog = prog or os.path.basename(argv[0] if argv else 'node')
    opts = parse_own_args(argv, prog)
    rclpy.init(args=argv)
    nodes: list[Node] = []
    try:
        for f in factories:
            nodes.append(f())
    except ParameterError as e:
        print(f'{prog}: parameter error: {e}', file=sys.stderr)
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown()
        return 2
    return spin_nodes(nodes, opts.executor)


def main_of(factory: NodeFactory) -> Callable[[], None]:
    """A console-script entry point for one node."""
    def main() -> None:
        sys.exit(run([factory]))
    return main
