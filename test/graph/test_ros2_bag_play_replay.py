"""A replay as ``ros2 bag play`` does it, into a fresh ``bilateral_controller`` started by hand with the
run's ``params.yaml`` and ``replay:=true``: the recorded commands come back, whatever the pacing, and a
dropped message costs only the step it fed, which the controller names.

The bag is recorded here by a short lockstep run in which the operator pushes from the start (so the
commands are not zero). The player (``test/helpers/bag_play.py``) publishes in bag-time order with the
recorded QoS, waits for discovery only, never for an answer. Its depth is 1000, as a
``--qos-profile-overrides-path`` file gives ``ros2 bag play``: with rosbag2's default of 10 a controller
that falls 10 samples behind the player (at ``--rate 5``, 2 ms; a busy machine does that) loses inputs, which
it then names as missed steps (as the dropped-message test shows), so the test would measure the
machine's speed. The player starts paused and resumes once the controller logs ``replay: inputs matched``
(as a user resumes ``ros2 bag play --start-paused``): a reliable publisher that already sees the
controller's subscription may still be unknown to it, and what it sends then arrives only as a late
retransmission, after later steps were answered (on a busy machine, steps 0 to 117 of the paddle-foot
replay were missed so). Where the bag time is the
recorder's receipt time (the newest ``/clock`` tick it had seen), a state of step ``k+1`` can come before
the other state of step ``k`` (the shipped ``test/data/bilateral_0.1s``: taken in its order, a controller
that refuses a step ahead of the next one, as in a run, answers 38 steps and refuses the other 125
states); the replay answers every complete step.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest
from nodes_util import PY, ROOT, replay_into

from hadamard_contact_ros.bag.reader import read_messages
from hadamard_contact_ros.bilateral import topics as T

pytestmark = pytest.mark.graph
PLAY = str(ROOT / 'test' / 'helpers' / 'bag_play.py')
TS_NS = 1_000_000


def _commands(bag: Path, topics=(T.MASTER_COMMAND, T.SLAVE_COMMAND)) -> dict[str, dict[int, tuple]]:
    out: dict[str, dict[int, tuple]] = {t: {} for t in topics}
    for topic, _, _, msg in read_messages(bag, list(out)):
        k = (msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec) // TS_NS
        assert k not in out[topic], (topic, k)  # each step answered once
        out[topic][k] = tuple(float(v) for v in msg.effort)
    return out


def _diff(a: tuple, b: tuple) -> float:
    assert len(a) == len(b)
    return max(abs(x - y) for x, y in zip(a, b))


@pytest.fixture(scope='module')
def recorded(tmp_path_factory) -> Path:
    """A run of 0.2 s whose operator pushes from t = 0 (its bag and params.yaml)."""
    out = tmp_path_factory.mktemp('run') / 'modal'
    r = subprocess.run([PY, '-m', 'hadamard_contact_ros.experiment.bilateral', '--duration', '0.2', '--out', str(out),
                        '--set', 'operator.push_start=0.0', '--set', 'operator.push_duration=0.1'],
                       cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stdout + r.stderr
    return out


def _replay(run: Path, tmp_path: Path, domain: int, expect: int, *play_args: str,
            node: tuple[str, ...] = (PY, '-m', 'hadamard_contact_ros.nodes.bilateral_controller'),
            states: tuple[str, ...] = (T.MASTER_STATE, T.SLAVE_STATE),
            commands: tuple[str, ...] = (T.MASTER_COMMAND, T.SLAVE_COMMAND)) -> tuple[dict, list[str]]:
    """Play the run's ``states`` into a fresh controller (replay mode); returns the ``commands`` it sent
    (as a bag_recorder recorded them) and the controller's log."""
    resume = tmp_path / 'resume'
    ctrl, _ = replay_into([*node, '--ros-args', '--params-file', str(run / 'params.yaml'), '-p', 'replay:=true',
                           '-p', 'autostart:=true'],
                          [PY, PLAY, str(run / 'bag'), '--topics', *states, '--depth', '1000',
                           '--resume-file', str(resume), *play_args],
                          commands, tmp_path / 'replay', domain, expect, resume_file=resume)
    return _commands(tmp_path / 'replay', commands), ctrl.err


