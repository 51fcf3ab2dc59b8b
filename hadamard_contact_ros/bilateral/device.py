"""One bilateral device per period: saturate the actuator, integrate, respect the end stops."""

from __future__ import annotations

from hadamard_contact_ros.bilateral.params import PlantParams
from hadamard_contact_ros.core.elementwise import clip, where
from hadamard_contact_ros.core.plant import LinearActuatorModel


def model_of(p: PlantParams) -> LinearActuatorModel:
    return LinearActuatorModel(mass=p.mass, damping=p.damping, ts=p.ts, integrator=p.integrator,
                               substeps=p.substeps)


def device_step(model: LinearActuatorModel, p: PlantParams, x, v, command, external):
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
