"""The rigid paddle foot plant: heave, roll, pitch on the unknown ground (DESIGN.md section 2).

One foot, small angles, pose ``q = (z, phi, theta)``:

    m z''          = F_heave - m gravity + sum_i f_i
    I_roll phi''   = tau_roll  + sum_i  y_i f_i
    I_pitch theta'' = tau_pitch - sum_i x_i f_i      (i.e. M q'' = u + J^T f + gravity)

with ``f_i`` the unilateral spring-damper ground (:mod:`hadamard_contact_ros.foot.ground`) acting on the
gaps ``g_i = z_i - h_i``. The command ``u = (F_heave, tau_roll, tau_pitch)`` (the leg's force on the foot,
positive up, and the ankle torques) is clipped to the actuator limits and held over the control period,
which is integrated by ``substeps`` classic RK4 steps (0.1 ms by default). The body is carried
kinematically: the leg load reaches the ground only through the heave command, and the foot's horizontal
position is the walking pattern's (no slip). The ground heights under the corners are evaluated at
``t_k`` and ``t_{k+1}`` (the foot moves horizontally in swing) and interpolated linearly in between, so
the ground's own vertical rate enters the damper.

The plant is deterministic and its state explicit (:class:`FootState`): a lockstep graph that calls
``measure`` and ``step`` in the same order reproduces :func:`~hadamard_contact_ros.foot.simulate.simulate`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hadamard_contact_ros.foot.geometry import corners, pose_jacobian
from hadamard_contact_ros.foot.ground import corner_forces
from hadamard_contact_ros.foot.params import FootPlantParams, GroundParams
from hadamard_contact_ros.foot.terrain import Terrain
from hadamard_contact_ros.foot.walking import WalkingPattern


@dataclass(frozen=True)
class FootState:
    """Plant state at step ``k`` (time ``k Ts``): pose ``q = (z, phi, theta)`` and its rate."""

    k: int
    q: NDArray[np.float64]
    qd: NDArray[np.float64]


@dataclass(frozen=True)
class FootMeasurement:
    """What the plant publishes for step ``k``: joint states, corner gaps and corner forces."""

    k: int
    t: float
    q: NDArray[np.float64]        # heave [m], roll [rad], pitch [rad]
    qd: NDArray[np.float64]       # their rates
    gaps: NDArray[np.float64]     # corner gap sensors g_i = z_i - h_i, clipped to the sensor range [m]
    forces: NDArray[np.float64]   # corner forces f_i >= 0 [N]


class FootPlant:
    """Foot ``foot`` (0 left, 1 right) of the walk, on its own lane of the terrain."""

    def __init__(self, foot: int, params: FootPlantParams, ground: GroundParams, terrain: Terrain,
                 pattern: WalkingPattern) -> None:
        self.foot = foot
        self.p = params
        self.ground = ground
        self.terrain = terrain
        self.pattern = pattern
        self.ts = params.control_period
        self.corner_xy = corners(params.half_length, params.half_width)
        self.jac = pose_jacobian(params.half_length, params.half_width)
        self.jac_t = self.jac.T.copy()
        self.inv_mass = 1.0 / np.array([params.foot_mass, params.roll_inertia, params.pitch_inertia])
        self.gravity_force = np.array([-params.foot_mass * params.gravity, 0.0, 0.0])
        self.limits = np.array([params.heave_force_limit, params.roll_torque_limit, params.pitch_torque_limit])

    # --- states -----------------------------------------------------------------------------------
    def rest_state(self, load: float, k: int = 0) -> FootState:
        """Static equilibrium on the (flat) initial foothold carrying ``load`` plus the foot's weight."""
        h = self.ground_heights(k * self.ts)
        z = float(np.mean(h)) - (load + self.p.foot_mass * self.p.gravity) / (4.0 * self.ground.stiffness)
        return FootState(k, np.array([z, 0.0, 0.0]), np.zeros(3))

    def ground_heights(self, t: float) -> NDArray[np.float64]:
        """True ground height under the four corners at ``t`` (plant side; the controller never sees it)."""
        return self.terrain.corner_heights(self.foot, self.pattern.foot_x(self.foot, t),
                                           self.terrain.lane_y[self.foot], self.corner_xy)

    def _ground_segment(self, k: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        h0 = self.ground_heights(k * self.ts)
        h1 = self.ground_heights((k + 1) * self.ts)
        return h0, (h1 - h0) / self.ts

    # --- outputs ----------------------------------------------------------------------------------
    def contact_forces(self, q: NDArray[np.float64], qd: NDArray[np.float64], h: NDArray[np.float64],
                       hd: NDArray[np.float64]) -> NDArray[np.float64]:
        g = self.jac @ q - h
        gd = self.jac @ qd - hd
        return corner_forces(g, gd, self.ground.stiffness, self.ground.damping)

    def measure(self, state: FootState) -> FootMeasurement:
        h, hd = self._ground_segment(state.k)
        gaps = self.jac @ state.q - h
        f = self.contact_forces(state.q, state.qd, h, hd)
        return FootMeasurement(state.k, state.k * self.ts, state.q.copy(), state.qd.copy(),
                               np.minimum(gaps, self.p.gap_sensor_range), f)

    # --- dynamics ---------------------------------------------------------------------------------
    def clip_command(self, command: ArrayLike) -> NDArray[np.float64]:
        return np.clip(np.asarray(command, dtype=float), -self.limits, self.limits)

    def step(self, state: FootState, command: ArrayLike) -> FootState:
        """Advance one control period from ``state`` with ``command`` (3,) held: state at ``k + 1``."""
        u = self.clip_command(command) + self.gravity_force
        h0, hd = self._ground_segment(state.k)
        n = self.p.substeps
        dt = self.ts / n
        jac, jac_t, inv_m = self.jac, self.jac_t, self.inv_mass
        kg, bg = self.ground.stiffness, self.ground.damping

        def acc(q: NDArray[np.float64], qd: NDArray[np.float64], tau: float) -> NDArray[np.float64]:
            g = jac @ q - (h0 + tau * hd)
            f = -kg * g - bg * (jac @ qd - hd)
            f = np.where(g < 0.0, np.maximum(f, 0.0), 0.0)
            return (u + jac_t @ f) * inv_m

        q, qd = state.q.copy(), state.qd.copy()
        for i in range(n):
            tau = i * dt
            a1 = acc(q, qd, tau)
            q2, v2 = q + 0.5 * dt * qd, qd + 0.5 * dt * a1
            a2 = acc(q2, v2, tau + 0.5 * dt)
            q3, v3 = q + 0.5 * dt * v2, qd + 0.5 * dt * a2
            a3 = acc(q3, v3, tau + 0.5 * dt)
            q4, v4 = q + dt * v3, qd + dt * a3
            a4 = acc(q4, v4, tau + dt)
            q = q + dt / 6.0 * (qd + 2.0 * v2 + 2.0 * v3 + v4)
            qd = qd + dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        return FootState(state.k + 1, q, qd)
