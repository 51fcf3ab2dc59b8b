"""``analyze`` on bags of this package: metrics and figures, --compare, --csv, and clean errors."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', *args], cwd=REPO, capture_output=True, text=True, timeout=300)


@pytest.fixture(scope='module')
def runs(tmp_path_factory):
    out = tmp_path_factory.mktemp('sim')
    r = _cli('hadamard_contact_ros.cli.simulate', '--controller', 'modal,position_symmetric', '--out', str(out),
             '--set', '**.duration=0.8')
    assert r.returncode == 0, r.stderr
    return out


def test_analyze_writes_metrics_figures_comparison_and_csv(runs, tmp_path):
    r = _cli('hadamard_contact_ros.cli.analyze', str(runs / 'modal' / 'bag'), '--out', str(tmp_path),
             '--compare', str(runs / 'position_symmetric' / 'bag'), '--csv')
    assert r.returncode == 0, r.stderr
    m = json.loads((tmp_path / 'metrics.json').read_text())
    offline = json.loads((runs / 'modal' / 'metrics.json').read_text())
    for key in ('contact_time_s', 'operator_force_free_max_N', 'position_error_free_max_m'):
        assert m[key] == offline[key], key  # the bag holds the run exactly
    assert (tmp_path / 'figures' / 'fig3_modal.png').stat().st_size > 10_000
    both = json.loads((tmp_path / 'compare' / 'metrics.json').read_text())
    assert set(both) == {'modal', 'position_symmetric'}
    assert both['modal']['operator_force_free_max_N'] < both['position_symmetric']['operator_force_free_max_N']
    assert (tmp_path / 'compare' / 'figures' / 'comparison.png').exists()
    with open(tmp_path / 'csv' / 'master__joint_states.csv') as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 801
    assert float(rows[0]['position[0]']) == 0.0 and 'header.stamp.sec' in rows[0]


@pytest.mark.parametrize('make', ['missing', 'empty_dir', 'foreign', 'truncated'])
def test_analyze_bad_bag_is_one_line_and_exit_1(runs, tmp_path, make):
    import shutil
    bag = tmp_path / 'bag'
    if make == 'empty_dir':
        bag.mkdir()
    elif make == 'foreign':
        (bag).mkdir()
        (bag / 'metadata.yaml').write_text('hello: world\n')
    elif make == 'truncated':
        shutil.copytree(runs / 'modal' / 'bag', bag)
        f = next(bag.glob('*.mcap'))
        f.write_bytes(f.read_bytes()[:2000])
    r = _cli('hadamard_contact_ros.cli.analyze', str(bag), '--out', str(tmp_path / 'out'))
    assert r.returncode == 1, (r.stdout, r.stderr)
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith('analyze: '), r.stderr
    assert 'Traceback' not in r.stderr
