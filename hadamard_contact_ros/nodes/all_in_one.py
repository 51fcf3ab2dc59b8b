"""``bilateral_graph`` / ``paddle_foot_graph``: every node of a graph in one process, on one executor.

The same nodes as the separate executables, spun together (``--executor`` as for any node). Parameters come
from the same params file (each node reads its own section).
"""

from __future__ import annotations

import sys

from hadamard_contact_ros.nodes.bilateral_controller import BilateralControllerNode
from hadamard_contact_ros.nodes.icem_controller import IcemControllerNode
from hadamard_contact_ros.ros.runtime import run
from sim_nodes.environment_node import EnvironmentNode
from sim_nodes.operator_node import OperatorNode
from sim_nodes.paddle_foot_plant import PaddleFootPlantNode
from sim_nodes.plant_node import PlantNode


def main_bilateral() -> None:
    sys.exit(run([lambda: PlantNode('master'), lambda: PlantNode('slave'), OperatorNode, EnvironmentNode,
                  BilateralControllerNode]))


def main_paddle_foot() -> None:
    sys.exit(run([PaddleFootPlantNode, IcemControllerNode]))
