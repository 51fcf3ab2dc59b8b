"""The disturbance observer the foot controller uses (core.observer), on a constant disturbance."""

import numpy as np
import pytest

from hadamard_contact_ros.core.observer import observer_update
from hadamard_contact_ros.foot.controller import SWING, IcemController
from hadamard_contact_ros.foot.dynamics import FootPlant
from hadamard_contact_ros.foot.params import (
    FootPlantParams,
    GroundParams,
    IcemControllerParams,
    TerrainParams,
    WalkingParams,
)
from hadamard_contact_ros.foot.terrain import Terrain
from hadamard_contact_ros.foot.walking import WalkingPattern


def test_dob_tracks_a_constant_disturbance_on_a_mass():
    """J x'' = F - d with F = J_n a_ref + d_hat, a_ref = 0: d_hat -> d and the mass stops accelerating."""
    jn, g, ts, d = 1.5, 600.0, 1e-3, 7.0
    x = v = 0.0
    z, u = 0.0, 0.0
    history = []
    for _ in range(200):
        z, d_hat = observer_update(z, u, v, g, jn, ts)
        history.append(v)
        u = d_hat                                       # a_ref = 0
        for _ in range(10):                             # plant, force held over the period
            acc = (u - d) / jn
            x += 1e-4 * v + 0.5 * 1e-8 * acc
            v += 1e-4 * acc
    assert d_hat == pytest.approx(d, rel=1e-6)
    assert abs(history[-1] - history[-50]) < 1e-6      # no acceleration left (a_ref = 0 holds velocity)
    assert abs(history[5] - history[0]) > 1e-3         # ... while it took the observer time to see d


def test_foot_in_the_air_holds_its_pose_against_gravity_and_a_wrong_mass():
    """A heavier foot than the nominal model (2.0 vs 1.5 kg): the DOB estimates weight and keeps the pose."""
    wp = WalkingParams()
    pat = WalkingPattern(wp)
    pp = FootPlantParams(foot_mass=2.0)
    terrain = Terrain.from_params(TerrainParams(terrain='flat'), 2, 0.1, 0.05, 0.2, 0.2)
    plant = FootPlant(1, pp, GroundParams(), terrain, pat)
    ctrl = IcemController(IcemControllerParams(icem=False), wp)
    from hadamard_contact_ros.foot.dynamics import FootState
    from hadamard_contact_ros.foot.walking import FootPlan
    hold = FootPlan(0.0, -0.1, 0.05, 0.0, 0.0, 0, 0.0, 1, 10.0, 11.0)   # swing, hover 50 mm up
    s = FootState(0, np.array([0.05, 0.0, 0.0]), np.zeros(3))
    cs = ctrl.initial_state(plant.measure(s), hold)
    for _ in range(300):
        cs, cmd, diag = ctrl.step(cs, plant.measure(s), hold)
        s = plant.step(s, cmd)
    assert cs.situation == SWING
    assert diag.dob_estimate[0] == pytest.approx(pp.foot_mass * pp.gravity, rel=1e-3)
    assert abs(s.q[0] - 0.05) < 1e-5 and np.all(np.abs(s.q[1:]) < 1e-9)
