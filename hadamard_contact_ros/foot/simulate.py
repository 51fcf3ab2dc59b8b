"""Offline single-process run of a whole walk: both feet, each landing on its own terrain patch.

Per control step ``k`` (``t_k = k Ts``), in exactly this order (the lockstep graph does the same):

1. each plant measures its state ``k`` (joint states, gaps, corner forces);
2. the walking pattern is evaluated at ``t_k``;
3. each foot's controller computes its command for step ``k`` from those step-``k`` inputs;
4. each plant integrates to ``k + 1`` with its command held.

Both feet are simulated (left = foot 0 stands on the flat foothold 0 at ``t = 0`` carrying the body,
right = foot 1 lifts off from foothold -1); landings ``j = 1..steps`` alternate right, left, ... and each
lands on patch ``j`` of its lane. All state is explicit and the random terrain comes from a seeded
``numpy.random.default_rng``, so a run is a pure function of its :class:`FootSimConfig`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from hadamard_contact_ros.foot.controller import ControllerState, IcemController
from hadamard_contact_ros.foot.dynamics import FootPlant, FootState
from hadamard_contact_ros.foot.geometry import force_modes, gap_modes
from hadamard_contact_ros.foot.params import FootSimConfig, IcemControllerParams
from hadamard_contact_ros.foot.terrain import Patch, Terrain
from hadamard_contact_ros.foot.walking import STANCE, WalkingPattern


@dataclass
class FootResult:
    """Arrays per control step ``k = 0..K`` (axis 0) and foot (axis 1)."""

    config: FootSimConfig
    t: NDArray[np.float64]                 # (K+1,)
    com_x: NDArray[np.float64]             # (K+1,) body CoM (LIPM)
    zmp: NDArray[np.float64]               # (K+1,)
    foot_x: NDArray[np.float64]            # (K+1, 2) planned horizontal foot position
    plan_z: NDArray[np.float64]            # (K+1, 2) planned sole height
    plan_load: NDArray[np.float64]         # (K+1, 2) planned leg load [N]
    plan_stance: NDArray[np.bool_]         # (K+1, 2)
    q: NDArray[np.float64]                 # (K+1, 2, 3) heave, roll, pitch
    qd: NDArray[np.float64]                # (K+1, 2, 3)
    gaps: NDArray[np.float64]              # (K+1, 2, 4) true corner gaps (analysis)
    forces: NDArray[np.float64]            # (K+1, 2, 4) true corner ground forces (analysis)
    gaps_measured: NDArray[np.float64]     # (K+1, 2, 4) what the gap sensors read (range, noise)
    forces_measured: NDArray[np.float64]   # (K+1, 2, 4) what the force sensors read (noise)
    ground: NDArray[np.float64]            # (K+1, 2, 4) true ground height under the corners (analysis only)
    command: NDArray[np.float64]           # (K+1, 2, 3) heave force, roll torque, pitch torque
    command_reference: NDArray[np.float64]  # (K+1, 2, 3) the command asked for before the controller's limits
    gap_modes: NDArray[np.float64]         # (K+1, 2, 4) controller's view (from the measured gaps)
    force_modes: NDArray[np.float64]       # (K+1, 2, 4) controller's view (from the measured forces)
    control: NDArray[np.int8]              # (K+1, 2, 4) control per mode (controller.POSITION, ...)
    situation: NDArray[np.int8]            # (K+1, 2)
    load_ref: NDArray[np.float64]          # (K+1, 2)
    saturated: NDArray[np.bool_]           # (K+1, 2) the controller cut the command at a limit
    landings: list[tuple[int, int, float]] = field(default_factory=list)   # (j, foot, planned touchdown)
    patches: list[Patch] = field(default_factory=list)

    @property
    def true_gap_modes(self) -> NDArray[np.float64]:
        """Gap modes of the true gaps (no sensor range or noise), (K+1, 2, 4)."""
        return gap_modes(self.gaps)

    @property
    def true_force_modes(self) -> NDArray[np.float64]:
        """Force modes of the true ground forces, (K+1, 2, 4)."""
        return force_modes(self.forces)

    @property
    def body_weight(self) -> float:
        return self.config.walking.body_mass * self.config.walking.gravity


def build(config: FootSimConfig) -> tuple[WalkingPattern, Terrain, list[FootPlant], IcemController]:
    """The pieces of a run (the graph's nodes build the same from the same parameters)."""
    pattern = WalkingPattern(config.walking)
    pp, wp = config.plant, config.walking
    terrain = Terrain.from_params(config.terrain, wp.steps, pp.half_length, pp.half_width, wp.step_length,
                                  wp.foot_separation)
    plants = [FootPlant(f, pp, config.ground, terrain, pattern) for f in (0, 1)]
    return pattern, terrain, plants, IcemController(config.controller, config.walking)


def initial_states(pattern: WalkingPattern, plants: list[FootPlant], ctrl: IcemController
                   ) -> tuple[list[FootState], list[ControllerState]]:
    """Both feet at rest at ``t = 0`` (the stance foot carrying the body), controllers started from the
    first measurement and plan. A plant node calls ``rest_state``; a controller node ``initial_state``
    on the step-0 measurement it receives."""
    plan0 = pattern.at(0.0)
    states = [plants[f].rest_state(plan0.feet[f].load) for f in (0, 1)]
    cstates = [ctrl.initial_state(plants[f].measure(states[f]), plan0.feet[f]) for f in (0, 1)]
    return states, cstates


def simulate(config: FootSimConfig | None = None, last_step: int | None = None,
             controller_changes: dict[int, IcemControllerParams] | None = None) -> FootResult:
    """One whole walk; see the module docstring for the order of a step.

    ``last_step``: only up to the state of that step (e.g. where a graph run stopped).
    ``controller_changes`` maps a step to the :class:`IcemControllerParams` used from that step on: what a
    run-time parameter change does to ``icem_controller`` (a new control law, the controller state kept)."""
    config = config or FootSimConfig()
    pattern, terrain, plants, ctrl = build(config)
    changes = controller_changes or {}
    ts = config.plant.control_period
    n = int(round(pattern.duration / ts))
    if last_step is not None:
        n = min(n, last_step)
    shape = (n + 1, 2)
    r = {name: np.zeros(shape + extra) for name, extra in (
        ('foot_x', ()), ('plan_z', ()), ('plan_load', ()), ('q', (3,)), ('qd', (3,)), ('gaps', (4,)),
        ('forces', (4,)), ('gaps_measured', (4,)), ('forces_measured', (4,)), ('ground', (4,)),
        ('command', (3,)), ('command_reference', (3,)), ('gap_modes', (4,)), ('force_modes', (4,)), ('load_ref', ()))}
    plan_stance = np.zeros(shape, dtype=bool)
    control = np.zeros(shape + (4,), dtype=np.int8)
    situation = np.zeros(shape, dtype=np.int8)
    saturated = np.zeros(shape, dtype=bool)
    com_x, zmp, t_arr = np.zeros(n + 1), np.zeros(n + 1), np.arange(n + 1, dtype=np.float64) * ts

    states, cstates = initial_states(pattern, plants, ctrl)
    for k in range(n + 1):
        t = k * ts
        if k in changes:
            ctrl = IcemController(changes[k], config.walking)
        meas = [plants[f].measure(states[f]) for f in (0, 1)]
        plan = pattern.at(t)
        com_x[k], zmp[k] = plan.com_x, plan.zmp
        for f in (0, 1):
            fp = plan.feet[f]
            cstates[f], cmd, diag = ctrl.step(cstates[f], meas[f], fp)
            m = meas[f]
            r['foot_x'][k, f], r['plan_z'][k, f], r['plan_load'][k, f] = fp.x, fp.z, fp.load
            plan_stance[k, f] = fp.phase == STANCE
            r['q'][k, f], r['qd'][k, f] = m.q, m.qd
            r['gaps_measured'][k, f], r['forces_measured'][k, f] = m.gaps, m.forces
            r['gaps'][k, f], r['forces'][k, f] = plants[f].truth(states[f])
            r['ground'][k, f] = plants[f].ground_heights(t)
            r['command'][k, f] = cmd
            r['command_reference'][k, f], saturated[k, f] = diag.reference, diag.saturated
            r['gap_modes'][k, f], r['force_modes'][k, f] = diag.gap_modes, diag.force_modes
            control[k, f] = diag.control
            situation[k, f] = diag.situation
            r['load_ref'][k, f] = diag.load_ref
            if k < n:
                states[f] = plants[f].step(states[f], cmd)
    return FootResult(config=config, t=t_arr, com_x=com_x, zmp=zmp, plan_stance=plan_stance, control=control,
                      situation=situation, saturated=saturated, landings=pattern.landings(),
                      patches=list(terrain.patches), **r)


def result_from_measurements(config: FootSimConfig, q: NDArray[np.float64], qd: NDArray[np.float64],
                             gaps: NDArray[np.float64], forces: NDArray[np.float64],
                             command: NDArray[np.float64], control: NDArray[np.int8] | None = None,
                             situation: NDArray[np.int8] | None = None,
                             load_ref: NDArray[np.float64] | None = None,
                             command_reference: NDArray[np.float64] | None = None) -> FootResult:
    """A :class:`FootResult` from per-step arrays recorded elsewhere (e.g. read from a bag of the graph),
    shapes ``(K+1, 2, n)`` indexed by step: the plan and the true ground are recomputed from ``config``
    (they are pure functions of it), and the modes from the given gaps and forces; without
    ``command_reference`` (a bag without ``/foot/saturation``) it is NaN and nothing counts as saturated.
    Without sensor noise the recorded gaps and forces are the truth, so
    :func:`~hadamard_contact_ros.foot.metrics.run_metrics` gives the metrics of the run; with noise they are
    the readings and the metrics judge those."""
    pattern, terrain, plants, _ = build(config)
    n = q.shape[0]
    ts = config.plant.control_period
    t = np.arange(n, dtype=np.float64) * ts
    com_x, zmp = np.zeros(n), np.zeros(n)
    foot_x, plan_z, plan_load = np.zeros((n, 2)), np.zeros((n, 2)), np.zeros((n, 2))
    plan_stance = np.zeros((n, 2), dtype=bool)
    ground = np.zeros((n, 2, 4))
    for k in range(n):
        plan = pattern.at(k * ts)
        com_x[k], zmp[k] = plan.com_x, plan.zmp
        for f in (0, 1):
            fp = plan.feet[f]
            foot_x[k, f], plan_z[k, f], plan_load[k, f] = fp.x, fp.z, fp.load
            plan_stance[k, f] = fp.phase == STANCE
            ground[k, f] = plants[f].ground_heights(k * ts)
    g = np.asarray(gaps, dtype=float)
    fo = np.asarray(forces, dtype=float)
    return FootResult(
        config=config, t=t, com_x=com_x, zmp=zmp, foot_x=foot_x, plan_z=plan_z, plan_load=plan_load,
        plan_stance=plan_stance, q=np.asarray(q, dtype=float), qd=np.asarray(qd, dtype=float), gaps=g,
        forces=fo, gaps_measured=g, forces_measured=fo, ground=ground, command=np.asarray(command, dtype=float),
        gap_modes=gap_modes(g), force_modes=force_modes(fo),
        control=np.zeros((n, 2, 4), dtype=np.int8) if control is None else np.asarray(control, dtype=np.int8),
        situation=np.zeros((n, 2), dtype=np.int8) if situation is None else np.asarray(situation, dtype=np.int8),
        load_ref=np.zeros((n, 2)) if load_ref is None else np.asarray(load_ref, dtype=float),
        command_reference=(np.full((n, 2, 3), np.nan) if command_reference is None
                           else np.asarray(command_reference, dtype=float)),
        saturated=_cut(command, command_reference),
        landings=pattern.landings(), patches=list(terrain.patches))


def _cut(command: NDArray[np.float64], reference: NDArray[np.float64] | None) -> NDArray[np.bool_]:
    """Per step and foot: the command differs from the one asked for (a NaN row, never sent, does not)."""
    command = np.asarray(command, dtype=float)
    if reference is None:
        return np.zeros(command.shape[:2], dtype=bool)
    cut = (np.abs(np.asarray(reference, dtype=float) - command) > 0.0).any(axis=-1)
    return np.asarray(cut, dtype=np.bool_)
