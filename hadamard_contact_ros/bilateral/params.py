"""Parameters of the bilateral system, Table I values and the default experiment (docs/design.md,
"Bilateral system").

Each dataclass is the parameter set of one node; the field names are the ROS parameter names and
``config/bilateral.yaml`` sets them per node. ``ts`` (the control period) and ``duration`` appear in
several nodes and are set once in the file's ``/**`` section.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from hadamard_contact_ros.params.errors import ParameterError
from hadamard_contact_ros.params.spec import param

CONTROLLERS = ('modal', 'position_symmetric', 'position_symmetric_dob', 'modal_cdob', 'modal_tdpa')
FORCE_SENSING = ('rfob', 'sensor')
PROFILES = ('minimum_jerk', 'step', 'sine', 'hold')


def _ts() -> Any:
    return param(0.001, 'control period Ts; every loop message is stamped k*Ts', unit='s', low=1e-5, high=0.1,
                 read_only=True)


@dataclass(frozen=True)
class PlantParams:
    """One 1-DOF device ``J x'' + D x' = F + f`` (Table I: J = 0.5 kg, D = 0.1 N s/m)."""

    ts: float = _ts()
    duration: float = param(3.0, 'simulated time after which the plant publishes its last state and exits 0',
                            unit='s', low=0.0, high=1e6, read_only=True)
    mass: float = param(0.5, 'inertia J', unit='kg', low=1e-4, high=1e4)
    damping: float = param(0.1, 'viscous friction D', unit='N s/m', low=0.0, high=1e5)
    initial_position: float = param(0.0, 'position at t = 0', unit='m', low=-10.0, high=10.0, read_only=True)
    initial_velocity: float = param(0.0, 'velocity at t = 0', unit='m/s', low=-10.0, high=10.0, read_only=True)
    integrator: str = param('exact', 'exact zero-order-hold transition, or rk4 with substeps',
                            choices=('exact', 'rk4'), read_only=True)
    substeps: int = param(10, 'RK4 steps per control period (integrator rk4)', low=1, high=10000, read_only=True)
    force_limit: float = param(100.0, 'actuator saturation |F| <= force_limit, applied by the plant',
                               unit='N', low=0.0, high=1e6)
    position_min: float = param(-1.0, 'lower end stop (position clamped, velocity zeroed there)', unit='m',
                                low=-100.0, high=100.0)
    position_max: float = param(1.0, 'upper end stop', unit='m', low=-100.0, high=100.0)

    def _check(self) -> None:
        if self.position_min >= self.position_max:
            raise ParameterError(f'position_min={self.position_min} must be below position_max={self.position_max}')
        if not self.position_min <= self.initial_position <= self.position_max:
            raise ParameterError(f'initial_position={self.initial_position} outside '
                                 f'[position_min, position_max] = [{self.position_min}, {self.position_max}]')

    @property
    def steps(self) -> int:
        """Number of control periods in the run (the last state is at ``steps * ts``)."""
        return int(round(self.duration / self.ts))


