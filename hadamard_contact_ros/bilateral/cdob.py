"""The modal controller over a delayed link with a communication disturbance observer (ROS-free).

Layout (docs/cdob.md): each device is an acceleration-controlled plant with its own disturbance and
reaction force observers, run beside it (``J_n = J_vn / 2`` per device; the modal DOBs of the paper are
their sum and difference, ``F_dis_vs = F_dis_m + F_dis_s``, ``F_dis_vd = F_dis_m - F_dis_s``, since
``J_vn v_vs = J_n v_m + J_n v_s``). The modal laws, per device (``x = H2 x_v``: ``a_m = a_vs + a_vd``,
``a_s = a_vs - a_vd``), are

    a_vd = Kc_p (x_vd_cmd - x_vd) - Kc_v v_vd,
    a_m = c(f_h_hat) + c(f_e_hat) - B_c v_m / Mv + a_vd,    a_s = c(f_h_hat) + c(f_e_hat) - B_c v_s / Mv - a_vd,
    c(f) = (F_vs_cmd/2 + f) / Mv,

so the sum of the two is the paper's sum-mode law ``(F_vs_cmd + f_h + f_e - B v_vs)/Mv`` with the damping
``B_c`` on each device's own velocity: across the link go forces only (a delayed velocity would feed energy
in). Beside the master: its hand share ``c(f_h_hat) - B_c v_m/Mv``, at once; from the slave side, late:
``c(f_e_hat)`` and ``a_vd``. The difference mode needs the master's state on the slave side, which arrives
late: the communication disturbance observer (CDOB) restores it. Each share carries the integrals
``V_sent``, ``P_sent`` (single and zero-order-hold double integral of the shares ``r = c(f_e_hat) + a_vd``
sent so far) and its stamp; the master echoes them, with the share ``r_j`` its state shows last, in its
report. The network disturbance is the motion the master has still to show under what was sent since
(:func:`network_disturbance`), estimated through ``Q(s) = g/(s + g)`` and added to the received state:
``x_m_hat = x_m(t - T1) + Q w_p``, ``v_m_hat = v_m(t - T1) + Q w_v``. No delay model is needed (the echo
measures the round trip, also under jitter and loss); the master's own motion (hand, model errors) is in
the received state itself, so nothing drifts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from hadamard_contact_ros.core.elementwise import Elementwise, clip, where
from hadamard_contact_ros.core.hadamard import to_modes2
from hadamard_contact_ros.core.observer import observer_update


def lowpass(z_prev: Elementwise, u: Elementwise, cutoff: Elementwise, ts: float) -> Elementwise:
    """The CDOB's filter ``Q(s) = g/(s + g)`` by backward Euler: ``z_k = (z_{k-1} + g Ts u_k)/(1 + g Ts)``.

    A constant input ``u`` is reached with the factor ``1/(1 + g Ts)`` per step on the remaining error
    (time constant ``1/g`` for ``g Ts << 1``); a ramp of slope ``c`` is followed with the exact lag ``c/g``.
    """
    gts = cutoff * ts
    return (z_prev + gts * u) / (1.0 + gts)


def damped_terms(beta: Elementwise, h: Elementwise) -> tuple[Elementwise, Elementwise, Elementwise]:
    """The response of the master's nominal model ``1/(s (s + beta))`` over a time ``h`` (``beta = B_c/Mv``):
    ``(e^{-beta h}, phi1, phi2)`` with ``phi1 = (1 - e^{-beta h})/beta`` (velocity gained per unit of a
    held acceleration input, the distance a unit velocity still covers) and ``phi2 = (h - phi1)/beta``
    (distance per unit of a held input). ``beta = 0`` gives ``(1, h, h^2/2)``, the double integrator; below
    ``beta h = 1e-2`` a series keeps the cancellation out (error under 1e-11 relative).
    """
    x = beta * h
    small = x < 1e-2
    safe: Elementwise
    e: Elementwise
    if isinstance(x, np.ndarray):
        safe = np.where(small, 1.0, beta)
        e = np.exp(-x)
    else:
        safe = 1.0 if small else beta
        e = math.exp(-x)
    phi1 = where(small, h * (1.0 - x / 2.0 + x * x / 6.0 - x * x * x / 24.0), (1.0 - e) / safe)
    phi2 = where(small, h * h * (0.5 - x / 6.0 + x * x / 24.0 - x * x * x / 120.0), (h - phi1) / safe)
    return e, phi1, phi2


def integrate(p_prev: Elementwise, v_prev: Elementwise, a: Elementwise, ts: float, beta: Elementwise = 0.0
              ) -> tuple[Elementwise, Elementwise]:
    """The master's nominal model ``1/(s (s + beta))`` under a zero-order hold, one step of ``ts``:
    ``V' = e V + phi1 a``, ``P' = P + phi1 V + phi2 a`` (:func:`damped_terms`; ``beta = 0``: ``P += Ts V +
    Ts^2 a/2``, ``V += Ts a``)."""
    e, phi1, phi2 = damped_terms(beta, ts)
    return p_prev + phi1 * v_prev + phi2 * a, e * v_prev + phi1 * a


@dataclass
class MasterSide:
    """What runs beside the master: its observers."""

    z_dis: Elementwise = 0.0
    z_ext: Elementwise = 0.0
    held: Any = 0.0
    """The downlink packet applied over the previous period (a plain 0 before the first arrival)."""


@dataclass
class SlaveSide:
    """The slave's observers, the integrals of what was sent to the master and the CDOB's filter states."""

    z_dis: Elementwise = 0.0
    z_ext: Elementwise = 0.0
    sent_v: Elementwise = 0.0
    """``V_sent(k)``: ``Ts sum_{j<k} r_j`` of the shares ``r = a_e + a_vd`` sent so far [m/s]."""
    sent_p: Elementwise = 0.0
    """``P_sent(k)``, the zero-order-hold double integral [m]."""
    w_v_hat: Elementwise = 0.0
    """``Q w_v``: estimated velocity the master is still to gain [m/s]."""
    w_p_hat: Elementwise = 0.0
    """``Q w_p`` [m]."""


@dataclass
class CdobState:
    master: MasterSide
    slave: SlaveSide

    @classmethod
    def zero(cls) -> CdobState:
        return cls(MasterSide(), SlaveSide())


Shares = tuple[Elementwise, Elementwise, Elementwise, Elementwise, Elementwise]
"""The downlink packet of send step ``j``: ``(c(f_e_hat), a_vd, V_sent(j+1), P_sent(j+1), t_{j+1})``, the
integrals including this share (they are echoed once the master's state shows it)."""


REPORT_LENGTH = 7
"""Fields of :func:`master_report`'s packet."""


def cross_share(p: Any, force: Elementwise) -> Elementwise:
    """A device's external force in the sum-mode law, ``(F_vs_cmd/2 + f) / Mv``, for both devices."""
    return (0.5 * p.sum_force_command + force) / p.virtual_mass


def local_damping(p: Any, v: Elementwise) -> Elementwise:
    """``B_c v / Mv``: the damping each device gets from its own velocity only, never across the link."""
    return p.cdob_damping * v / p.virtual_mass


def master_observe(p: Any, m: MasterSide, v_m: Elementwise, applied_m: Elementwise,
                   sensed_hand: Elementwise = None) -> tuple[MasterSide, Elementwise, Elementwise]:
    """The master's DOB and RFOB at ``t_k`` from its own state; returns ``(side, F_dis_m, f_h_hat)``.

    ``f_h_hat`` is the RFOB's estimate of the hand force (``f``-convention), or the sensed one with
    ``force_sensing: sensor``.
    """
    jn, dn, ts = 0.5 * p.modal_nominal_mass, 0.5 * p.modal_nominal_damping, p.ts
    z_dis, dis = observer_update(m.z_dis, applied_m, v_m, p.observer_cutoff, jn, ts)
    z_ext, ext = observer_update(m.z_ext, applied_m, v_m, p.reaction_observer_cutoff, jn, ts, dn)
    hand = sensed_hand if p.force_sensing == 'sensor' and sensed_hand is not None else -ext
    return MasterSide(z_dis, z_ext, m.held), dis, hand


def received_shares(held: Any, like: Elementwise) -> Shares:
    """The downlink's packet; before the first arrival it holds a plain 0: nothing sent, stamp 0."""
    if isinstance(held, tuple):
        return held
    zero = 0.0 * like
    return zero, zero, zero, zero, zero


def master_force(p: Any, v_m: Elementwise, dis_m: Elementwise, hand: Elementwise, shares: Shares
                 ) -> tuple[Elementwise, Elementwise]:
    """``F_m = J_n (c(f_h_hat) - B_c v_m/Mv + c(f_e_hat) + a_vd) + F_dis_m`` from the shares that arrived,
    saturated at ``force_limit``; returns ``(F_m, F_m before saturation)``."""
    jn, lim = 0.5 * p.modal_nominal_mass, p.force_limit
    a_e, a_vd = shares[0], shares[1]
    ref = jn * (cross_share(p, hand) - local_damping(p, v_m) + a_e + a_vd) + dis_m
    return clip(ref, -lim, lim), ref


def master_report(x_m: Elementwise, v_m: Elementwise, hand: Elementwise, shares: Shares
                  ) -> tuple[Elementwise, ...]:
    """The uplink packet at ``t_k``: the master's state and hand force, and the echo of the share applied
    over the previous period (the newest one its state shows): its integrals, stamp and value ``r_j``."""
    return x_m, v_m, hand, shares[2], shares[3], shares[4], shares[0] + shares[1]


def network_disturbance(s: SlaveSide, report: tuple[Elementwise, ...], t_k: Elementwise, beta: Elementwise = 0.0
                        ) -> tuple[Elementwise, Elementwise]:
    """The network disturbance ``(w_v, w_p)`` at ``t_k`` from the report held.

    It is the motion the master still makes under the shares sent after the echoed step ``j`` (its state
    shows shares up to ``j``; ``H = t_k - t_{j+1}``), its velocity held and its acceleration changed by
    what the newer shares differ from ``r_j``, through the master's nominal model ``1/(s (s + beta))``
    (``beta = B_c/Mv``, its own damping; :func:`damped_terms` over ``H``: ``e``, ``phi1``, ``phi2``)::

        w_v = V_sent(k) - e V_sent(j+1) - r_j phi1
        w_p = P_sent(k) - P_sent(j+1) - V_sent(j+1) phi1 - r_j phi2 + v_m H

    (``beta = 0``: ``e = 1``, ``phi1 = H``, ``phi2 = H^2/2``, the double integrator).
    """
    _, v_mr, _, echo_v, echo_p, echo_t, r_j = report
    h = t_k - echo_t
    e, phi1, phi2 = damped_terms(beta, h)
    w_v = s.sent_v - e * echo_v - r_j * phi1
    w_p = s.sent_p - echo_p - echo_v * phi1 - r_j * phi2 + v_mr * h
    return w_v, w_p


@dataclass
class SlaveStep:
    """The slave side's result at ``t_k``."""

    force: Elementwise
    reference: Elementwise
    """``F_s`` before saturation [N]."""
    shares: Shares
    """Sent to the master."""
    x_m_hat: Elementwise
    v_m_hat: Elementwise
    disturbance: Elementwise
    """``F_dis_s`` [N]."""
    environment_force: Elementwise
    """``f_e_hat`` [N]."""
    accel_sum: Elementwise
    accel_diff: Elementwise


def slave_step(p: Any, s: SlaveSide, k: int, report: tuple[Elementwise, ...], x_s: Elementwise,
               v_s: Elementwise, applied_s: Elementwise, sensed_env: Elementwise = None
               ) -> tuple[SlaveSide, SlaveStep]:
    """The slave side at ``t_k``: its observers, the CDOB on the received master report, the modal laws.

    ``report`` is the uplink packet held at ``t_k`` (:func:`master_report` of some earlier step).
    """
    jn, dn, ts, lim = 0.5 * p.modal_nominal_mass, 0.5 * p.modal_nominal_damping, p.ts, p.force_limit
    if len(report) != REPORT_LENGTH:  # another variant's packet in flight after a run-time switch
        report = (report[0], report[1], 0.0 * x_s, s.sent_v, s.sent_p, k * ts + 0.0 * x_s, 0.0 * x_s)
    x_mr, v_mr = report[0], report[1]
    z_dis, dis = observer_update(s.z_dis, applied_s, v_s, p.observer_cutoff, jn, ts)
    z_ext, ext = observer_update(s.z_ext, applied_s, v_s, p.reaction_observer_cutoff, jn, ts, dn)
    env = sensed_env if p.force_sensing == 'sensor' and sensed_env is not None else -ext
    t_k = k * ts
    beta = p.cdob_damping / p.virtual_mass
    w_v, w_p = network_disturbance(s, report, t_k, beta)
    w_v_hat = lowpass(s.w_v_hat, w_v, p.cdob_cutoff, ts)
    w_p_hat = lowpass(s.w_p_hat, w_p, p.cdob_cutoff, ts)
    x_m_hat, v_m_hat = x_mr + w_p_hat, v_mr + w_v_hat
    _, x_vd = to_modes2(x_m_hat, x_s)
    _, v_vd = to_modes2(v_m_hat, v_s)
    a_vd = p.cdob_kp * (p.difference_position_command - x_vd) - p.cdob_kv * v_vd
    a_env = cross_share(p, env)
    a_hand = cross_share(p, report[2])
    ref = jn * (a_hand + a_env - local_damping(p, v_s) - a_vd) + dis
    sent_p, sent_v = integrate(s.sent_p, s.sent_v, a_env + a_vd, ts, beta)
    shares = (a_env, a_vd, sent_v, sent_p, (k + 1) * ts + 0.0 * x_s)
    new = SlaveSide(z_dis, z_ext, sent_v, sent_p, w_v_hat, w_p_hat)
    return new, SlaveStep(clip(ref, -lim, lim), ref, shares, x_m_hat, v_m_hat, dis, env, a_hand + a_env, a_vd)
