"""Geometry of the rectangular paddle foot and its Hadamard modes (paper eq. (20); docs/design.md, "Paddle foot").

Corner order: 1 FL ``(+a,+b)``, 2 FR ``(+a,-b)``, 3 RL ``(-a,+b)``, 4 RR ``(-a,-b)`` (x forward, y left).
With Sylvester ``H4`` (rows ``[1,1,1,1]``, ``[1,-1,1,-1]``, ``[1,1,-1,-1]``, ``[1,-1,-1,1]``):

* gap (or height) modes ``(1/4) H4 g``: up-down (mean), left-right slope (left minus right, i.e. roll),
  incline-decline (front minus rear, i.e. pitch), non-flatness (diagonal difference, twist);
* force modes ``H4 f``: total vertical force, roll moment / b, (minus) pitch moment / a, twist.

Foot pose ``q = (z, phi, theta)`` (heave, roll about +x, pitch about +y), small angles:
``z_i = z + y_i phi - x_i theta`` (:func:`corner_heights`). In modal coordinates the three rigid modes are
``x_v = S q`` with ``S = diag(1, b, -a)``: ``(1/4) H4 z_corner = (z, b phi, -a theta, 0)``; the fourth
(twist) is identically zero, so the non-flatness of the gaps is the environment's alone:
``g_nf = -(1/4) H4[3] h``. Virtual work ``F_v . x_v' = f . z_corner'`` gives the generalized forces
``Q = S F_v[:3]`` (heave force, roll torque, pitch torque) and modal masses ``(m, I_roll/b^2, I_pitch/a^2)``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hadamard_contact_ros.core.hadamard import forces_to_modes, sylvester, to_modes

GAP_MODE_NAMES = ('up_down', 'left_right', 'incline_decline', 'non_flatness')
FORCE_MODE_NAMES = ('total', 'roll', 'pitch', 'twist')
JOINT_NAMES = ('heave', 'roll', 'pitch')
CORNER_NAMES = ('FL', 'FR', 'RL', 'RR')

H4 = sylvester(4)
TWIST_SIGNS = H4[3]


def corners(a: float, b: float) -> NDArray[np.float64]:
    """Corner positions in the sole frame, shape (4, 2): rows (x_i, y_i) in the order FL, FR, RL, RR."""
    return np.array([[a, b], [a, -b], [-a, b], [-a, -b]], dtype=float)


def pose_jacobian(a: float, b: float) -> NDArray[np.float64]:
    """``d z_corner / d q``, shape (4, 3): rows ``[1, y_i, -x_i]``. Also ``Q = J^T f``."""
    c = corners(a, b)
    return np.column_stack([np.ones(4), c[:, 1], -c[:, 0]])


def corner_heights(q: ArrayLike, a: float, b: float) -> NDArray[np.float64]:
    """Small-angle corner heights ``z_i = z + y_i phi - x_i theta`` of pose(s) ``q`` (..., 3) -> (..., 4)."""
    out: NDArray[np.float64] = np.asarray(q, dtype=np.float64) @ pose_jacobian(a, b).T
    return out


def corner_heights_exact(q: ArrayLike, a: float, b: float) -> NDArray[np.float64]:
    """Corner heights for the finite rotation ``R = R_y(theta) R_x(phi)``:
    ``z_i = z - x_i sin(theta) + y_i cos(theta) sin(phi)``. Affine in (x_i, y_i), so also twist-free."""
    pose = np.asarray(q, dtype=np.float64)
    c = corners(a, b)
    z, phi, th = pose[..., 0:1], pose[..., 1:2], pose[..., 2:3]
    out: NDArray[np.float64] = z - c[:, 0] * np.sin(th) + c[:, 1] * np.cos(th) * np.sin(phi)
    return out


def modal_scale(a: float, b: float) -> NDArray[np.float64]:
    """Diagonal of ``S``: pose ``q`` to rigid modal coordinates ``x_v = S q`` (metres of corner height)."""
    return np.array([1.0, b, -a])


def modal_masses(mass: float, roll_inertia: float, pitch_inertia: float, a: float,
                 b: float) -> NDArray[np.float64]:
    """Modal masses of the rigid modes, ``(m, I_roll / b^2, I_pitch / a^2)`` (kinetic energy preserved)."""
    return np.array([mass, roll_inertia / b**2, pitch_inertia / a**2])


def gap_modes(g: ArrayLike) -> NDArray[np.float64]:
    """Eq. (20): ``(1/4) H4 g`` -> (up_down, left_right, incline_decline, non_flatness)."""
    return to_modes(g)


def force_modes(f: ArrayLike) -> NDArray[np.float64]:
    """``H4 f`` -> (total, roll moment / b, -pitch moment / a, twist)."""
    return forces_to_modes(f)


def twist(heights: ArrayLike) -> NDArray[np.float64]:
    """Non-flatness mode ``(1/4) H4[3] h`` of four corner heights (..., 4)."""
    out: NDArray[np.float64] = np.asarray(heights, dtype=np.float64) @ TWIST_SIGNS / 4.0
    return out


def generalized_forces(f: ArrayLike, a: float, b: float) -> NDArray[np.float64]:
    """Corner forces (..., 4) to ``Q = J^T f`` = (vertical force, roll torque, pitch torque) (..., 3)."""
    return np.asarray(f, dtype=float) @ pose_jacobian(a, b)


def modal_to_command(f_v: ArrayLike, a: float, b: float) -> NDArray[np.float64]:
    """Rigid modal forces (..., 3) to actuator commands ``Q = S F_v`` (heave N, roll N m, pitch N m)."""
    return np.asarray(f_v, dtype=float) * modal_scale(a, b)


def command_to_modal(u: ArrayLike, a: float, b: float) -> NDArray[np.float64]:
    """Inverse of :func:`modal_to_command`."""
    return np.asarray(u, dtype=float) / modal_scale(a, b)


def cop(f: ArrayLike) -> NDArray[np.float64]:
    """Normalized centre of pressure from corner forces (..., 4): ``(cop_x / a, cop_y / b)``.

    ``cop_x = sum x_i f_i / sum f = a F_id / F_total`` (front minus rear), ``cop_y / b = F_lr / F_total``.
    NaN where the total force is not positive. The sole's edge is at 1.0.
    """
    fm = force_modes(f)
    tot = fm[..., 0]
    with np.errstate(invalid='ignore', divide='ignore'):
        cx = np.where(tot > 0, fm[..., 2] / np.where(tot > 0, tot, 1.0), np.nan)
        cy = np.where(tot > 0, fm[..., 1] / np.where(tot > 0, tot, 1.0), np.nan)
    return np.stack([cx, cy], axis=-1)


def cop_excursion(f: ArrayLike) -> NDArray[np.float64]:
    """``max(|cop_x| / a, |cop_y| / b)``: 0 at the sole centre, 1.0 at its edge (NaN when unloaded)."""
    c = cop(f)
    out: NDArray[np.float64] = np.max(np.abs(c), axis=-1)
    return out
