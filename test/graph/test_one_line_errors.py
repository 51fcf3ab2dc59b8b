"""Bad command lines and bad files give one line on stderr, never a traceback: exit 2 for a usage error
(caught before anything runs), 1 for a runtime failure. Each case runs the real command as a process."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from graph_helpers import REPO

from hadamard_contact_ros.experiment.graph import executable
from hadamard_contact_ros.params.errors import ParameterError
from hadamard_contact_ros.params.yaml_file import load_params_file

BILATERAL = 'hadamard_contact_ros.experiment.bilateral'
FOOT = 'hadamard_contact_ros.experiment.paddle_foot'
SIMULATE = 'hadamard_contact_ros.cli.simulate'
ANALYZE = 'hadamard_contact_ros.cli.analyze'

MALFORMED = 'master_plant:\n  ros__parameters:\n    mass: [1.0,\n'
DUPLICATE = 'master_plant:\n  ros__parameters:\n    mass: 1.0\n    damping: 0.1\n    mass: 2.0\n'


def _one_line(argv: list[str], rc: int, *expect: str) -> str:
    r = subprocess.run(argv, cwd=REPO, capture_output=True, text=True, timeout=120)
    lines = r.stderr.strip().splitlines()
    assert 'Traceback' not in r.stderr and len(lines) == 1, r.stderr
    assert r.returncode == rc, (r.returncode, r.stderr)
    for e in expect:
        assert e in lines[0], lines[0]
    return lines[0]


def _py(module: str, *args: str) -> list[str]:
    return [sys.executable, '-m', module, *map(str, args)]


@pytest.fixture
def files(tmp_path):
    f = {'file': tmp_path / 'a_file', 'with_bag': tmp_path / 'done', 'non_utf8': tmp_path / 'latin1.yaml',
         'malformed': tmp_path / 'malformed.yaml', 'duplicate': tmp_path / 'duplicate.yaml',
         'foreign': tmp_path / 'other.mcap', 'missing': tmp_path / 'missing.yaml'}
    f['file'].write_text('not a folder\n')
    (f['with_bag'] / 'bag').mkdir(parents=True)
    f['non_utf8'].write_bytes('master_plant:\n  ros__parameters:\n    mass: 1.0  # kg, \xb5\n'.encode('latin-1'))
    f['malformed'].write_text(MALFORMED)
    f['duplicate'].write_text(DUPLICATE)
    from mcap.writer import Writer
    with f['foreign'].open('wb') as fh:
        w = Writer(fh)
        w.start(profile='', library='another tool')
        schema = w.register_schema('s', 'jsonschema', b'{}')
        w.add_message(w.register_channel('/x', 'json', schema), log_time=0, data=b'{}', publish_time=0)
        w.finish()
    return f


@pytest.mark.parametrize('module', [BILATERAL, FOOT])
def test_experiment_scripts(module, files, tmp_path):
    _one_line(_py(module, '--out', files['file']), 2, 'is not a folder')
    _one_line(_py(module, '--offline', '--out', files['with_bag']), 2, 'bag exists already')
    _one_line(_py(module, '--out', files['with_bag']), 2, 'bag exists already')
    _one_line(_py(module, '--timeout', '-5'), 2, '--timeout', 'positive')
    _one_line(_py(module, '--timeout', 'soon'), 2, '--timeout')
    _one_line(_py(module, '--config', files['non_utf8']), 2, 'not UTF-8')
    _one_line(_py(module, '--config', files['malformed']), 2, 'not valid YAML at line 4')
    _one_line(_py(module, '--config', files['duplicate']), 2, "'mass' given twice (lines 3 and 5)")
    _one_line(_py(module, '--config', files['missing']), 2, 'does not exist')
    assert not (tmp_path / 'runs').exists()


@pytest.mark.parametrize('duration', ['0', '0.0001'])
def test_a_run_without_a_step_is_refused_before_it_starts(duration, tmp_path):
    out = tmp_path / 'out'
    _one_line(_py(BILATERAL, '--duration', duration, '--out', out), 2, 'shorter than one control period')
    _one_line(_py(SIMULATE, '--set', f'**.duration={duration}', '--out', out), 2, 'no step')
    assert not out.exists()


def test_simulate_and_analyze(files):
    _one_line(_py(SIMULATE, '--out', files['file']), 2, 'is not a folder')
    _one_line(_py(SIMULATE, '--out', files['with_bag']), 2, 'bag exists already')
    _one_line(_py(SIMULATE, '--system', 'paddle_foot', '--out', files['with_bag']), 2, 'bag exists already')
    _one_line(_py(SIMULATE, '--config', files['duplicate']), 2, 'given twice')
    _one_line(_py(ANALYZE, files['with_bag'] / 'bag', '--out', files['file']), 2, 'is not a folder')
    line = _one_line(_py(ANALYZE, files['foreign']), 1, 'not a rosbag2 bag')
    assert 'reindex' not in line


@pytest.mark.parametrize('exe', ['master_plant', 'bilateral_controller', 'paddle_foot_plant'])
def test_a_node_given_a_missing_or_malformed_params_file(exe, files):
    for f, what in ((files['missing'], 'Error opening YAML file'), (files['malformed'], "params file")):
        _one_line([executable(exe), '--ros-args', '--params-file', str(f)], 2, f'{exe}: bad --ros-args', what)
    _one_line([executable(exe), '--ros-args', '-p', 'mass'], 2, 'bad --ros-args')


def test_duplicate_keys_are_refused_with_the_key_and_its_lines(tmp_path):
    f = tmp_path / 'p.yaml'
    f.write_text(DUPLICATE)
    with pytest.raises(ParameterError, match=r"key 'mass' given twice \(lines 3 and 5\)"):
        load_params_file(f)
    f.write_text('a:\n  ros__parameters: {x: 1}\nb:\n  ros__parameters: {x: 1}\n')  # same key, other mapping
    assert load_params_file(f) == {'a': {'x': 1}, 'b': {'x': 1}}
    f.write_text('/**:\n  ros__parameters: {x: 1}\n/**:\n  ros__parameters: {y: 2}\n')
    with pytest.raises(ParameterError, match="'/\\*\\*' given twice"):
        load_params_file(Path(f))
