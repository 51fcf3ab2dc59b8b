"""The bilateral experiment in one process, with the very functions the nodes call.

Per step ``k`` (``t_k = k Ts``), in the order of the graph: the plants' states at ``t_k``; the operator's
and the wall's forces from them; the controller's commands from the states (and the forces, with
``force_sensing: sensor``); then both plants advance to ``k+1`` with command and external force held.
States exist for ``k = 0..N``, everything else for ``k = 0..N-1`` (``N = duration/Ts``), as in a bag of the
graph.

:func:`simulate_batch` runs many parameter sets at once with numpy arrays, one element per scenario.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from hadamard_contact_ros.bilateral import controller as ctl
from hadamard_contact_ros.bilateral.channel import link_of
from hadamard_contact_ros.bilateral.config import BilateralConfig
from hadamard_contact_ros.bilateral.device import device_step, model_of
from hadamard_contact_ros.bilateral.operator import hand_force
from hadamard_contact_ros.bilateral.wall import wall_force


@dataclass
class BilateralRun:
    """Sampled signals of one run (arrays; ``t`` and the states have N+1 samples, the rest N)."""

    ts: float
    t: np.ndarray
    x_m: np.ndarray
    v_m: np.ndarray
    applied_m: np.ndarray
    """Force applied over the period ending at ``t_k`` (the JointState effort)."""
    x_s: np.ndarray
    v_s: np.ndarray
    applied_s: np.ndarray
    f_h: np.ndarray
    f_e: np.ndarray
    cmd_m: np.ndarray
    cmd_s: np.ndarray
    x_sum: np.ndarray
    x_diff: np.ndarray
    v_sum: np.ndarray
    v_diff: np.ndarray
    f_sum: np.ndarray
    f_diff: np.ndarray
    dis_sum: np.ndarray
    dis_diff: np.ndarray
    ext_sum: np.ndarray
    ext_diff: np.ndarray
    ref_sum: np.ndarray
    """Modal force reference before saturation (``/bilateral/saturation``); equals ``f_sum`` unless saturated."""
    ref_diff: np.ndarray

    @property
    def steps(self) -> int:
        return len(self.t) - 1

    def arrays(self) -> dict[str, np.ndarray]:
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name != 'ts'}


OUTPUT_FIELDS = ('x_sum', 'x_diff', 'v_sum', 'v_diff', 'force_sum', 'force_diff', 'disturbance_sum',
                 'disturbance_diff', 'external_sum', 'external_diff', 'reference_sum', 'reference_diff')
RUN_FIELDS = ('x_sum', 'x_diff', 'v_sum', 'v_diff', 'f_sum', 'f_diff', 'dis_sum', 'dis_diff', 'ext_sum',
              'ext_diff', 'ref_sum', 'ref_diff')


def simulate(cfg: BilateralConfig, controller_changes: dict | None = None) -> BilateralRun:
    """One scenario, on Python floats (fast for a single run).

    ``controller_changes`` maps a step to the :class:`ControllerParams` used from that step on: what a
    run-time parameter change does to the node (it takes a change at its next step).
    """
    n = cfg.steps
    ts = cfg.master.ts
    mm, ms = model_of(cfg.master), model_of(cfg.slave)
    pm, ps, pc, po, pw = cfg.master, cfg.slave, cfg.controller, cfg.operator, cfg.wall
    state = np.zeros((n + 1, 6))
    out = np.zeros((n, 4 + len(OUTPUT_FIELDS)))
    x_m, v_m, x_s, v_s = pm.initial_position, pm.initial_velocity, ps.initial_position, ps.initial_velocity
    a_m = a_s = 0.0
    cs = ctl.ControllerState()
    sensor = pc.force_sensing == 'sensor'
    link = link_of(pc)
    for k in range(n):
        if controller_changes and k in controller_changes:
            pc = controller_changes[k]
        state[k] = (x_m, v_m, a_m, x_s, v_s, a_s)
        t = k * ts
        f_h = hand_force(po, t, x_m, v_m)
        f_e = wall_force(pw, x_s, v_s)
        # The controller is on the slave side: the master's state crosses the link (channel.py).
        xm_c, vm_c, am_c, fh_c = link.uplink.deliver(k, (x_m, v_m, a_m, f_h))
        cs, o = ctl.step(pc, cs, xm_c, vm_c, x_s, v_s, fh_c if sensor else None, f_e if sensor else None,
                         am_c, a_s)
        cmd_m = link.downlink.deliver(k, o.force_master)
        out[k, :4] = (f_h, f_e, cmd_m, o.force_slave)
        out[k, 4:] = [getattr(o, name) for name in OUTPUT_FIELDS]
        x_m, v_m, a_m = device_step(mm, pm, x_m, v_m, cmd_m, f_h)
        x_s, v_s, a_s = device_step(ms, ps, x_s, v_s, o.force_slave, f_e)
    state[n] = (x_m, v_m, a_m, x_s, v_s, a_s)
    cols = dict(zip(RUN_FIELDS, out[:, 4:].T))
    return BilateralRun(ts=ts, t=np.arange(n + 1) * ts, x_m=state[:, 0], v_m=state[:, 1], applied_m=state[:, 2],
                        x_s=state[:, 3], v_s=state[:, 4], applied_s=state[:, 5], f_h=out[:, 0], f_e=out[:, 1],
                        cmd_m=out[:, 2], cmd_s=out[:, 3], **cols)
