"""Replay for regression: a recorded bag's plant states, played by ``bag_player`` into a fresh
``bilateral_controller`` (lockstep, its own process), give back exactly the commands recorded in the bag.

The bag under ``test/data/bilateral_0.1s`` was recorded by ``experiments/bilateral.sh --duration 0.1``
(with its ``params.yaml``, the run's effective parameters); regenerate it the same way if the message
layout changes. The controller's observers take the applied force from the states' effort, so the states
alone determine its answers. The player runs with ``--stamp-order``: the bag holds each step's messages in
the order the recorder received them, which across topics is not step order, and the stateful controller
refuses a step ahead of the one it expects.
"""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import pytest
from nodes_util import PY, Proc, recorder, ros_env

from hadamard_contact_ros.bag.errors import BagError
from hadamard_contact_ros.bag.reader import bag_info, read_messages
from hadamard_contact_ros.bilateral import topics as T

pytestmark = pytest.mark.graph
DATA = Path(__file__).resolve().parents[1] / 'data' / 'bilateral_0.1s'


def _commands(bag: Path) -> dict[str, dict[int, bytes]]:
    out: dict[str, dict[int, tuple]] = {T.MASTER_COMMAND: {}, T.SLAVE_COMMAND: {}}
    for topic, _, _, msg in read_messages(bag, list(out)):
        ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        out[topic][ns] = (tuple(msg.name), tuple(msg.effort.tolist()))
    return out


def _count(bag: Path) -> int:
    """Messages in a bag being recorded (flushed every 0.25 s; a read during a flush may see a torn tail)."""
    try:
        return bag_info(bag).message_count
    except BagError:
        return 0


def test_player_drives_a_fresh_controller_to_the_recorded_commands(tmp_path, domain):
    shutil.copytree(DATA, tmp_path / 'data')
    recorded = _commands(tmp_path / 'data' / 'bag')
    assert len(recorded[T.MASTER_COMMAND]) == 100
    ctrl = Proc([PY, '-m', 'hadamard_contact_ros.nodes.bilateral_controller', '--ros-args', '--params-file',
                 str(tmp_path / 'data' / 'params.yaml'), '-p', 'autostart:=true'], ros_env(domain))
    rec = recorder(tmp_path, 'replay', domain, f"topics:=['{T.MASTER_COMMAND}', '{T.SLAVE_COMMAND}']",
                   f"wait_for_topics:=['{T.MASTER_COMMAND}', '{T.SLAVE_COMMAND}']")
    play = None
    try:
        rec.wait_line('recording ', timeout=60)
        play = Proc([PY, '-m', 'hadamard_contact_ros.bag.player_node', str(tmp_path / 'data' / 'bag'),
                     '--topics', T.MASTER_STATE, T.SLAVE_STATE, '--clock-topics', T.MASTER_STATE,
                     '--wait-for-subscribers', '1', '--wait-timeout', '60', '--stamp-order'], ros_env(domain))
        assert play.p.wait(120) == 0, play.err
        assert play.lines[-1].startswith('played 202 messages'), play.lines
        # The player does not wait for the controller: let it answer what it has received, then stop.
        deadline = time.monotonic() + 60
        while ctrl.p.poll() is None and time.monotonic() < deadline and _count(tmp_path / 'replay') < 200:
            time.sleep(0.2)
    finally:
        if play is not None:
            play.stop()
        ctrl_code = ctrl.stop()
        rec_code = rec.stop()
    assert ctrl_code == 0 and rec_code == 0, (ctrl.err[-5:], rec.err[-5:])
    replayed = _commands(tmp_path / 'replay')
    for topic in recorded:
        assert replayed[topic] == recorded[topic], (topic, ctrl.err[-8:])
