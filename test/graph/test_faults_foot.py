"""Faults injected into the real paddle-foot graph (node processes over DDS): the controller hangs
(SIGSTOP) or dies (SIGKILL) in the middle of a lockstep walk, or pauses in a free-running one; run-time
parameter changes through the nodes' services. The runner is the one of ``experiments/paddle_foot.sh``;
every run leases its own ROS domain with localhost discovery; waits are generous bounds on conditions,
never measurements.
"""

from __future__ import annotations

import dataclasses
import json
import re
import signal

import numpy as np
import pytest
from fault_helpers import FOOT_PLANTS, fault_counters, joined_run, read_text, signal_mid_run, signal_pid, wait_for
from graph_helpers import no_process_left, start_experiment
from test_graph_foot import assert_bag_equals

from hadamard_contact_ros.foot import topics as T
from hadamard_contact_ros.foot.bag_io import recorded_arrays, result_from_bag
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


TRIP = re.compile(r'watchdog: no /foot/effort_command for [\d.]+ s .* at step (\d+);')


def test_free_running_watchdog_zeroes_both_feet_and_resumes(tmp_path):
    """Free-running (plant and controller on their own timers, a quarter of real time), the controller is
    paused (SIGSTOP) mid-walk: after command_timeout (0.05 s of simulated time) the plant applies zero effort
    to both feet and logs it once, keeps walking the path, and takes the commands again when the
    controller continues (SIGCONT); the walk ends with exit 0 (``--allow-faults``: the run is kept, marked
    ``valid: false`` with the watchdog named in metrics.json), and its bag reads with the hole in it."""
    out = tmp_path / 'free'
    plant_log = out / 'logs' / 'paddle_foot_plant.log'
    p = start_experiment(RUNNER, '--icem', 'true', '--steps', '2', '--real-time-factor', '0.25', '--no-figures',
                         '--out', str(out), '--set', 'paddle_foot_plant.timing=free_running',
                         '--set', 'icem_controller.timing=free_running', '--allow-faults')

    def pause(client, pids):
        trip = wait_for(lambda: client.spin(0.05) or TRIP.search(read_text(plant_log)), 60, 'the watchdog to trip',
                        p)
        # (the plant's step from its log: our /clock may lag behind it, never run ahead)
        tripped = int(trip.group(1))
        wait_for(lambda: client.spin(0.05) or client.step > tripped + 150, 60, '150 steps at zero effort', p)
        signal_pid(pids['icem_controller'], signal.SIGCONT)

    stdout, stderr, pids = signal_mid_run(p, out, 'icem_controller', signal.SIGSTOP, after_step=300,
                                          plants=FOOT_PLANTS, then=pause)
    assert p.returncode == 0, stdout + stderr
    assert 'warning: invalid run kept (--allow-faults)' in stderr, stderr
    metrics = json.loads((out / 'metrics.json').read_text())
    assert metrics['valid'] is False
    assert any(r.startswith('paddle_foot_plant: watchdog_steps=') for r in metrics['reasons']), metrics['reasons']
    log = read_text(plant_log)
    trips = re.findall(r'watchdog: no /foot/effort_command for ([\d.]+) s .* at step (\d+); applying '
                       r'\(0\.0, 0\.0, 0\.0, 0\.0, 0\.0, 0\.0\) \(the safe state\)', log)
    assert trips and 'watchdog: fresh /foot/effort_command again' in log, log[-2000:]
    c = fault_counters(plant_log)
    assert c['watchdog_trips'] == len(trips) and c['watchdog_steps'] > 100, c
    assert no_process_left(pids) == []
    r = result_from_bag(out / 'bag')
    steps = len(r.t) - 1
    assert steps == c['step']                      # the walk went to its end
    applied = recorded_arrays(out / 'bag')['/foot/joint_states.effort']
    zero = np.flatnonzero((applied == 0.0).all(axis=1))
    zero = zero[zero > 10]                         # (before the first command arrived, it is zero too)
    runs = np.split(zero, np.flatnonzero(np.diff(zero) > 1) + 1)
    longest = max(runs, key=len)
    assert len(longest) > 100 and np.any(applied[longest[-1] + 1:] != 0.0), len(longest)
    # (the controller answers the states queued while it was stopped when it continues, so the bag holds
    # commands for those steps too: late ones, which the plant's zero effort shows it did not apply then)
    assert np.all(np.isfinite(r.q)) and np.all(np.isfinite(r.forces))
    first_trip = float(trips[0][0])
    print(f'\nfoot free-running: watchdog tripped {len(trips)}x (first after {first_trip:.3f} s without a command, '
          f'at step {trips[0][1]}), {len(longest)} steps at zero effort, {c["watchdog_steps"]} watchdog steps; '
          f'walk of {steps} steps finished, peak corner force {r.forces.max():.0f} N')


