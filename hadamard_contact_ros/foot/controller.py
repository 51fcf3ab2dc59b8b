"""ICEM controller of one paddle foot: acceleration control with a DOB per rigid mode (paper section III).

In the rigid modal coordinates ``x_v = S q = (z, b phi, -a theta)`` of :mod:`~hadamard_contact_ros.foot.geometry`,
per mode ``F_v = J_n a_ref + F_dis_hat + F_ff``, the load feed-forward ``F_ff`` outside the observer and the
observer fed the command the plant reports as applied (after its limits or its watchdog), minus the
feed-forward. The situation (``SWING``, ``ALIGN``, ``STANCE``) selects each mode's control; the laws and
their reasons are in docs/design.md, "ICEM controller". The command is clipped to the controller's limits
mode by mode; the one asked for before the limits is reported (:attr:`Diagnostics.reference`). The
controller sees only the measurement and the plan, never the terrain.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from hadamard_contact_ros.core.observer import observer_update
from hadamard_contact_ros.foot.dynamics import FootMeasurement
from hadamard_contact_ros.foot.geometry import force_modes, gap_modes, modal_scale
from hadamard_contact_ros.foot.params import IcemControllerParams, WalkingParams
from hadamard_contact_ros.foot.walking import STANCE as PLAN_STANCE
from hadamard_contact_ros.foot.walking import FootPlan

# situations
SWING, ALIGN, STANCE = 0, 1, 2
SITUATION_NAMES = ('swing', 'align', 'stance')
# control of a mode
POSITION, GAP, FORCE, MEASURED = 0, 1, 2, 3
CONTROL_NAMES = ('position', 'gap', 'force', 'measured')


@dataclass(frozen=True)
class ControllerState:
    """Everything the controller of one foot carries from one step to the next."""

    dob_z: NDArray[np.float64]          # observer low-pass states (3)
    u_obs: NDArray[np.float64]          # modal command applied over the previous sample, minus feed-forward
    situation: int                      # SWING, ALIGN or STANCE
    landing: int                        # foothold the foot stands on or swings to
    t_contact: float                    # detected contact on that foothold (nan before)
    t_liftoff: float                    # last lift-off (start of the swing blend)
    liftoff_offset: NDArray[np.float64]  # modal pose minus plan at lift-off (3)
    ff_prev: NDArray[np.float64] | None = None  # modal feed-forward of the previous command (None before one)


@dataclass(frozen=True)
class Diagnostics:
    """Per-step outputs besides the command (published on ``/foot/modes`` by the node)."""

    gap_modes: NDArray[np.float64]      # (1/4) H4 g: up_down, left_right, incline_decline, non_flatness [m]
    force_modes: NDArray[np.float64]    # H4 f: total, roll, pitch, twist [N]
    control: tuple[int, int, int, int]  # control per mode (heave, roll, pitch, non-flatness)
    situation: int
    contact: bool                       # contact detected this step
    load_ref: float                     # leg load reference used [N]
    dob_estimate: NDArray[np.float64]   # F_dis_hat (3) [N]
    a_ref: NDArray[np.float64]          # modal acceleration references (3) [m/s^2]
    reference: NDArray[np.float64]      # command asked for before the limits (3) [N, N m, N m]
    saturated: bool                     # the command was cut at a limit this step


def _smoothstep(s: float) -> tuple[float, float, float]:
    """``3 s^2 - 2 s^3`` clipped to [0, 1] and its first two derivatives in ``s``."""
    if s <= 0.0:
        return 0.0, 0.0, 0.0
    if s >= 1.0:
        return 1.0, 0.0, 0.0
    return s * s * (3.0 - 2.0 * s), 6.0 * s * (1.0 - s), 6.0 - 12.0 * s


class IcemController:
    """The controller of one foot; pure: ``step`` returns a new state and never mutates its input."""

    def __init__(self, params: IcemControllerParams, walking: WalkingParams) -> None:
        """``walking`` gives the load of a full stance (body weight) and the load-transfer time."""
        self.p = params
        self.walking = walking
        self.scale = modal_scale(params.half_length, params.half_width)
        self.jn = np.array([params.heave_mass, params.roll_mass, params.pitch_mass])
        self.limits_modal = np.array([params.heave_force_limit, params.roll_torque_limit,
                                      params.pitch_torque_limit]) / np.abs(self.scale)
        self.weight = walking.body_mass * walking.gravity
        self.foot_weight = params.heave_mass * params.gravity

    # --- initial state --------------------------------------------------------------------------
    def initial_state(self, meas: FootMeasurement, plan: FootPlan) -> ControllerState:
        """Start at rest in the situation the plan implies, with the observer at the static disturbance
        (so that a foot standing still stays still: the estimate equals applied force minus feed-forward)."""
        fm = force_modes(meas.forces)
        v = self.scale * meas.qd
        stance = plan.phase == PLAN_STANCE
        ff = self._feed_forward(plan.load if stance else 0.0)
        f_static = np.array([self.foot_weight, 0.0, 0.0]) - fm[:3]
        u_obs = f_static - ff
        z = u_obs + self.p.dob_gain * self.jn * v
        x = self.scale * meas.q
        offset = x - np.array([plan.z, 0.0, 0.0])
        return ControllerState(dob_z=z, u_obs=u_obs, situation=STANCE if stance else SWING,
                               landing=plan.landing, t_contact=-math.inf if stance else math.nan,
                               t_liftoff=meas.t if not stance else -math.inf, liftoff_offset=offset)

    @staticmethod
    def _feed_forward(load: float) -> NDArray[np.float64]:
        return np.array([-load, 0.0, 0.0])

    # --- references -----------------------------------------------------------------------------
    def _swing_reference(self, st: ControllerState, plan: FootPlan, t: float
                         ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Planned modal pose, rate, acceleration, blended from the lift-off pose."""
        bl, bld, bldd = _smoothstep((t - st.t_liftoff) / self.p.swing_blend)
        tb = self.p.swing_blend
        off = st.liftoff_offset
        x = np.array([plan.z, 0.0, 0.0]) + (1.0 - bl) * off
        v = np.array([plan.vz, 0.0, 0.0]) - bld / tb * off
        a = np.array([plan.az, 0.0, 0.0]) - bldd / tb**2 * off
        return x, v, a

    def _stance_load(self, st: ControllerState, plan: FootPlan, t: float) -> float:
        """ICEM load reference: ramps in from detected contact; follows the plan when it unloads."""
        t_ds = self.walking.double_support
        ramp = self.weight * min(max((t - st.t_contact) / t_ds, 0.0), 1.0)
        if plan.phase == PLAN_STANCE and t >= plan.t_liftoff - t_ds:
            return min(ramp, plan.load)
        return ramp

    # --- one step -------------------------------------------------------------------------------
    def step(self, st: ControllerState, meas: FootMeasurement, plan: FootPlan
             ) -> tuple[ControllerState, NDArray[np.float64], Diagnostics]:
        """Command ``(F_heave [N], tau_roll [N m], tau_pitch [N m])`` for step ``k`` from step-``k`` inputs."""
        p = self.p
        t = meas.t
        x = self.scale * meas.q
        v = self.scale * meas.qd
        gm = gap_modes(meas.gaps)
        fm = force_modes(meas.forces)
        if meas.applied is not None and st.ff_prev is not None:
            u_prev = np.asarray(meas.applied, dtype=float) / self.scale - st.ff_prev   # what the plant applied
        else:
            u_prev = st.u_obs
        dob_z, f_hat = observer_update(st.dob_z, u_prev, v, p.dob_gain, self.jn, p.control_period)
        contact = bool(fm[0] > p.contact_force)

        # situation
        if plan.landing != st.landing:     # the plan moved this foot on: lift-off into the swing
            st = replace(st, situation=SWING, landing=plan.landing, t_contact=math.nan, t_liftoff=t,
                         liftoff_offset=x - np.array([plan.z, 0.0, 0.0]))
        situation = st.situation
        if not p.icem:
            situation = STANCE if plan.phase == PLAN_STANCE else SWING
            if situation == STANCE and math.isnan(st.t_contact):
                st = replace(st, t_contact=t)
        else:
            if situation == SWING and t >= plan.t_touchdown - p.align_time:
                situation = ALIGN
            if situation == ALIGN and contact:
                situation = STANCE
                st = replace(st, t_contact=t)

        a = np.zeros(3)
        ff = np.zeros(3)
        load = 0.0
        if situation == SWING:
            xr, vr, ar = self._swing_reference(st, plan, t)
            a = ar + p.kp * (xr - x) + p.kv * (vr - v)
            control = (POSITION, POSITION, POSITION, MEASURED)
        elif situation == ALIGN:
            xs, vs, as_ = self._swing_reference(st, plan, t)
            w = _smoothstep((t - (plan.t_touchdown - p.align_time)) / p.align_blend)[0]
            if np.any(meas.gaps >= p.gap_sensor_range):   # a sensor without reading: keep the plan
                w = 0.0
            ground = x - gm[:3]                   # ground's rigid modes under the sole (pose minus gap)
            # up-down gap reference: the planned height above the planned ground plus a ramp that closes
            # the gap at landing_speed at the planned touchdown and keeps closing it after
            g_ref = plan.z + p.landing_speed * (plan.t_touchdown - t)
            g_rate = plan.vz - p.landing_speed
            xg = ground + np.array([g_ref, 0.0, 0.0])
            vg = np.array([g_rate, 0.0, 0.0])
            ag = np.array([plan.az, 0.0, 0.0])
            xr = (1.0 - w) * xs + w * xg
            vr = (1.0 - w) * vs + w * vg
            vr[0] = max(vr[0], -p.max_descent_speed)
            a = (1.0 - w) * as_ + w * ag + p.kp * (xr - x) + p.kv * (vr - v)
            c = GAP if w > 0.0 else POSITION
            control = (c, c, c, MEASURED)
        elif p.icem:
            load = self._stance_load(st, plan, t)
            ff = self._feed_forward(load)
            a[0] = p.force_gain / self.jn[0] * (fm[0] - load - self.foot_weight) - p.force_damping * v[0]
            a[1:] = p.moment_gain / self.jn[1:] * fm[1:3] - p.moment_damping * v[1:]
            control = (FORCE, FORCE, FORCE, MEASURED)
        else:
            load = plan.load
            ff = self._feed_forward(load)
            sink = (load + self.foot_weight) / (4.0 * p.nominal_ground_stiffness)
            xr = np.array([plan.z - sink, 0.0, 0.0])
            a = p.kp * (xr - x) - p.kv * v
            control = (POSITION, POSITION, POSITION, MEASURED)

        f_ask = self.jn * a + f_hat + ff
        f_v = np.clip(f_ask, -self.limits_modal, self.limits_modal)
        command = f_v * self.scale
        st = replace(st, dob_z=dob_z, u_obs=f_v - ff, situation=situation, ff_prev=ff)
        diag = Diagnostics(gm, fm, control, situation, contact, load, f_hat, a, f_ask * self.scale,
                           bool(np.any(f_v != f_ask)))
        return st, command, diag
