"""Faults injected into the real paddle-foot graph (node processes over DDS, issue 6): the controller hangs
(SIGSTOP) or dies (SIGKILL) in the middle of a lockstep walk. The runner is the one of
``experiments/paddle_foot.sh``; every run leases its own ROS domain with localhost discovery; waits are
generous bounds on conditions, never measurements.
"""

from __future__ import annotations

import re
import signal

import numpy as np
import pytest

from fault_helpers import FOOT_PLANTS, read_text, signal_mid_run
from graph_helpers import no_process_left, start_experiment
from hadamard_contact_ros.foot.bag_io import result_from_bag
from hadamard_contact_ros.foot.config import load_config
from hadamard_contact_ros.foot.simulate import simulate

pytestmark = pytest.mark.graph
RUNNER = 'hadamard_contact_ros.experiment.paddle_foot'
STALL = 3.0
"""stall_timeout of the plant [s]: small, so the test is short; only steps > 0 get it (step 0 has
start_timeout, 60 s), and a lockstep loop of a running graph makes progress every millisecond or so."""


def _walk_with_a_faulty_controller(out, sig: int):
    """A 20-landing ICEM walk (15.6 s simulated, paced at real time so it cannot end first); once the plant
    is past step 300 the controller gets ``sig``. Returns the runner's (exit code, stderr) and the pids."""
    p = start_experiment(RUNNER, '--icem', 'true', '--steps', '20', '--real-time-factor', '1.0', '--no-figures',
                         '--out', str(out), '--set', f'paddle_foot_plant.stall_timeout={STALL}')
    stdout, stderr, pids = signal_mid_run(p, out, 'icem_controller', sig, after_step=300, plants=FOOT_PLANTS)
    return p.returncode, stdout + stderr, pids


def _assert_bag_equals_simulate(out) -> int:
    """The bag kept is readable and, up to where the run stopped, is the offline walk; its last step."""
    graph = result_from_bag(out / 'bag')
    k = len(graph.t) - 1
    offline = simulate(load_config(out / 'params.yaml'), last_step=k)
    assert len(offline.t) == k + 1
    # states 0..k; the answers to step k were never (or not all) sent, so their row is left out
    for name in ('q', 'qd', 'gaps', 'forces'):
        np.testing.assert_allclose(getattr(graph, name), getattr(offline, name), rtol=0, atol=1e-9, err_msg=name)
    for name in ('command', 'command_reference', 'control', 'situation', 'load_ref'):
        g, o = getattr(graph, name)[:-1], getattr(offline, name)[:-1]
        assert np.all(np.isfinite(g)), name
        np.testing.assert_allclose(g, o, rtol=0, atol=1e-9, err_msg=name)
    return k


def test_hung_controller_stalls_the_plant_which_names_the_missing_input(tmp_path):
    """SIGSTOP: the plant waits, saying which input of which step (once a second); after stall_timeout it
    exits 3, and the runner exits 1 with FAILED naming the plant, its exit code and the missing input."""
    out = tmp_path / 'stall'
    code, output, pids = _walk_with_a_faulty_controller(out, signal.SIGSTOP)
    assert code == 1, output
    assert 'FAILED: node paddle_foot_plant failed (exit code 3)' in output, output
    assert 'waiting for /foot/effort_command' in output, output
    log = read_text(out / 'logs' / 'paddle_foot_plant.log')
    stalled = re.findall(rf'stalled at step (\d+) for {STALL:g} s, waiting for /foot/effort_command', log)
    assert len(stalled) == 1, log[-2000:]
    s = int(stalled[0])
    waits = [int(w) for w in re.findall(r'step (\d+): waiting [\d.]+ s for /foot/effort_command', log)]
    assert waits and set(waits) == {s}, (waits, s)
    assert no_process_left(pids) == []
    k = _assert_bag_equals_simulate(out)
    assert 300 < k <= s <= k + 2, (k, s)
    print(f'\nfoot stall: controller stopped, plant stalled at step {s} ({len(waits)} waiting lines), '
          f'bag holds states 0..{k} equal to simulate')


def test_killed_controller_fails_loudly_and_leaves_a_readable_bag(tmp_path):
    """SIGKILL: the runner notices the dead controller itself (no stall_timeout needed), exits 1 naming it,
    stops the rest; the bag is readable and equals simulate up to there."""
    out = tmp_path / 'killed'
    code, output, pids = _walk_with_a_faulty_controller(out, signal.SIGKILL)
    assert code == 1, output
    assert f'FAILED: node icem_controller failed (exit code {-signal.SIGKILL})' in output, output
    assert 'stalled at step' not in read_text(out / 'logs' / 'paddle_foot_plant.log')
    assert no_process_left(pids) == []
    k = _assert_bag_equals_simulate(out)
    assert k > 300
    print(f'\nfoot kill: controller killed, bag holds states 0..{k} equal to simulate')
