"""Unknown terrain: one patch per landing, in two lanes (one per foot). Plant side only.

The ground under lane ``f`` (foot ``f``) is a function of the world position: the point ``(x, y)`` belongs
to the patch of the nearest foothold ``j`` of that lane (``j = f (mod 2)``, at ``x_j = j step``); the
patch is described in local coordinates ``(xl, yl) = (x - x_j, y - y_j)``:

    h = dz + sx xl + sy yl + bump_h cos^2(pi r / (2 R))  (r = distance to the bump centre, r < R)

Patch kinds: ``flat``; ``height_error`` (``dz``, the paper's modelling error); ``slope_lateral`` (``sy``, +
rises to the left), ``slope_longitudinal`` (``sx``, + rises forward); ``bump``: a smooth bell under one
corner of the planned foothold (a non-flatness: all four gap modes get ``bump_h / 4`` each, signs per the
corner); ``random``: per landing one of the other kinds, magnitudes drawn from ``numpy.random.default_rng(seed)``.
The borders between patches lie half-way between footholds of a lane, which the corners cross near the top
of the swing (about 30 mm high), so a patch's offset never appears under a standing foot. Footholds
``j <= 0`` (the initial stance) are flat.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hadamard_contact_ros.foot.geometry import corners
from hadamard_contact_ros.foot.params import TerrainParams

KINDS = ('flat', 'height_error', 'slope_lateral', 'slope_longitudinal', 'bump')


@dataclass(frozen=True)
class Patch:
    kind: str = 'flat'
    dz: float = 0.0
    sx: float = 0.0
    sy: float = 0.0
    bump_h: float = 0.0
    bump_x: float = 0.0
    bump_y: float = 0.0
    bump_r: float = 0.03

    def height(self, xl: NDArray[np.float64], yl: NDArray[np.float64]) -> NDArray[np.float64]:
        h = self.dz + self.sx * xl + self.sy * yl
        if self.bump_h != 0.0:
            r = np.hypot(xl - self.bump_x, yl - self.bump_y)
            h = h + np.where(r < self.bump_r, self.bump_h * np.cos(0.5 * math.pi * r / self.bump_r) ** 2, 0.0)
        return h


FLAT = Patch()


def make_patch(kind: str, params: TerrainParams, a: float, b: float, magnitude: float | None = None,
               corner: int | None = None) -> Patch:
    """A patch of ``kind`` with the magnitude of ``params`` (or the given one)."""
    if kind == 'flat':
        return FLAT
    if kind == 'height_error':
        return Patch(kind, dz=params.height_error if magnitude is None else magnitude)
    if kind == 'slope_lateral':
        return Patch(kind, sy=math.tan(params.slope if magnitude is None else magnitude))
    if kind == 'slope_longitudinal':
        return Patch(kind, sx=math.tan(params.slope if magnitude is None else magnitude))
    if kind == 'bump':
        c = corners(a, b)[(params.bump_corner if corner is None else corner) - 1]
        return Patch(kind, bump_h=params.bump_height if magnitude is None else magnitude,
                     bump_x=float(c[0]), bump_y=float(c[1]), bump_r=params.bump_radius)
    raise ValueError(f'unknown patch kind {kind!r}')


def make_patches(params: TerrainParams, n_landings: int, a: float, b: float) -> list[Patch]:
    """Patches for footholds ``0..n_landings+1`` (index = foothold; 0 is the flat initial one)."""
    patches = [FLAT]
    rng = np.random.default_rng(params.seed)
    for _ in range(1, n_landings + 2):
        if params.terrain != 'random':
            patches.append(make_patch(params.terrain, params, a, b))
            continue
        kind = KINDS[int(rng.integers(len(KINDS)))]
        u = float(rng.uniform(-1.0, 1.0))
        corner = int(rng.integers(1, 5))
        mag = {'flat': 0.0, 'height_error': u * params.random_height,
               'slope_lateral': u * params.random_slope, 'slope_longitudinal': u * params.random_slope,
               'bump': abs(u) * params.bump_height}[kind]
        patches.append(make_patch(kind, params, a, b, magnitude=mag, corner=corner))
    return patches


class Terrain:
    """Ground height of both lanes as a pure function of world position."""

    def __init__(self, patches: list[Patch], step_length: float, foot_separation: float) -> None:
        self.patches = patches
        self.step = step_length
        self.lane_y = (0.5 * foot_separation, -0.5 * foot_separation)

    @classmethod
    def from_params(cls, params: TerrainParams, n_landings: int, a: float, b: float, step_length: float,
                    foot_separation: float) -> 'Terrain':
        return cls(make_patches(params, n_landings, a, b), step_length, foot_separation)

    def patch(self, j: int) -> Patch:
        return self.patches[j] if 0 < j < len(self.patches) else FLAT

    def foothold_of(self, foot: int, x: float) -> int:
        """Nearest foothold of lane ``foot`` to world ``x``."""
        return foot + 2 * round((x / self.step - foot) / 2.0)

    def heights(self, foot: int, x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
        """Ground height under world points ``(x, y)`` of lane ``foot``."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        out = np.empty(np.broadcast(x, y).shape)
        xs, ys = np.broadcast_arrays(x, y)
        for idx in np.ndindex(out.shape):
            j = self.foothold_of(foot, float(xs[idx]))
            out[idx] = self.patch(j).height(np.array(xs[idx] - j * self.step),
                                            np.array(ys[idx] - self.lane_y[foot]))
        return out

    def corner_heights(self, foot: int, foot_x: float, foot_y: float, corner_xy: NDArray[np.float64]
                       ) -> NDArray[np.float64]:
        """Ground height under the four corners of a level sole centred at ``(foot_x, foot_y)``.

        Horizontal corner positions ignore the small roll/pitch (small-angle model)."""
        xs = foot_x + corner_xy[:, 0]
        ys = foot_y + corner_xy[:, 1] - self.lane_y[foot]
        js = [self.foothold_of(foot, float(x)) for x in xs]
        if js[0] == js[1] == js[2] == js[3]:
            return self.patch(js[0]).height(xs - js[0] * self.step, ys)
        return np.array([float(self.patch(j).height(np.array(x - j * self.step), np.array(y)))
                         for j, x, y in zip(js, xs, ys, strict=True)])
