"""Docstring style of the package, as ``ament_pep257`` checks a ROS package (ros2/examples' ``test_pep257``).

ruff's pydocstyle rules as ``ruff.toml`` selects them (it says which are left out and why); ruff rather
than the ament wheel for the reason in ``test_flake8.py``.
"""

import re

import pytest


@pytest.mark.linter
def test_pep257(ruff_findings):
    docstrings = [f for f in ruff_findings if re.search(r': D\d{3} ', f)]
    assert not docstrings, f'{len(docstrings)} docstring style errors (ruff check):\n' + '\n'.join(docstrings)
