"""The documentation that is generated from the code is current."""

import runpy
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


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
    """The results table of README.md and docs/bilateral.md is what scripts/bilateral_table.py prints for the
    default experiment (the
    offline run, which the graph equals to 1e-9)."""
    table = _bilateral_table()
    for doc in ('README.md', 'docs/bilateral.md'):
        assert table in (REPO / doc).read_text(), \
            f'{doc}: the bilateral table is stale; paste the output of scripts/bilateral_table.py:\n' + table


def test_paddle_foot_results_tables_are_current():
    """The paddle-foot tables of docs/paddle_foot.md (full) and README.md (compact) are what
    scripts/paddle_foot_table.py prints for the six terrains, ICEM against the baseline (offline runs of the
    default walk, which the graph equals sample for sample)."""
    from hadamard_contact_ros.foot.config import config_of, load_sections, parse_overrides
    from hadamard_contact_ros.foot.metrics import run_metrics
    from hadamard_contact_ros.foot.params import TERRAINS
    from hadamard_contact_ros.foot.simulate import simulate
    table = runpy.run_path(str(REPO / 'scripts' / 'paddle_foot_table.py'))
    summaries = {}
    for terrain in TERRAINS:
        for name, icem in (('baseline', 'false'), ('icem', 'true')):
            sections = load_sections(None, parse_overrides([f'controller.icem={icem}', f'terrain.terrain={terrain}']))
            summaries[terrain, name] = run_metrics(simulate(config_of(sections)))['summary']
    for doc, text in (('docs/paddle_foot.md', table['render'](summaries)),
                      ('README.md', table['render_compact'](summaries))):
        assert text in (REPO / doc).read_text(), \
            f'{doc}: the paddle-foot table is stale; paste the output of scripts/paddle_foot_table.py:\n{text}'
