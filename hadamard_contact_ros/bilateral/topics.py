"""Topic names, message types and field layout of the bilateral graph (documented in README.md).

Signs: ``position`` [m] and ``velocity`` [m/s] along +x; external forces in the ``f``-convention, the
force the outside applies to the device along +x [N] (operator pushing forward > 0, wall pushing back < 0).
"""

from __future__ import annotations

JOINT_STATE = 'sensor_msgs/msg/JointState'
WRENCH = 'geometry_msgs/msg/WrenchStamped'
CLOCK = 'rosgraph_msgs/msg/Clock'

MASTER_STATE = '/master/joint_states'
"""JointState ``[master_joint]``: position, velocity at ``t_k``; effort = actuator force applied over
``[t_{k-1}, t_k)`` (0 at k = 0), after the plant's saturation."""
SLAVE_STATE = '/slave/joint_states'
MASTER_FORCE = '/master/external_force'
"""WrenchStamped from ``operator``: ``force.x`` = hand force f_h on the master at ``t_k``, held over the period."""
SLAVE_FORCE = '/slave/external_force'
"""WrenchStamped from ``environment``: ``force.x`` = wall force f_e <= 0 on the slave at ``t_k``."""
MASTER_COMMAND = '/master/effort_command'
"""JointState ``[master_joint]`` with only ``effort``: actuator force for ``[t_k, t_{k+1})`` [N]. With a
master-slave delay (``channel_*`` parameters, :mod:`.channel`) this is the command as it *arrives* at the
master at step ``k``, i.e. the one the controller computed ``d`` (+ jitter) steps earlier."""
SLAVE_COMMAND = '/slave/effort_command'
MODES = '/bilateral/modes'
"""JointState ``[sum, difference]``: position ``x_v = (1/2) H2 x`` [m], velocity [m/s], effort = applied
modal force ``F_v = H2 F`` [N]."""
DISTURBANCE = '/bilateral/disturbance_estimate'
"""JointState ``[sum, difference]``, effort = DOB estimate ``F_dis_hat`` [N]."""
EXTERNAL_ESTIMATE = '/bilateral/external_force_estimate'
"""JointState ``[sum, difference]``, effort = RFOB estimate of the modal external force ``H2 f``:
sum = ``f_h + f_e`` (0 under the law of action and reaction), difference = ``f_h - f_e`` [N]."""
SATURATION = '/bilateral/saturation'
"""JointState ``[sum, difference]``, effort = the modal force the control law asked for, *before* the
per-device saturation at ``force_limit`` [N]. Where nothing saturates it equals the ``/bilateral/modes``
effort (the applied modal force); where a device hits its limit the two differ by the force that was cut,
so saturation is visible mode by mode in the recorded modal signals. The observers are fed the applied
force, never this one (anti-windup)."""
DIAGNOSTICS = '/diagnostics'
"""``diagnostic_msgs/DiagnosticArray`` from every loop node at 1 Hz wall time (not recorded in the bag by
default): one status per node with the counts of rejected inputs by reason, late inputs, saturated steps,
watchdog trips and channel statistics (see docs/reliability.md)."""
CLOCK_TOPIC = '/clock'

MASTER_JOINT = 'master_joint'
SLAVE_JOINT = 'slave_joint'
MODE_NAMES = ('sum', 'difference')
MASTER_FRAME = 'master'
SLAVE_FRAME = 'slave'

TYPES: dict[str, str] = {
    MASTER_STATE: JOINT_STATE, SLAVE_STATE: JOINT_STATE,
    MASTER_FORCE: WRENCH, SLAVE_FORCE: WRENCH,
    MASTER_COMMAND: JOINT_STATE, SLAVE_COMMAND: JOINT_STATE,
    MODES: JOINT_STATE, DISTURBANCE: JOINT_STATE, EXTERNAL_ESTIMATE: JOINT_STATE, SATURATION: JOINT_STATE,
    CLOCK_TOPIC: CLOCK,
}
LOOP_TOPICS = tuple(t for t in TYPES if t != CLOCK_TOPIC)
