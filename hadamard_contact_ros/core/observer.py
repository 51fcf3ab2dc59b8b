"""Disturbance and reaction force observers in pseudo-derivative form (eqs. (6)-(12)).

For a nominal plant ``J_n x'' = F - F_dis`` the disturbance observer estimates
``F_dis_hat = Q(s) (F - J_n s v)``, ``Q(s) = g/(s + g)``, without differentiating the velocity:
``Q(s) J_n s v = g J_n v - Q(s) g J_n v``, hence

    z = Q(s) [F + g J_n v],    F_dis_hat = z - g J_n v.

The reaction force observer (RFOB) is the same with the known viscous term removed,
``F_ext_hat = Q_r(s) (F - J_n s v - D_n v)``, i.e. ``z = Q_r[F + (g J_n - D_n) v]``.

Discretization: the low-pass by backward Euler, ``z_k = (z_{k-1} + g Ts u_k)/(1 + g Ts)``; unconditionally
stable, and unlike Tustin it keeps its damping near ``g Ts = 1-2``. ``F`` is the force actually applied over
the previous sample (held by the plant over ``[t_{k-1}, t_k)``), ``v`` the velocity measured at ``t_k``.
"""

from __future__ import annotations

from hadamard_contact_ros.core.elementwise import Elementwise


def observer_update(z_prev: Elementwise, force_prev: Elementwise, velocity: Elementwise, cutoff: Elementwise,
                    nominal_mass: Elementwise, ts: float, nominal_damping: Elementwise = 0.0
                    ) -> tuple[Elementwise, Elementwise]:
    """One sample of the observer; returns ``(z_k, estimate_k)``.

    ``cutoff`` is ``g`` [rad/s], ``nominal_mass`` ``J_n`` [kg], ``nominal_damping`` ``D_n`` [N s/m]
    (0 for the DOB, the known viscosity for the RFOB). Works element-wise on floats or arrays.
    """
    gj = cutoff * nominal_mass
    gts = cutoff * ts
    z = (z_prev + gts * (force_prev + (gj - nominal_damping) * velocity)) / (1.0 + gts)
    return z, z - gj * velocity
