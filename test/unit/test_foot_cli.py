"""``simulate --system paddle_foot`` (and its alias ``paddle_foot_simulate``) writes metrics.json and
readable figures, and refuses a bad parameter with one line."""

import json

import pytest

from hadamard_contact_ros.cli.simulate import main, main_paddle_foot


def _exit_code(fn, argv):
    with pytest.raises(SystemExit) as e:
        fn(argv)
    return e.value.code


def test_simulate_both_writes_metrics_and_figures(tmp_path):
    rc = _exit_code(main, ['--system', 'paddle_foot', '--icem', 'both', '--terrain', 'slope_longitudinal',
                           '--steps', '1', '--out', str(tmp_path), '--no-bag'])
    assert rc == 0
    doc = json.loads((tmp_path / 'metrics.json').read_text())
    assert set(doc) == {'baseline', 'icem'}
    assert doc['icem']['summary']['icem'] is True and doc['baseline']['summary']['icem'] is False
    assert doc['icem']['parameters']['terrain.terrain'] == 'slope_longitudinal'
    assert doc['icem']['per_landing'][0]['landing'] == 1
    figures = sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob('*.png'))
    assert figures == ['baseline/figures/modes_baseline.png', 'baseline/figures/walk_baseline.png',
                       'figures/landing1_compare.png', 'icem/figures/modes_icem.png', 'icem/figures/walk_icem.png']
    assert all((tmp_path / f).stat().st_size > 20_000 for f in figures)
    assert not any(tmp_path.rglob('bag'))


def test_alias_runs_the_same_simulate_and_rejects_bad_parameters(tmp_path, capsys):
    assert _exit_code(main_paddle_foot, ['--set', 'controller.kp=-1', '--out', str(tmp_path), '--no-figures']) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('simulate: parameter error:') and 'controller.kp' in err[0]
    assert not (tmp_path / 'metrics.json').exists()
