"""The tree is a proper ament_python package: colcon builds it and installs every executable to
``lib/hadamard_contact_ros`` (where ``ros2 run`` looks), with the ament index marker, package.xml and the
config files in ``share/``."""

from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _executables() -> list[str]:
    tree = ast.parse((REPO / 'setup.py').read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and getattr(node.targets[0], 'id', '') == 'EXECUTABLES':
            return list(ast.literal_eval(node.value))
    raise AssertionError('setup.py has no EXECUTABLES dict')


def test_package_xml_format_3():
    root = ET.parse(REPO / 'package.xml').getroot()
    assert root.tag == 'package' and root.get('format') == '3'
    assert root.findtext('name') == 'hadamard_contact_ros'
    assert root.find('export/build_type').text == 'ament_python'
    deps = {e.text for e in root.findall('exec_depend')}
    assert {'rclpy', 'sensor_msgs', 'geometry_msgs', 'rosgraph_msgs'} <= deps
    assert (REPO / 'resource' / 'hadamard_contact_ros').exists()


def test_colcon_build_installs_executables_to_lib(tmp_path):
    colcon = shutil.which('colcon') or str(Path(sys.executable).parent / 'colcon')
    if not Path(colcon).exists():
        pytest.fail('colcon is not installed; scripts/setup_env.sh --test installs colcon-common-extensions')
    src = tmp_path / 'src' / 'hadamard_contact_ros'
    shutil.copytree(REPO, src, ignore=shutil.ignore_patterns('.venv', '.git', 'runs', 'build', 'install', 'log',
                                                             '__pycache__', '*.egg-info', '.hypothesis'))
    r = subprocess.run([colcon, 'build', '--base-paths', 'src'], cwd=tmp_path, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    prefix = tmp_path / 'install' / 'hadamard_contact_ros'
    lib = prefix / 'lib' / 'hadamard_contact_ros'
    for exe in _executables():
        assert (lib / exe).exists(), f'{exe} not installed to lib/hadamard_contact_ros'
        assert os.access(lib / exe, os.X_OK)
    share = prefix / 'share'
    assert (share / 'ament_index' / 'resource_index' / 'packages' / 'hadamard_contact_ros').exists()
    assert (share / 'hadamard_contact_ros' / 'package.xml').exists()
    assert (share / 'hadamard_contact_ros' / 'config' / 'bilateral.yaml').exists()
    # An installed executable runs from the install space (as `ros2 run` would start it).
    site = next((prefix / 'lib').glob('python3*/site-packages'))
    assert (site / 'hadamard_contact_ros' / 'ros' / 'fastdds_profiles.xml').exists()  # the nodes' Fast DDS profile
    env = dict(os.environ, PYTHONPATH=f'{site}{os.pathsep}{os.environ.get("PYTHONPATH", "")}')
    r = subprocess.run([sys.executable, str(lib / 'master_plant'), '--help'], capture_output=True, text=True,
                       env=env, timeout=60)
    assert r.returncode == 0 and 'master_plant' in r.stdout, r.stderr


def test_nodes_start_fast_dds_with_the_package_profile_unless_one_is_named():
    from hadamard_contact_ros.ros.middleware import PROFILES, PROFILES_VAR, use_profiles
    ET.parse(PROFILES)  # well-formed, and where the package (and colcon's install) puts it
    env: dict[str, str] = {}
    assert use_profiles(env) == str(PROFILES) == env[PROFILES_VAR]
    theirs = {PROFILES_VAR: '/somewhere/mine.xml'}
    assert use_profiles(theirs) == '/somewhere/mine.xml'
