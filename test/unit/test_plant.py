"""The sampled linear actuator ``J x'' + D x' = u`` (core/plant.py) against its analytic solution."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hadamard_contact_ros.core.plant import LinearActuatorModel


def analytic(mass, damping, x0, v0, u, t):
    """Solution of ``J x'' + D x' = u`` with constant ``u`` from ``(x0, v0)``.

    With ``a = D/J`` and the terminal velocity ``v_inf = u/D``:
    ``v(t) = v_inf + (v0 - v_inf) e^{-a t}``,
    ``x(t) = x0 + v_inf t + (v0 - v_inf) (1 - e^{-a t}) / a``;
    for ``D = 0``: ``v = v0 + u t / J``, ``x = x0 + v0 t + u t^2 / (2 J)``.
    Written with ``expm1`` and the series of ``t - (1 - e^{-at})/a`` so that small ``a t`` loses no digits.
    """
    if damping == 0.0:
        return x0 + v0 * t + u * t * t / (2.0 * mass), v0 + u * t / mass
    a = damping / mass
    decay = -math.expm1(-a * t)  # 1 - e^{-a t}
    # x = x0 + v0 decay/a + (u/D) (t - decay/a); t - decay/a = t^2 a/2 - t^3 a^2/6 + ... (use the series
    # when a t is small to avoid cancellation)
    at = a * t
    if at < 1e-3:
        rest = t * (at / 2.0 - at**2 / 6.0 + at**3 / 24.0 - at**4 / 120.0)
    else:
        rest = t - decay / a
    return x0 + v0 * decay / a + (u / damping) * rest, v0 * (1.0 - decay) + (u / mass) * t * (decay / at)


@settings(deadline=None, max_examples=100)
@given(mass=st.floats(0.05, 10.0), damping=st.one_of(st.just(0.0), st.floats(1e-6, 50.0)),
       x0=st.floats(-1.0, 1.0), v0=st.floats(-2.0, 2.0), u=st.floats(-100.0, 100.0),
       ts=st.sampled_from([1e-4, 1e-3, 1e-2]), steps=st.integers(1, 50))
def test_exact_zoh_equals_analytic_solution(mass, damping, x0, v0, u, ts, steps):
    model = LinearActuatorModel(mass=mass, damping=damping, ts=ts, integrator='exact')
    x, v = x0, v0
    for _ in range(steps):
        x, v = model.step(x, v, u)
    xa, va = analytic(mass, damping, x0, v0, u, steps * ts)
    scale_v = abs(v0) + abs(u) / mass * steps * ts + 1e-12
    scale_x = abs(x0) + abs(v0) * steps * ts + abs(u) / mass * (steps * ts) ** 2 + 1e-12
    assert abs(v - va) <= 1e-11 * scale_v
    assert abs(x - xa) <= 1e-11 * scale_x


def test_exact_zoh_table_one_values():
    # Table I plant, Ts = 1 ms, 1 N from rest for one second: v -> u/D (1 - e^{-0.2}) = 1.8127 m/s.
    model = LinearActuatorModel(mass=0.5, damping=0.1, ts=1e-3)
    x = v = 0.0
    for _ in range(1000):
        x, v = model.step(x, v, 1.0)
    assert v == pytest.approx(10.0 * (1.0 - math.exp(-0.2)), rel=1e-12)
    assert x == pytest.approx(10.0 * (1.0 - (1.0 - math.exp(-0.2)) / 0.2), rel=1e-11)


def test_plant_step_elementwise_on_arrays():
    model = LinearActuatorModel(mass=0.5, damping=0.1, ts=1e-3)
    x = np.array([0.0, 0.1, -0.3])
    v = np.array([1.0, 0.0, -2.0])
    u = np.array([5.0, -1.0, 0.0])
    xs, vs = model.step(x, v, u)
    for i in range(3):
        xi, vi = model.step(float(x[i]), float(v[i]), float(u[i]))
        assert xs[i] == pytest.approx(xi, rel=1e-15) and vs[i] == pytest.approx(vi, rel=1e-15)


def test_rk4_converges_to_exact_with_fourth_order():
    """A stiff-enough case (D Ts / J = 1) so the RK4 error stays far above round-off."""
    mass, damping, ts = 0.5, 10.0, 0.05
    exact = LinearActuatorModel(mass=mass, damping=damping, ts=ts, integrator='exact')
    states = [(0.1, 1.0, 3.0), (0.0, -2.0, 0.0), (-0.2, 0.0, -7.0)]
    errors = []
    subs = [1, 2, 4, 8, 16, 32]
    for n in subs:
        rk = LinearActuatorModel(mass=mass, damping=damping, ts=ts, integrator='rk4', substeps=n)
        err = 0.0
        for x, v, u in states:
            xe, ve = exact.step(x, v, u)
            xr, vr = rk.step(x, v, u)
            err = max(err, abs(xr - xe), abs(vr - ve))
        errors.append(err)
    assert errors[-1] < 1e-8
    ratios = [errors[i] / errors[i + 1] for i in range(len(errors) - 1)]
    assert all(r > 1.0 for r in ratios), errors  # decreasing
    # Global error ~ C h^4: halving h divides it by 2^4 = 16 once h is small (a h <= 1/4 here; measured
    # 24.4, 19.7, 17.8, 16.9, 16.4 from a h = 1 on, approaching 16 from above).
    for r in ratios[2:]:
        assert 14.0 < r < 18.5, (ratios, errors)
    assert abs(ratios[-1] - 16.0) < 1.0


def test_rk4_default_substeps_match_exact_at_table_one():
    # At the default experiment (a Ts = 2e-4) RK4 with 10 substeps is indistinguishable from exact.
    exact = LinearActuatorModel(mass=0.5, damping=0.1, ts=1e-3)
    rk = LinearActuatorModel(mass=0.5, damping=0.1, ts=1e-3, integrator='rk4', substeps=10)
    for x, v, u in [(0.0, 0.0, 1.0), (0.02, 0.3, -50.0)]:
        np.testing.assert_allclose(rk.step(x, v, u), exact.step(x, v, u), rtol=1e-13, atol=1e-16)


def test_unknown_integrator_is_rejected():
    with pytest.raises(ValueError, match='integrator'):
        LinearActuatorModel(mass=0.5, damping=0.1, ts=1e-3, integrator='euler')
