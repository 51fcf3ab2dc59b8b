"""``master_plant`` / ``slave_plant``: a 1-DOF device of the bilateral system.

Publishes ``/<side>/joint_states`` for every step; takes ``/<side>/effort_command`` (controller) and
``/<side>/external_force`` (operator or environment) of the same step, then integrates one period with
both held (:func:`hadamard_contact_ros.bilateral.device.device_step`). ``publish_clock`` makes it the
graph's ``/clock`` (the master does in ``config/bilateral.yaml``). The actuator saturates at
``force_limit`` and the position stays within the end stops; free-running, a command older than
``command_timeout`` is replaced by zero force (the watchdog, :mod:`hadamard_contact_ros.ros.plant_base`).
"""

from __future__ import annotations

from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState

from hadamard_contact_ros.bilateral import topics
from hadamard_contact_ros.bilateral.device import device_step, model_of
from hadamard_contact_ros.bilateral.params import PlantParams
from hadamard_contact_ros.lockstep.params import LoopParams
from hadamard_contact_ros.ros import qos
from hadamard_contact_ros.ros.messages import JointStateWriter, read_force_x, read_joint_state
from hadamard_contact_ros.ros.params import DeclaredParams
from hadamard_contact_ros.ros.plant_base import Input, SteppedPlantNode
from hadamard_contact_ros.ros.runtime import main_of

SIDES = {
    'master': (topics.MASTER_STATE, topics.MASTER_COMMAND, topics.MASTER_FORCE, topics.MASTER_JOINT),
    'slave': (topics.SLAVE_STATE, topics.SLAVE_COMMAND, topics.SLAVE_FORCE, topics.SLAVE_JOINT),
}


class PlantNode(SteppedPlantNode):
    def __init__(self, side: str, node_name: str | None = None) -> None:
        state_topic, command_topic, force_topic, joint = SIDES[side]
        inputs = {
            # The controller answers the master's state: the slave's command carries the master's step.
            'command': Input(command_topic, JointState, lambda m: read_joint_state(m, (joint,), 'e')[2][0],
                             safe=0.0, answers_state=side == 'master'),
            'external_force': Input(force_topic, WrenchStamped, read_force_x),
        }
        super().__init__(node_name or f'{side}_plant', inputs=inputs, state_topic=state_topic)
        self.joint = joint

    def configure(self) -> None:
        super().configure()
        self.params = DeclaredParams(self, PlantParams)
        p = self.params.value
        self.set_time_grid(p.ts, p.steps)
        self.model = model_of(p)
        self.x, self.v, self.applied = p.initial_position, p.initial_velocity, 0.0
        self.pub = self.create_lifecycle_publisher(JointState, self.state_topic, qos.LOOP)
        self.writer = JointStateWriter((self.joint,), self.ts_ns)

    def publish_state(self, k: int) -> None:
        self.pub.publish(self.writer.fill(k, (self.x,), (self.v,), (self.applied,)))

    def advance(self, values) -> None:
        if self.params.take_pending():
            p = self.params.value
            self.model = model_of(p)
            self.get_logger().info('plant parameters changed')
        self.x, self.v, self.applied = device_step(self.model, self.params.value, self.x, self.v,
                                                   values['command'], values['external_force'])

    def hold_value(self, name: str) -> float:
        return 0.0


PARAMS = (('', PlantParams), ('', LoopParams))
main_master = main_of(lambda: PlantNode('master'), params=PARAMS)
main_slave = main_of(lambda: PlantNode('slave'), params=PARAMS)


if __name__ == '__main__':
    # python -m hadamard_contact_ros.sim_nodes.plant_node master|slave --ros-args ...
    import sys
    side = sys.argv.pop(1) if len(sys.argv) > 1 and sys.argv[1] in SIDES else 'master'
    (main_master if side == 'master' else main_slave)()
