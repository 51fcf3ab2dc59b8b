"""The modal bilateral controller against closed-form responses, the wall, the operator and the default
experiment (paper section II; docs/design.md, "Bilateral system").

Signs (docs/design.md, "Units and signs"): a device is ``J x'' + D x' = F + f`` with ``f = -F_ext`` the force the
outside applies along +x. The controller's ``external_sum`` estimates ``f_m + f_s``; the paper's sum-mode
reaction ``F_vs_res = F_m_ext + F_s_ext = -(f_m + f_s)``.
"""

import math

import numpy as np
import pytest
import scipy.signal as sig
from hypothesis import given, settings
from hypothesis import strategies as st

from hadamard_contact_ros.bilateral import controller as ctl
from hadamard_contact_ros.bilateral.config import load_config, with_values
from hadamard_contact_ros.bilateral.device import device_step, model_of
from hadamard_contact_ros.bilateral.operator import hand_force, target
from hadamard_contact_ros.bilateral.params import ControllerParams, OperatorParams, PlantParams, WallParams
from hadamard_contact_ros.bilateral.simulate import simulate
from hadamard_contact_ros.bilateral.wall import wall_force
from hadamard_contact_ros.params.spec import from_mapping

KP, KV = 900.0, 60.0
G = 600.0
MV, BV = 0.5, 0.1


def run_pair(pc, pm, ps, steps, external=None, report_applied=False):
    """Master and slave under ``controller.step`` and ``device.device_step``, no operator or wall unless
    ``external(x_m, v_m, x_s, v_s) -> (f_m, f_s)`` gives the outside's forces (sampled at t_k, held; also
    passed as the force sensors' readings, used with ``force_sensing: sensor``). With ``report_applied``
    the controller is given the forces the plants applied (their JointState effort), as the node does."""
    mm, ms = model_of(pm), model_of(ps)
    x_m, v_m, x_s, v_s = pm.initial_position, pm.initial_velocity, ps.initial_position, ps.initial_velocity
    cs = ctl.ControllerState()
    rows = []
    outs = []
    a_m = a_s = 0.0
    for _ in range(steps):
        f_m, f_s = external(x_m, v_m, x_s, v_s) if external else (0.0, 0.0)
        applied = (a_m, a_s) if report_applied else (None, None)
        cs, o = ctl.step(pc, cs, x_m, v_m, x_s, v_s, f_m, f_s, *applied)
        rows.append((x_m, v_m, x_s, v_s, f_m, f_s))
        outs.append(o)
        x_m, v_m, a_m = device_step(mm, pm, x_m, v_m, o.force_master, f_m)
        x_s, v_s, a_s = device_step(ms, ps, x_s, v_s, o.force_slave, f_s)
    r = np.array(rows)
    return {'x_m': r[:, 0], 'v_m': r[:, 1], 'x_s': r[:, 2], 'v_s': r[:, 3], 'f_m': r[:, 4], 'f_s': r[:, 5],
            'out': outs, 't': np.arange(steps) * pc.ts}


def controller(**values):
    return from_mapping(ControllerParams, values)


def plant(**values):
    return from_mapping(PlantParams, values)


# --- 4. closed difference mode ---------------------------------------------------------------------------

@pytest.mark.parametrize('masses', [(0.5, 0.5), (0.3, 0.9)], ids=['nominal', 'mismatched'])
@pytest.mark.parametrize('command', [0.01, -0.002])
def test_difference_mode_step_follows_second_order(masses, command):
    """DOB + PD with the derivative on the measurement: x_vd/x_vd_cmd = Kp/(s^2 + Kv s + Kp)."""
    steps = 1000
    r = run_pair(controller(difference_position_command=command), plant(mass=masses[0]), plant(mass=masses[1]),
                 steps)
    x_vd = (r['x_m'] - r['x_s']) / 2.0
    _, y = sig.step(([KP], [1.0, KV, KP]), T=r['t'])
    err = np.max(np.abs(x_vd - command * y))
    # Measured: 0.57 % of the step nominal, 0.69 % with J_m = 0.3, J_s = 0.9 (modes coupled by the
    # off-diagonal J_m - J_s of eq. (5); the DOB absorbs it). Mostly the sampling lag at Ts = 1 ms.
    assert err <= 0.015 * abs(command), err / abs(command)
    assert x_vd[-1] == pytest.approx(command, rel=1e-4)
    assert np.all(command * x_vd <= command**2 * (1 + 1e-6))  # critically damped: no overshoot


