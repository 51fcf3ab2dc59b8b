"""The modal bilateral controller (paper section II, Fig. 3) and the position-symmetric baselines (Fig. 2).

Per step, from the master and slave states at ``t_k``: modes ``x_v = (1/2) H2 [x_m, x_s]``; a DOB and an
RFOB per mode; difference-mode PD ``a_vd = Kp (x_vd_cmd - x_vd) - Kv v_vd`` and sum-mode virtual-mass force
control ``a_vs = (F_vs_cmd - F_vs_res - Bv v_vs) / Mv``; ``F_v = J_vn a_ref + F_dis_hat``, back to the
devices with ``F = (1/2) H2^T F_v`` and saturated at ``force_limit``, the observers fed the applied force
(docs/design.md, "Controller"). The state is explicit (:class:`ControllerState`) and every function works
element-wise on floats (the node, one offline run) or arrays (a batch of scenarios).
"""

from __future__ import annotations

from dataclasses import dataclass

from hadamard_contact_ros.bilateral.params import ControllerParams
from hadamard_contact_ros.core.elementwise import Elementwise, clip
from hadamard_contact_ros.core.hadamard import forces_from_modes2, forces_to_modes2, to_modes2
from hadamard_contact_ros.core.observer import observer_update


@dataclass
class ControllerState:
    """Observer states and the modal force applied over the previous period."""

    z_dis_sum: Elementwise = 0.0
    z_dis_diff: Elementwise = 0.0
    z_ext_sum: Elementwise = 0.0
    z_ext_diff: Elementwise = 0.0
    applied_sum: Elementwise = 0.0
    applied_diff: Elementwise = 0.0


@dataclass
class ControllerOutput:
    """Device forces for this period and the modal signals behind them (``f``-convention where noted)."""

    force_master: Elementwise
    force_slave: Elementwise
    x_sum: Elementwise
    x_diff: Elementwise
    v_sum: Elementwise
    v_diff: Elementwise
    force_sum: Elementwise
    """Applied modal force F_vs = F_m + F_s after saturation [N]."""
    force_diff: Elementwise
    disturbance_sum: Elementwise
    """DOB estimate F_dis_hat in the sum mode [N]."""
    disturbance_diff: Elementwise
    external_sum: Elementwise
    """Estimated modal external force applied by the outside, ``f_h + f_e`` (``-F_ext_hat``) [N]."""
    external_diff: Elementwise
    """Estimated ``f_h - f_e`` [N]."""
    accel_ref_sum: Elementwise
    accel_ref_diff: Elementwise
    saturated: Elementwise
    """True where a device force hit ``force_limit``."""
    reference_sum: Elementwise = 0.0
    """Modal force the control law asked for in the sum mode, before saturation [N] (``force_sum`` where
    nothing saturates; published on ``/bilateral/saturation``)."""
    reference_diff: Elementwise = 0.0


def step(p: ControllerParams, s: ControllerState, x_m: Elementwise, v_m: Elementwise, x_s: Elementwise,
         v_s: Elementwise, sensed_master: Elementwise = None, sensed_slave: Elementwise = None,
         applied_master: Elementwise = None, applied_slave: Elementwise = None,
         observers: tuple[Elementwise, Elementwise, Elementwise, Elementwise] | None = None
         ) -> tuple[ControllerState, ControllerOutput]:
    """One control step. ``sensed_*`` are the external forces from the force topics (``f``-convention),
    used when ``p.force_sensing == 'sensor'``. ``applied_*``, when given, are the forces the plants report
    they applied over the previous period (their JointState effort): the observers then use those instead
    of the controller's own record, which keeps them consistent when a command was delayed, lost or cut
    by a plant's watchdog or force limit. ``observers``, when given, are the four observer states of this
    step ``(z_dis_sum, z_dis_diff, z_ext_sum, z_ext_diff)`` already updated elsewhere (``modal_tdpa`` runs
    the master's share of each beside the master, :func:`.tdpa.observer_shares`); the estimates are then
    ``z - g J_n v`` of the modal velocities given."""
    ts = p.ts
    x_vs, x_vd = to_modes2(x_m, x_s)
    v_vs, v_vd = to_modes2(v_m, v_s)
    jn = p.modal_nominal_mass
    if applied_master is not None and applied_slave is not None:
        prev_sum, prev_diff = forces_to_modes2(applied_master, applied_slave)
    else:
        prev_sum, prev_diff = s.applied_sum, s.applied_diff
    if observers is None:
        z_ds, dis_s = observer_update(s.z_dis_sum, prev_sum, v_vs, p.observer_cutoff, jn, ts)
        z_dd, dis_d = observer_update(s.z_dis_diff, prev_diff, v_vd, p.observer_cutoff, jn, ts)
        z_es, ext_s = observer_update(s.z_ext_sum, prev_sum, v_vs, p.reaction_observer_cutoff, jn, ts,
                                      p.modal_nominal_damping)
        z_ed, ext_d = observer_update(s.z_ext_diff, prev_diff, v_vd, p.reaction_observer_cutoff, jn, ts,
                                      p.modal_nominal_damping)
    else:
        z_ds, z_dd, z_es, z_ed = observers
        gd, gr = p.observer_cutoff * jn, p.reaction_observer_cutoff * jn
        dis_s, dis_d, ext_s, ext_d = z_ds - gd * v_vs, z_dd - gd * v_vd, z_es - gr * v_vs, z_ed - gr * v_vd
    if p.force_sensing == 'sensor' and sensed_master is not None and sensed_slave is not None:
        sensed_sum, _ = forces_to_modes2(sensed_master, sensed_slave)
        reaction_sum = -sensed_sum
    else:
        reaction_sum = ext_s

    a_vd = p.kp * (p.difference_position_command - x_vd) - p.kv * v_vd
    f_vd = jn * a_vd + dis_d
    if p.controller in ('modal', 'modal_tdpa'):
        a_vs = (p.sum_force_command - reaction_sum - p.virtual_damping * v_vs) / p.virtual_mass
        f_vs = jn * a_vs + dis_s
    elif p.controller == 'position_symmetric_dob':
        a_vs = 0.0 * v_vs
        f_vs = dis_s
    else:
        a_vs = 0.0 * v_vs
        f_vs = 0.0 * v_vs

    f_m, f_s = forces_from_modes2(f_vs, f_vd)
    lim = p.force_limit
    f_m_sat, f_s_sat = clip(f_m, -lim, lim), clip(f_s, -lim, lim)
    saturated = (f_m_sat != f_m) | (f_s_sat != f_s)
    ref_s, ref_d = f_vs, f_vd
    f_vs, f_vd = forces_to_modes2(f_m_sat, f_s_sat)
    new = ControllerState(z_ds, z_dd, z_es, z_ed, f_vs, f_vd)
    out = ControllerOutput(f_m_sat, f_s_sat, x_vs, x_vd, v_vs, v_vd, f_vs, f_vd, dis_s, dis_d, -ext_s, -ext_d,
                           a_vs, a_vd, saturated, ref_s, ref_d)
    return new, out
