"""Timing parameters of the nodes that take part in the loop (not part of any model)."""

from __future__ import annotations

from dataclasses import dataclass

from hadamard_contact_ros.params.spec import param

TIMING = ('lockstep', 'free_running')


@dataclass(frozen=True)
class LoopParams:
    """Of a plant, the node that keeps time."""

    timing: str = param('lockstep', 'lockstep: advance when all inputs of the step are in; free_running: '
                        'step on a wall-clock timer with whatever arrived (zero-order hold)', choices=TIMING,
                        read_only=True)
    publish_clock: bool = param(False, 'publish /clock (exactly one node of a graph does)', read_only=True)
    real_time_factor: float = param(0.0, 'pace lockstep to the wall clock at this speed-up; 0 = as fast as '
                                    'possible', low=0.0, high=1e6)
    resend_period: float = param(5.0, 'wall time after which a waiting plant re-publishes its state (it also '
                                 'does when a new reader of its state appears)', unit='s', low=0.01,
                                 high=3600.0)
    stall_timeout: float = param(30.0, 'wall time without progress after which the plant gives up '
                                 'after step 0 (exit code 3); 0 = wait forever', unit='s', low=0.0, high=1e6)
    min_subscribers: int = param(0, 'before step 0, wait until the state topic has this many subscribers '
                                 '(e.g. controller, operator and recorder)', low=0, high=1000, read_only=True)
    command_timeout: float = param(0.05, 'free_running watchdog: when no command has arrived for this long '
                                   '(simulated time: wall time x real_time_factor), apply zero actuator force '
                                   'until a fresh one arrives; 0 = off', unit='s', low=0.0, high=1e6)
    free_running_clock: str = param('thread', 'free_running: what paces the steps; thread: a thread of its own '
                                    'sleeping to absolute deadlines on a grid shared by every plant; timer: an '
                                    'rclpy timer in the executor', choices=('thread', 'timer'), read_only=True)
    start_timeout: float = param(60.0, 'wall time to wait for inputs and subscribers before step 0, '
                                 'and for the inputs of step 0 (exit code 3); 0 = wait forever', unit='s', low=0.0, high=1e6, read_only=True)


@dataclass(frozen=True)
class ResponderParams:
    """Of a node that answers the plants' steps (controller, operator, environment)."""

    timing: str = param('lockstep', 'lockstep: answer step k from step-k inputs; free_running: answer each '
                        'trigger input with the latest of the others', choices=TIMING, read_only=True)
    duration: float = param(3.0, 'steps at t >= duration are not answered (the plants stop there)', unit='s',
                            low=0.0, high=1e6, read_only=True)
    answer_cache: int = param(64, 'answered steps kept for re-publishing on a re-sent input', low=1,
                              high=100000, read_only=True)
