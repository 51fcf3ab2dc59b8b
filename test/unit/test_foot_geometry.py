"""Geometry and Hadamard modes of the paddle foot."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hadamard_contact_ros.core.hadamard import forces_from_modes, from_modes
from hadamard_contact_ros.foot.geometry import (
    H4,
    command_to_modal,
    cop,
    cop_excursion,
    corner_heights,
    corner_heights_exact,
    corners,
    force_modes,
    gap_modes,
    generalized_forces,
    modal_masses,
    modal_scale,
    modal_to_command,
    twist,
)

SETTINGS = settings(deadline=None)   # no timing assertions: a loaded machine must not fail a property

finite = st.floats(-1.0, 1.0, allow_nan=False)
angle = st.floats(-0.5, 0.5, allow_nan=False)
half = st.floats(0.02, 0.3, allow_nan=False)


def test_corner_order_and_rows():
    c = corners(0.1, 0.05)
    assert c.tolist() == [[0.1, 0.05], [0.1, -0.05], [-0.1, 0.05], [-0.1, -0.05]]
    assert H4.tolist() == [[1, 1, 1, 1], [1, -1, 1, -1], [1, 1, -1, -1], [1, -1, -1, 1]]


@SETTINGS
@given(z=finite, phi=angle, theta=angle, a=half, b=half)
def test_rigid_pose_has_no_twist(z, phi, theta, a, b):
    q = np.array([z, phi, theta])
    assert abs(twist(corner_heights(q, a, b))) < 1e-12
    assert abs(twist(corner_heights_exact(q, a, b))) < 1e-12


@SETTINGS
@given(z=finite, phi=angle, theta=angle, a=half, b=half)
def test_height_modes_of_a_pose_are_the_scaled_pose(z, phi, theta, a, b):
    q = np.array([z, phi, theta])
    m = gap_modes(corner_heights(q, a, b))
    np.testing.assert_allclose(m, [z, b * phi, -a * theta, 0.0], atol=1e-12)
    np.testing.assert_allclose(m[:3], modal_scale(a, b) * q, atol=1e-12)


@SETTINGS
@given(z=finite, phi=angle, theta=angle, h=st.lists(st.floats(-0.05, 0.05), min_size=4, max_size=4))
def test_non_flatness_gap_mode_is_minus_the_ground_twist(z, phi, theta, h):
    a, b = 0.1, 0.05
    h = np.array(h)
    g = corner_heights(np.array([z, phi, theta]), a, b) - h
    assert gap_modes(g)[3] == pytest.approx(-twist(h), abs=1e-12)


@SETTINGS
@given(v=st.lists(finite, min_size=4, max_size=4), f=st.lists(finite, min_size=4, max_size=4))
def test_h4_modes_round_trip_and_preserve_power(v, f):
    v, f = np.array(v), np.array(f)
    np.testing.assert_allclose(from_modes(gap_modes(v)), v, atol=1e-12)
    np.testing.assert_allclose(forces_from_modes(force_modes(f)), f, atol=1e-12)
    assert force_modes(f) @ gap_modes(v) == pytest.approx(f @ v, abs=1e-12)


@SETTINGS
@given(f=st.lists(st.floats(0.0, 100.0), min_size=4, max_size=4))
def test_generalized_forces_are_the_scaled_force_modes(f):
    a, b = 0.1, 0.05
    f = np.array(f)
    np.testing.assert_allclose(generalized_forces(f, a, b), modal_to_command(force_modes(f)[:3], a, b),
                               atol=1e-9)
    np.testing.assert_allclose(command_to_modal(modal_to_command(f[:3], a, b), a, b), f[:3], atol=1e-12)
    q = generalized_forces(f, a, b)
    assert q[1] == pytest.approx(sum(y * fi for (x, y), fi in zip(corners(a, b), f)))
    assert q[2] == pytest.approx(-sum(x * fi for (x, y), fi in zip(corners(a, b), f)))


def test_modal_masses_of_a_uniform_plate():
    m, a, b = 1.5, 0.1, 0.05
    jm = modal_masses(m, m * (2 * b) ** 2 / 12, m * (2 * a) ** 2 / 12, a, b)
    np.testing.assert_allclose(jm, [m, m / 3, m / 3])


def test_centre_of_pressure():
    assert cop_excursion([10, 10, 10, 10]) == 0.0
    np.testing.assert_allclose(cop([10, 0, 10, 0]), [0.0, 1.0])      # left edge
    np.testing.assert_allclose(cop([5, 5, 0, 0]), [1.0, 0.0])        # front edge
    np.testing.assert_allclose(cop([3, 1, 1, 3]), [0.0, 0.0])        # twist moves no pressure
    assert cop_excursion([4, 0, 2, 2]) == pytest.approx(0.5)
    assert np.isnan(cop_excursion([0, 0, 0, 0]))
