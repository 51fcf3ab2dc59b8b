"""Whole walks: ICEM against the position baseline, determinism, and the lockstep order of the API."""

import json

import numpy as np
import pytest

from hadamard_contact_ros.foot.controller import FORCE, GAP, IcemController
from hadamard_contact_ros.foot.metrics import jsonable, run_metrics
from hadamard_contact_ros.foot.params import FootSimConfig
from hadamard_contact_ros.foot.simulate import build, initial_states, simulate
from hadamard_contact_ros.params import ParameterError

STEPS = 2


def _run(terrain: str, icem: bool, **extra):
    cfg = FootSimConfig.from_mapping({'controller.icem': icem, 'terrain.terrain': terrain,
                                      'walking.steps': STEPS, **extra})
    r = simulate(cfg)
    return r, run_metrics(r)


@pytest.fixture(scope='module')
def runs():
    out = {}
    for terrain in ('height_error', 'slope_lateral', 'slope_longitudinal'):
        for icem in (True, False):
            out[terrain, icem] = _run(terrain, icem)
    return out


@pytest.mark.parametrize('terrain', ['height_error', 'slope_lateral', 'slope_longitudinal'])
def test_icem_beats_the_baseline(runs, terrain):
    _, mi = runs[terrain, True]
    _, mb = runs[terrain, False]
    i, b = mi['summary'], mb['summary']
    assert i['missed_landings'] == 0 and b['missed_landings'] == 0
    assert not i['diverged'] and not b['diverged']
    # lower impact peak: ICEM lands at about the static load, the baseline well above it
    assert i['peak_force_bw'] < 1.15
    assert b['peak_force_bw'] > 1.5 * i['peak_force_bw']
    if terrain == 'height_error':       # the baseline hits the early ground at swing speed
        assert i['impact_force_bw'] < 0.5 and b['impact_force_bw'] > 2.0
    # no lift-offs, pressure centre well inside the sole, never at the edge
    assert i['liftoffs'] == 0 and i['tipped'] == 0
    assert i['cop_excursion'] < 0.2
    # sole aligned with the unknown ground at touchdown
    assert i['alignment_error'] < 1e-3
    # the baseline bounces or tips: on slopes it stands on an edge
    if terrain.startswith('slope'):
        assert b['tipped'] == b['landings'] and b['cop_excursion'] > 0.95
        assert b['alignment_error'] > 0.02
    # ICEM carries the planned load, the baseline does not
    assert i['support_error'] < 0.05 < b['support_error']


def test_icem_switches_control_by_situation(runs):
    r, _ = runs['slope_lateral', True]
    ctl = r.control[:, 1]              # right foot: landing 1
    assert np.any(ctl[:, 1] == GAP) and np.any(ctl[:, 1] == FORCE)
    assert np.all(r.control[..., 3] == 3)           # non-flatness measured only
    rb, _ = runs['slope_lateral', False]
    assert np.all(rb.control[..., :3] == 0)          # baseline: position control throughout
    # roll aligned to the slope before touchdown (gap mode left_right ~ 0), while the baseline lands flat
    _, foot, t_td = r.landings[0]
    k = int(round((t_td - 0.05) / r.config.plant.control_period))
    assert abs(r.q[k, foot, 1] - 0.1) < 2e-3
    k = int(round((t_td - 0.1) / r.config.plant.control_period))     # before its uphill corners hit
    assert abs(rb.q[k, foot, 1]) < 1e-3


def test_non_flatness_is_measured_and_not_actuated():
    r, m = _run('bump', True)
    _, foot, t_td = r.landings[0]
    k = int(round((t_td + 0.3) / r.config.plant.control_period))
    bump = r.config.terrain.bump_height
    assert r.gap_modes[k, foot, 3] == pytest.approx(-bump / 4, rel=0.05)      # twist of the gaps
    assert r.force_modes[k, foot, 3] > 100.0                                   # twist carried by forces
    assert not m['summary']['diverged']


def test_flat_ground_is_fine_for_both():
    for icem in (True, False):
        _, m = _run('flat', icem, **{'walking.steps': 1})
        s = m['summary']
        assert s['tipped'] == 0 and s['liftoffs'] == 0 and s['peak_force_bw'] < 1.1 and not s['diverged']


def test_runs_are_deterministic_and_metrics_are_json():
    a, ma = _run('random', True, **{'walking.steps': 1, 'terrain.seed': 5})
    b, mb = _run('random', True, **{'walking.steps': 1, 'terrain.seed': 5})
    for name in ('q', 'qd', 'forces', 'command', 'gap_modes'):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert json.loads(json.dumps(jsonable(ma), allow_nan=False)) == json.loads(json.dumps(jsonable(mb)))


def test_the_public_api_in_lockstep_order_reproduces_simulate():
    """What the node graph will do: measure -> pattern -> controller -> integrate, per step."""
    cfg = FootSimConfig.from_mapping({'walking.steps': 1, 'terrain.terrain': 'slope_lateral'})
    ref = simulate(cfg)
    pattern, _, plants, ctrl = build(cfg)
    assert isinstance(ctrl, IcemController)
    states, cst = initial_states(pattern, plants, ctrl)
    for k in range(len(ref.t)):
        meas = [p.measure(s) for p, s in zip(plants, states)]
        plan = pattern.at(k * cfg.plant.control_period)
        for f in (0, 1):
            cst[f], cmd, _ = ctrl.step(cst[f], meas[f], plan.feet[f])
            assert np.max(np.abs(meas[f].q - ref.q[k, f])) <= 1e-9
            assert np.max(np.abs(cmd - ref.command[k, f])) <= 1e-9
            if k + 1 < len(ref.t):
                states[f] = plants[f].step(states[f], cmd)


def test_config_rejects_mismatched_periods_and_typos():
    with pytest.raises(ParameterError):
        FootSimConfig.from_mapping({'controller.control_period': 0.002})
    with pytest.raises(ParameterError):
        FootSimConfig.from_mapping({'controller.kpp': 1.0})
    with pytest.raises(ParameterError):
        FootSimConfig.from_mapping({'walking.single_support': 0.6005})


def test_icem_still_wins_with_noisy_sensors():
    """0.2 mm gap noise and 2 N per corner force noise (contact threshold raised above the noise)."""
    noisy = {'plant.gap_noise': 2e-4, 'plant.force_noise': 2.0, 'controller.contact_force': 25.0,
             'walking.steps': 1}
    _, mi = _run('slope_lateral', True, **noisy)
    _, mb = _run('slope_lateral', False, **noisy)
    i, b = mi['summary'], mb['summary']
    assert i['liftoffs'] == 0 and i['tipped'] == 0 and i['cop_excursion'] < 0.2
    assert b['tipped'] == 1 and b['peak_force_bw'] > 1.5 * i['peak_force_bw']


def test_a_result_rebuilt_from_recorded_arrays_gives_the_same_metrics(runs):
    """The analysis of a bag of the graph: only states, gaps, forces and commands are recorded."""
    from hadamard_contact_ros.foot.simulate import result_from_measurements
    r, m = runs['slope_longitudinal', True]
    rebuilt = result_from_measurements(r.config, r.q, r.qd, r.gaps, r.forces, r.command, r.control,
                                       r.situation, r.load_ref)
    for name in ('com_x', 'zmp', 'foot_x', 'plan_z', 'plan_load', 'plan_stance', 'ground', 'gap_modes',
                 'force_modes'):
        np.testing.assert_allclose(getattr(rebuilt, name), getattr(r, name), atol=1e-12, err_msg=name)
    assert run_metrics(rebuilt) == m
