"""The time guards of the real nodes, in-process and on a fake clock (no timing in the test): the
free-running plant's command watchdog (zero force after ``command_timeout`` without commands, logged,
resumed on the next fresh one), the refusal of stamps far ahead, in plants and responders, and the
lockstep plant's stall limits (``start_timeout`` at step 0, ``stall_timeout`` after)."""

from __future__ import annotations


import pytest
from rclpy.serialization import serialize_message

from hadamard_contact_ros.bilateral import topics as T
from hadamard_contact_ros.experiment.domain import DomainLease

rclpy = pytest.importorskip('rclpy')

from test_bad_input import joint_state, wrench  # noqa: E402


class FakeTime:
    def __init__(self) -> None:
        self.now = 1000.0

    def monotonic(self) -> float:
        return self.now


def _nodes_on_fake_clock(monkeypatch, ros_args):
    """A master plant and an operator in one context, the plant's monotonic clock faked, the start gate
    passed; yields (plant, operator, clock)."""
    lease = DomainLease()
    monkeypatch.setenv('ROS_DOMAIN_ID', str(lease.domain_id))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    clock = FakeTime()
    import hadamard_contact_ros.ros.plant_base as pb
    monkeypatch.setattr(pb.time, 'monotonic', clock.monotonic)
    ctx = rclpy.Context()
    rclpy.init(args=['--ros-args', *ros_args], context=ctx)
    import rclpy.node as rn
    orig_init = rn.Node.__init__

    def init_in_ctx(self, name, *a, **kw):
        kw.setdefault('context', ctx)
        orig_init(self, name, *a, **kw)

    monkeypatch.setattr(rn.Node, '__init__', init_in_ctx)
    from sim_nodes.operator_node import OperatorNode
    from sim_nodes.plant_node import PlantNode
    plant, operator = PlantNode('master'), OperatorNode()
    monkeypatch.setattr(rn.Node, '__init__', orig_init)
    plant._ready_to_start = lambda: []
    plant._start_gate()
    yield plant, operator, clock
    plant.destroy_node()
    operator.destroy_node()
    rclpy.shutdown(context=ctx)
    lease.release()


@pytest.fixture
def free_nodes(monkeypatch):
    # Defaults otherwise (Ts 1 ms, 3 s).
    yield from _nodes_on_fake_clock(monkeypatch, ['-p', 'timing:=free_running', '-p', 'real_time_factor:=0.5',
                                                  '-p', 'command_timeout:=0.02'])


@pytest.fixture
def lockstep_nodes(monkeypatch):
    yield from _nodes_on_fake_clock(monkeypatch, ['-p', 'stall_timeout:=2.0', '-p', 'start_timeout:=20.0'])


def _feed(node, topic, msg):
    sub = next(s for s in node.subscriptions if s.topic_name == topic)
    sub.callback(serialize_message(msg))


def test_watchdog_zeroes_the_command_after_the_timeout_and_resumes(free_nodes):
    plant, _, clock = free_nodes
    period = plant.ts / 0.5  # wall time per tick at real_time_factor 0.5
    warnings, errors = [], []
    log = plant.get_logger()
    plant.get_logger = lambda: type('L', (), {'error': lambda s, t: errors.append(t),
                                              'warning': lambda s, t: warnings.append(t),
                                              'info': log.info})()
    applied = []
    for k in range(60):
        clock.now += period
        if k < 10 or k >= 40:  # the controller answers steps 0-9, then is silent, then answers again
            _feed(plant, T.MASTER_COMMAND, joint_state(plant.step, [T.MASTER_JOINT], effort=[7.0]))
        _feed(plant, T.MASTER_FORCE, wrench(plant.step, 0.0))
        plant._free_tick()
        applied.append(plant.applied)
    # 0.02 s simulated = 0.04 s wall = 20 ticks of 2 ms without a command: zero force until one arrives.
    assert applied[:10] == [7.0] * 10
    assert applied[10:30] == [7.0] * 20  # held (zero-order hold) while within the timeout
    assert all(a == 0.0 for a in applied[31:40]) and applied[30] in (0.0, 7.0)
    assert applied[40:] == [7.0] * 20
    assert plant.watchdog_trips == 1 and 9 <= plant.watchdog_steps <= 10
    assert len(errors) == 1 and 'watchdog: no /master/effort_command' in errors[0] and 'safe state' in errors[0]
    assert any('watchdog: fresh /master/effort_command again' in w for w in warnings)


def test_free_running_refuses_stamps_far_ahead(free_nodes):
    plant, operator, clock = free_nodes
    clock.now += 0.002
    _feed(plant, T.MASTER_COMMAND, joint_state(0, [T.MASTER_JOINT], effort=[1.0]))
    ahead = plant.step + int(round(1.0 / plant.ts)) + 1
    _feed(plant, T.MASTER_COMMAND, joint_state(ahead, [T.MASTER_JOINT], effort=[99.0]))
    assert plant._latest['command'] == (0, 1.0) and plant.rejects.counts['future'] == 1
    # A command a little ahead (the other plant's clock) is taken.
    _feed(plant, T.MASTER_COMMAND, joint_state(plant.step + 5, [T.MASTER_JOINT], effort=[2.0]))
    assert plant._latest['command'] == (plant.step + 5, 2.0)

    answers = []
    operator._publish_answer = lambda k, a: answers.append(k)
    state = lambda k: joint_state(k, [T.MASTER_JOINT], [0.0], [0.0], [0.0])  # noqa: E731
    _feed(operator, T.MASTER_STATE, state(10))
    _feed(operator, T.MASTER_STATE, state(10 + 2000))   # a jump of 2 s: refused
    _feed(operator, T.MASTER_STATE, state(3001))        # beyond the run (3 s): refused
    _feed(operator, T.MASTER_STATE, state(11))
    assert answers == [10, 11]
    assert operator.rejects.counts['future'] == 2


def test_lockstep_step_zero_waits_start_timeout_then_later_steps_stall_timeout(lockstep_nodes):
    """Step 0's inputs need the whole graph started (the other plant may start seconds later on a loaded
    machine: a CI run once gave up there after a 3 s stall_timeout), so step 0 gets start_timeout; a later
    step without progress gives up after stall_timeout."""
    plant, _, clock = lockstep_nodes
    clock.now += 19.0
    plant._watch()
    assert not plant.done and plant.step == 0  # 19 s at step 0: beyond stall_timeout, within start_timeout
    _feed(plant, T.MASTER_COMMAND, joint_state(0, [T.MASTER_JOINT], effort=[1.0]))
    _feed(plant, T.MASTER_FORCE, wrench(0, 0.0))
    assert plant.step == 1 and not plant.done
    clock.now += 1.9
    plant._watch()
    assert not plant.done
    clock.now += 0.2
    plant._watch()
    assert plant.done and plant.exit_code == 3


def test_lockstep_gives_up_at_step_zero_after_start_timeout(lockstep_nodes):
    plant, _, clock = lockstep_nodes
    clock.now += 20.1
    plant._watch()
    assert plant.done and plant.exit_code == 3 and plant.step == 0
