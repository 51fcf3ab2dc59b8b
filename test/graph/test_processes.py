"""``--processes per-node|per-side|one``: the grouping table, the commands it makes, and per-side lockstep
graphs that equal ``simulate`` to 1e-9 (both systems)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from graph_helpers import REPO, assert_bag_equals_simulate, fifo_allowed, no_process_left, run_experiment

from hadamard_contact_ros.experiment import bilateral as B
from hadamard_contact_ros.experiment import paddle_foot as F
from hadamard_contact_ros.experiment import processes as P
from hadamard_contact_ros.nodes import compose

PARAMS = Path('/nonexistent/params.yaml')


def _nodes(specs) -> dict[str, tuple[str, ...]]:
    """Process name -> the nodes it runs, read back from its command line."""
    out = {}
    for s in specs:
        argv = s.argv()
        out[s.name] = tuple(argv[argv.index('--nodes') + 1].split(',')) if '--nodes' in argv else (s.name,)
    return out


def test_sides_cover_every_node_once():
    for sides, nodes in ((B.SIDES, B.PLANTS + B.RESPONDERS), (F.SIDES, (F.PLANT, F.CONTROLLER))):
        listed = [n for ns in sides.values() for n in ns]
        assert sorted(listed) == sorted(nodes)
        assert all(n in compose.NODES for n in listed)
    assert B.SIDES['master'] == ('master_plant', 'operator')
    assert set(B.SIDES['slave']) == {'slave_plant', 'environment', 'bilateral_controller'}


def test_groups_per_mode():
    sides = {'a': ('x', 'y'), 'b': ('z',)}
    assert P.groups('per-node', sides, 'all') == [P.Group('x', ('x',)), P.Group('y', ('y',)), P.Group('z', ('z',))]
    assert P.groups('per-side', sides, 'all') == [P.Group('a_side', ('x', 'y')), P.Group('b_side', ('z',))]
    assert P.groups('one', sides, 'all') == [P.Group('all', ('x', 'y', 'z'))]
    with pytest.raises(ValueError, match='per-side'):
        P.groups('two', sides, 'all')


@pytest.mark.parametrize('mode', P.PROCESSES)
def test_bilateral_processes(mode):
    answering, finishing = B.graph_specs(PARAMS, mode, 'events')
    got = {**_nodes(answering), **_nodes(finishing)}
    assert sorted(n for ns in got.values() for n in ns) == sorted(B.PLANTS + B.RESPONDERS)
    # the processes holding a plant end the run; the others answer until stopped
    assert all(any(n in B.PLANTS for n in got[s.name]) for s in finishing)
    assert not any(n in B.PLANTS for s in answering for n in got[s.name])
    expected = {'per-node': {n: (n,) for n in B.PLANTS + B.RESPONDERS},
                'per-side': {'master_side': B.SIDES['master'], 'slave_side': B.SIDES['slave']},
                'one': {'bilateral_graph': B.SIDES['master'] + B.SIDES['slave']}}[mode]
    assert got == expected
    for s in answering + finishing:
        argv = s.argv()
        assert argv[argv.index('--params-file') + 1] == str(PARAMS)
        # one node per process: renamed as asked; composed nodes keep their own names
        assert ('-r' in argv) == (mode == 'per-node')


def test_foot_processes():
    for mode, names in (('per-node', ['icem_controller', 'paddle_foot_plant']),
                        ('per-side', ['controller_side', 'robot_side']), ('one', ['paddle_foot_graph'])):
        g = F.graph_of(PARAMS, Path('/nonexistent/bag'), 'mcap', mode, 'events')
        assert [s.name for s in g.answering + g.finishing] == names
        assert [s.name for s in g.finishing] == names[-1:]


def test_nice_sets_the_process_and_its_autogroup():
    _, finishing = B.graph_specs(PARAMS, 'per-node', 'events', nice=-5)
    argv = finishing[0].argv()
    assert Path(argv[0]).name == 'sh' and argv[1] == '-c'
    assert 'echo -5 > /proc/self/autogroup' in argv[2] and 'exec nice -n -5 "$0" "$@"' in argv[2]
    assert Path(argv[3]).name == 'master_plant' and argv[4:6] == ['--executor', 'events']


def test_realtime_runs_the_process_under_chrt_and_the_recorder_below_it():
    _, finishing = B.graph_specs(PARAMS, 'per-side', 'events', realtime=80)
    argv = finishing[0].argv()
    assert Path(argv[0]).name == 'chrt' and argv[1:3] == ['-f', '80'] and Path(argv[3]).name == 'compose'
    rec = B.recorder_spec(Path('/tmp/bag'), 'mcap', realtime=80).argv()
    assert Path(rec[0]).name == 'chrt' and rec[1:3] == ['-f', '70'] and Path(rec[3]).name == 'bag_recorder'
    assert Path(B.recorder_spec(Path('/tmp/bag'), 'mcap').argv()[0]).name == 'bag_recorder'


@pytest.mark.graph
@pytest.mark.skipif(not fifo_allowed(), reason='SCHED_FIFO is not allowed here (chrt -f refused)')
def test_free_running_under_sched_fifo_runs_to_its_end_with_a_complete_bag(tmp_path):
    """``--realtime``: every node process and the recorder under SCHED_FIFO, Fast DDS's writer threads
    at normal scheduling (at a real-time priority they spin and starve the machine); the run ends, nothing
    is left running, the bag covers every step. (Its rate is the benchmark's business: docs/benchmarks.md.)"""
    out = tmp_path / 'run'
    r = run_experiment(B.__name__, '--timing', 'free_running', '--processes', 'per-side', '--realtime', '50',
                       '--allow-faults', '--duration', '2', '--out', str(out))
    assert r.returncode == 0, r.stdout + r.stderr
    run = json.loads((out / 'run.json').read_text())
    assert run['realtime'] == 50
    assert no_process_left(json.loads((out / 'logs' / 'pids.json').read_text())) == []
    for log, prio in (('master_side', 50), ('slave_side', 50), ('bag_recorder', 40)):
        text = (out / 'logs' / f'{log}.log').read_text()
        assert f'SCHED_FIFO {prio}; normal scheduling for dds.asyn' in text, (log, text[-2000:])
    metrics = json.loads((out / 'metrics.json').read_text())
    assert metrics['complete'] is True


@pytest.mark.graph
@pytest.mark.parametrize('processes', ['per-node', 'per-side'])
def test_no_node_process_leaves_its_dds_participant_to_the_exit(tmp_path, processes):
    """Every node process destroys its DDS participant before it exits (the runtime names one still alive on
    stderr). A managed node's lifecycle state machine held the rcl node, so the participant was left to
    C++'s static destructors at the exit: a segfault there in 3 of 93 per-side runs, and a hang with no
    teardown deadline left."""
    out = tmp_path / 'run'
    r = run_experiment(B.__name__, '--processes', processes, '--duration', '0.2', '--out', str(out))
    assert r.returncode == 0, r.stdout + r.stderr
    logs = {log.stem: log.read_text() for log in (out / 'logs').glob('*.log')}
    assert 'bag_recorder' in logs and len(logs) == {'per-node': 6, 'per-side': 3}[processes], sorted(logs)
    left = {name: text[-500:] for name, text in logs.items() if 'outlived rclpy.shutdown' in text}
    assert left == {}


def test_compose_refuses_an_unknown_node_with_one_line():
    r = subprocess.run([str(Path(sys.executable).parent / 'compose'), '--nodes', 'master_plant,bogus'],
                       capture_output=True, text=True, timeout=60, cwd=REPO)
    assert r.returncode == 2
    assert 'bogus' in r.stderr and 'known:' in r.stderr and 'Traceback' not in r.stderr


@pytest.mark.graph
def test_per_side_bilateral_lockstep_equals_simulate(tmp_path):
    out = tmp_path / 'run'
    r = run_experiment(B.__name__, '--processes', 'per-side', '--duration', '0.6', '--out', str(out))
    assert r.returncode == 0, r.stdout + r.stderr
    pids = json.loads((out / 'logs' / 'pids.json').read_text())
    assert set(pids) == {'bag_recorder', 'master_side', 'slave_side'}
    assert no_process_left(pids) == []
    run = json.loads((out / 'run.json').read_text())
    assert run['processes'] == 'per-side' and set(run['loop_timing']['plants']) == set(B.PLANTS)
    assert_bag_equals_simulate(out, 600)


@pytest.mark.graph
def test_per_side_paddle_foot_lockstep_equals_simulate(tmp_path):
    from hadamard_contact_ros.foot.bag_io import recorded_arrays, write_result_bag
    from hadamard_contact_ros.foot.config import load_config
    from hadamard_contact_ros.foot.simulate import simulate
    out = tmp_path / 'run'
    r = run_experiment(F.__name__, '--processes', 'per-side', '--steps', '1', '--no-figures', '--out', str(out))
    assert r.returncode == 0, r.stdout + r.stderr
    pids = json.loads((out / 'logs' / 'pids.json').read_text())
    assert set(pids) == {'bag_recorder', 'controller_side', 'robot_side'}
    offline = simulate(load_config(out / 'params.yaml'))
    write_result_bag(offline, tmp_path / 'offline')
    graph, expected = recorded_arrays(out / 'bag'), recorded_arrays(tmp_path / 'offline')
    assert graph.keys() == expected.keys() and graph
    for key, g in graph.items():
        assert g.shape == expected[key].shape and np.all(np.isfinite(g)), key
        np.testing.assert_allclose(g, expected[key], rtol=0, atol=1e-9, err_msg=key)
