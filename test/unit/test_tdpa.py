"""Time-domain passivity control (``modal_tdpa``): the observer, the controller, element-wise arithmetic, and
the bag-side energy over random links and walls (docs/tdpa.md)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from hadamard_contact_ros.bilateral import delay_map, tdpa
from hadamard_contact_ros.bilateral.config import load_config, with_values
from hadamard_contact_ros.bilateral.energy import sampled_energy
from hadamard_contact_ros.bilateral.params import ControllerParams
from hadamard_contact_ros.bilateral.simulate import simulate, simulate_batch
from hadamard_contact_ros.bilateral.tdpa_study import ObservedTeleoperator, cell_config, measure
from hadamard_contact_ros.core.observer import observer_update

TS = 0.001
OBSERVER_SLACK = 5e-5
"""The observers may dip below zero by one period's prediction error, which the next period's exact booking
catches: measured down to -1.9 uJ on the tables of docs/tdpa.md (with and without jitter and loss); asserted
with 50 uJ."""


# --- the passivity observer ---------------------------------------------------------------------------------

def test_observer_books_the_exact_work_of_a_hand_computed_sequence():
    # positions 0, 10, 30, 20, 20 mm; forces held over each period 2, -1, 3, 5 N
    s = tdpa.PortState()
    for x, f in ((0.01, 2.0), (0.03, -1.0), (0.02, 3.0), (0.02, 5.0)):
        s = tdpa.book(s, f, x)
        s = tdpa.PortState(**{**s.__dict__, 'x_prev': x})
    # W = 2*0.01 = +0.02 (out), -1*0.02 = -0.02 (in), 3*(-0.01) = -0.03 (in), 5*0 = 0
    assert s.e_out == pytest.approx(0.02, abs=1e-15)
    assert s.e_in == pytest.approx(0.05, abs=1e-15)
    assert s.reservoir(0.001) == pytest.approx(0.001 + 0.05 - 0.02, abs=1e-15)
    s = tdpa.PortState(e_in=0.05, e_out=0.02, sent=0.01, received=0.004)
    assert s.reservoir(0.0) == pytest.approx(0.05 - 0.02 - 0.01 + 0.004, abs=1e-15)


def test_exact_work_catches_what_sampled_power_misses_at_a_reversal():
    """Over a period in which the velocity reverses, ``F v_k Ts`` books the wrong sign; ``F dx`` does not."""
    mass, f = 0.5, -4.0
    v0 = 0.002
    dx = v0 * TS + f / mass * TS**2 / 2  # exact ZOH displacement without damping: negative
    assert dx < 0 < v0
    assert tdpa.exact_work(f, dx, 0.0) > 0 > f * v0 * TS


# --- the modal observers, split between the two sides ------------------------------------------------------

def test_observer_shares_add_up_to_the_modal_observers():
    """``z_vs = z^m + z^s``, ``z_vd = z^m - z^s`` for the DOB and the RFOB, on a random sequence."""
    p = ControllerParams(reaction_observer_cutoff=400.0, modal_nominal_damping=0.3)
    rng = np.random.default_rng(4)
    zm, zs = tdpa.ObserverShares(), tdpa.ObserverShares()
    z = [0.0, 0.0, 0.0, 0.0]
    jn, ts = p.modal_nominal_mass, p.ts
    for _ in range(300):
        f_m, f_s, v_m, v_s = rng.normal(0, 5), rng.normal(0, 5), rng.normal(0, 0.1), rng.normal(0, 0.1)
        zm, zs = tdpa.observer_shares(p, zm, f_m, v_m), tdpa.observer_shares(p, zs, f_s, v_s)
        (fs, fd), (vs, vd) = (f_m + f_s, f_m - f_s), (0.5 * (v_m + v_s), 0.5 * (v_m - v_s))
        z = [observer_update(z[0], fs, vs, p.observer_cutoff, jn, ts)[0],
             observer_update(z[1], fd, vd, p.observer_cutoff, jn, ts)[0],
             observer_update(z[2], fs, vs, p.reaction_observer_cutoff, jn, ts, p.modal_nominal_damping)[0],
             observer_update(z[3], fd, vd, p.reaction_observer_cutoff, jn, ts, p.modal_nominal_damping)[0]]
        got = (zm.dis + zs.dis, zm.dis - zs.dis, zm.ext + zs.ext, zm.ext - zs.ext)
        np.testing.assert_allclose(got, z, rtol=0, atol=1e-12)


def _map_cell(delay_ms: int, stiffness: float, jitter_ms: int, loss: float, seed: int):
    """A cell of the delay map's experiment (docs/delay.md: holds long enough for 300 ms) with modal_tdpa."""
    base = load_config()
    sched = delay_map.schedule_for(base, delay_map.MAX_DELAY_MS / 1e3)
    cell = delay_map.Cell('modal_tdpa', int(round(delay_ms * 1e-3 / TS)), stiffness)
    cfg = delay_map.cell_config(delay_map.map_config(base, sched), cell, int(round(jitter_ms * 1e-3 / TS)), loss,
                                seed)
    return cfg, sched


