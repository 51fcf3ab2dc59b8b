"""``environment``: the slave's surroundings, a unilateral spring-damper wall.

Answers each ``/slave/joint_states`` of step ``k`` with ``/slave/external_force`` (``force.x = f_e <= 0``),
stamped ``t_k`` (:func:`hadamard_contact_ros.bilateral.wall.wall_force`).
"""

from __future__ import annotations

from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState

from hadamard_contact_ros.bilateral import topics
from hadamard_contact_ros.bilateral.params import WallParams
from hadamard_contact_ros.bilateral.wall import wall_force
from hadamard_contact_ros.lockstep.grid import period_ns
from hadamard_contact_ros.lockstep.params import ResponderParams
from hadamard_contact_ros.ros import qos
from hadamard_contact_ros.ros.messages import WrenchWriter, read_joint_state
from hadamard_contact_ros.ros.params import DeclaredParams
from hadamard_contact_ros.ros.plant_base import Input
from hadamard_contact_ros.ros.responder_base import ResponderNode
from hadamard_contact_ros.ros.runtime import main_of


class EnvironmentNode(ResponderNode):
    def __init__(self, node_name: str = 'environment') -> None:
        super().__init__(node_name)

    def configure(self) -> None:
        super().configure()
        self.params = DeclaredParams(self, WallParams)
        ts = self.params.value.ts
        self.pub = self.create_lifecycle_publisher(WrenchStamped, topics.SLAVE_FORCE, qos.LOOP)
        self.writer = WrenchWriter(topics.SLAVE_FRAME, period_ns(ts))
        inputs = {'slave': Input(topics.SLAVE_STATE, JointState,
                                 lambda m: read_joint_state(m, (topics.SLAVE_JOINT,), 'pv'))}
        self.start_responding(ts, inputs, self._compute_force, self._publish, stateful=False)

    def _compute_force(self, k: int, values) -> float:
        self.params.take_pending()
        pos, vel, _ = values['slave']
        return wall_force(self.params.value, pos[0], vel[0])

    def _publish(self, k: int, f_e: float) -> None:
        self.pub.publish(self.writer.fill(k, f_e))


main = main_of(EnvironmentNode, params=(('', WallParams), ('', ResponderParams)))


if __name__ == '__main__':
    main()
