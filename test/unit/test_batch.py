"""simulate_batch: many scenarios at once equal simulate of each scenario."""

from __future__ import annotations

import numpy as np
import pytest

from hadamard_contact_ros.bilateral.config import load_config, with_values
from hadamard_contact_ros.bilateral.simulate import simulate, simulate_batch


def _base(**controller):
    cfg = load_config(overrides={'**': {'duration': 1.0}})
    return with_values(cfg, 'bilateral_controller', **controller) if controller else cfg


def _sweep(cfg):
    """Scenarios that differ in gains, wall, masses, operator and limits (the last one saturates)."""
    return [
        cfg,
        with_values(cfg, 'bilateral_controller', kp=400.0, kv=40.0),
        with_values(cfg, 'environment', stiffness=20000.0, damping=50.0),
        with_values(with_values(cfg, 'master_plant', mass=0.8), 'slave_plant', damping=1.0),
        with_values(cfg, 'operator', amplitude=0.06, stiffness=500.0),
        with_values(with_values(cfg, 'bilateral_controller', force_limit=3.0), 'environment', position=0.01),
    ]


@pytest.mark.parametrize('controller', ['modal', 'position_symmetric', 'position_symmetric_dob'])
def test_batch_equals_simulate_per_scenario(controller):
    cfgs = _sweep(_base(controller=controller))
    batch = simulate_batch(cfgs)
    assert len(batch) == len(cfgs)
    for i, cfg in enumerate(cfgs):
        ref = simulate(cfg)
        got = batch.run(i)
        assert got.steps == ref.steps == 1000
        for name, r in ref.arrays().items():
            np.testing.assert_allclose(getattr(got, name), r, rtol=0, atol=1e-12, err_msg=f'{i} {name}')
    # The sweep really differs between scenarios, and reaches the wall.
    if controller != 'modal':
        return
    sig = {b''.join(batch.arrays[k][i].tobytes() for k in ('x_m', 'x_s', 'f_h', 'f_e')) for i in range(len(cfgs))}
    assert len(sig) == len(cfgs)
    assert batch.arrays['f_e'].min() < -1.0


def test_batch_with_force_sensors():
    cfgs = _sweep(_base(force_sensing='sensor'))[:3]
    batch = simulate_batch(cfgs)
    for i, cfg in enumerate(cfgs):
        np.testing.assert_allclose(batch.run(i).ext_sum, simulate(cfg).ext_sum, rtol=0, atol=1e-12)


def test_a_batch_of_one_is_simulate():
    cfg = _base()
    np.testing.assert_array_equal(simulate_batch([cfg]).run(0).x_s, simulate(cfg).x_s)


def test_code_path_parameters_must_agree():
    cfg = _base()
    with pytest.raises(ValueError, match='controller.controller'):
        simulate_batch([cfg, with_values(cfg, 'bilateral_controller', controller='position_symmetric')])
    with pytest.raises(ValueError, match='operator.push_start'):
        simulate_batch([cfg, with_values(cfg, 'operator', push_start=0.3)])
    with pytest.raises(ValueError):
        simulate_batch([])


def test_record_keeps_only_the_named_signals():
    cfgs = _sweep(_base())[:3]
    full = simulate_batch(cfgs)
    part = simulate_batch(cfgs, record=('x_s', 'f_e'))
    assert set(part.arrays) == {'t', 'x_s', 'f_e'}
    np.testing.assert_array_equal(part.arrays['x_s'], full.arrays['x_s'])
    np.testing.assert_array_equal(part.arrays['f_e'], full.arrays['f_e'])
    with pytest.raises(ValueError):
        part.run(0)
    with pytest.raises(ValueError, match='unknown'):
        simulate_batch(cfgs, record=('nope',))