def test_jitter_leaves_the_slave_sides_hand_force_estimate_intact():
    """40000 N/m, 100 ms, jitter 50 ms, 5 % loss: with the observers run on the held and skipped master
    samples the slave side misjudged ``f_h + f_e`` by 2.2 N RMS in the contact hold and the slave rang
    against the wall (9 mm/s RMS); with the master's share from the master side, 0.05 N and 0.03 mm/s."""
    cfg, sched = _map_cell(100, 40000.0, 50, 0.05, 1)
    run = simulate(cfg)
    (a, b), _ = sched.windows()['contact']
    hold = slice(int(round(a / TS)), int(round(sched.return_start / TS)))
    err = run.ext_sum[hold] - (run.f_h[hold] + run.f_e[hold])
    assert np.sqrt(np.mean(err**2)) < 0.2
    assert np.sqrt(np.mean(run.v_s[hold] ** 2)) < 1e-3


# --- the passivity controller -------------------------------------------------------------------------------

@pytest.mark.parametrize('f, v, e_prev', [(3.0, 0.1, 0.0001), (3.0, 0.1, -0.0002), (-2.0, 0.05, 0.001),
                                          (5.0, -0.2, 0.0), (0.0, 0.0, -1.0)])
def test_damper_matches_its_definition(f, v, e_prev):
    energy = e_prev - f * v * TS  # observer (input positive) including this step's sampled output f v Ts
    alpha = -energy / (TS * v * v) if energy < 0 and v != 0 else 0.0
    got = tdpa.damper(f, v, energy, TS)
    assert got == pytest.approx(f - alpha * v, rel=1e-14, abs=1e-14)
    if energy < 0 and v != 0:  # the damped force leaves the observer at exactly zero
        assert e_prev - got * v * TS == pytest.approx(0.0, abs=1e-15)


def test_exact_work_controller_reduces_to_the_damper_for_a_vanishing_own_force_term():
    rng = np.random.default_rng(1)
    for _ in range(200):
        f, v, budget = rng.normal(0, 5), rng.normal(0, 0.1), rng.normal(0, 1e-4)
        energy = budget - f * v * TS
        got, _, _ = tdpa.passivity_controller(f, budget, v * TS, 0.0, 1e-15)
        if energy >= 0 or budget < 0:  # the damper's cases where the interval bound is the nearer one
            continue
        assert got == pytest.approx(tdpa.damper(f, v, energy, TS), rel=1e-6, abs=1e-9)


def test_controller_keeps_the_predicted_work_within_the_budget():
    rng = np.random.default_rng(2)
    g = TS * TS / (2 * 0.5)
    for _ in range(500):
        f, d0, prev = rng.normal(0, 5), rng.normal(0, 1e-4), rng.normal(0, 5)
        budget = abs(rng.normal(0, 1e-4))
        out, w, _ = tdpa.passivity_controller(f, budget, d0, prev, g)
        assert w <= budget + 1e-15
        assert abs(out) <= abs(f) + 1e-12  # never more force than asked for
        if (g * f + d0 - g * prev) * f <= budget:
            assert out == f  # untouched where the demand fits


def test_empty_interval_gives_the_force_of_least_work():
    g, c, budget = 1e-6, 1e-5, -1.0  # c^2 + 4 g budget < 0
    lo, hi = tdpa.work_interval(budget, c, g)
    assert lo == hi == pytest.approx(-c / (2 * g))


