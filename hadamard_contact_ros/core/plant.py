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

import math
from dataclasses import dataclass, field

import numpy as np

from hadamard_contact_ros.core.elementwise import Elementwise


def zoh_transition(mass: float, damping: float, ts: float) -> tuple[float, float, float, float, float, float]:
    """``exp(A Ts)`` and ``int_0^Ts exp(A s) ds B`` of ``J x'' + D x' = u`` in closed form.

    With ``c = D/J`` and ``d = 1 - e^{-c Ts}`` (``expm1``): ``Phi = [[1, d/c], [0, 1 - d]]``,
    ``Gamma = [(Ts - d/c)/D, d/(c J)]``; ``Ts - d/c`` by its series for small ``c Ts`` (no cancellation);
    ``D = 0``: ``Phi = [[1, Ts], [0, 1]]``, ``Gamma = [Ts^2/(2J), Ts/J]``. Equal to the matrix exponential
    to rounding (test/unit/test_plant.py), without scipy (25 MB of resident memory in every plant process).
    """
    if damping == 0.0:
        return 1.0, ts, 0.0, 1.0, ts * ts / (2.0 * mass), ts / mass
    c = damping / mass
    a = c * ts
    d = -math.expm1(-a)
    if a < 1e-2:
        inner = 1 / 120 - a * (1 / 720 - a * (1 / 5040 - a / 40320))
        rest = ts * a * (1 / 2 - a * (1 / 6 - a * (1 / 24 - a * inner)))
    else:
        rest = ts - d / c
    return 1.0, d / c, 0.0, math.exp(-a), rest / damping, d / (c * mass)


@dataclass(frozen=True)
class LinearActuatorModel:
    """Precomputed one-period transition of ``J x'' + D x' = u``."""

    mass: float
    damping: float
    ts: float
    integrator: str = 'exact'
    substeps: int = 10
    _c: tuple[float, float, float, float, float, float] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        a = np.array([[0.0, 1.0], [0.0, -self.damping / self.mass]])
        b = np.array([0.0, 1.0 / self.mass])
        if self.integrator == 'exact':
            object.__setattr__(self, '_c', zoh_transition(self.mass, self.damping, self.ts))
            return
        if self.integrator == 'rk4':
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
        object.__setattr__(self, '_c', (float(phi[0, 0]), float(phi[0, 1]), float(phi[1, 0]), float(phi[1, 1]),
                                        float(gamma[0]), float(gamma[1])))

    @property
    def coefficients(self) -> tuple[float, float, float, float, float, float]:
        """``(Phi_00, Phi_01, Phi_10, Phi_11, Gamma_0, Gamma_1)`` of one period."""
        return self._c

    def step(self, x: Elementwise, v: Elementwise, u: Elementwise) -> tuple[Elementwise, Elementwise]:
        """State after one period with ``u`` held; floats or arrays."""
        p00, p01, p10, p11, g0, g1 = self._c
        return p00 * x + p01 * v + g0 * u, p10 * x + p11 * v + g1 * u