def test_difference_mode_check_discriminates_without_a_working_dob():
    """The same check fails when the DOB is too slow to hide a mass mismatch (g = 20 rad/s)."""
    command = 0.01
    r = run_pair(controller(difference_position_command=command, observer_cutoff=20.0), plant(mass=0.3),
                 plant(mass=0.9), 1000)
    _, y = sig.step(([KP], [1.0, KV, KP]), T=r['t'])
    assert np.max(np.abs((r['x_m'] - r['x_s']) / 2.0 - command * y)) > 0.015 * command


# --- 5. sum mode on a spring-damper, eq. (17) ------------------------------------------------------------

def observer_bandwidth_model(ke, be, g, jv=1.0, dv=0.2, rfob=True):
    """F_vs_res / F_vs_cmd of the continuous loop with Q = g/(s+g) in the DOB and (``rfob``) the RFOB.

    Plant ``J_v s^2 X = F_v - Z X - D_v s X`` with ``Z = Be s + Ke``; DOB ``Q (Z + D_v s) X``; reaction
    ``R = Q Z X`` (RFOB) or ``Z X`` (sensors); ``F_v = J_v (F_cmd - R - Bv s X)/Mv + Q (Z + D_v s) X``, so
    ``J_v s^2 X = J_v (F_cmd - R - Bv s X)/Mv - (1 - Q)(Z + D_v s) X``. Multiplying by ``s + g``:

        RFOB:    F_res/F_cmd = Z (J_v/Mv)(s+g) / [J_v s^2 (s+g) + (J_v/Mv)(g Z + Bv s (s+g)) + s (Z + D_v s)]
        sensor:  F_res/F_cmd = Z (J_v/Mv)(s+g) / [J_v s^2 (s+g) + (J_v/Mv)(Z + Bv s)(s+g) + s (Z + D_v s)]

    Both tend to eq. (17), ``Z/(Mv s^2 + (Be + Bv) s + Ke)``, as g -> infinity.
    """
    s, sg, z = np.poly1d([1.0, 0.0]), np.poly1d([1.0, g]), np.poly1d([be, ke])
    num = z * (jv / MV) * sg
    reaction = g * z if rfob else z * sg
    den = jv * s * s * sg + (jv / MV) * (reaction + BV * s * sg) + s * (z + dv * s)
    return num.coeffs, den.coeffs


def run_sum_mode(ke, be, force, ts, duration, sensing='rfob'):
    def spring(x_m, v_m, x_s, v_s):  # Ke/2, Be/2 on each device: F_vs_res = Ke x_vs + Be v_vs
        return -(ke / 2) * x_m - (be / 2) * v_m, -(ke / 2) * x_s - (be / 2) * v_s
    r = run_pair(controller(sum_force_command=force, ts=ts, force_sensing=sensing), plant(ts=ts), plant(ts=ts),
                 int(round(duration / ts)), spring)
    x_vs, v_vs = (r['x_m'] + r['x_s']) / 2.0, (r['v_m'] + r['v_s']) / 2.0
    f_res = ke * x_vs + be * v_vs
    np.testing.assert_allclose(f_res, -(r['f_m'] + r['f_s']), rtol=1e-12, atol=1e-15)  # the sign convention
    return r, f_res


