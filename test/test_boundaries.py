"""The two boundaries of the design notes, enforced.

* The detection chain (``rudder_fd/chain``: synchronizer to diagnosis) imports only the shared
  records: no rclpy, no ROS message code, nothing of the simulator.
* The tools a user runs on their own vehicle (``training``, ``analysis``, the node, the CLI
  commands ``train`` / ``analyze`` / ``monitor``) import nothing from ``rudder_fd.sim``: the
  chain knows a vehicle through its detection vehicle file and what training fitted.
"""
from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / 'rudder_fd'
CHAIN_MAY_IMPORT = ('rudder_fd.chain', 'rudder_fd.vehicle', 'rudder_fd.fins', 'rudder_fd.samples',
                    'rudder_fd.errors', 'rudder_fd.faults')
THIRD_PARTY_OK = ('numpy', 'scipy', 'torch', 'numba', 'yaml')


def imports_of(path: Path) -> set[str]:
    """Every module a file imports, at any depth (function-level imports included)."""
    tree = ast.parse(path.read_text(encoding='utf-8'))
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
    return found


def _stdlib(name: str) -> bool:
    return name.split('.')[0] in sys.stdlib_module_names or name == '__future__'


@pytest.mark.parametrize('path', sorted((PACKAGE / 'chain').rglob('*.py')), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_the_chain_imports_only_the_records(path):
    bad = sorted(m for m in imports_of(path)
                 if not _stdlib(m) and not m.startswith(CHAIN_MAY_IMPORT) and m.split('.')[0] not in THIRD_PARTY_OK)
    assert not bad, f'{path.relative_to(ROOT)} imports {bad}'


USER_TOOLS = ('training.py', 'analysis.py', 'report.py', 'params.py', 'vehicle.py', 'bag/samples.py', 'bag/reader.py',
              'ros/monitor_node.py', 'ros/status.py', 'cli/train.py', 'cli/analyze.py', 'cli/monitor.py',
              'cli/inputs.py')


@pytest.mark.parametrize('name', USER_TOOLS)
def test_user_tools_import_nothing_of_the_simulator(name):
    bad = sorted(m for m in imports_of(PACKAGE / name) if m.startswith('rudder_fd.sim'))
    assert not bad, f'rudder_fd/{name} imports {bad}'


def test_loading_the_chain_and_the_tools_loads_no_simulator_and_no_rclpy():
    """At run time too (an import inside an imported module would show here)."""
    code = ('import sys; import rudder_fd.chain.monitor, rudder_fd.training, rudder_fd.analysis, '
            'rudder_fd.cli.train, rudder_fd.cli.analyze; '
            'bad = sorted(m for m in sys.modules if m.startswith("rudder_fd.sim") or m.split(".")[0] == "rclpy"); '
            'print(bad); sys.exit(1 if bad else 0)')
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_the_node_loads_no_simulator():
    pytest.importorskip('rclpy')
    code = ('import sys; import rudder_fd.ros.monitor_node; '
            'bad = sorted(m for m in sys.modules if m.startswith("rudder_fd.sim")); print(bad); sys.exit(1 if bad else 0)')
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 0, proc.stdout + proc.stderr
