"""The slave's environment: a unilateral spring-damper wall.

With penetration ``d = x_s - x_w``, the wall pushes back with ``f_e = -max(0, Ke d + Be x_s')`` while
``d > 0`` and is 0 otherwise: it never pulls, also when the slave withdraws faster than the spring
relaxes (the damper alone would pull there).
"""

from __future__ import annotations

from hadamard_contact_ros.bilateral.params import WallParams
from hadamard_contact_ros.core.elementwise import Elementwise, positive_part, where


def wall_force(p: WallParams, x_s: Elementwise, v_s: Elementwise) -> Elementwise:
    """``f_e`` [N] on the slave along +x (<= 0)."""
    if not p.enabled:
        return 0.0 * x_s
    d = x_s - p.position
    push = positive_part(p.stiffness * d + p.damping * v_s)
    return where(d > 0.0, -push, 0.0 * x_s)
