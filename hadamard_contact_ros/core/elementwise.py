"""Element-wise helpers that keep Python floats as floats and numpy arrays as arrays.

The core's step functions run on scalars in the nodes and in a single offline run (numpy scalar overhead
would dominate there) and on arrays in the batch simulation (one element per scenario).
"""

from __future__ import annotations

from typing import Any, TypeAlias

import numpy as np

Elementwise: TypeAlias = Any
"""A Python float or a numpy array (one element per scenario): the step functions accept and return either."""


def clip(x: Elementwise, lo: Elementwise, hi: Elementwise) -> Elementwise:
    if x.__class__ is float and lo.__class__ is float and hi.__class__ is float:  # the nodes' hot path
        return lo if x < lo else hi if x > hi else x
    if isinstance(x, np.ndarray) or isinstance(lo, np.ndarray) or isinstance(hi, np.ndarray):
        return np.minimum(np.maximum(x, lo), hi)  # np.clip's Python wrapper costs ~5 us per call
    return lo if x < lo else hi if x > hi else x


def positive_part(x: Elementwise) -> Elementwise:
    """``max(x, 0)``."""
    if x.__class__ is float:
        return x if x > 0.0 else 0.0
    if isinstance(x, np.ndarray):
        return np.maximum(x, 0.0)
    return x if x > 0.0 else 0.0


def where(cond: Elementwise, a: Elementwise, b: Elementwise) -> Elementwise:
    if cond is True:
        return a
    if cond is False:
        return b
    if isinstance(cond, np.ndarray):
        return np.where(cond, a, b)
    return a if cond else b
