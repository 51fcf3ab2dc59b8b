"""Unilateral spring-damper ground at the four corners (docs/design.md, "Plant").

``f_i = max(0, -K g_i - B g_i')`` while ``g_i < 0`` (penetration), else 0. The ``max`` keeps the damper
from pulling a separating corner back (the ground never pulls).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def corner_forces(gaps: ArrayLike, gap_rates: ArrayLike, stiffness: float,
                  damping: float) -> NDArray[np.float64]:
    """Vertical ground forces on the corners (>= 0, upward) for gaps ``g`` and gap rates ``g'``."""
    g = np.asarray(gaps, dtype=float)
    gd = np.asarray(gap_rates, dtype=float)
    f = -stiffness * g - damping * gd
    return np.where(g < 0.0, np.maximum(f, 0.0), 0.0)
