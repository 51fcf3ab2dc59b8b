"""Sylvester Hadamard matrices and the modal transforms (paper eqs. (2)-(5); docs/design.md, "Hadamard modes")."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from hadamard_contact_ros.core import hadamard as hd

POWERS = [1, 2, 4, 8, 16]
SETTINGS = settings(deadline=None, max_examples=60)
finite = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False, allow_infinity=False)


def vectors(n):
    """Single vectors and batches (up to two leading axes) with last axis n."""
    return hnp.arrays(np.float64, hnp.array_shapes(min_dims=0, max_dims=2, max_side=4).map(lambda s: s + (n,)),
                      elements=finite)


@pytest.mark.parametrize('n', POWERS)
def test_sylvester_orthogonality_and_structure(n):
    h = hd.sylvester(n)
    assert h.shape == (n, n)
    assert set(np.unique(h)) <= {-1.0, 1.0}
    np.testing.assert_array_equal(h, h.T)
    np.testing.assert_array_equal(h.T @ h, n * np.eye(n))  # eq. (3), exact in floating point
    assert np.all(h[0] == 1) and np.all(h[:, 0] == 1)
    if n > 1:  # Sylvester recursion H_n = [[H, H], [H, -H]] with H = H_{n/2}
        half = hd.sylvester(n // 2)
        np.testing.assert_array_equal(h, np.block([[half, half], [half, -half]]))


def test_sylvester_small_orders_written_out():
    np.testing.assert_array_equal(hd.sylvester(1), [[1.0]])
    np.testing.assert_array_equal(hd.sylvester(2), [[1, 1], [1, -1]])
    # docs/design.md, "Geometry and modes": the H4 rows used for the paddle foot modes.
    np.testing.assert_array_equal(hd.sylvester(4), [[1, 1, 1, 1], [1, -1, 1, -1], [1, 1, -1, -1], [1, -1, -1, 1]])


def test_sylvester_is_read_only():
    # The matrix is cached and shared: a caller must not be able to corrupt it.
    with pytest.raises(ValueError):
        hd.sylvester(4)[0, 0] = 5.0


@pytest.mark.parametrize('n', [0, -1, -2, 3, 5, 6, 7, 12, 15, 24, 2.0, 2.5, '2', None])
def test_sylvester_rejects_non_powers_of_two(n):
    with pytest.raises(ValueError, match='power of two'):
        hd.sylvester(n)


@pytest.mark.parametrize('n', [3, 6])
def test_transforms_reject_non_power_lengths(n):
    with pytest.raises(ValueError):
        hd.to_modes(np.ones(n))
    with pytest.raises(ValueError):
        hd.forces_to_modes(np.ones(n))


@pytest.mark.parametrize('n', POWERS)
@SETTINGS
@given(data=st.data())
def test_modal_transforms_round_trip_and_match_matrix_form(n, data):
    x = data.draw(vectors(n))
    h = hd.sylvester(n)
    xv = hd.to_modes(x)
    assert xv.shape == x.shape
    np.testing.assert_allclose(xv, np.einsum('ij,...j->...i', h, x) / n, rtol=1e-12, atol=1e-9)  # x_v = H x / n
    np.testing.assert_allclose(hd.from_modes(xv), x, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(hd.to_modes(hd.from_modes(x)), x, rtol=1e-12, atol=1e-9)
    fv = hd.forces_to_modes(x)
    np.testing.assert_allclose(fv, np.einsum('ji,...j->...i', h, x), rtol=1e-12, atol=1e-9)  # F_v = H^T F
    np.testing.assert_allclose(hd.forces_from_modes(fv), x, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(hd.forces_to_modes(hd.forces_from_modes(x)), x, rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize('n', POWERS)
@SETTINGS
@given(data=st.data())
def test_power_is_preserved(n, data):
    """F_v . x_v = F . x (virtual work), so the modal forces are the duals of the modal coordinates."""
    f = data.draw(hnp.arrays(np.float64, n, elements=finite))
    x = data.draw(hnp.arrays(np.float64, n, elements=finite))
    lhs = hd.forces_to_modes(f) @ hd.to_modes(x)
    assert lhs == pytest.approx(f @ x, rel=1e-9, abs=1e-6)


@SETTINGS
@given(a=finite, b=finite)
def test_written_out_n2_forms_equal_matrix_forms_on_floats(a, b):
    np.testing.assert_allclose(hd.to_modes2(a, b), hd.to_modes([a, b]), rtol=1e-15, atol=1e-12)
    np.testing.assert_allclose(hd.forces_to_modes2(a, b), hd.forces_to_modes([a, b]), rtol=1e-15, atol=1e-12)
    np.testing.assert_allclose(hd.forces_from_modes2(a, b), hd.forces_from_modes([a, b]), rtol=1e-15, atol=1e-12)
    # Sum and difference, as docs/design.md names them.
    assert hd.to_modes2(a, b)[0] == pytest.approx((a + b) / 2)
    assert hd.to_modes2(a, b)[1] == pytest.approx((a - b) / 2)


@SETTINGS
@given(ab=hnp.arrays(np.float64, hnp.array_shapes(min_dims=1, max_dims=1, max_side=6).map(lambda s: s + (2,)),
                     elements=finite))
def test_written_out_n2_forms_equal_matrix_forms_on_arrays(ab):
    a, b = ab[:, 0], ab[:, 1]
    for written, matrix in [(hd.to_modes2, hd.to_modes), (hd.forces_to_modes2, hd.forces_to_modes),
                            (hd.forces_from_modes2, hd.forces_from_modes)]:
        out = written(a, b)
        np.testing.assert_allclose(np.stack(out, axis=-1), matrix(ab), rtol=1e-15, atol=1e-12)


@SETTINGS
@given(jm=st.floats(0.01, 100.0), js=st.floats(0.01, 100.0))
def test_modal_inertia_is_eq5(jm, js):
    jv = hd.modal_matrix(np.diag([jm, js]))
    np.testing.assert_allclose(jv, [[jm + js, jm - js], [jm - js, jm + js]], rtol=1e-14)


def test_modal_inertia_and_damping_of_table_one():
    # Table I: J = 0.5 kg, D = 0.1 N s/m per device -> J_v = diag(1, 1), D_v = diag(0.2, 0.2).
    np.testing.assert_allclose(hd.modal_matrix(np.diag([0.5, 0.5])), np.diag([1.0, 1.0]))
    np.testing.assert_allclose(hd.modal_matrix(np.diag([0.1, 0.1])), np.diag([0.2, 0.2]))


@pytest.mark.parametrize('n', [2, 4, 8])
@SETTINGS
@given(data=st.data())
def test_modal_plant_equation(n, data):
    """J x'' = F  <=>  J_v x_v'' = F_v with J_v = H^T J H (eq. (5)), for any diagonal J."""
    j = np.diag(data.draw(hnp.arrays(np.float64, n, elements=st.floats(0.01, 100.0))))
    f = data.draw(hnp.arrays(np.float64, n, elements=finite))
    acc = np.linalg.solve(j, f)
    # Round-off scales with the largest modal force (the sum of |F|), not with each entry.
    np.testing.assert_allclose(hd.modal_matrix(j) @ hd.to_modes(acc), hd.forces_to_modes(f), rtol=1e-9,
                               atol=1e-12 * (1.0 + np.abs(f).sum()))
