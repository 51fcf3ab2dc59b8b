"""The rigid foot plant: equilibrium, impact integration, the exact free-flight shortcut."""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hadamard_contact_ros.foot.dynamics import FootPlant, FootState
from hadamard_contact_ros.foot.params import FootPlantParams, GroundParams, TerrainParams, WalkingParams
from hadamard_contact_ros.foot.terrain import Terrain
from hadamard_contact_ros.foot.walking import WalkingPattern

SETTINGS = settings(deadline=None)   # no timing assertions: a loaded machine must not fail a property


def _plant(substeps: int = 10, terrain: str = 'flat', foot: int = 0) -> FootPlant:
    pat = WalkingPattern(WalkingParams())
    ter = Terrain.from_params(TerrainParams(terrain=terrain), 4, 0.1, 0.05, 0.2, 0.2)
    return FootPlant(foot, FootPlantParams(substeps=substeps), GroundParams(), ter, pat)


def test_rest_state_is_an_equilibrium_under_its_load():
    p = _plant()
    load = 294.3
    s = p.rest_state(load)
    m = p.measure(s)
    assert m.forces.sum() == pytest.approx(load + 1.5 * 9.81)
    for _ in range(50):
        s = p.step(s, [-load, 0.0, 0.0])
    np.testing.assert_allclose(s.q, p.rest_state(load).q, atol=1e-12)
    np.testing.assert_allclose(s.qd, 0.0, atol=1e-9)


def test_impact_matches_a_fine_integration():
    """A tilted foot dropping onto the ground at 0.3 m/s: 0.1 ms RK4 against 5 us RK4 (and both against
    momentum: the ground's impulse stops the fall)."""
    coarse, fine = _plant(10), _plant(200)
    s0 = FootState(0, np.array([0.0015, 0.02, -0.01]), np.array([-0.3, 0.0, 0.0]))
    a, b = s0, s0
    for _ in range(40):
        a = coarse.step(a, [0.0, 0.0, 0.0])
        b = fine.step(b, [0.0, 0.0, 0.0])
    np.testing.assert_allclose(a.q, b.q, atol=1e-6)         # 1 um, 1 urad after the impact
    np.testing.assert_allclose(a.qd, b.qd, atol=2e-4)
    assert a.qd[0] > -0.05                        # the fall was stopped
    assert coarse.measure(a).forces.sum() > 0.0


@SETTINGS
@given(h=st.floats(1e-5, 0.01), v=st.floats(-2.0, 0.5), w=st.floats(-3.0, 3.0))
def test_free_flight_shortcut_agrees_with_rk4(h, v, w):
    """Whether or not a corner reaches the ground inside the period, ``step`` equals plain RK4."""
    p = _plant(10)
    forced = _plant(10)
    forced._airborne = lambda *args: False        # always integrate through the contact model
    s = FootState(0, np.array([h, 0.0, 0.0]), np.array([v, w, 0.0]))
    a, b = p.step(s, [5.0, 0.0, 0.0]), forced.step(s, [5.0, 0.0, 0.0])
    np.testing.assert_allclose(a.q, b.q, atol=1e-12)
    np.testing.assert_allclose(a.qd, b.qd, atol=1e-9)


def test_commands_are_clipped_to_the_actuator_limits():
    p = _plant()
    s = FootState(0, np.array([0.1, 0.0, 0.0]), np.zeros(3))
    a = p.step(s, [1e6, 1e6, -1e6])
    b = p.step(s, [1200.0, 30.0, -60.0])
    np.testing.assert_array_equal(a.q, b.q)


def test_gap_sensors_read_the_ground_under_the_corners_with_a_range():
    p = _plant(terrain='slope_lateral', foot=1)
    t_td = p.pattern.t_touchdown(1)
    k = int(round(t_td / p.ts))
    s = FootState(k, np.array([0.01, 0.0, 0.0]), np.zeros(3))
    m = p.measure(s)
    np.testing.assert_allclose(m.gaps, 0.01 - p.ground_heights(k * p.ts))
    high = p.measure(dataclasses.replace(s, q=np.array([1.0, 0.0, 0.0])))
    np.testing.assert_array_equal(high.gaps, p.p.gap_sensor_range)


def test_sensor_noise_is_seeded_per_step_and_foot():
    pat = WalkingPattern(WalkingParams())
    ter = Terrain.from_params(TerrainParams(terrain='flat'), 4, 0.1, 0.05, 0.2, 0.2)
    pp = FootPlantParams(gap_noise=1e-4, force_noise=1.0, noise_seed=3)
    p0, p1 = FootPlant(0, pp, GroundParams(), ter, pat), FootPlant(1, pp, GroundParams(), ter, pat)
    s = p0.rest_state(100.0)
    a, b = p0.measure(s), p0.measure(s)
    np.testing.assert_array_equal(a.gaps, b.gaps)
    np.testing.assert_array_equal(a.forces, b.forces)
    assert not np.array_equal(a.gaps, p0.measure(dataclasses.replace(s, k=1)).gaps)
    assert not np.array_equal(a.gaps, p1.measure(s).gaps)
    gaps, forces = p0.truth(s)
    assert 0.0 < np.max(np.abs(a.gaps - gaps)) < 1e-3
    assert np.all(a.forces >= 0.0) and 0.0 < np.max(np.abs(a.forces - forces)) < 10.0
