"""Actuator limits of the paddle foot, offline: what the controller's limits cut is reported
(``Diagnostics.reference``, ``/foot/saturation``, ``FootResult.saturated``), and the observers take the
command the plant reports as applied, so a plant that saturates below the controller's limits does not
wind them up (the bilateral controller does the same with its plants' applied forces)."""

from __future__ import annotations

import dataclasses

import numpy as np

from hadamard_contact_ros.foot.params import FootSimConfig
from hadamard_contact_ros.foot.simulate import build, initial_states, simulate


def test_saturation_is_reported_where_the_command_was_cut():
    """The baseline on the 15 mm height error pushes against the ground it did not expect: its heave
    command sits at the 1200 N limit for most of the stance. ICEM never reaches a limit."""
    base = simulate(FootSimConfig.from_mapping({'controller.icem': False, 'walking.steps': 1}))
    lim = np.array([1200.0, 30.0, 60.0])
    cut = base.saturated
    assert 500 < cut.any(axis=1).sum() < len(base.t)
    # where cut: the command at the limit, the reference beyond it; elsewhere the two are the same numbers
    assert np.all(np.abs(base.command_reference[cut][:, 0]) > lim[0])
    np.testing.assert_allclose(np.abs(base.command[cut][:, 0]), lim[0], rtol=1e-12)
    assert np.array_equal(base.command_reference[~cut], base.command[~cut])
    assert np.all(np.abs(base.command) <= lim * (1 + 1e-12))
    icem = simulate(FootSimConfig.from_mapping({'controller.icem': True, 'walking.steps': 1}))
    assert not icem.saturated.any() and np.array_equal(icem.command_reference, icem.command)


def _heave_observer_error(values: dict, own_record: bool) -> tuple[np.ndarray, np.ndarray, float]:
    """Walk ``values`` step by step like ``simulate``; per step and foot the heave DOB estimate's error
    against the disturbance it estimates (``L + m g - F_ground``: load feed-forward of the command held,
    foot weight, ground force), whether the plant cut the heave command held over the period before, and
    the largest heave command asked for.
    ``own_record``: hide the plant's report of what it applied (the controller then takes its own record)."""
    cfg = FootSimConfig.from_mapping(values)
    pattern, _, plants, ctrl = build(cfg)
    ts = cfg.plant.control_period
    n = int(round(pattern.duration / ts))
    weight = cfg.plant.foot_mass * cfg.plant.gravity
    states, cstates = initial_states(pattern, plants, ctrl)
    err, cut = np.zeros((n, 2)), np.zeros((n, 2), dtype=bool)
    held = [0.0, 0.0]
    asked = 0.0
    for k in range(n):
        plan = pattern.at(k * ts)
        for f in (0, 1):
            meas = plants[f].measure(states[f])
            if own_record:
                meas = dataclasses.replace(meas, applied=None)
            load = -cstates[f].ff_prev[0] if cstates[f].ff_prev is not None else 0.0
            _, ground = plants[f].truth(states[f])
            cstates[f], cmd, diag = ctrl.step(cstates[f], meas, plan.feet[f])
            err[k, f] = abs(diag.dob_estimate[0] - (load + weight - ground.sum()))
            cut[k, f] = k > 0 and abs(held[f]) > cfg.plant.heave_force_limit
            held[f] = cmd[0]
            asked = max(asked, abs(cmd[0]))
            states[f] = plants[f].step(states[f], cmd)
    return err, cut, asked


def test_observers_take_what_the_plant_applied_not_what_was_asked():
    """Plant heave limited to 600 N, the controller's limit left at 1200 N (it does not know): the baseline
    asks for more than 600 N for most of the stance. Fed what the plant applied, the heave DOB estimate
    stays on the disturbance (within the lag of Q(s) at the impact); fed the controller's own record, it
    is off by the 600 N the plant cut, and the command winds up to the controller's limit."""
    values = {'controller.icem': False, 'walking.steps': 1, 'plant.heave_force_limit': 600.0}
    err, cut, asked = _heave_observer_error(values, own_record=False)
    wound, cut_own, asked_own = _heave_observer_error(values, own_record=True)
    assert cut.sum() > 500 and cut_own.sum() > 500
    print(f'\nanti-windup: plant cut the heave command on {cut.sum()} foot-steps; DOB error while cut: fed '
          f'applied max {err[cut].max():.1f} N (median {np.median(err[cut]):.2g}), largest command '
          f'{asked:.0f} N; fed own record max {wound[cut_own].max():.1f} N (median '
          f'{np.median(wound[cut_own]):.1f}), largest command {asked_own:.0f} N')
    assert err[cut].max() < 50.0 and np.median(err[cut]) < 1e-6 and asked < 800.0
    assert np.median(wound[cut_own]) > 500.0 and asked_own == 1200.0
