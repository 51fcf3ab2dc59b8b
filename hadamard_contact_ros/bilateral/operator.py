"""The operator: a hand impedance around a target motion (docs/design.md, "Operator and wall").

``f_h = Kh (x_hd - x_m) + Bh (x_hd' - x_m')`` is the force the hand applies to the master along +x.
Targets: a minimum-jerk push ``x_hd = A s(tau)``, ``s = 10 tau^3 - 15 tau^4 + 6 tau^5``, held and returned
(the default experiment); a step; a sine ``A sin(2 pi f (t - t0))`` from ``t0``; or hold at 0.
"""

from __future__ import annotations

import math

from hadamard_contact_ros.bilateral.params import OperatorParams
from hadamard_contact_ros.core.elementwise import Elementwise


def _min_jerk(t: float, t0: float, duration: float) -> tuple[float, float]:
    """Normalized minimum-jerk position ``s`` and its time derivative at ``t``."""
    tau = (t - t0) / duration
    if tau <= 0.0:
        return 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0
    s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
    ds = 30.0 * tau**2 * (1.0 - tau) ** 2 / duration
    return s, ds


def target(p: OperatorParams, t: float) -> tuple[float, float]:
    """The hand's target position and velocity ``(x_hd, x_hd')`` at time ``t``."""
    if p.profile == 'minimum_jerk':
        s1, ds1 = _min_jerk(t, p.push_start, p.push_duration)
        s2, ds2 = _min_jerk(t, p.return_start, p.return_duration)
        return p.amplitude * (s1 - s2), p.amplitude * (ds1 - ds2)
    if p.profile == 'step':
        return (p.amplitude, 0.0) if t >= p.push_start else (0.0, 0.0)
    if p.profile == 'sine':
        if t < p.push_start:
            return 0.0, 0.0
        w = 2.0 * math.pi * p.frequency
        ph = w * (t - p.push_start)
        return p.amplitude * math.sin(ph), p.amplitude * w * math.cos(ph)
    return 0.0, 0.0


def hand_force(p: OperatorParams, t: float, x_m: Elementwise, v_m: Elementwise) -> Elementwise:
    """``f_h`` [N] on the master at time ``t`` given its position and velocity."""
    xd, vd = target(p, t)
    return p.stiffness * (xd - x_m) + p.damping * (vd - v_m)
