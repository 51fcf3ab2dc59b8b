"""docs/paddle_foot.md is current: its parameter tables are the declarations', its figures exist and are small."""

import re
from pathlib import Path

from hadamard_contact_ros.foot.params import (
    FootMetricsParams,
    FootPlantParams,
    GroundParams,
    IcemControllerParams,
    TerrainParams,
    WalkingParams,
)
from hadamard_contact_ros.params.spec import describe

REPO = Path(__file__).resolve().parents[2]
DOC = REPO / 'docs' / 'paddle_foot.md'


def test_parameter_tables_are_current():
    text = DOC.read_text()
    for cls in (FootPlantParams, GroundParams, TerrainParams, WalkingParams, IcemControllerParams, FootMetricsParams):
        assert describe(cls) in text, f'docs/paddle_foot.md: the table of {cls.__name__} is stale'


def test_figures_exist_and_are_small():
    figs = re.findall(r'\]\((figures/[^)]+\.png)\)', DOC.read_text())
    assert len(figs) >= 2
    for f in figs:
        path = DOC.parent / f
        assert path.exists(), f
        assert path.stat().st_size < 150_000, f
