"""The communication disturbance observer (bilateral/cdob.py) and the ``modal_cdob`` variant (docs/cdob.md)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hadamard_contact_ros.bilateral import delay_map
from hadamard_contact_ros.bilateral.cdob import SlaveSide, damped_terms, integrate, lowpass, network_disturbance
from hadamard_contact_ros.bilateral.config import load_config, with_values
from hadamard_contact_ros.bilateral.metrics import bilateral_metrics
from hadamard_contact_ros.bilateral.simulate import simulate

TS = 1e-3


def _run_filter(u_of_k, g, n, like=0.0):
    z = 0.0 * like
    out = []
    for k in range(n):
        z = lowpass(z, u_of_k(k) + 0.0 * like, g, TS)
        out.append(z)
    return out


@pytest.mark.parametrize('like', [0.0, np.zeros(3)])
def test_constant_network_disturbance_is_reached_with_time_constant_1_over_g(like):
    """Backward Euler ``Q``: the remaining error shrinks by ``1/(1 + g Ts)`` per step, so after ``1/g`` it is
    ``(1 + g Ts)^(-1/(g Ts))`` of the step (``e^-1`` as ``g Ts -> 0``), and the estimate converges to ``d``."""
    g, d = 50.0, 2.5
    z = _run_filter(lambda k: d, g, 2000, like)
    n_tau = round(1.0 / (g * TS))
    expected = d * (1.0 - (1.0 + g * TS) ** -(n_tau + 1))
    assert np.all(np.abs(np.asarray(z[n_tau]) - expected) < 1e-12)
    assert abs(float(np.max(z[n_tau])) / d - (1.0 - math.exp(-1.0))) < 0.01
    assert np.all(np.abs(np.asarray(z[-1]) - d) < 1e-12)


@pytest.mark.parametrize('like', [0.0, np.zeros(3)])
def test_ramp_network_disturbance_lags_by_slope_over_g(like):
    g, c = 40.0, 3.0
    z = _run_filter(lambda k: c * k * TS, g, 3000, like)
    lag = c * 2999 * TS - np.asarray(z[-1])
    assert np.all(np.abs(lag - c / g) < 1e-9)


def test_floats_and_arrays_agree_element_wise():
    u = [0.3, -1.0, 7.0]
    zf = [lowpass(0.1, x, 30.0, TS) for x in u]
    za = lowpass(np.full(3, 0.1), np.array(u), 30.0, TS)
    assert list(za) == zf
    pf = [integrate(0.2, v, a, TS) for v, a in zip(u, u, strict=True)]
    pa = integrate(np.full(3, 0.2), np.array(u), np.array(u), TS)
    assert list(pa[0]) == [p for p, _ in pf] and list(pa[1]) == [v for _, v in pf]


def test_network_disturbance_of_shares_in_flight():
    """With a constant share ``r`` sent for ``n`` steps and none of it shown yet (echo of step -1: zero
    integrals, stamp 0), the master is still to gain ``r t`` and ``r t^2/2`` (the ZOH integrals)."""
    r, n = 2.0, 37
    s = SlaveSide()
    for _ in range(n):
        s.sent_p, s.sent_v = integrate(s.sent_p, s.sent_v, r, TS)
    t = n * TS
    w_v, w_p = network_disturbance(s, (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), t)
    assert w_v == pytest.approx(r * t, rel=1e-12)
    assert w_p == pytest.approx(0.5 * r * t * t, rel=1e-12)
    # Everything shown (the echo carries today's integrals and stamp): nothing left but the held velocity.
    w_v, w_p = network_disturbance(s, (0.0, 0.1, 0.0, s.sent_v, s.sent_p, t, r), t)
    assert (w_v, w_p) == (0.0, 0.0)


@pytest.mark.parametrize('like', [0.0, np.zeros(3)])
def test_damped_model_of_shares_in_flight(like):
    """Through the master's damped model ``1/(s (s + beta))`` a constant share ``r`` sent for ``n`` steps (none
    shown yet) is still to give ``r (1 - e^{-beta t})/beta`` in velocity and ``r (t - (1 - e^{-beta t})/beta)
    /beta`` in position (the zero-order hold is exact for a constant input); ``beta -> 0`` is the double
    integrator."""
    r, n, beta = 2.0, 37, 400.0
    s = SlaveSide(sent_v=0.0 * like, sent_p=0.0 * like)
    for _ in range(n):
        s.sent_p, s.sent_v = integrate(s.sent_p, s.sent_v, r + 0.0 * like, TS, beta)
    t = n * TS
    zero = 0.0 * like
    w_v, w_p = network_disturbance(s, (zero, zero, zero, zero, zero, zero, zero), t + zero, beta)
    phi1 = (1.0 - math.exp(-beta * t)) / beta
    assert np.all(np.abs(np.asarray(w_v) - r * phi1) < 1e-12)
    assert np.all(np.abs(np.asarray(w_p) - r * (t - phi1) / beta) < 1e-12)
    # Everything shown: nothing left, whatever the held share.
    w_v, w_p = network_disturbance(s, (zero, zero, zero, s.sent_v, s.sent_p, t + zero, r + zero), t + zero, beta)
    assert np.all(np.abs(np.asarray(w_v)) < 1e-15) and np.all(np.abs(np.asarray(w_p)) < 1e-15)


def test_damped_terms_join_the_double_integrator():
    """The series below ``beta h = 1e-2`` and the exact form agree at the switch, and ``beta = 0`` gives
    ``(1, h, h^2/2)``."""
    h = 0.2
    assert damped_terms(0.0, h) == (1.0, h, 0.5 * h * h)
    lo, hi = damped_terms(0.999999e-2 / h, h), damped_terms(1.000001e-2 / h, h)
    for a, b in zip(lo, hi, strict=True):
        assert a == pytest.approx(b, rel=1e-6)
    arr = damped_terms(np.array([0.0, 0.01, 400.0]), np.full(3, h))
    for i, beta in enumerate((0.0, 0.01, 400.0)):
        for a, b in zip((x[i] for x in arr), damped_terms(beta, h), strict=True):
            assert a == pytest.approx(b, rel=1e-12)


def _cfg(delay, **kw):
    return with_values(load_config(), 'bilateral_controller', controller='modal_cdob', channel_delay_steps=delay,
                       **kw)


def test_without_delay_and_local_damping_it_is_the_modal_controller():
    """Per-device observers are the modal ones split (``J_vn v_vs = J_n v_m + J_n v_s``) and the two device
    laws add up to the sum-mode law, so with no delay, no damping and the modal gains the variant runs the
    paper's controller (to rounding)."""
    a = simulate(_cfg(0, cdob_damping=0.0, cdob_kp=900.0, cdob_kv=60.0, virtual_damping=0.0))
    b = simulate(with_values(load_config(), 'bilateral_controller', controller='modal', virtual_damping=0.0))
    assert np.max(np.abs(a.x_m - b.x_m)) < 1e-9 and np.max(np.abs(a.x_s - b.x_s)) < 1e-9
    assert np.max(np.abs(a.f_e - b.f_e)) < 1e-6


