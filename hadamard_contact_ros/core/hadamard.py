"""Hadamard matrices and the modal transforms built on them.

Sylvester's construction ``H_1 = [1]``, ``H_2n = [[H_n, H_n], [H_n, -H_n]]`` gives a symmetric matrix with
entries +-1 and ``H_n^T H_n = n I`` (the paper's eq. (3), misprinted there as ``H^T H^T``), so
``H_n^-1 = H_n / n``.

Positions go to modes with ``x_v = (1/n) H_n x`` (eq. (2), (20)); forces, by the static (virtual work)
relation, with ``F_v = H_n^T F`` and back with ``F = (1/n) H_n F_v`` (eq. (4)). With that pair power is
preserved, ``F_v . x_v' = F^T H_n H_n x' / n = F . x'``, and the plant ``J x'' = F`` becomes
``J_v x_v'' = F_v`` with ``J_v = H_n^T J H_n`` (eq. (5)).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hadamard_contact_ros.core.elementwise import Elementwise


def is_power_of_two(n: int) -> bool:
    return n >= 1 and (n & (n - 1)) == 0


@lru_cache(maxsize=None)
def _sylvester(n: int) -> NDArray[np.float64]:
    h = np.ones((1, 1))
    while h.shape[0] < n:
        h = np.block([[h, h], [h, -h]])
    h.setflags(write=False)
    return h


def sylvester(n: int) -> NDArray[np.float64]:
    """Sylvester Hadamard matrix of order ``n`` (a power of two), read-only."""
    if not isinstance(n, (int, np.integer)) or not is_power_of_two(int(n)):
        raise ValueError(f'Sylvester Hadamard order must be a power of two >= 1, got {n!r}')
    return _sylvester(int(n))


def to_modes(x: ArrayLike) -> NDArray[np.float64]:
    """Coordinates to modes: ``x_v = (1/n) H_n x``. Works on the last axis (batched input allowed)."""
    a = np.asarray(x, dtype=np.float64)
    n = a.shape[-1]
    out: NDArray[np.float64] = a @ sylvester(n).T / n
    return out


def from_modes(x_v: ArrayLike) -> NDArray[np.float64]:
    """Modes to coordinates: ``x = H_n x_v`` (inverse of :func:`to_modes`)."""
    a = np.asarray(x_v, dtype=np.float64)
    out: NDArray[np.float64] = a @ sylvester(a.shape[-1]).T
    return out


def forces_to_modes(f: ArrayLike) -> NDArray[np.float64]:
    """Forces to modal forces: ``F_v = H_n^T F`` (H is symmetric)."""
    a = np.asarray(f, dtype=np.float64)
    out: NDArray[np.float64] = a @ sylvester(a.shape[-1])
    return out


def forces_from_modes(f_v: ArrayLike) -> NDArray[np.float64]:
    """Modal forces to forces: ``F = (1/n) H_n^T F_v`` (eq. (4))."""
    a = np.asarray(f_v, dtype=np.float64)
    n = a.shape[-1]
    out: NDArray[np.float64] = a @ sylvester(n) / n
    return out


def modal_matrix(m: ArrayLike) -> NDArray[np.float64]:
    """Modal form of an inertia or damping matrix: ``M_v = H_n^T M H_n`` (eq. (5))."""
    a = np.asarray(m, dtype=np.float64)
    h = sylvester(a.shape[0])
    out: NDArray[np.float64] = h.T @ a @ h
    return out


def to_modes2(a: Elementwise, b: Elementwise) -> tuple[Elementwise, Elementwise]:
    """``(1/2) H_2 [a, b]`` written out: ``((a + b)/2, (a - b)/2)`` (sum, difference).

    The hot loops of the bilateral controller call this specialization; it works on floats and on numpy
    arrays alike, and :mod:`test.test_hadamard` checks it against the matrix form.
    """
    return 0.5 * (a + b), 0.5 * (a - b)


def forces_to_modes2(fa: Elementwise, fb: Elementwise) -> tuple[Elementwise, Elementwise]:
    """``H_2^T [fa, fb]`` written out: ``(fa + fb, fa - fb)``."""
    return fa + fb, fa - fb


def forces_from_modes2(fs: Elementwise, fd: Elementwise) -> tuple[Elementwise, Elementwise]:
    """``(1/2) H_2^T [fs, fd]`` written out: ``((fs + fd)/2, (fs - fd)/2)`` (eq. (4))."""
    return 0.5 * (fs + fd), 0.5 * (fs - fd)