@pytest.mark.parametrize('ke,be', [(100.0, 5.0), (400.0, 20.0)])
def test_sum_mode_force_response_follows_eq17(ke, be):
    """Step in F_vs_cmd; F_vs_res(t) against eq. (17) within the observers' finite bandwidth.

    The default wall (Ke = 4000, Be = 150, poles at -30 and -270 rad/s) is too fast for g = 600 rad/s and
    Ts = 1 ms (24 % error); these softer environments have their poles at 14 and 28 rad/s.

    Tolerance: at Ts = 0.1 ms the loop equals the continuous model with Q(s) (next test), so the deviation
    from eq. (17) is the observers' bandwidth. At Ts = 1 ms sampling adds lag in the reaction path: the RFOB
    at t_k sees the mean reaction over the previous period (half a sample late, test_observer's ramp), its
    estimate is held over the next period, and the environment force is sampled and held; the loop matches
    the same model with an effective RFOB lag ``1/g + 2 Ts`` (measured: 0.1 % and 0.4 % of the step; with
    force sensors instead, the plain g model fits to 0.03 % and 0.3 %, see below). So F_res may deviate from
    eq. (17) by that model's deviation (computed here: 2.2 % and 4.4 %) plus 1 % of the step.
    """
    force, ts = 1.0, 1e-3
    r, f_res = run_sum_mode(ke, be, force, ts, 1.5)
    t = r['t']
    _, y17 = sig.step(([be, ke], [MV, be + BV, ke]), T=t)
    _, y_lag = sig.step(observer_bandwidth_model(ke, be, 1.0 / (1.0 / G + 2.0 * ts)), T=t)
    bound = np.max(np.abs(y_lag - y17)) + 0.01
    assert bound < 0.06
    assert np.max(np.abs(f_res - force * y17)) <= bound * force
    assert np.max(np.abs(f_res - force * y_lag)) <= 0.01 * force
    assert f_res[-1] == pytest.approx(force, rel=1e-3)  # static: F_res = F_cmd
    # The controller's reaction estimate has the convention of the topics: external_sum = f_m + f_s.
    assert r['out'][-1].external_sum == pytest.approx(r['f_m'][-1] + r['f_s'][-1], abs=1e-3)
    assert -r['out'][-1].external_sum == pytest.approx(force, rel=2e-3)


def test_sum_mode_fine_sampling_equals_observer_bandwidth_model():
    """At Ts = 0.1 ms only the observers' bandwidth remains: the loop is the continuous Q(s) model."""
    ke, be, force, ts = 400.0, 20.0, 1.0, 1e-4
    r, f_res = run_sum_mode(ke, be, force, ts, 0.5)
    _, yq = sig.step(observer_bandwidth_model(ke, be, G), T=r['t'])
    _, y17 = sig.step(([be, ke], [MV, be + BV, ke]), T=r['t'])
    assert np.max(np.abs(f_res - force * yq)) <= 0.004 * force  # measured 0.24 % (sampling, g Ts = 0.06)
    assert np.max(np.abs(f_res - force * y17)) <= (np.max(np.abs(yq - y17)) + 0.004) * force


@pytest.mark.parametrize('ke,be', [(100.0, 5.0), (400.0, 20.0)])
def test_sum_mode_with_force_sensors_follows_eq17_within_the_dob_bandwidth(ke, be):
    """With ``force_sensing: sensor`` only the sum-mode DOB's Q(s) stands between the loop and eq. (17)."""
    force, ts = 1.0, 1e-3
    r, f_res = run_sum_mode(ke, be, force, ts, 1.5, sensing='sensor')
    _, ys = sig.step(observer_bandwidth_model(ke, be, G, rfob=False), T=r['t'])
    _, y17 = sig.step(([be, ke], [MV, be + BV, ke]), T=r['t'])
    assert np.max(np.abs(f_res - force * ys)) <= 0.005 * force  # measured 0.03 % and 0.26 %
    gap = np.max(np.abs(ys - y17))  # 1.0 % and 1.9 %: the DOB's bandwidth
    assert np.max(np.abs(f_res - force * y17)) <= (gap + 0.005) * force
    assert f_res[-1] == pytest.approx(force, rel=1e-3)


# --- 8. saturation and anti-windup -----------------------------------------------------------------------

