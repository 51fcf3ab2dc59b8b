"""The unilateral ground and the terrain patches."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hadamard_contact_ros.foot.geometry import corners, gap_modes, twist
from hadamard_contact_ros.foot.ground import corner_forces
from hadamard_contact_ros.foot.params import TerrainParams
from hadamard_contact_ros.foot.terrain import Terrain, make_patches

SETTINGS = settings(deadline=None)   # no timing assertions: a loaded machine must not fail a property

gaps = st.lists(st.floats(-0.05, 0.05), min_size=4, max_size=4)
rates = st.lists(st.floats(-5.0, 5.0), min_size=4, max_size=4)


@SETTINGS
@given(g=gaps, gd=rates, k=st.floats(1.0, 1e7), b=st.floats(0.0, 1e5))
def test_ground_never_pulls(g, gd, k, b):
    f = corner_forces(np.array(g), np.array(gd), k, b)
    assert np.all(f >= 0.0)
    assert np.all(f[np.array(g) >= 0.0] == 0.0)


@SETTINGS
@given(g=st.floats(-0.05, -1e-6), k=st.floats(1.0, 1e7), b=st.floats(1.0, 1e5))
def test_ground_pushes_as_a_spring_when_still_and_not_when_separating_fast(g, k, b):
    assert corner_forces(np.array([g]), np.array([0.0]), k, b)[0] == pytest.approx(-k * g)
    assert corner_forces(np.array([g]), np.array([-1.0]), k, b)[0] == pytest.approx(-k * g + b)
    fast = 2.0 * (-k * g) / b + 1.0                # separating faster than the spring can push
    assert corner_forces(np.array([g]), np.array([fast]), k, b)[0] == 0.0


def _terrain(kind: str, **kw) -> Terrain:
    p = TerrainParams(terrain=kind, **kw)
    return Terrain.from_params(p, 4, 0.1, 0.05, 0.2, 0.2)


def test_patches_under_a_planned_foothold():
    xy = corners(0.1, 0.05)
    j, foot = 1, 1                                  # landing 1, right lane, at x = 0.2
    h = _terrain('height_error', height_error=0.012).corner_heights(foot, 0.2, -0.1, xy)
    np.testing.assert_allclose(h, 0.012)
    h = _terrain('slope_lateral', slope=0.1).corner_heights(foot, 0.2, -0.1, xy)
    np.testing.assert_allclose(gap_modes(h), [0.0, 0.05 * np.tan(0.1), 0.0, 0.0], atol=1e-15)
    h = _terrain('slope_longitudinal', slope=0.1).corner_heights(foot, 0.2, -0.1, xy)
    np.testing.assert_allclose(gap_modes(h), [0.0, 0.0, 0.1 * np.tan(0.1), 0.0], atol=1e-15)
    h = _terrain('bump', bump_height=0.006, bump_corner=1).corner_heights(foot, 0.2, -0.1, xy)
    np.testing.assert_allclose(h, [0.006, 0.0, 0.0, 0.0])
    assert twist(h) == pytest.approx(0.006 / 4)
    # the initial footholds are flat, and so is lane 0 at its own foothold 0
    np.testing.assert_allclose(_terrain('height_error').corner_heights(0, 0.0, 0.1, xy), 0.0)
    np.testing.assert_allclose(_terrain('height_error').corner_heights(1, -0.2, -0.1, xy), 0.0)
    assert j == 1


def test_random_patches_are_seeded():
    p = TerrainParams(terrain='random', seed=7)
    a = make_patches(p, 20, 0.1, 0.05)
    assert a == make_patches(p, 20, 0.1, 0.05)
    assert a != make_patches(TerrainParams(terrain='random', seed=8), 20, 0.1, 0.05)
    assert len({x.kind for x in a[1:]}) >= 3
    assert all(abs(x.dz) <= p.random_height and abs(x.sx) <= np.tan(p.random_slope) + 1e-12 for x in a)
