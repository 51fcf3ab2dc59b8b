"""Disturbance and reaction force observers (eqs. (6)-(12)) in a sampled plant loop.

The loop: a plant from :mod:`core.plant` (exact ZOH, integrated in ``SUB`` substeps so that a time-varying
disturbance acts continuously inside the period), the actuator force ``F`` held over each control period,
and the observer at ``t_k`` fed the velocity at ``t_k`` and the force applied over ``[t_{k-1}, t_k)``.

Closed forms used (D = 0, J = J_n, so ``v_k - v_{k-1} = Ts/J (F_{k-1} - dbar_{k-1})`` with ``dbar`` the
mean disturbance over the period): substituting into the backward-Euler observer gives

    est_k = (est_{k-1} + g Ts dbar_{k-1}) / (1 + g Ts),    est_0 = 0,

i.e. ``Q(s) = g/(s+g)`` with its pole ``e^{-g Ts}`` mapped to ``1/(1 + g Ts)``, acting on the disturbance
delayed by the sample. Independent of ``F``: the control law does not matter on a nominal plant.
"""

import math

import numpy as np
import pytest

from hadamard_contact_ros.core.observer import observer_update
from hadamard_contact_ros.core.plant import LinearActuatorModel

G = 600.0  # observer cutoff g [rad/s] (Table I)
TS = 1e-3
J = 0.5
SUB = 20


def run_loop(disturbance, steps, *, ts=TS, mass=J, damping=0.0, nominal_damping=0.0, control='regulator',
             seed=0):
    """Returns ``t_k``, the observer estimates at ``t_k`` and the velocities at ``t_k``.

    ``disturbance(t)`` is ``F_dis`` in ``J x'' + D x' = F - F_dis`` (the plant gets ``u = F - F_dis``).
    """
    fine = LinearActuatorModel(mass=mass, damping=damping, ts=ts / SUB, integrator='exact')
    rng = np.random.default_rng(seed)
    x = v = z = applied = 0.0
    est = np.zeros(steps)
    vel = np.zeros(steps)
    for k in range(steps):
        z, e = observer_update(z, applied, v, G, mass, ts, nominal_damping)
        est[k], vel[k] = e, v
        if control == 'regulator':  # the DOB-compensated loop: F = J_n a_ref + est
            force = mass * (-900.0 * x - 60.0 * v) + e
        elif control == 'random':
            force = float(rng.normal(0.0, 5.0))
        else:
            force = float(control)
        h = ts / SUB
        for i in range(SUB):
            x, v = fine.step(x, v, force - disturbance(k * ts + (i + 0.5) * h))
        applied = force
    return np.arange(steps) * ts, est, vel


def backward_euler_gap(ts, steps=200):
    """max_k |(1 + g Ts)^-k - e^{-g k Ts}|: the whole step-response error of the discretized Q."""
    k = np.arange(steps)
    return float(np.max(np.abs((1.0 + G * ts) ** -k - np.exp(-G * k * ts))))


@pytest.mark.parametrize('control', ['regulator', 'random'])
@pytest.mark.parametrize('ts', [1e-3, 1e-4])
def test_dob_constant_disturbance_first_order_error(ts, control):
    d = 3.0
    steps = int(round(0.05 / ts))
    t, est, _ = run_loop(lambda t: d, steps, ts=ts, control=control)
    # Exactly the discrete first-order response of the backward-Euler Q(s):
    np.testing.assert_allclose(est, d * (1.0 - (1.0 + G * ts) ** -np.arange(steps)), rtol=0, atol=1e-9 * d)
    # Against the continuous Q(s): est = d (1 - e^{-g t}) up to the backward-Euler pole mapping, whose
    # worst gap is 0.089 d at g Ts = 0.6 (first sample: e^{-0.6} = 0.549 vs 1/1.6 = 0.625) and 0.011 d at
    # g Ts = 0.06 (Ts = 0.1 ms): first order in g Ts, about 0.18 g Ts. The tolerance is that gap, under
    # 0.2 g Ts (12 % of d at Ts = 1 ms).
    gap = backward_euler_gap(ts)
    assert gap < 0.2 * G * ts
    err = est - d * (1.0 - np.exp(-G * t))
    assert np.max(np.abs(err)) <= gap * d + 1e-9
    # ... and it converges: the error of Q decays with its time constant (within 1e-3 d after 12/g = 20 ms).
    assert np.all(np.abs(est[t >= 0.02] - d) < 1e-3 * d)


