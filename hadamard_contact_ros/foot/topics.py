"""Topic names, message types and field layout of the paddle-foot graph (documented in docs/paddle_foot.md).

Both feet travel in every message, left first: joint names ``left_heave, left_roll, left_pitch,
right_heave, ...``, corner names ``left_FL, left_FR, left_RL, left_RR, right_FL, ...`` (corner order of
:mod:`hadamard_contact_ros.foot.geometry`: FL ``(+a,+b)``, FR ``(+a,-b)``, RL ``(-a,+b)``, RR ``(-a,-b)``;
x forward, y left, z up), mode names ``left_up_down, left_left_right, left_incline_decline,
left_non_flatness, right_...``. Every message is stamped ``t_k = k Ts`` of the step it belongs to.

Signs: heave ``z`` [m] up (sole centre height in the world frame), roll ``phi`` [rad] about +x (positive
lifts the left edge), pitch ``theta`` [rad] about +y (positive lowers the toe), so corner heights are
``z_i = z + y_i phi - x_i theta``; gaps ``g_i = z_i - h_i`` [m], positive above the ground; corner forces
``f_i >= 0`` [N], the ground pushing up on the sole.
"""

from __future__ import annotations

from typing import Any

from hadamard_contact_ros.foot.geometry import CORNER_NAMES, GAP_MODE_NAMES, JOINT_NAMES

JOINT_STATE = 'sensor_msgs/msg/JointState'
CLOCK = 'rosgraph_msgs/msg/Clock'
STRING = 'std_msgs/msg/String'

FEET = ('left', 'right')

JOINT_STATES = '/foot/joint_states'
"""JointState ``JOINTS`` from ``paddle_foot_plant``: position = pose ``(z [m], phi [rad], theta [rad])`` per
foot at ``t_k``, velocity = its rate, effort = the actuator command applied over ``[t_{k-1}, t_k)`` after
the plant's limits (heave force [N], roll torque [N m], pitch torque [N m]; 0 at k = 0)."""
CORNER_GAPS = '/foot/corner_gaps'
"""JointState ``CORNERS`` from ``paddle_foot_plant``, position only: the gap sensors at ``t_k``, corner
height above the ground under it [m] (clipped at ``plant.gap_sensor_range``, plus ``plant.gap_noise``)."""
CORNER_FORCES = '/foot/corner_forces'
"""JointState ``CORNERS`` from ``paddle_foot_plant``, effort only: the corner force sensors at ``t_k``, the
ground's vertical force on each corner [N] (>= 0; plus ``plant.force_noise``, kept >= 0)."""
COMMAND = '/foot/effort_command'
"""JointState ``JOINTS`` from ``icem_controller``, effort only: heave force [N] (the leg pushing the foot
down is negative), roll torque [N m], pitch torque [N m] per foot, held over ``[t_k, t_{k+1})``."""
MODES = '/foot/modes'
"""JointState ``MODES`` from ``icem_controller``, the environmental modes as the controller sees them at
``t_k``: position = gap mode ``(1/4) H4 g`` [m], effort = force mode ``H4 f`` [N] (total, roll moment / b,
-pitch moment / a, twist), velocity = the control active in that mode at step ``k`` as a code
(:data:`CONTROL_CODES`: 0 position, 1 gap, 2 force, 3 measured only; the non-flatness mode is always 3)."""
CONTROLLER_STATE = '/foot/controller_state'
"""JointState ``[left, right]`` from ``icem_controller``: position = situation code (0 swing, 1 align,
2 stance; :data:`SITUATION_CODES`), velocity = contact detected (1.0) or not (0.0), effort = leg load
reference used at step ``k`` [N]."""
SATURATION = '/foot/saturation'
"""JointState ``JOINTS`` from ``icem_controller``, effort only: the command the control law asked for at
step ``k`` before the controller's actuator limits (heave force [N], roll and pitch torque [N m] per foot).
Where nothing saturates it equals ``/foot/effort_command``; where a mode hit its limit the two differ by
what was cut. (The plant's own limits show in ``/foot/joint_states`` effort, what it applied; the
observers are fed that, never this one: anti-windup.)"""
PARAMETERS = '/foot/parameters'
"""``std_msgs/String`` (transient local) from each foot node when it starts and whenever a run-time change
takes effect: JSON ``{"node": NAME, "from_step": k, "parameters": {"group.name": value, ...}}`` with the
node's model parameters, so that a bag alone says which walk, terrain and controller it holds (the analysis
rebuilds the plan and the ground from it)."""
CLOCK_TOPIC = '/clock'

JOINTS = tuple(f'{foot}_{j}' for foot in FEET for j in JOINT_NAMES)
CORNERS = tuple(f'{foot}_{c}' for foot in FEET for c in CORNER_NAMES)
MODE_NAMES = tuple(f'{foot}_{m}' for foot in FEET for m in GAP_MODE_NAMES)
CONTROL_CODES = {0: 'position', 1: 'gap', 2: 'force', 3: 'measured'}
SITUATION_CODES = {0: 'swing', 1: 'align', 2: 'stance'}
FRAME = 'foot'

TYPES: dict[str, str] = {
    JOINT_STATES: JOINT_STATE, CORNER_GAPS: JOINT_STATE, CORNER_FORCES: JOINT_STATE, COMMAND: JOINT_STATE,
    MODES: JOINT_STATE, CONTROLLER_STATE: JOINT_STATE, SATURATION: JOINT_STATE, PARAMETERS: STRING, CLOCK_TOPIC: CLOCK,
}
STAMPED = tuple(t for t in TYPES if t not in (PARAMETERS, CLOCK_TOPIC))
"""The topics whose messages carry the step in their header stamp."""
PLANT_TOPICS = (JOINT_STATES, CORNER_GAPS, CORNER_FORCES)
CONTROLLER_TOPICS = (COMMAND, MODES, CONTROLLER_STATE, SATURATION)

NAMES: dict[str, tuple[str, ...]] = {
    JOINT_STATES: JOINTS, CORNER_GAPS: CORNERS, CORNER_FORCES: CORNERS, COMMAND: JOINTS, MODES: MODE_NAMES,
    CONTROLLER_STATE: FEET, SATURATION: JOINTS,
}
ARRAYS: dict[str, str] = {
    JOINT_STATES: 'pve', CORNER_GAPS: 'p', CORNER_FORCES: 'e', COMMAND: 'e', MODES: 'pve', CONTROLLER_STATE: 'pve',
    SATURATION: 'e',
}
"""Which of position (p), velocity (v) and effort (e) each topic carries (the others are empty)."""


def parameters_text(node: str, parameters: dict[str, Any], from_step: int = 0) -> str:
    """The ``/foot/parameters`` payload."""
    import json
    return json.dumps({'node': node, 'from_step': int(from_step), 'parameters': parameters}, sort_keys=True)
