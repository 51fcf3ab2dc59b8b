"""The documentation that is generated from the code is current."""

import runpy
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_parameter_tables_are_current():
    render = runpy.run_path(str(REPO / 'scripts' / 'param_tables.py'))['render']
    assert (REPO / 'docs' / 'parameters.md').read_text() == render(), \
        'docs/parameters.md is stale: run .venv/bin/python scripts/param_tables.py > docs/parameters.md'