def test_runtime_parameters_through_the_set_parameters_service(tmp_path):
    """While the walk runs, through the nodes' set_parameters services: bad values and changes of the walk,
    the time grid or the world are refused with the reason; good ones (gains and a heave limit) are taken at
    the controller's next step and re-published on /foot/parameters, and the bag equals simulate with the
    change at that step."""
    out = tmp_path / 'params'
    # The walk is held (the plant stopped) while the controller's changes are made, so they land at the
    # step after the hold, whatever the service calls cost on a busy machine; the plant's stall limit is
    # raised so that the hold is not taken for a hung graph.
    p = start_experiment(RUNNER, '--icem', 'true', '--steps', '6', '--real-time-factor', '1.0', '--no-figures',
                         '--out', str(out), '--set', 'paddle_foot_plant.stall_timeout=600.0')
    with joined_run(p, out, after_step=300, plants=FOOT_PLANTS,
                    services=('icem_controller', 'paddle_foot_plant')) as (client, pids):
        signal_pid(pids['paddle_foot_plant'], signal.SIGSTOP)
        try:
            kp, step_length, period = client.set_parameters('icem_controller', {
                'controller.kp': -5.0, 'walking.step_length': 0.3, 'controller.control_period': 0.002})
            assert not kp.successful and 'controller.kp' in kp.reason, kp.reason
            for r in (step_length, period):
                assert not r.successful and 'cannot change at run time' in r.reason, r.reason
            good = client.set_parameters('icem_controller', {'controller.kp': 3000.0, 'controller.kv': 110.0,
                                                             'controller.heave_force_limit': 500.0})
            assert all(r.successful for r in good), [r.reason for r in good]
        finally:
            signal_pid(pids['paddle_foot_plant'], signal.SIGCONT)
        ground = client.set_parameters('paddle_foot_plant', {'terrain.height_error': 0.0})[0]
        assert not ground.successful and 'cannot change at run time' in ground.reason, ground.reason
        stdout, stderr = p.communicate(timeout=180)
    assert p.returncode == 0, stdout + stderr
    found = re.findall(r'step (\d+): now ICEM \(kp 3000, kv 110, dob_gain 600\)',
                       read_text(out / 'logs' / 'icem_controller.log'))
    assert len(found) == 1
    k = int(found[0])
    cfg = load_config(out / 'params.yaml')
    changed = dataclasses.replace(cfg.controller, kp=3000.0, kv=110.0, heave_force_limit=500.0)
    offline = simulate(cfg, controller_changes={k: changed})
    assert 300 < k < len(offline.t) - 300, (k, len(offline.t))  # else the service calls took most of the walk
    graph = assert_bag_equals(out / 'bag', offline, tmp_path / 'offline')
    command = graph[f'{T.COMMAND}.effort']
    assert np.abs(command[k:, [0, 3]]).max() <= 500.0 + 1e-9
    assert not np.allclose(command[k:], simulate(cfg).command[k:-1].reshape(-1, 6))   # the change did something
    assert json.loads((out / 'metrics.json').read_text())['bag']['parameter_changes'] == 1
    print(f'\nfoot run-time parameters: 4 refused, 3 taken at step {k}; bag equals simulate with the change there')