def test_saturation_clips_and_observers_do_not_wind_up():
    command, lim = 0.05, 2.0  # PD alone asks for Kp * 0.05 * J_vn / 2 = 22.5 N per device at t = 0
    pc = controller(difference_position_command=command, force_limit=lim)
    r = run_pair(pc, plant(), plant(), 2000)
    outs = r['out']
    sat = np.array([bool(o.saturated) for o in outs])
    f_m = np.array([o.force_master for o in outs])
    f_s = np.array([o.force_slave for o in outs])
    assert np.all(np.abs(f_m) <= lim) and np.all(np.abs(f_s) <= lim)
    assert sat[0] and not sat[-1]
    last = int(np.nonzero(sat)[0][-1])
    assert 50 < last < 500
    # Saturated outputs are the limits; the modal force reported is the applied one.
    at_limit = (np.abs(f_m) == lim) | (np.abs(f_s) == lim)
    np.testing.assert_array_equal(sat, at_limit)
    np.testing.assert_allclose([o.force_sum for o in outs], f_m + f_s, atol=1e-12)
    np.testing.assert_allclose([o.force_diff for o in outs], f_m - f_s, atol=1e-12)
    # While both devices sit at the limits, the difference mode is J_v x'' + D_v x' = 2 lim: a closed form.
    k_full = int(np.argmax(~((np.abs(f_m) == lim) & (np.abs(f_s) == lim))))
    assert k_full > 20
    a = 0.2 / 1.0
    t = r['t'][:k_full + 1]
    x_vd_free = (2 * lim / 0.2) * (t - (1.0 - np.exp(-a * t)) / a)
    np.testing.assert_allclose((r['x_m'] - r['x_s'])[:k_full + 1] / 2.0, x_vd_free, rtol=1e-9, atol=1e-15)
    # The DOB sees only the true disturbance (D_v v_vd, below 0.2 N) during saturation, not the cut-off force.
    dis = np.array([o.disturbance_diff for o in outs])
    assert np.max(np.abs(dis)) < 0.2
    # Recovery: no overshoot beyond 1 % of the step, settled to 1e-6 by the end.
    x_vd = (r['x_m'] - r['x_s']) / 2.0
    assert np.max(x_vd) <= 1.01 * command
    assert x_vd[-1] == pytest.approx(command, rel=1e-6)


def test_saturation_check_discriminates_a_wound_up_observer():
    """If the plant saturates but the controller does not know (its limit far above the plant's), the
    observers are fed a force that was never applied and wind up: the check above would fail."""
    command, lim = 0.05, 2.0
    r = run_pair(controller(difference_position_command=command, force_limit=1e6), plant(force_limit=lim),
                 plant(force_limit=lim), 2000)
    x_vd = (r['x_m'] - r['x_s']) / 2.0
    assert np.max(np.abs(x_vd)) > 1.01 * command or abs(x_vd[-1] - command) > 1e-6 * command


def test_plant_saturation_reported_back_does_not_wind_up():
    """The case above, with the plants' applied force reported (as the graph and simulate do): the plant's
    own limit no longer winds the observers up; the step settles without overshoot."""
    command, lim = 0.05, 2.0
    r = run_pair(controller(difference_position_command=command, force_limit=1e6), plant(force_limit=lim),
                 plant(force_limit=lim), 2000, report_applied=True)
    x_vd = (r['x_m'] - r['x_s']) / 2.0
    assert np.max(x_vd) <= 1.01 * command
    assert x_vd[-1] == pytest.approx(command, rel=1e-6)
    assert np.max(np.abs([o.disturbance_diff for o in r['out']])) < 0.2


def test_saturation_flag_when_one_device_saturates():
    # x_vd = 0.01 with a zero command: F_vd = J_vn Kp (0 - 0.01) = -9 N; F_vs_cmd = 4.5 N from rest:
    # F_vs = J_vn F_cmd / Mv = 9 N. So F_m = (9 - 9)/2 = 0 and F_s = (9 + 9)/2 = 9 N, beyond a 5 N limit.
    pc = controller(sum_force_command=4.5, force_limit=5.0)
    state, o = ctl.step(pc, ctl.ControllerState(), 0.01, 0.0, -0.01, 0.0)
    assert o.force_master == pytest.approx(0.0, abs=1e-12) and o.force_slave == 5.0
    assert o.saturated
    assert (state.applied_sum, state.applied_diff) == pytest.approx((5.0, -5.0))  # what the plants get
    state, o = ctl.step(controller(sum_force_command=4.5, force_limit=10.0), ctl.ControllerState(), 0.01, 0.0,
                        -0.01, 0.0)
    assert not o.saturated and o.force_slave == pytest.approx(9.0)


def test_position_symmetric_has_no_sum_mode_control():
    pc = controller(controller='position_symmetric', sum_force_command=3.0)
    state = ctl.ControllerState(z_dis_sum=2.0, z_ext_sum=1.0)
    _, o = ctl.step(pc, state, 0.01, 0.3, 0.012, 0.2)
    assert o.force_sum == 0.0 and o.accel_ref_sum == 0.0
    assert o.force_master == pytest.approx(-o.force_slave)