def test_functions_are_element_wise():
    rng = np.random.default_rng(3)
    n = 64
    f, d0, prev = rng.normal(0, 5, n), rng.normal(0, 1e-4, n), rng.normal(0, 5, n)
    budget = rng.normal(0, 1e-4, n)
    budget[:4] = 0.0
    d0[:2] = 0.0
    prev[:2] = 0.0
    g = TS * TS / (2 * 0.5)
    arr = tdpa.passivity_controller(f, budget, d0, prev, g)
    v = d0 / TS
    energy = budget - f * v * TS
    damp = tdpa.damper(f, v, energy, TS)
    s = tdpa.PortState(e_in=np.abs(budget), sent=np.zeros(n))
    port = tdpa.port_step(s, f, v, d0, prev, 1e-3, 2e-3, 0.5, 100.0, TS)
    for i in range(n):
        one = tdpa.passivity_controller(float(f[i]), float(budget[i]), float(d0[i]), float(prev[i]), g)
        for a, b in zip(arr, one, strict=True):
            assert a[i] == b
        assert damp[i] == tdpa.damper(float(f[i]), float(v[i]), float(energy[i]), TS)
        p1 = tdpa.port_step(tdpa.PortState(e_in=abs(float(budget[i])), sent=0.0), float(f[i]), float(v[i]),
                            float(d0[i]), float(prev[i]), 1e-3, 2e-3, 0.5, 100.0, TS)
        assert p1.force == port.force[i] and p1.state.sent == port.state.sent[i]


def test_batch_equals_single_runs():
    """The whole variant element-wise: simulate_batch (arrays) equals simulate (floats) per scenario."""
    base = with_values(load_config(), 'master_plant', duration=1.0)
    base = with_values(base, 'slave_plant', duration=1.0)
    cfgs = [cell_config(base, 'modal_tdpa', 0.0, ke) for ke in (100.0, 4000.0, 40000.0)]
    batch = simulate_batch(cfgs)
    for i, c in enumerate(cfgs):
        one = simulate(c)
        for name, a in one.arrays().items():
            np.testing.assert_array_equal(batch.arrays[name][i] if name != 't' else batch.arrays[name], a, name)


# --- the variant on the default experiment ------------------------------------------------------------------

def test_undelayed_tdpa_holds_like_modal_and_stays_passive():
    base = load_config()
    modal = measure(cell_config(base, 'modal', 0.0, 4000.0))
    c = measure(cell_config(base, 'modal_tdpa', 0.0, 4000.0))
    assert modal.min_energy < -1e-3  # the paper's controller gives energy back (about -4.5 mJ)
    assert c.min_energy >= -1e-6
    assert c.hold_force == pytest.approx(modal.hold_force, rel=0.01)


@pytest.mark.parametrize('delay', [0.1, 0.3])
def test_no_starvation_at_long_delay(delay):
    base = load_config()
    ref = measure(cell_config(base, 'modal', 0.0, 4000.0)).hold_force
    c = measure(cell_config(base, 'modal_tdpa', delay, 4000.0))
    assert c.stable and c.min_energy >= -10e-3 and c.min_observer >= -OBSERVER_SLACK
    assert c.contact_share > 0.9
    assert c.hold_force == pytest.approx(ref, rel=0.15)


def test_switching_variants_at_run_time_keeps_the_run_going():
    """modal -> modal_tdpa -> modal over a delayed link: packets of the other shape in flight are read."""
    cfg = cell_config(load_config(), 'modal', 0.05, 4000.0)
    p = cfg.controller
    tdpa_p = with_values(cfg, 'bilateral_controller', controller='modal_tdpa').controller
    run = simulate(cfg, controller_changes={300: tdpa_p, 1500: p})
    assert np.all(np.isfinite(run.x_s)) and np.abs(run.x_s).max() < 0.5


@settings(max_examples=8, deadline=None, derandomize=True)
@given(delay=st.integers(0, 300), jitter=st.integers(0, 50), loss=st.sampled_from([0.0, 0.02, 0.05]),
       log_ke=st.floats(2.0, np.log10(40000.0)), seed=st.integers(0, 1000))
@example(delay=100, jitter=50, loss=0.05, log_ke=np.log10(40000.0), seed=1)  # the worst cells of the jitter
@example(delay=140, jitter=50, loss=0.05, log_ke=np.log10(40000.0), seed=1)  # map before the master's observer
@example(delay=180, jitter=50, loss=0.05, log_ke=np.log10(40000.0), seed=1)  # share: -14.3, -14.2, -12.5 mJ
def test_observers_and_bag_energy_over_random_links(delay, jitter, loss, log_ke, seed):
    """On the delay map's experiment: both observers never below zero by more than one period's prediction
    error, and the bag-side energy from the SAMPLED states and forces, ``sum (f_h v_m + f_e v_s) Ts`` (the
    map's ``min_energy_sampled_J``), never below -10 mJ."""
    cfg, _ = _map_cell(delay, 10.0**log_ke, jitter, loss, seed)
    tele = ObservedTeleoperator.of(cfg.controller)
    run = simulate(cfg, tele=tele)
    assert np.all(np.isfinite(run.x_s))
    assert np.min(tele.observers) >= -OBSERVER_SLACK
    assert sampled_energy(run.f_h, run.v_m, run.f_e, run.v_s, run.ts).min() >= -10e-3
