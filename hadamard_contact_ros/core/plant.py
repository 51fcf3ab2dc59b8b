"""A 1-DOF linear actuator ``J x'' + D x' = u`` with ``u`` held over each control period.

``u`` is the sum of the actuator force and the force the outside applies (``f = -F_ext``, positive along
+x). Both are sampled at ``t_k`` and held over ``[t_k, t_k + Ts)``: the environment and the operator are
separate nodes, so the plant sees their force only at the sampling instants, exactly as a sampled-data
controller would. With ``u`` constant the exact discretization (zero-order hold) is

    [x, v]_{k+1} = Phi [x, v]_k + Gamma u_k,   Phi = exp(A Ts), Gamma = int_0^Ts exp(A s) ds B,

which is what ``integrator='exact'`` uses; ``'rk4'`` integrates the same ODE with ``substeps`` classic
Runge-Kutta steps (for comparison, and for plants with non-linear terms).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm


@dataclass(frozen=True)
class LinearActuatorModel:
    """Precomputed one-period transition of ``J x'' + D x' = u``."""

    mass: float
    damping: float
    ts: float
    integrator: str = 'exact'
    substeps: int = 10

    def __post_init__(self) -> None:
        a = np.array([[0.0, 1.0], [0.0, -self.damping / self.mass]])
        b = np.array([0.0, 1.0 / self.mass])
        if self.integrator == 'exact':
            m = np.zeros((3, 3))
            m[:2, :2] = a * self.ts
            m[:2, 2] = b * self.ts
            e = expm(m)
            phi, gamma = e[:2, :2], e[:2, 2]
        elif self.integrator == 'rk4':
            h = self.ts / self.substeps
            eye = np.eye(2)
            # RK4 on a linear ODE with constant input is the 4th-order Taylor polynomial of exp(A h).
            p = eye + a * h + (a @ a) * h**2 / 2 + (a @ a @ a) * h**3 / 6 + (a @ a @ a @ a) * h**4 / 24
            q = (eye * h + a * h**2 / 2 + (a @ a) * h**3 / 6 + (a @ a @ a) * h**4 / 24) @ b
            phi, gamma = np.eye(2), np.zeros(2)
            for _ in range(self.substeps):
                phi, gamma = p @ phi, p @ gamma + q
        else:
            raise ValueError(f"integrator must be 'exact' or 'rk4', got {self.integrator!r}")
        object.__setattr__(self, '_c', tuple(float(c) for c in
                                             (phi[0, 0], phi[0, 1], phi[1, 0], phi[1, 1], gamma[0], gamma[1])))

    def step(self, x, v, u):
        """State after one period with ``u`` held; floats or arrays."""
        p00, p01, p10, p11, g0, g1 = self._c
        return p00 * x + p01 * v + g0 * u, p10 * x + p11 * v + g1 * u