@dataclass(frozen=True)
class ControllerParams:
    """The modal bilateral controller (eqs. (13), (15)) and its baselines."""

    ts: float = _ts()
    controller: str = param('modal', 'modal (Fig. 3); position_symmetric (Fig. 2: no sum-mode control); '
                            'position_symmetric_dob (sum-mode DOB with zero acceleration reference); modal_cdob (modal '
                            'with a communication disturbance observer for a delayed link, docs/cdob.md); modal_tdpa '
                            '(modal with time-domain passivity control of the delayed link, docs/tdpa.md)',
                            choices=CONTROLLERS)
    kp: float = param(900.0, 'difference-mode position gain Kp', unit='1/s^2', low=0.0, high=1e8)
    kv: float = param(60.0, 'difference-mode velocity gain Kv', unit='1/s', low=0.0, high=1e5)
    observer_cutoff: float = param(600.0, 'disturbance observer cutoff g of Q(s) = g/(s+g)', unit='rad/s',
                                   low=1.0, high=1e5)
    reaction_observer_cutoff: float = param(600.0, 'reaction force observer cutoff', unit='rad/s', low=1.0,
                                            high=1e5)
    modal_nominal_mass: float = param(1.0, 'nominal modal inertia J_vn per mode (H2^T J H2 = 2 J = 1 kg)',
                                      unit='kg', low=1e-4, high=1e4)
    modal_nominal_damping: float = param(0.2, 'known modal viscosity D_vn removed by the RFOB (2 D)',
                                         unit='N s/m', low=0.0, high=1e5)
    virtual_mass: float = param(0.5, 'sum-mode virtual mass Mv', unit='kg', low=1e-4, high=1e4)
    virtual_damping: float = param(0.1, 'sum-mode virtual damping Bv', unit='N s/m', low=0.0, high=1e5)
    sum_force_command: float = param(0.0, 'sum-mode force command F_vs_cmd (eq. (15)); 0 in teleoperation',
                                     unit='N', low=-1e4, high=1e4)
    difference_position_command: float = param(0.0, 'difference-mode position command x_vd_cmd; 0 = track',
                                               unit='m', low=-1.0, high=1.0)
    force_sensing: str = param('rfob', 'sum-mode reaction force from the RFOB, or from the force topics',
                               choices=FORCE_SENSING)
    force_limit: float = param(100.0, 'actuator saturation per device |F| <= force_limit; the observers are '
                               'fed the saturated force (anti-windup)', unit='N', low=0.0, high=1e6)
    cdob_cutoff: float = param(100.0, 'modal_cdob: cutoff g of the communication disturbance observer\'s '
                               'Q(s) = g/(s+g)', unit='rad/s', low=0.01, high=1e5)
    cdob_kp: float = param(3000.0, 'modal_cdob: difference-mode position gain', unit='1/s^2', low=0.0, high=1e8)
    cdob_kv: float = param(0.0, 'modal_cdob: difference-mode velocity gain', unit='1/s', low=0.0, high=1e5)
    cdob_damping: float = param(200.0, 'modal_cdob: damping of each device on its own velocity, in the '
                                'sum-mode law in place of Bv (the link carries forces only)', unit='N s/m',
                                low=0.0, high=1e5)
    channel_delay_steps: int = param(0, 'one-way delay of the master-slave link in control periods (the '
                                     'controller is on the slave side: the master state reaches it, and its '
                                     'master command reaches the master, this many steps late)', low=0,
                                     high=10000, read_only=True)
    channel_jitter_steps: int = param(0, 'extra one-way delay drawn per sample from 0..this many steps',
                                      low=0, high=1000, read_only=True)
    channel_loss: float = param(0.0, 'probability that a sample on the master-slave link is lost (the '
                                'receiver holds the last one)', low=0.0, high=0.95, read_only=True)
    channel_seed: int = param(0, 'seed of the link\'s jitter and loss draws (deterministic per step)', low=0,
                              high=2**31 - 1, read_only=True)
    tdpa_initial_energy: float = param(0.001, 'modal_tdpa: energy each port\'s passivity observer starts with '
                                       '(the network may give out at most twice this more than it took in)',
                                       unit='J', low=0.0, high=1.0)
    tdpa_harvest_damping: float = param(30.0, 'modal_tdpa: damping the master side adds to the master command; the '
                                        'energy it takes from the hand funds the slave while no force feedback '
                                        'has arrived yet', unit='N s/m', low=0.0, high=1e4)
    tdpa_master_reserve: float = param(0.002, 'modal_tdpa: energy the master port keeps for itself (energy '
                                       'reflection); the surplus goes to the slave', unit='J', low=0.0, high=1e3)
    tdpa_slave_reserve: float = param(0.01, 'modal_tdpa: energy the slave port keeps for itself; the surplus '
                                      'goes to the master', unit='J', low=0.0, high=1e3)


@dataclass(frozen=True)
class OperatorParams:
    """The human operator as an impedance ``f_h = Kh (x_hd - x_m) + Bh (x_hd' - x_m')`` around a motion."""

    ts: float = _ts()
    stiffness: float = param(300.0, 'hand stiffness Kh', unit='N/m', low=0.0, high=1e6)
    damping: float = param(20.0, 'hand damping Bh', unit='N s/m', low=0.0, high=1e5)
    profile: str = param('minimum_jerk', 'target motion x_hd: minimum_jerk push and return, step, sine, hold',
                         choices=PROFILES)
    amplitude: float = param(0.04, 'push distance (minimum_jerk, step) or sine amplitude', unit='m', low=-1.0,
                             high=1.0)
    push_start: float = param(0.2, 'start of the push (minimum_jerk), of the step, or of the sine', unit='s',
                              low=0.0, high=1e6)
    push_duration: float = param(0.5, 'duration of the minimum-jerk push', unit='s', low=1e-3, high=1e6)
    return_start: float = param(1.7, 'start of the minimum-jerk return', unit='s', low=0.0, high=1e6)
    return_duration: float = param(0.5, 'duration of the minimum-jerk return', unit='s', low=1e-3, high=1e6)
    frequency: float = param(1.0, 'sine frequency', unit='Hz', low=0.0, high=1e3)

    def _check(self) -> None:
        if self.profile == 'minimum_jerk' and self.return_start < self.push_start + self.push_duration:
            raise ParameterError(f'return_start={self.return_start} must not precede the end of the push '
                                 f'(push_start + push_duration = {self.push_start + self.push_duration})')


@dataclass(frozen=True)
class WallParams:
    """A unilateral spring-damper wall (Table I: Ke = 4000 N/m, Be = 150 N s/m) in front of the slave."""

    ts: float = _ts()
    enabled: bool = param(True, 'false: free space (no wall), for maneuverability runs')
    position: float = param(0.02, 'wall surface; contact while x_s > position', unit='m', low=-10.0, high=10.0)
    stiffness: float = param(4000.0, 'Ke', unit='N/m', low=0.0, high=1e8)
    damping: float = param(150.0, 'Be', unit='N s/m', low=0.0, high=1e6)