def _energy_min(r):
    """``min_t E(t)``, ``E(t) = sum (f_h v_m + f_e v_s) Ts``: the energy hand and wall put in [J]."""
    n = len(r.f_h)
    return float(np.min(np.cumsum((r.f_h * r.v_m[:n] + r.f_e * r.v_s[:n]) * r.ts)))


def _settled(r):
    return np.ptp(r.x_m[-300:] - r.x_s[-300:])


@pytest.mark.parametrize('delay,jitter,loss', [(30, 0, 0.0), (100, 0, 0.0), (100, 50, 0.05)])
def test_stable_and_tracking_to_100_ms(delay, jitter, loss):
    """The bounds docs/cdob.md states at the default wall (4000 N/m): finite, in contact with about the
    undelayed force, contact position error below 5 mm, settled, no energy given back beyond 1 mJ."""
    r = simulate(_cfg(delay, channel_jitter_steps=jitter, channel_loss=loss, channel_seed=1))
    m = bilateral_metrics(r)
    assert m['finite'] and m['static_contact_force_N'] == pytest.approx(5.5, abs=0.6)
    assert m['position_error_contact_max_m'] < 0.005
    assert m['position_error_free_max_m'] < 0.005
    assert m['action_reaction_error_settled_mean_N'] < 1.1
    assert _settled(r) < 1e-3 and _energy_min(r) > -1e-3


