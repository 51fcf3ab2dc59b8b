"""The LIPM walking pattern against its own differential equation."""

import math

import numpy as np
import pytest

from hadamard_contact_ros.foot.params import WalkingParams
from hadamard_contact_ros.foot.walking import STANCE, SWING, WalkingPattern, lipm_closed_form


def test_closed_form_solves_the_pendulum():
    tc, x0, v0, p0, pr = 0.25, 0.03, 0.4, 0.1, 0.7
    h = 1e-5
    for t in (0.0, 0.1, 0.37):
        x, v = lipm_closed_form(t, x0, v0, p0, pr, tc)
        xp, vp = lipm_closed_form(t + h, x0, v0, p0, pr, tc)
        xm, _ = lipm_closed_form(t - h, x0, v0, p0, pr, tc) if t > 0 else (x, v)
        assert (xp - x) / h == pytest.approx(v, rel=1e-3, abs=1e-6)
        if t > 0:
            acc = (xp - 2 * x + xm) / h**2
            assert acc == pytest.approx((x - (p0 + pr * t)) / tc**2, rel=1e-3, abs=1e-3)


def test_pattern_matches_an_integrated_lipm():
    """Integrate x'' = (x - p(t))/Tc^2 with the pattern's own ZMP by fine RK4 and compare over 3 steps."""
    w = WalkingParams(steps=3)
    pat = WalkingPattern(w)
    x, v, _ = pat.com(0.0)
    dt = 1e-4
    n = int(round(3 * pat.period / dt))
    worst = 0.0

    def acc(t, x):
        return (x - pat.com(t)[2]) / pat.tc**2

    for i in range(n):
        t = i * dt
        k1x, k1v = v, acc(t, x)
        k2x, k2v = v + 0.5 * dt * k1v, acc(t + 0.5 * dt, x + 0.5 * dt * k1x)
        k3x, k3v = v + 0.5 * dt * k2v, acc(t + 0.5 * dt, x + 0.5 * dt * k2x)
        k4x, k4v = v + dt * k3v, acc(t + dt, x + dt * k3x)
        x += dt / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
        v += dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        if i % 100 == 99:
            worst = max(worst, abs(x - pat.com((i + 1) * dt)[0]))
    assert worst < 2e-5          # 3 steps of an unstable ODE integrated through ZMP kinks: tens of um


def test_gait_is_periodic_and_continuous():
    pat = WalkingPattern(WalkingParams())
    for t in (0.05, 0.3, 0.62, 0.7):
        x0, v0, p0 = pat.com(t)
        x1, v1, p1 = pat.com(t + pat.period)
        assert x1 - x0 == pytest.approx(pat.p.step_length, abs=1e-12)
        assert v1 == pytest.approx(v0, abs=1e-12)
    for tb in (pat.p.single_support, pat.period, pat.period + pat.p.single_support):
        a, b = pat.com(tb - 1e-9), pat.com(tb + 1e-9)
        assert a[0] == pytest.approx(b[0], abs=1e-8) and a[1] == pytest.approx(b[1], abs=1e-6)
    assert 0.0 < pat.d < pat.p.step_length / 2


def test_feet_swing_land_and_share_the_load():
    w = WalkingParams(steps=4)
    pat = WalkingPattern(w)
    weight = w.body_mass * w.gravity
    for t in np.arange(0.0, pat.duration, 0.0037):
        plan = pat.at(float(t))
        assert sum(f.load for f in plan.feet) == pytest.approx(weight, abs=1e-9)
        assert any(f.phase == STANCE for f in plan.feet)
        for f in plan.feet:
            if f.phase == SWING:
                assert f.load == 0.0 and f.z >= 0.0
            assert pat.foot_x(plan.feet.index(f), float(t)) == pytest.approx(f.x)
    for j, foot, t_td in pat.landings():
        before, after = pat.foot(foot, t_td - 1e-9), pat.foot(foot, t_td)
        assert before.phase == SWING and after.phase == STANCE and after.landing == j
        assert before.z == pytest.approx(0.0, abs=1e-9) and before.vz == pytest.approx(0.0, abs=1e-6)
        assert before.x == pytest.approx(j * w.step_length, abs=1e-9)
        mid = pat.foot(foot, t_td - 0.5 * w.single_support)
        assert mid.z == pytest.approx(w.swing_height)
    assert math.isclose(pat.duration, (w.steps + 1) * pat.period - w.double_support)