def test_controller_step_elementwise_on_arrays():
    pc = controller(difference_position_command=0.01, force_limit=5.0)
    rng = np.random.default_rng(3)
    xm, vm, xs, vs = (rng.normal(0, 0.02, 4), rng.normal(0, 0.2, 4), rng.normal(0, 0.02, 4),
                      rng.normal(0, 0.2, 4))
    st_arr = ctl.ControllerState(*[rng.normal(0, 1, 4) for _ in range(6)])
    new_arr, out_arr = ctl.step(pc, st_arr, xm, vm, xs, vs)
    for i in range(4):
        st_i = ctl.ControllerState(*[float(getattr(st_arr, f)[i]) for f in
                                     ('z_dis_sum', 'z_dis_diff', 'z_ext_sum', 'z_ext_diff', 'applied_sum',
                                      'applied_diff')])
        new_i, out_i = ctl.step(pc, st_i, float(xm[i]), float(vm[i]), float(xs[i]), float(vs[i]))
        for name in ('force_master', 'force_slave', 'disturbance_sum', 'external_sum', 'saturated'):
            assert getattr(out_arr, name)[i] == pytest.approx(getattr(out_i, name), rel=1e-12, abs=1e-12)
        assert new_arr.applied_sum[i] == pytest.approx(new_i.applied_sum, rel=1e-12, abs=1e-12)


def test_device_saturates_and_stops_at_the_end_stops():
    p = plant(force_limit=3.0, position_min=-0.01, position_max=0.01)
    model = model_of(p)
    x, v, applied = device_step(model, p, 0.0, 0.0, 50.0, 0.0)
    assert applied == 3.0
    assert (x, v) == pytest.approx(model.step(0.0, 0.0, 3.0))
    x, v, applied = device_step(model, p, 0.0, 0.0, -50.0, 1.0)  # the external force is not limited
    assert applied == -3.0 and (x, v) == pytest.approx(model.step(0.0, 0.0, -2.0))
    x, v, _ = device_step(model, p, 0.0099, 2.0, 0.0, 0.0)  # runs into the upper stop
    assert x == 0.01 and v == 0.0
    x, v, _ = device_step(model, p, 0.01, -0.5, 0.0, 0.0)  # leaving the stop is allowed
    assert x < 0.01 and v < 0.0


# --- 6. wall and operator --------------------------------------------------------------------------------

@settings(deadline=None, max_examples=300)
@given(x=st.floats(-1.0, 1.0), v=st.floats(-100.0, 100.0), ke=st.floats(0.0, 1e6), be=st.floats(0.0, 1e4),
       xw=st.floats(-0.5, 0.5))
def test_wall_never_pulls(x, v, ke, be, xw):
    p = from_mapping(WallParams, {'stiffness': ke, 'damping': be, 'position': xw})
    f = wall_force(p, x, v)
    assert f <= 0.0
    if x <= xw:
        assert f == 0.0
    elif ke * (x - xw) + be * v >= 0.0:
        assert f == pytest.approx(-(ke * (x - xw) + be * v), rel=1e-12, abs=1e-12)
    else:
        assert f == 0.0  # withdrawing faster than the spring relaxes: the damper alone would pull
    arr = wall_force(p, np.array([x, xw - 1.0]), np.array([v, v]))
    assert arr[0] == pytest.approx(f, rel=1e-12, abs=1e-300) and arr[1] == 0.0
    assert wall_force(from_mapping(WallParams, {'enabled': False}), x, v) == 0.0


def test_wall_table_one_force():
    p = from_mapping(WallParams, {})
    assert wall_force(p, 0.02, 5.0) == 0.0  # at the surface: not penetrating yet
    assert wall_force(p, 0.021, 0.0) == pytest.approx(-4.0)
    assert wall_force(p, 0.021, 0.01) == pytest.approx(-5.5)
    assert wall_force(p, 0.021, -0.1) == 0.0
    assert wall_force(p, 0.019, 1.0) == 0.0


