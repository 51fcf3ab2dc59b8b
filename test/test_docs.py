"""The documentation that is generated from the code is current."""

import runpy
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_parameter_tables_are_current():
    render = runpy.run_path(str(REPO / 'scripts' / 'param_tables.py'))['render']
    assert (REPO / 'docs' / 'parameters.md').read_text() == render(), \
        'docs/parameters.md is stale: run .venv/bin/python scripts/param_tables.py > docs/parameters.md'


def _bilateral_table() -> str:
    from hadamard_contact_ros.bilateral.config import DEFAULT_CONFIG, load_config
    from hadamard_contact_ros.bilateral.metrics import bilateral_metrics
    from hadamard_contact_ros.bilateral.simulate import simulate
    render = runpy.run_path(str(REPO / 'scripts' / 'bilateral_table.py'))['render']
    metrics = {c: bilateral_metrics(simulate(load_config(DEFAULT_CONFIG, {'bilateral_controller': {'controller': c}})))
               for c in ('modal', 'position_symmetric')}
    return render(metrics)


def test_bilateral_results_table_is_current():
    """The results table of README.md and docs/bilateral.md is what scripts/bilateral_table.py prints for the default experiment (the
    offline run, which the graph equals to 1e-9)."""
    table = _bilateral_table()
    for doc in ('README.md', 'docs/bilateral.md'):
        assert table in (REPO / doc).read_text(), \
            f'{doc}: the bilateral table is stale; paste the output of scripts/bilateral_table.py:\n' + table
