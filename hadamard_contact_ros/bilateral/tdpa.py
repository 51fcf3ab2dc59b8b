"""Time-domain passivity control of the delayed master-slave link (``controller: modal_tdpa``), ROS-free.

The network between the two device ports is everything between the actuators: the modal controller (on
the slave side) and both directions of the link. A passivity observer (PO) per port books the exact work
the network does on its device over each period and a passivity controller (PC) per port changes the
port's force so that the network never gives out more energy than it has taken in (Ryu, Kwon, Hannaford,
"Stable teleoperation with time-domain passivity control", IEEE T-RA 2004; the time-delay power network of
Ryu, Artigas, Preusche, Advanced Robotics 2010). docs/tdpa.md states the equations and the measured price.

Per port, per step ``k`` (``F_{k-1}`` the force the device applied over the last period, as it reports it):

* exact work of the last period (zero-order hold: the force is constant while the device moves by
  ``x_k - x_{k-1}``): ``W_{k-1} = F_{k-1} (x_k - x_{k-1})``; ``W > 0`` is output (network -> device),
  booked in ``e_out``, ``W < 0`` is input, booked in ``e_in``;
* the port's reservoir (its observer) ``R = E_0 + e_in - e_out - sent + received``: ``sent`` is the
  cumulative energy handed to the other side, ``received`` the other side's ``sent`` as the newest packet
  over the link tells it (a count, so a lost or late packet only delays energy and never duplicates it);
* the PC: with the predicted displacement of this period ``d(F) = d_0 + g (F - F_{k-1})``, ``d_0 =
  Ts (3 v_k - v_{k-1}) / 2`` (second-order Adams-Bashforth) and ``g = Ts^2 / (2 J)``, the predicted work
  ``W(F) = F d(F) = g F^2 + c F`` (``c = d_0 - g F_{k-1}``) must not exceed ``R``; the PC applies the force
  nearest the demand inside ``{F : W(F) <= R}``, an interval ``[r_1, r_2]`` between the roots of
  ``g F^2 + c F - R = 0``. For ``g -> 0`` and ``d_0 = v_k Ts`` this is Ryu's adaptive damper ``F' = F -
  alpha v_k``, ``alpha = -E / (Ts v_k^2)`` where ``E = R - F v_k Ts < 0`` (:func:`damper`);
* energy reflection: what a port absorbs stays in its own reservoir up to ``reserve`` (it can be given back
  at the port it came in at) and only the surplus is sent to the other side;
* beside the master, a harvesting damper ``-b v_m`` in the master command: while no force has come back
  over the link it takes energy from the hand into the master port, which funds the slave (without it a
  long delay starves the slave: it never reaches the wall);
* the master's share of the modal observers runs beside the master and crosses the link with its state
  (:func:`observer_shares`): fed the held and skipped samples of a jittered link, the observers on the
  slave side would turn the master PC's period-2 chatter into a wrong hand force.

The sum of both reservoirs plus the energy in transit is ``2 E_0 + (energy absorbed) - (energy given)``,
so the network gives out at most ``2 E_0`` more than it took in, for any delay, jitter and loss, up to the
one-period prediction error that the next period's exact booking catches. Every function works
element-wise on floats (the node, one run) and numpy arrays (a batch).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from hadamard_contact_ros.bilateral import controller as ctl
from hadamard_contact_ros.bilateral.channel import Link
from hadamard_contact_ros.core.elementwise import Elementwise, clip, positive_part, where
from hadamard_contact_ros.core.hadamard import forces_to_modes2
from hadamard_contact_ros.core.observer import observer_update


def _sqrt(x: Elementwise) -> Elementwise:
    return math.sqrt(x) if x.__class__ is float else np.sqrt(x)


@dataclass
class PortState:
    """Passivity observer of one port, with the energy counts that cross the link [J]."""

    x_prev: Elementwise = 0.0
    """Position at the last step [m]."""
    v_prev: Elementwise = 0.0
    """Velocity at the last step [m/s]."""
    e_in: Elementwise = 0.0
    """Energy the device put into the network (cumulative)."""
    e_out: Elementwise = 0.0
    """Energy the network gave to the device (cumulative)."""
    sent: Elementwise = 0.0
    """Energy handed to the other side (cumulative; travels in the link's packets)."""
    received: Elementwise = 0.0
    """The other side's ``sent``, as the newest packet that arrived tells it."""
    demand_prev: Elementwise = 0.0
    """Force the port was asked for at the last step [N]."""
    force_prev: Elementwise = 0.0
    """Force the PC gave instead [N]."""
    dissipated: Elementwise = 0.0
    """Exact work the PC's correction took from the device, ``sum (F_demand - F') (x_k - x_{k-1})`` (cumulative)."""

    def reservoir(self, initial: Elementwise) -> Elementwise:
        """The observer ``R = E_0 + e_in - e_out - sent + received``."""
        return initial + self.e_in - self.e_out - self.sent + self.received


@dataclass
class ObserverShares:
    """One device's share of the modal observers' states (:func:`observer_shares`) [N]."""

    dis: Elementwise = 0.0
    """Share of the DOBs' ``z`` (sum and difference mode)."""
    ext: Elementwise = 0.0
    """Share of the RFOBs' ``z``."""


@dataclass
class TdpaState:
    """Both ports (the master port runs beside the master, the slave port beside the controller) and both
    devices' shares of the modal observers (the master's share runs beside the master)."""

    master: PortState = field(default_factory=PortState)
    slave: PortState = field(default_factory=PortState)
    master_obs: ObserverShares = field(default_factory=ObserverShares)
    slave_obs: ObserverShares = field(default_factory=ObserverShares)
    last_k: int = -2
    """Step of the last TDPA step; a gap (the variant was switched off) re-anchors the observers."""


def exact_work(applied: Elementwise, x: Elementwise, x_prev: Elementwise) -> Elementwise:
    """Work of a force held over one period: ``W = F_{k-1} (x_k - x_{k-1})`` [J]."""
    return applied * (x - x_prev)


def book(s: PortState, applied: Elementwise, x: Elementwise) -> PortState:
    """The observer after the last period's exact work (output ``W > 0`` to ``e_out``, input to ``e_in``)."""
    w = exact_work(applied, x, s.x_prev)
    return replace(s, e_in=s.e_in + positive_part(-w), e_out=s.e_out + positive_part(w),
                   dissipated=s.dissipated + exact_work(s.demand_prev - s.force_prev, x, s.x_prev))


def damper(force: Elementwise, v: Elementwise, energy: Elementwise, ts: float) -> Elementwise:
    """Ryu's adaptive damper: ``F' = F - alpha v``, ``alpha = -E / (Ts v^2)`` where ``E < 0`` and ``v != 0``,
    else ``alpha = 0``; ``E`` is the observer including this step's sampled work ``F v Ts`` (output)."""
    act = (energy < 0.0) & (v != 0.0)
    alpha = where(act, -energy / (ts * where(act, v, 1.0) ** 2), 0.0)
    return force - alpha * v


def predicted_displacement(v: Elementwise, v_prev: Elementwise, ts: float) -> Elementwise:
    """``d_0 = Ts (3 v_k - v_{k-1}) / 2``: the displacement over this period at the last period's acceleration."""
    return ts * (1.5 * v - 0.5 * v_prev)


def work_interval(budget: Elementwise, c: Elementwise, g: float) -> tuple[Elementwise, Elementwise]:
    """``[r_1, r_2] = {F : g F^2 + c F <= budget}`` (``g > 0``); where it is empty (``c^2 + 4 g budget < 0``)
    the force of least work ``-c / (2 g)``. Roots by the cancellation-free pair ``q / g``, ``-budget / q``."""
    disc = c * c + 4.0 * g * budget
    sq = _sqrt(positive_part(disc))
    q = -0.5 * (c + where(c >= 0.0, sq, -sq))
    a = q / g
    b = where(q != 0.0, -budget / where(q != 0.0, q, 1.0), 0.0)
    lo, hi = where(a < b, a, b), where(a < b, b, a)
    empty = disc < 0.0
    least = -c / (2.0 * g)
    return where(empty, least, lo), where(empty, least, hi)


def passivity_controller(force: Elementwise, budget: Elementwise, d0: Elementwise, applied_prev: Elementwise,
                         g: float) -> tuple[Elementwise, Elementwise, Elementwise]:
    """The force nearest ``force`` whose predicted work ``W(F) = F (d_0 + g (F - F_{k-1}))`` is at most
    ``budget``; returns ``(F', W(F'), W(F) - W(F'))``. With ``budget >= 0``, ``|F'| <= |F|``."""
    c = d0 - g * applied_prev
    lo, hi = work_interval(budget, c, g)
    out = clip(force, lo, hi)
    w_out = (g * out + c) * out
    return out, w_out, (g * force + c) * force - w_out


@dataclass(frozen=True)
class PortStep:
    """One port's PC result and its observer after the step."""

    force: Elementwise
    state: PortState


def port_step(s: PortState, force: Elementwise, v: Elementwise, x: Elementwise, applied_prev: Elementwise,
              initial: Elementwise, reserve: Elementwise, mass: Elementwise, limit: Elementwise,
              ts: float) -> PortStep:
    """PC of one port (after :func:`book` and the update of ``received``), then the transfer of the surplus
    over ``reserve`` to the other side. The force is limited to ``limit`` after the PC."""
    g = ts * ts / (2.0 * mass)
    budget = s.reservoir(initial)
    f_pc, w_pred, _ = passivity_controller(force, budget, predicted_displacement(v, s.v_prev, ts), applied_prev, g)
    f_out = clip(f_pc, -limit, limit)
    surplus = positive_part(budget - positive_part(w_pred) - reserve)
    return PortStep(f_out, replace(s, x_prev=x, v_prev=v, sent=s.sent + surplus, demand_prev=force,
                                   force_prev=f_out))


def observer_shares(p: Any, s: ObserverShares, applied: Elementwise, v: Elementwise) -> ObserverShares:
    """One device's share of the modal observers after this step.

    The modal observers are linear in the devices' forces and velocities: with ``F_vs = F_m + F_s``,
    ``v_vs = (v_m + v_s) / 2`` (and the difference mode with ``-``), ``z_vs = Q[F_vs + (g J_n - D_n) v_vs]``
    is ``z^m + z^s`` and ``z_vd = z^m - z^s`` with each device's share ``z^i = Q[F_i + (g J_n - D_n) v_i /
    2]`` (``D_n = 0`` for the DOB). The master's share runs beside the master on its own state of every
    step and crosses the link in the uplink packet; a constant delay then gives the slave side exactly the
    observer of the delayed state it had before (the filter is time-invariant), and with jitter or loss it
    gets a consistent share of one step instead of a filter driven by the held and skipped samples of
    ``F_m`` and ``v_m``, whose jumps it turned into force errors of about 2 N RMS in the contact hold
    (docs/tdpa.md, "Jitter and loss")."""
    jn, ts = p.modal_nominal_mass, p.ts
    dis, _ = observer_update(s.dis, applied, 0.5 * v, p.observer_cutoff, jn, ts)
    ext, _ = observer_update(s.ext, applied, 0.5 * v, p.reaction_observer_cutoff, jn, ts, p.modal_nominal_damping)
    return ObserverShares(dis, ext)


def _modal_observers(m: ObserverShares, s: ObserverShares
                     ) -> tuple[Elementwise, Elementwise, Elementwise, Elementwise]:
    """``(z_dis_sum, z_dis_diff, z_ext_sum, z_ext_diff)`` from both devices' shares."""
    return m.dis + s.dis, m.dis - s.dis, m.ext + s.ext, m.ext - s.ext


def _split(cs: ctl.ControllerState) -> tuple[ObserverShares, ObserverShares]:
    """Both shares of the controller's modal observers (the inverse of :func:`_modal_observers`)."""
    return (ObserverShares(0.5 * (cs.z_dis_sum + cs.z_dis_diff), 0.5 * (cs.z_ext_sum + cs.z_ext_diff)),
            ObserverShares(0.5 * (cs.z_dis_sum - cs.z_dis_diff), 0.5 * (cs.z_ext_sum - cs.z_ext_diff)))


UPLINK_FIELDS = 6
"""``(x_m, v_m, f_h sensed or None, sent_m, master's DOB share, master's RFOB share)``."""


def _master_side(packet: Any) -> tuple[Elementwise, Elementwise]:
    """``(force, slave's sent count)`` of a downlink packet; the link's initial value (nothing arrived yet,
    or a packet of another variant) is a bare force and carries no energy."""
    return (packet[0], packet[1]) if isinstance(packet, tuple) else (packet, 0.0)


def step(p: Any, cs: ctl.ControllerState, ts_: TdpaState, link: Link | None, k: int,
         master: tuple[Elementwise, Elementwise, Elementwise], slave: tuple[Elementwise, Elementwise, Elementwise],
         master_force: Elementwise, slave_force: Elementwise
         ) -> tuple[ctl.ControllerState, TdpaState, ctl.ControllerOutput, Elementwise]:
    """One step of the teleoperator with TDPA: master-side booking, uplink ``(x_m, v_m, F_m, f_h, sent_m)``,
    slave-side booking, the modal controller, the slave PC, downlink ``(F_m, sent_s)``, the master-side
    harvesting damper ``-b v_m`` and the master PC with the master's own state at ``k``.

    Returns the controller state, the TDPA state, the output (``force_slave`` after the slave PC) and the
    force the master applies at ``k``."""
    x_m, v_m, a_m = master
    x_s, v_s, a_s = slave
    pm, ps = ts_.master, ts_.slave
    om, os_ = ts_.master_obs, ts_.slave_obs
    if ts_.last_k != k - 1:  # first TDPA step (or after a gap): anchor the observers, book nothing
        pm, ps = replace(pm, x_prev=x_m, v_prev=v_m), replace(ps, x_prev=x_s, v_prev=v_s)
        om, os_ = _split(cs)
    pm = book(pm, a_m, x_m)
    om = observer_shares(p, om, a_m, v_m)
    packet = (x_m, v_m, master_force, pm.sent, om.dis, om.ext)
    if link is not None:
        packet = link.uplink.deliver(k, packet)
    os_ = observer_shares(p, os_, a_s, v_s)
    if len(packet) == UPLINK_FIELDS:
        dx_m, dv_m, d_force, sent_m = packet[:4]
        held = ObserverShares(packet[4], packet[5])
    else:  # another variant's packet in flight after a run-time switch: the master's share as it was
        dx_m, dv_m, d_force, sent_m, held = packet[0], packet[1], None, 0.0, om
    ps = replace(book(ps, a_s, x_s), received=sent_m)
    cs, out = ctl.step(p, cs, dx_m, dv_m, x_s, v_s, d_force, slave_force, observers=_modal_observers(held, os_))
    mass = 0.5 * p.modal_nominal_mass
    lim = p.force_limit
    slave_pc = port_step(ps, out.force_slave, v_s, x_s, a_s, p.tdpa_initial_energy, p.tdpa_slave_reserve, mass,
                         lim, p.ts)
    f_sum, f_diff = forces_to_modes2(out.force_master, slave_pc.force)
    out = replace(out, force_slave=slave_pc.force, force_sum=f_sum, force_diff=f_diff)
    down = (out.force_master, slave_pc.state.sent)
    f_cmd, sent_s = _master_side(down if link is None else link.downlink.deliver(k, down))
    pm = replace(pm, received=sent_s)
    master_pc = port_step(pm, f_cmd - p.tdpa_harvest_damping * v_m, v_m, x_m, a_m, p.tdpa_initial_energy,
                          p.tdpa_master_reserve, mass, lim, p.ts)
    return cs, TdpaState(master_pc.state, slave_pc.state, om, os_, k), out, master_pc.force
