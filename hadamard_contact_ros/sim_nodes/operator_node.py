"""``operator``: the human hand on the master, an impedance around a target motion.

Answers each ``/master/joint_states`` of step ``k`` with ``/master/external_force`` (``force.x = f_h``),
stamped ``t_k`` (:func:`hadamard_contact_ros.bilateral.operator.hand_force`).
"""

from __future__ import annotations

from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState

from hadamard_contact_ros.bilateral import topics
from hadamard_contact_ros.bilateral.operator import hand_force
from hadamard_contact_ros.bilateral.params import OperatorParams
from hadamard_contact_ros.lockstep.grid import period_ns
from hadamard_contact_ros.lockstep.params import ResponderParams
from hadamard_contact_ros.ros import qos
from hadamard_contact_ros.ros.messages import WrenchWriter, read_joint_state
from hadamard_contact_ros.ros.params import DeclaredParams
from hadamard_contact_ros.ros.plant_base import Input
from hadamard_contact_ros.ros.responder_base import ResponderNode
from hadamard_contact_ros.ros.runtime import main_of


class OperatorNode(ResponderNode):
    def __init__(self, node_name: str = 'operator') -> None:
        super().__init__(node_name)

    def configure(self) -> None:
        super().configure()
        self.params = DeclaredParams(self, OperatorParams)
        ts = self.params.value.ts
        self.pub = self.create_lifecycle_publisher(WrenchStamped, topics.MASTER_FORCE, qos.LOOP)
        self.writer = WrenchWriter(topics.MASTER_FRAME, period_ns(ts))
        self.ts = ts
        inputs = {'master': Input(topics.MASTER_STATE, JointState,
                                  lambda m: read_joint_state(m, (topics.MASTER_JOINT,), 'pv'))}
        self.start_responding(ts, inputs, self._compute_force, self._publish, stateful=False)

    def _compute_force(self, k: int, values) -> float:
        self.params.take_pending()
        pos, vel, _ = values['master']
        return hand_force(self.params.value, k * self.ts, pos[0], vel[0])

    def _publish(self, k: int, f_h: float) -> None:
        self.pub.publish(self.writer.fill(k, f_h))


main = main_of(OperatorNode, params=(('', OperatorParams), ('', ResponderParams)))


if __name__ == '__main__':
    main()