def test_free_motion_error_below_the_modal_controllers():
    """At 30 ms one way (where the paper's controller is still stable)."""
    m = bilateral_metrics(simulate(_cfg(30)))
    modal = bilateral_metrics(simulate(with_values(load_config(), 'bilateral_controller', controller='modal',
                                                   channel_delay_steps=30)))
    assert m['position_error_free_max_m'] < 0.5 * modal['position_error_free_max_m']


def test_on_the_maps_experiment_stable_to_200_ms_and_the_stated_limit():
    """The map's experiment and criterion (``delay_map``, 7.6 s for a 300 ms map) at the default wall: the
    100 ms and 200 ms cells are judged stable (the contact hold decays: a CDOB at 0.15 rad/s on the
    double-integrator model crept there with a 6.7 s time constant and failed the 100 ms cell), with the
    contact position error below 5 mm at 100 ms; at 300 ms the free hold keeps its oscillation (docs/cdob.md)."""
    spec = delay_map.MapSpec(('modal_cdob',), (0, 100, 200, 300), (4000.0,))
    rows = {r['delay_steps']: r for r in delay_map.run_map(load_config(), spec, check=False).rows}
    assert rows[100]['stable'] and rows[200]['stable'], (rows[100]['reasons'], rows[200]['reasons'])
    assert rows[100]['contact_hold_decay_ratio'] < 0.5
    assert rows[100]['position_error_contact_max_m'] < 0.005
    assert rows[100]['hold_force_ratio'] == pytest.approx(1.0, abs=0.02)
    assert not rows[300]['stable'] and any('free hold' in r for r in rows[300]['reasons'])


def test_saturation_with_delay_stays_stable():
    """``force_limit`` cuts both device forces; the observers get the applied force, the run stays finite
    and settles in contact."""
    r = simulate(_cfg(100, force_limit=3.0))
    assert np.max(np.abs(r.cmd_s)) <= 3.0 and np.max(np.abs(r.cmd_m)) <= 3.0
    assert np.any(np.abs(r.ref_sum - r.f_sum) > 1e-6)
    m = bilateral_metrics(r)
    assert m['finite'] and np.ptp(r.x_m[-300:] - r.x_s[-300:]) < 1e-3


def test_run_time_switch_from_modal():
    """The variant's state exists from the start: switching at run time from ``modal`` starts it at zero."""
    base = with_values(load_config(), 'bilateral_controller', controller='modal', channel_delay_steps=10)
    r = simulate(base, controller_changes={100: _cfg(10).controller})
    assert bilateral_metrics(r)['finite']


def test_run_time_switch_back_to_modal():
    """Packets of the other variant still in flight are taken for what they hold (state only) or nothing."""
    modal = with_values(load_config(), 'bilateral_controller', controller='modal', channel_delay_steps=10)
    r = simulate(_cfg(10), controller_changes={800: modal.controller})
    assert bilateral_metrics(r)['finite'] and np.ptp(r.x_m[-300:] - r.x_s[-300:]) < 1e-3


def test_batch_equals_single_runs_element_wise():
    """``simulate_batch`` (numpy arrays, one element per scenario) gives each ``simulate`` run to rounding."""
    from hadamard_contact_ros.bilateral.simulate import simulate_batch
    cfgs = [with_values(_cfg(0), 'environment', stiffness=k) for k in (1000.0, 4000.0, 20000.0)]
    batch = simulate_batch(cfgs, record=('x_m', 'x_s', 'f_e', 'cmd_m'))
    for i, c in enumerate(cfgs):
        one = simulate(c)
        for name in ('x_m', 'x_s', 'f_e', 'cmd_m'):
            np.testing.assert_allclose(batch.arrays[name][i], getattr(one, name), rtol=0, atol=1e-12, err_msg=name)


def test_force_sensing_sensor_at_100_ms():
    """With the force topics in place of the RFOBs (each side its own sensor) the variant holds as well."""
    r = simulate(_cfg(100, force_sensing='sensor'))
    m = bilateral_metrics(r)
    assert m['finite'] and m['position_error_contact_max_m'] < 0.005 and _settled(r) < 1e-3