def _counters(log: list[str]) -> dict[str, int]:
    line = next(x for x in reversed(log) if 'fault counters:' in x)
    return {k: int(v) for k, v in re.findall(r'(\w+)=(\d+)', line.split('fault counters:', 1)[1])}


@pytest.mark.parametrize('rate', ['1', '5'])
def test_replay_in_bag_time_order_gives_back_every_recorded_command(recorded, tmp_path, domain, rate):
    want = _commands(recorded / 'bag')
    assert len(want[T.MASTER_COMMAND]) == len(want[T.SLAVE_COMMAND]) == 200
    assert max(abs(v[0]) for v in want[T.MASTER_COMMAND].values()) > 1.0  # the operator pushed
    replayed, log = _replay(recorded, tmp_path, domain, 400, '--rate', rate)
    for topic, steps in want.items():
        assert sorted(replayed[topic]) == sorted(steps), topic
        assert max(_diff(replayed[topic][k], v) for k, v in steps.items()) <= 1e-9, topic
    c = _counters(log)
    assert c.get('answered') == 200 and c.get('missed_steps', 0) == 0, c
    assert any('replay: answered 200 steps' in x and 'missed 0: none' in x for x in log), log[-5:]


def test_a_dropped_message_costs_the_step_it_fed_and_is_named(recorded, tmp_path, domain):
    """The slave state of step 37 is left out: step 37 is never answered and the controller names it;
    every other step is answered, those before 37 exactly as recorded. (The later steps are answered from
    an observer state that never saw step 37, so they differ from the recorded ones a little.)"""
    want = _commands(recorded / 'bag')
    replayed, log = _replay(recorded, tmp_path, domain, 398, '--rate', '1', '--drop', f'{T.SLAVE_STATE}:37')
    for topic, steps in want.items():
        assert sorted(replayed[topic]) == [k for k in sorted(steps) if k != 37], topic
        assert max(_diff(replayed[topic][k], steps[k]) for k in range(37)) <= 1e-9, topic
        after = max(_diff(replayed[topic][k], steps[k]) for k in range(38, 200))
        print(f'\n{topic}: largest difference after the gap {after:.3g} N')
    c = _counters(log)
    assert c.get('answered') == 199 and c.get('missed_steps') == 1, c
    assert any('replay: answered 199 steps' in x and 'missed 1: 37' in x for x in log), log[-5:]


def test_foot_controller_replay_gives_back_every_command(tmp_path_factory, tmp_path, domain):
    """The same for ``icem_controller``: a one-landing paddle-foot run's three state topics played at
    ``--rate 5`` give back every recorded ``/foot/effort_command`` (six efforts each) to 1e-9."""
    from hadamard_contact_ros.foot import topics as FT
    out = tmp_path_factory.mktemp('foot') / 'icem'
    r = subprocess.run([PY, '-m', 'hadamard_contact_ros.experiment.paddle_foot', '--steps', '1', '--out', str(out)],
                       cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stdout + r.stderr
    want = _commands(out / 'bag', (FT.COMMAND,))[FT.COMMAND]
    assert len(want) > 1000
    replayed, log = _replay(out, tmp_path, domain, len(want), '--rate', '5',
                            node=(str(Path(PY).parent / 'icem_controller'),),
                            states=(FT.JOINT_STATES, FT.CORNER_GAPS, FT.CORNER_FORCES), commands=(FT.COMMAND,))
    got = replayed[FT.COMMAND]
    assert sorted(got) == sorted(want), (len(got), log[-6:])
    assert max(_diff(got[k], v) for k, v in want.items()) <= 1e-9
    c = _counters(log)
    assert c.get('answered') == len(want) and c.get('missed_steps', 0) == 0, c
