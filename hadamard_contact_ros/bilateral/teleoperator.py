"""The teleoperator as a whole, one step: the controller on the slave side, the master-slave link, and what a
variant runs beside the master (ROS-free).

The node and both ``simulate``s call :meth:`Teleoperator.step` with the true states of both devices at
``t_k``; the master's state reaches the controller through the uplink and the master command reaches the
master through the downlink (:mod:`.channel`). With a link of numpy elements
(:class:`~.channel.Link` of per-scenario delay lines, or the identity), the same code runs a batch.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from hadamard_contact_ros.bilateral import cdob, tdpa
from hadamard_contact_ros.bilateral import controller as ctl
from hadamard_contact_ros.bilateral.channel import Link, link_of
from hadamard_contact_ros.bilateral.params import ControllerParams
from hadamard_contact_ros.core.elementwise import Elementwise
from hadamard_contact_ros.core.hadamard import forces_to_modes2, to_modes2

DeviceState = tuple[Elementwise, Elementwise, Elementwise]
"""``(x, v, applied)``: position [m], velocity [m/s] and the force applied over the previous period [N]."""


@dataclass
class Teleoperator:
    """Controller state, link and parameters of one run (or one batch of runs)."""

    params: Any
    """:class:`~.params.ControllerParams` (or a stacked set of them for a batch)."""
    link: Link | None = None
    """``None``: the identity link (no delay, jitter or loss), also for a batch."""
    state: ctl.ControllerState = field(default_factory=ctl.ControllerState)
    cdob_state: cdob.CdobState = field(default_factory=cdob.CdobState.zero)
    """State of ``modal_cdob`` (both sides), kept from the start so a run-time switch finds it."""
    passivity: tdpa.TdpaState = field(default_factory=tdpa.TdpaState)
    """The passivity observers of modal_tdpa (kept while another variant runs)."""
    extras: dict[str, Elementwise] = field(default_factory=dict)
    """Signals of the variant at the step just taken, beside the controller's outputs (modal_tdpa: the energy
    its passivity controllers dissipated, J); ``simulate`` records them (``BilateralRun.extras``)."""

    @classmethod
    def of(cls, p: ControllerParams) -> Teleoperator:
        """The teleoperator with the link of ``p``'s ``channel_*`` parameters."""
        return cls(p, link_of(p))

    def step(self, k: int, master: DeviceState, slave: DeviceState, master_force: Elementwise = None,
             slave_force: Elementwise = None) -> tuple[ctl.ControllerOutput, Elementwise]:
        """Step ``k``: the controller's output and the command that arrives at the master at ``k``.

        ``master_force``/``slave_force`` are the sensed external forces (``force_sensing: sensor``), or None.
        """
        self.extras = {}
        if self.params.controller == 'modal_cdob':
            return self._step_cdob(k, master, slave, master_force, slave_force)
        if self.params.controller == 'modal_tdpa':
            self.state, self.passivity, out, command = tdpa.step(self.params, self.state, self.passivity, self.link,
                                                                 k, master, slave, master_force, slave_force)
            self.extras = {'tdpa_dissipated_J': self.passivity.master.dissipated + self.passivity.slave.dissipated}
            return out, command
        x_m, v_m, a_m = master
        x_s, v_s, a_s = slave
        if self.link is not None:
            packet = self.link.uplink.deliver(k, (x_m, v_m, a_m, master_force))
            # After a run-time switch a variant's packets may still be in flight: modal_tdpa's (6 fields)
            # give the master's state and sensed force, modal_cdob's (7) the master's state only.
            x_m, v_m, a_m, master_force = (packet if len(packet) == 4 else
                                           (packet[0], packet[1], None, packet[2]) if len(packet) == tdpa.UPLINK_FIELDS
                                           else (packet[0], packet[1], None, None))
        self.state, out = ctl.step(self.params, self.state, x_m, v_m, x_s, v_s, master_force, slave_force,
                                   a_m, a_s)
        command_master = out.force_master if self.link is None else self.link.downlink.deliver(k, out.force_master)
        if isinstance(command_master, tuple):  # modal_tdpa's (force, energy); modal_cdob's shares: no force yet
            command_master = command_master[0] if len(command_master) == 2 else 0.0 * out.force_master
        return out, command_master

    def _step_cdob(self, k: int, master: DeviceState, slave: DeviceState, master_force: Elementwise,
                   slave_force: Elementwise) -> tuple[ctl.ControllerOutput, Elementwise]:
        """``modal_cdob`` (:mod:`.cdob`): the master's observers beside it, its report up the link, the slave
        side's CDOB and modal laws, the share down the link, the master's force from what arrived."""
        p, st = self.params, self.cdob_state
        x_m, v_m, a_m = master
        x_s, v_s, a_s = slave
        ms, dis_m, hand = cdob.master_observe(p, st.master, v_m, a_m, master_force)
        held = cdob.received_shares(ms.held, v_m)
        report = cdob.master_report(x_m, v_m, hand, held)
        if self.link is not None:
            report = self.link.uplink.deliver(k, report)
        ss, out = cdob.slave_step(p, st.slave, k, report, x_s, v_s, a_s, slave_force)
        shares = out.shares if self.link is None else self.link.downlink.deliver(k, out.shares)
        shares = cdob.received_shares(shares, v_m)
        ms = cdob.MasterSide(ms.z_dis, ms.z_ext, shares)
        f_m, ref_m = cdob.master_force(p, v_m, dis_m, hand, shares)
        self.cdob_state = cdob.CdobState(ms, ss)
        x_vs, x_vd = to_modes2(out.x_m_hat, x_s)
        v_vs, v_vd = to_modes2(out.v_m_hat, v_s)
        f_vs, f_vd = forces_to_modes2(f_m, out.force)
        ref_s, ref_d = forces_to_modes2(ref_m, out.reference)
        dis_s, dis_d = forces_to_modes2(dis_m, out.disturbance)
        ext_s, ext_d = forces_to_modes2(hand, out.environment_force)
        saturated = (f_m != ref_m) | (out.force != out.reference)
        return ctl.ControllerOutput(f_m, out.force, x_vs, x_vd, v_vs, v_vd, f_vs, f_vd, dis_s, dis_d, ext_s, ext_d,
                                    out.accel_sum, out.accel_diff, saturated, ref_s, ref_d), f_m