@pytest.mark.parametrize('ts', [1e-3, 1e-4])
def test_dob_ramp_disturbance_steady_lag(ts):
    r = 100.0  # N/s
    steps = int(round(0.06 / ts))
    t, est, _ = run_loop(lambda t: r * t, steps, ts=ts)
    lag = r * t - est
    settled = lag[t >= 0.04]
    # Continuous Q(s) lags a ramp by r/g. The sampled observer sees the disturbance's mean over the previous
    # period, d(t_k - Ts/2): half a sample more. Solving the recursion above for est_k = r (k - c) Ts gives
    # c = 1/(g Ts) + 1/2, i.e. a steady lag of exactly r (1/g + Ts/2).
    np.testing.assert_allclose(settled, r * (1.0 / G + ts / 2.0), rtol=1e-6)
    assert np.all(np.abs(settled - r / G) <= r * ts / 2.0 * (1 + 1e-6))
    assert np.all(np.abs(settled - r / G) / (r / G) < (0.31 if ts == 1e-3 else 0.031))


def test_rfob_removes_the_known_viscous_term():
    """With J = J_n and the plant's D known, the RFOB estimates F_ext, the DOB F_ext + D v."""
    d_visc = 5.0  # a large viscosity, so that D v is several newtons
    f_ext = 2.0
    push = 5.0  # constant actuator force: v -> (push - f_ext)/D = 0.6 m/s, time constant J/D = 0.1 s
    steps = 1000
    t, rfob, v = run_loop(lambda t: f_ext, steps, damping=d_visc, nominal_damping=d_visc, control=push)
    _, dob, v2 = run_loop(lambda t: f_ext, steps, damping=d_visc, nominal_damping=0.0, control=push)
    np.testing.assert_array_equal(v, v2)
    assert v[-1] == pytest.approx((push - f_ext) / d_visc, rel=1e-3)
    # RFOB: in continuous time F - J s v - D v = F_ext exactly, so only discretization remains: the
    # observer takes D v at t_k instead of its mean over the period, D |a| Ts/2 <= 5 * 6 * 0.5e-3 = 0.015 N.
    assert np.all(np.abs(rfob[t >= 0.02] - f_ext) < 0.02)
    assert rfob[-1] == pytest.approx(f_ext, abs=1e-6)
    # DOB: the viscous force is part of its disturbance, and Q lags its rise D a by D a (1/g + Ts/2) <=
    # 5 * 6 * (1/600 + 0.5e-3) = 0.065 N (the ramp lag of the test above).
    assert np.all(np.abs(dob[t >= 0.02] - (f_ext + d_visc * v[t >= 0.02])) < 0.07)
    assert dob[-1] == pytest.approx(f_ext + d_visc * v[-1], abs=1e-5)  # a(1 s) = 6 e^-10 m/s^2 still lags
    assert dob[-1] - rfob[-1] == pytest.approx(push - f_ext, rel=1e-3)  # D v = 3 N apart


def test_observer_update_elementwise_on_arrays():
    z = np.array([0.0, 1.0, -2.0])
    f = np.array([1.0, 0.5, 3.0])
    v = np.array([0.1, -0.2, 0.0])
    z1, e1 = observer_update(z, f, v, G, J, TS, 0.3)
    for i in range(3):
        zi, ei = observer_update(float(z[i]), float(f[i]), float(v[i]), G, J, TS, 0.3)
        assert z1[i] == pytest.approx(zi) and e1[i] == pytest.approx(ei)
    # The written formula: z_k = (z_{k-1} + g Ts (F + (g J - D) v)) / (1 + g Ts), est = z - g J v.
    zi = (1.0 + G * TS * (0.5 + (G * J - 0.3) * -0.2)) / (1.0 + G * TS)
    assert z1[1] == pytest.approx(zi, rel=1e-14) and e1[1] == pytest.approx(zi - G * J * -0.2, rel=1e-14)
    assert math.isfinite(e1.sum())