def test_minimum_jerk_profile():
    p = from_mapping(OperatorParams, {})
    a, t0, T, t1, T1 = p.amplitude, p.push_start, p.push_duration, p.return_start, p.return_duration
    assert target(p, 0.0) == (0.0, 0.0) and target(p, t0) == (0.0, 0.0)
    assert target(p, t0 + T) == pytest.approx((a, 0.0), abs=1e-12)
    assert target(p, t1) == (pytest.approx(a), 0.0)
    assert target(p, t1 + T1) == pytest.approx((0.0, 0.0), abs=1e-12)
    assert target(p, 3.0) == (pytest.approx(0.0, abs=1e-15), 0.0)
    assert target(p, t0 + T / 2)[0] == pytest.approx(a / 2)
    assert target(p, t0 + T / 2)[1] == pytest.approx(1.875 * a / T)  # peak velocity of minimum jerk
    dt = 1e-5
    ts = np.arange(0.0, 3.0, dt)
    xs = np.array([target(p, t)[0] for t in ts])
    vs = np.array([target(p, t)[1] for t in ts])
    # Velocity is the derivative of the position, continuous (also at the four corners), and the push is
    # monotonic; acceleration is bounded by its analytic maximum 10/sqrt(3) a / T^2.
    np.testing.assert_allclose(np.gradient(xs, dt)[1:-1], vs[1:-1], atol=1e-6)
    acc_max = 10.0 / math.sqrt(3.0) * a / T**2
    assert np.max(np.abs(np.diff(vs))) <= acc_max * dt * 1.01
    for corner in (t0, t0 + T, t1, t1 + T1):
        assert abs(target(p, corner - 1e-9)[1] - target(p, corner + 1e-9)[1]) < 1e-6
    push = (ts >= t0) & (ts <= t0 + T)
    assert np.all(np.diff(xs[push]) >= 0.0)
    assert np.all((xs >= 0.0) & (xs <= a * (1 + 1e-12)))


def test_step_sine_hold_profiles_and_hand_force():
    step = from_mapping(OperatorParams, {'profile': 'step', 'amplitude': 0.01, 'push_start': 0.5})
    assert target(step, 0.4999) == (0.0, 0.0) and target(step, 0.5) == (0.01, 0.0)
    assert target(step, 2.0) == (0.01, 0.0)
    sine = from_mapping(OperatorParams, {'profile': 'sine', 'amplitude': 0.02, 'frequency': 2.0, 'push_start': 0.1})
    assert target(sine, 0.05) == (0.0, 0.0)
    for t in (0.1, 0.2, 0.33, 1.7):
        x, v = target(sine, t)
        w = 2 * math.pi * 2.0
        assert x == pytest.approx(0.02 * math.sin(w * (t - 0.1)), abs=1e-15)
        assert v == pytest.approx(0.02 * w * math.cos(w * (t - 0.1)), abs=1e-15)
    hold = from_mapping(OperatorParams, {'profile': 'hold'})
    assert target(hold, 1.0) == (0.0, 0.0)
    # f_h = Kh (x_hd - x_m) + Bh (x_hd' - x_m'), along +x: pushing forward is positive.
    assert hand_force(step, 1.0, 0.004, 0.1) == pytest.approx(300.0 * 0.006 - 20.0 * 0.1)
    assert hand_force(hold, 1.0, -0.01, 0.0) == pytest.approx(3.0)


# --- 7. the default experiment ---------------------------------------------------------------------------

@pytest.fixture(scope='module')
def runs():
    cfg = load_config()
    return cfg, {c: simulate(with_values(cfg, 'bilateral_controller', controller=c))
                 for c in ('modal', 'position_symmetric', 'position_symmetric_dob')}


def first_contact(run):
    return float(run.t[int(np.nonzero(run.f_e < 0.0)[0][0])])


def test_default_experiment_contact_and_static_force(runs):
    cfg, rs = runs
    r = rs['modal']
    # Contact: the hand target crosses the wall at the minimum-jerk midpoint, 0.2 + 0.25 = 0.45 s, and
    # the slave follows a few milliseconds later.
    assert 0.45 <= first_contact(r) <= 0.47
    # Statics: x_m = x_s = x (the DOB removes the steady error of the difference mode), f_h + f_e = 0,
    # f_h = Kh (A - x), f_e = -Ke (x - x_w)  =>  x = (Kh A + Ke x_w)/(Kh + Ke) and
    # f_h = -f_e = Kh Ke (A - x_w)/(Kh + Ke) = 300 * 4000 * 0.02 / 4300 = 5.5814 N.
    kh, ke, a, xw = cfg.operator.stiffness, cfg.wall.stiffness, cfg.operator.amplitude, cfg.wall.position
    f_static = kh * ke * (a - xw) / (kh + ke)
    assert f_static == pytest.approx(5.5814, abs=1e-4)
    t = r.t[:-1]
    held = (t >= 1.2) & (t < cfg.operator.return_start)
    np.testing.assert_allclose(r.f_e[held], -f_static, rtol=1e-4)
    np.testing.assert_allclose(r.f_h[held], f_static, rtol=1e-4)
    x_static = (kh * a + ke * xw) / (kh + ke)
    np.testing.assert_allclose(r.x_m[:-1][held], x_static, rtol=1e-5)
    np.testing.assert_allclose(r.x_s[:-1][held], x_static, rtol=1e-5)
    # The run ends at rest at 0, out of contact.
    assert np.all(r.f_e[t >= 2.5] == 0.0)
    assert abs(r.x_m[-1]) < 1e-4 and abs(r.x_s[-1]) < 1e-4
    for rr in rs.values():
        assert all(np.all(np.isfinite(v)) for v in rr.arrays().values())
        # The effort of state k+1 is the command of step k as the plant applied it (limit 100 N).
        np.testing.assert_array_equal(rr.applied_m[1:], np.clip(rr.cmd_m, -100.0, 100.0))
        np.testing.assert_array_equal(rr.applied_s[1:], np.clip(rr.cmd_s, -100.0, 100.0))
        assert rr.applied_m[0] == 0.0 and len(rr.t) == cfg.steps + 1 and len(rr.f_h) == cfg.steps


