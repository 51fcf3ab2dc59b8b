"""The offline CLI writes metrics.json and readable figures."""

import json

from hadamard_contact_ros.foot.cli import main


def test_cli_both_writes_metrics_and_figures(tmp_path):
    rc = main(['--icem', 'both', '--terrain', 'slope_longitudinal', '--steps', '1', '--out', str(tmp_path)])
    assert rc == 0
    doc = json.loads((tmp_path / 'metrics.json').read_text())
    assert set(doc) == {'baseline', 'icem'}
    assert doc['icem']['summary']['icem'] is True and doc['baseline']['summary']['icem'] is False
    assert doc['icem']['parameters']['terrain.terrain'] == 'slope_longitudinal'
    assert doc['icem']['per_landing'][0]['landing'] == 1
    names = sorted(p.name for p in (tmp_path / 'figures').glob('*.png'))
    assert names == ['landing1_compare.png', 'modes_baseline.png', 'modes_icem.png', 'walk_baseline.png',
                     'walk_icem.png']
    assert all((tmp_path / 'figures' / n).stat().st_size > 20_000 for n in names)


def test_cli_rejects_bad_parameters(tmp_path, capsys):
    assert main(['--set', 'controller.kp=-1', '--out', str(tmp_path), '--no-figures']) == 2
    assert 'controller.kp' in capsys.readouterr().err
    assert not (tmp_path / 'metrics.json').exists()
