"""``compose --nodes a,b,...``: several nodes of the package in one process, on one executor.

Each node keeps its own name (so its own section of the ``--params-file``, its own parameters services and
``/diagnostics`` status) and stays a separate rclpy node; they share the process and one executor
(``--executor`` as for any node), as ``rclcpp_components`` composes C++ nodes. The process ends when every
plant among them has finished (:func:`hadamard_contact_ros.ros.runtime.spin_nodes`). ``bilateral_graph``
and ``paddle_foot_graph`` are the same with every node of their system as the default ``--nodes``.

    compose --nodes master_plant,operator [--executor events|single] --ros-args --params-file FILE
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Callable, Sequence

from rclpy.node import Node
from rclpy.utilities import remove_ros_args

from hadamard_contact_ros.ros.runtime import run

NODES: dict[str, tuple[str, str, tuple[str, ...]]] = {
    'master_plant': ('hadamard_contact_ros.sim_nodes.plant_node', 'PlantNode', ('master',)),
    'slave_plant': ('hadamard_contact_ros.sim_nodes.plant_node', 'PlantNode', ('slave',)),
    'operator': ('hadamard_contact_ros.sim_nodes.operator_node', 'OperatorNode', ()),
    'environment': ('hadamard_contact_ros.sim_nodes.environment_node', 'EnvironmentNode', ()),
    'bilateral_controller': ('hadamard_contact_ros.nodes.bilateral_controller', 'BilateralControllerNode', ()),
    'paddle_foot_plant': ('hadamard_contact_ros.sim_nodes.paddle_foot_plant', 'PaddleFootPlantNode', ()),
    'icem_controller': ('hadamard_contact_ros.nodes.icem_controller', 'IcemControllerNode', ()),
}
"""Node name -> (module, class, constructor arguments); imported only when asked for."""

SYSTEMS = {
    'bilateral': ('master_plant', 'slave_plant', 'operator', 'environment', 'bilateral_controller'),
    'paddle_foot': ('paddle_foot_plant', 'icem_controller'),
}


def factory(name: str) -> Callable[[argparse.Namespace], Node]:
    module, cls, args = NODES[name]

    def make(opts: argparse.Namespace) -> Node:
        return getattr(importlib.import_module(module), cls)(*args)
    return make


def node_list(text: str) -> tuple[str, ...]:
    """``a,b`` -> the node names, each known and given once (argparse type: a bad list is a usage error)."""
    names = tuple(n.strip() for n in text.split(',') if n.strip())
    unknown = [n for n in names if n not in NODES]
    if unknown or not names:
        raise argparse.ArgumentTypeError(f'unknown node(s) {", ".join(unknown) or "(none given)"}; '
                                         f'known: {", ".join(NODES)}')
    if len(set(names)) != len(names):
        raise argparse.ArgumentTypeError(f'a node named twice in {text!r}')
    return names


def main(argv: Sequence[str] | None = None, default: tuple[str, ...] | None = None, prog: str = 'compose') -> None:
    argv = list(sys.argv if argv is None else argv)

    def options(parser: argparse.ArgumentParser, required: bool = default is None) -> None:
        parser.add_argument('--nodes', type=node_list, required=required, default=default,
                            help='node names, comma separated: ' + ', '.join(NODES))
    pre = argparse.ArgumentParser(prog=prog, add_help=False)
    options(pre, required=False)  # the full parser (in run) gives --help and the usage errors
    known, _ = pre.parse_known_args(list(remove_ros_args(argv))[1:])
    sys.exit(run([factory(n) for n in known.nodes or ()], argv=argv, prog=prog, extra=options))


def main_bilateral() -> None:
    main(default=SYSTEMS['bilateral'], prog='bilateral_graph')


def main_paddle_foot() -> None:
    main(default=SYSTEMS['paddle_foot'], prog='paddle_foot_graph')


if __name__ == '__main__':
    main()