def test_default_experiment_modal_beats_position_symmetric(runs):
    cfg, rs = runs
    modal, sym = rs['modal'], rs['position_symmetric']

    def free(r):
        t = r.t[:-1]
        return (t >= cfg.operator.push_start) & (t < first_contact(r))

    def settled(r):  # in contact, past the impact transient, before the return
        t = r.t[:-1]
        return (t >= first_contact(r) + 0.05) & (t < cfg.operator.return_start)

    # Operator force in free motion: about half (measured 0.54 N vs 1.11 N peak; 0.37 vs 0.76 N rms).
    peak = {k: np.max(np.abs(r.f_h[free(r)])) for k, r in rs.items()}
    rms = {k: np.sqrt(np.mean(r.f_h[free(r)] ** 2)) for k, r in rs.items()}
    assert 0.35 <= peak['modal'] / peak['position_symmetric'] <= 0.65
    assert 0.35 <= rms['modal'] / rms['position_symmetric'] <= 0.65
    # Action-reaction error |f_h + f_e| in settled contact: smaller (measured mean 5.3 vs 8.4 mN, peak
    # 41 vs 122 mN), and a few hundredths of a newton at most.
    ar = {k: np.abs(r.f_h + r.f_e)[settled(r)] for k, r in (('modal', modal), ('position_symmetric', sym))}
    assert np.mean(ar['modal']) < 0.8 * np.mean(ar['position_symmetric'])
    assert np.max(ar['modal']) < 0.6 * np.max(ar['position_symmetric'])
    assert np.max(ar['modal']) < 0.05
    # Position error in free motion: tens of micrometres (measured 26 um modal, 49 um symmetric).
    err = np.max(np.abs(modal.x_m - modal.x_s)[:-1][free(modal)])
    assert 1e-5 <= err <= 1e-4
    # The RFOB estimate of f_h + f_e is what the modal controller regulates: a few mN off in contact.
    assert np.max(np.abs(modal.ext_sum - (modal.f_h + modal.f_e))[settled(modal)]) < 0.01


def test_default_experiment_position_symmetric_dob_is_heavier(runs):
    cfg, rs = runs
    r = rs['position_symmetric_dob']
    t = r.t[:-1]
    free = (t >= cfg.operator.push_start) & (t < first_contact(r))
    peak = {k: np.max(np.abs(rr.f_h[(rr.t[:-1] >= 0.2) & (rr.t[:-1] < first_contact(rr))])) for k, rr in
            rs.items()}
    assert peak['position_symmetric_dob'] > 3.0 * peak['position_symmetric'] > 3.0 * peak['modal']
    assert first_contact(r) > first_contact(rs['position_symmetric'])
    # The sum-mode DOB with a zero acceleration reference is a damper: from its recursion with
    # F_vs = F_dis_hat, F_vs = -g J_vn v_vs / (1 + g Ts) exactly (375 N s/m at Ts = 1 ms; g J_vn in the
    # continuous limit), as long as the device forces stay below the limit.
    pc = cfg.controller
    c = pc.observer_cutoff * pc.modal_nominal_mass / (1.0 + pc.observer_cutoff * pc.ts)
    np.testing.assert_allclose(r.f_sum[free], -c * r.v_sum[free], rtol=1e-9, atol=1e-12)
