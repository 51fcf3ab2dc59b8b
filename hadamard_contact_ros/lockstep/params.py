"""Timing parameters of the nodes that take part in the loop (not part of any model)."""

from __future__ import annotations

from dataclasses import dataclass

from hadamard_contact_ros.params.spec import param

TIMING = ('lockstep', 'free_running')
EXPECTED_PUBLISHERS = ('TOPIC=NODE per loop input: the one node whose messages on TOPIC are taken; a publisher '
                       'of any other node on it fails the node (exit 4). An input topic not listed is taken '
                       'from the first publisher seen on it, and others are refused while they are there')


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
    max_lead_steps: int = param(2, 'free_running: a command stamped more than this many steps after the '
                                'plant\'s own step is refused as future (the plants start their first period '
                                'at a common instant, so their step counts agree to within one)', low=0,
                                high=1000, read_only=True)
    expected_publishers: tuple[str, ...] = param((), EXPECTED_PUBLISHERS, read_only=True)
    start_time: float = param(0.0, 'system time (s since the epoch) at which step 0 begins, set before '
                              'activate so that every plant of a run starts at the same instant; 0 = as soon '
                              'as active and connected', unit='s', low=0.0, high=1e11)
    free_running_clock: str = param('thread', 'free_running: what paces the steps; thread: a thread of its own '
                                    'sleeping to absolute deadlines on a grid shared by every plant; timer: an '
                                    'rclpy timer in the executor', choices=('thread', 'timer'), read_only=True)
    start_timeout: float = param(60.0, 'wall time to wait for inputs and subscribers before step 0, '
                                 'and for the inputs of step 0 (exit code 3); 0 = wait forever', unit='s', low=0.0,
                                 high=1e6, read_only=True)


@dataclass(frozen=True)
class ResponderParams:
    """Of a node that answers the plants' steps (controller, operator, environment)."""

    timing: str = param('lockstep', 'lockstep: answer step k from step-k inputs; free_running: answer each '
                        'trigger input with the latest of the others', choices=TIMING, read_only=True)
    duration: float = param(3.0, 'steps at t >= duration are not answered (the plants stop there)', unit='s',
                            low=0.0, high=1e6, read_only=True)
    answer_cache: int = param(64, 'answered steps kept for re-publishing on a re-sent input', low=1,
                              high=100000, read_only=True)
    expected_publishers: tuple[str, ...] = param((), EXPECTED_PUBLISHERS, read_only=True)
    replay: bool = param(False, 'lockstep answers to a replay of recorded inputs (ros2 bag play, bag_player), '
                         'no plant waiting: each complete step is answered in step order, and a step that '
                         'never completes is skipped and counted (missed_steps, named in the log) instead of '
                         'stopping all answers after it; each input is taken from the first publisher seen '
                         '(the player), whatever expected_publishers says', read_only=True)
    replay_window: int = param(1, 'replay: a step still incomplete when a step this many later is complete is '
                               'missed (1 for a replay in stamp order; more tolerates inputs reordered by as '
                               'many steps)', low=1, high=100000, read_only=True)
