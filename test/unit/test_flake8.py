"""Code style of the package, as ``ament_flake8`` checks a ROS package (ros2/examples' ``test_flake8``).

The checks are ruff's (``ruff.toml``: pyflakes, pycodestyle, isort, bugbear, blind except, unused
``noqa``): the ``ros-jazzy-ament-flake8`` wheel on PyPI installs without flake8 and its plugins (apt
packages on a ROS machine), and ruff runs the same checks from one configuration for CI and this test.
"""

import re

import pytest


@pytest.mark.linter
def test_flake8(ruff_findings):
    style = [f for f in ruff_findings if not re.search(r': D\d{3} ', f)]
    assert not style, f'{len(style)} code style errors (ruff check):\n' + '\n'.join(style)
