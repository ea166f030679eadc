"""package.xml names a rosdep key for every third-party module the installed code imports (issue 9)."""
from __future__ import annotations

import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

ROSDEP_KEY = {
    'rclpy': 'rclpy', 'std_msgs': 'std_msgs', 'sensor_msgs': 'sensor_msgs', 'geometry_msgs': 'geometry_msgs',
    'nav_msgs': 'nav_msgs', 'diagnostic_msgs': 'diagnostic_msgs', 'rosgraph_msgs': 'rosgraph_msgs',
    'builtin_interfaces': 'builtin_interfaces', 'ament_index_python': 'ament_index_python',
    'rcl_interfaces': 'rcl_interfaces', 'launch': 'launch', 'launch_ros': 'launch_ros',
    'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'yaml': 'python3-yaml', 'matplotlib': 'python3-matplotlib',
}
"""Import name -> rosdep key."""

PIP_ONLY = {'torch', 'numba', 'rosbags'}
"""No rosdep key we rely on: installed with pip (package.xml says so in a comment)."""

OURS = {'rudder_fd', 'msg_adapters'}


def _imports(paths: list[Path]) -> set[str]:
    names: set[str] = set()
    for path in paths:
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names.update(a.name.split('.')[0] for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split('.')[0])
    return names - OURS - set(sys.stdlib_module_names) - {'__future__'}


def _depends() -> set[str]:
    root = ET.parse(REPO / 'package.xml').getroot()
    return {e.text.strip() for tag in ('exec_depend', 'depend') for e in root.iter(tag)}


def test_every_third_party_import_has_a_rosdep_key_or_is_pip_only():
    code = [p for d in ('rudder_fd', 'msg_adapters', 'launch') for p in (REPO / d).rglob('*.py')]
    third_party = _imports(code)
    unknown = third_party - set(ROSDEP_KEY) - PIP_ONLY
    assert not unknown, f'imports without a rosdep key or a pip-only note: {sorted(unknown)}'
    missing = {ROSDEP_KEY[m] for m in third_party if m in ROSDEP_KEY} - _depends()
    assert not missing, f'package.xml lacks exec_depend on {sorted(missing)}'


def test_pip_only_modules_are_in_requirements():
    text = (REPO / 'requirements.txt').read_text().lower()
    assert all(m in text for m in PIP_ONLY)
