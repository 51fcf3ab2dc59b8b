"""``paddle_foot_plant``: both paddle feet of the walk on the unknown ground, one lockstep plant node.

Both feet live in this one node, with the terrain and the spring-damper ground contact: the feet stand on
two lanes of one terrain and share the walk's time grid, so one node keeps one barrier and publishes one
consistent state per step (and the ground, which the controller must not see, stays inside the plant).

Publishes for every step ``k`` (stamped ``t_k = k Ts``, see :mod:`hadamard_contact_ros.foot.topics`):
``/foot/joint_states`` (heave, roll, pitch of each foot: position, velocity, applied effort),
``/foot/corner_gaps`` (gap sensors) and ``/foot/corner_forces`` (corner force sensors), and ``/clock``
(``publish_clock``). Takes ``/foot/effort_command`` of the same step and integrates both feet one period
with it held (:meth:`hadamard_contact_ros.foot.dynamics.FootPlant.step`: RK4 at ``Ts / plant.substeps``,
0.1 ms by default), clipped to the actuator limits (``plant.*_limit``); the joint states' effort reports
what was applied, which the controller's observers take (anti-windup). The horizontal foot path is the walking pattern's
(``walking.*``); the run has ``round(duration_of_walk / Ts)`` steps, after which the plant publishes its
last state and exits 0. Free-running, a command older than ``command_timeout`` is replaced by zero effort.

Parameters: ``plant.*``, ``ground.*``, ``terrain.*``, ``walking.*`` (:mod:`hadamard_contact_ros.foot.params`)
and the loop timing (:class:`~hadamard_contact_ros.lockstep.params.LoopParams`). The model is fixed once
the walk starts: a change of ``plant.*``, ``ground.*``, ``terrain.*`` or ``walking.*`` at run time is
refused (the controller plans the same walk; the terrain is the world).
"""

from __future__ import annotations

import numpy as np
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from hadamard_contact_ros.foot import topics as T
from hadamard_contact_ros.foot.dynamics import FootMeasurement, FootPlant, FootState
from hadamard_contact_ros.foot.params import FootPlantParams, GroundParams, TerrainParams, WalkingParams
from hadamard_contact_ros.foot.terrain import Terrain
from hadamard_contact_ros.foot.walking import WalkingPattern
from hadamard_contact_ros.lockstep.params import LoopParams
from hadamard_contact_ros.params.spec import to_mapping
from hadamard_contact_ros.ros import qos
from hadamard_contact_ros.ros.messages import JointStateWriter, read_joint_state
from hadamard_contact_ros.ros.params import DeclaredParams, refuse_changes
from hadamard_contact_ros.ros.plant_base import Input, SteppedPlantNode
from hadamard_contact_ros.ros.runtime import main_of

ZERO_COMMAND = (0.0,) * len(T.JOINTS)


def parse_command(msg: JointState) -> tuple[float, ...]:
    """The six efforts of ``/foot/effort_command`` (names, length and finiteness checked)."""
    return tuple(read_joint_state(msg, T.JOINTS, 'e')[2])


class PaddleFootPlantNode(SteppedPlantNode):
    def __init__(self, node_name: str = 'paddle_foot_plant') -> None:
        inputs = {'command': Input(T.COMMAND, JointState, parse_command, safe=ZERO_COMMAND)}
        super().__init__(node_name, inputs=inputs, state_topic=T.JOINT_STATES)

    def configure(self) -> None:
        super().configure()
        self.plant_p = DeclaredParams(self, FootPlantParams, prefix='plant.').value
        self.ground_p = DeclaredParams(self, GroundParams, prefix='ground.').value
        self.terrain_p = DeclaredParams(self, TerrainParams, prefix='terrain.').value
        self.walking_p = DeclaredParams(self, WalkingParams, prefix='walking.').value
        refuse_changes(self, ('plant.', 'ground.', 'terrain.', 'walking.'),
                       'the foot model, ground, terrain and walk are fixed once the walk starts')
        pp, wp = self.plant_p, self.walking_p
        self.pattern = WalkingPattern(wp)
        terrain = Terrain.from_params(self.terrain_p, wp.steps, pp.half_length, pp.half_width, wp.step_length,
                                      wp.foot_separation)
        self.feet = [FootPlant(f, pp, self.ground_p, terrain, self.pattern) for f in (0, 1)]
        ts = pp.control_period
        self.set_time_grid(ts, int(round(self.pattern.duration / ts)))
        plan0 = self.pattern.at(0.0)
        self.states: list[FootState] = [self.feet[f].rest_state(plan0.feet[f].load) for f in (0, 1)]
        self._measured: tuple[int, list[FootMeasurement]] | None = None
        self.pub_state = self.create_lifecycle_publisher(JointState, T.JOINT_STATES, qos.LOOP)
        self.pub_gaps = self.create_lifecycle_publisher(JointState, T.CORNER_GAPS, qos.LOOP)
        self.pub_forces = self.create_lifecycle_publisher(JointState, T.CORNER_FORCES, qos.LOOP)
        self.w_state = JointStateWriter(T.JOINTS, self.ts_ns, T.FRAME)
        self.w_corners = JointStateWriter(T.CORNERS, self.ts_ns, T.FRAME)
        self.pub_params = self.create_publisher(String, T.PARAMETERS, qos.LATCHED)
        values = {}
        for prefix, group in (('plant.', pp), ('ground.', self.ground_p), ('terrain.', self.terrain_p),
                              ('walking.', wp)):
            values.update(to_mapping(group, prefix))
        self.pub_params.publish(String(data=T.parameters_text(self.get_name(), values)))
        self.get_logger().info(f'paddle foot: terrain {self.terrain_p.terrain} (seed {self.terrain_p.seed}), '
                               f'{wp.steps} landings, {self.steps} steps of {ts:g} s, RK4 at '
                               f'{ts / pp.substeps:g} s')

    def measurements(self, k: int) -> list[FootMeasurement]:
        """Both feet's sensor readings at step ``k`` (computed once per step; re-sends repeat them)."""
        if self._measured is None or self._measured[0] != k:
            self._measured = (k, [self.feet[f].measure(self.states[f]) for f in (0, 1)])
        return self._measured[1]

    def publish_state(self, k: int) -> None:
        m0, m1 = self.measurements(k)
        assert m0.applied is not None and m1.applied is not None  # FootPlant.measure() always reports it
        self.pub_state.publish(self.w_state.fill(k, (*m0.q, *m1.q), (*m0.qd, *m1.qd), (*m0.applied, *m1.applied)))
        self.pub_gaps.publish(self.w_corners.fill(k, position=(*m0.gaps, *m1.gaps)))
        self.pub_forces.publish(self.w_corners.fill(k, effort=(*m0.forces, *m1.forces)))

    def advance(self, values) -> None:
        cmd = np.asarray(values['command'], dtype=float).reshape(2, 3)
        for f in (0, 1):
            self.states[f] = self.feet[f].step(self.states[f], cmd[f])

    def hold_value(self, name: str):
        return ZERO_COMMAND


main = main_of(PaddleFootPlantNode, params=(('plant.', FootPlantParams), ('ground.', GroundParams),
                                            ('terrain.', TerrainParams), ('walking.', WalkingParams),
                                            ('', LoopParams)))
