"""One bilateral device per period: saturate the actuator, integrate, respect the end stops."""

from __future__ import annotations

from functools import lru_cache

from hadamard_contact_ros.bilateral.params import PlantParams
from hadamard_contact_ros.core.elementwise import Elementwise, clip, where
from hadamard_contact_ros.core.plant import LinearActuatorModel


def model_of(p: PlantParams) -> LinearActuatorModel:
    """The plant's transition (cached: the matrix exponential costs 20 us to several ms under load)."""
    return _model(p.mass, p.damping, p.ts, p.integrator, p.substeps)


@lru_cache(maxsize=4096)
def _model(mass: float, damping: float, ts: float, integrator: str, substeps: int) -> LinearActuatorModel:
    return LinearActuatorModel(mass=mass, damping=damping, ts=ts, integrator=integrator, substeps=substeps)


def device_step(model: LinearActuatorModel, p: PlantParams, x: Elementwise, v: Elementwise, command: Elementwise,
                external: Elementwise) -> tuple[Elementwise, Elementwise, Elementwise]:
    """Advance one period; returns ``(x, v, applied)``.

    ``applied`` is the command after saturation at ``force_limit``, held over the period together with the
    external force ``external`` (``f``-convention). At an end stop the position is clamped and the
    velocity into the stop is zeroed (an inelastic stop).
    """
    applied = clip(command, -p.force_limit, p.force_limit)
    x1, v1 = model.step(x, v, applied + external)
    lo, hi = p.position_min, p.position_max
    v1 = where(x1 < lo, clip(v1, 0.0, float('inf')), where(x1 > hi, clip(v1, float('-inf'), 0.0), v1))
    return clip(x1, lo, hi), v1, applied
