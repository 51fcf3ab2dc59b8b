"""Contact motion in unknown environment, as a ROS 2 node graph.

The ROS-free core lives in :mod:`hadamard_contact_ros.core` (Hadamard transforms, observers, plants),
:mod:`hadamard_contact_ros.bilateral` and :mod:`hadamard_contact_ros.foot` (the paper's two systems),
:mod:`hadamard_contact_ros.lockstep` (the step protocol) and :mod:`hadamard_contact_ros.params`
(parameter specifications). Only :mod:`hadamard_contact_ros.ros`, the node modules and ``sim_nodes``
import rclpy. Imports go only down the layers of docs/design.md ("Layers").
"""

__version__ = '0.1.0'
