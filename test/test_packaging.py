"""Packaging: the ``rudder-fd`` command, package.xml and a colcon build of the package."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import types
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

import rudder_fd
from rudder_fd import cli
from rudder_fd.cli import COMMANDS, main
from rudder_fd.errors import BagError

REPO = Path(__file__).resolve().parents[1]
EXEC_DEPENDS = {
    'rclpy', 'std_msgs', 'sensor_msgs', 'geometry_msgs', 'nav_msgs', 'diagnostic_msgs',
    'rosgraph_msgs', 'builtin_interfaces', 'ament_index_python',
    'python3-numpy', 'python3-scipy', 'python3-yaml',
}
BUILD_TIMEOUT_S = 300


def run_cli(*args: str, **kwargs) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, '-m', 'rudder_fd', *args],
        capture_output=True, text=True, timeout=120, cwd=REPO, **kwargs,
    )


# --- the command ---------------------------------------------------------------------------

def test_help_lists_every_subcommand():
    result = run_cli('--help')
    assert result.returncode == 0, result.stderr
    for name in COMMANDS:
        assert name in result.stdout
    assert 'example' in result.stdout.lower()


@pytest.mark.parametrize('name', COMMANDS)
def test_subcommand_help_shows_examples(name):
    result = run_cli(name, '--help')
    assert result.returncode == 0, result.stderr
    assert f'rudder-fd {name}' in result.stdout
    assert 'example' in result.stdout.lower()


def test_unknown_subcommand_fails():
    result = run_cli('no-such-command')
    assert result.returncode != 0
    assert 'no-such-command' in result.stderr


def test_no_subcommand_prints_help_and_returns_2(capsys):
    assert main([]) == 2
    assert 'usage: rudder-fd' in capsys.readouterr().err


def test_version_matches_package():
    result = run_cli('--version')
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == f'rudder-fd {rudder_fd.__version__}'


@pytest.fixture
def fake_command(monkeypatch):
    """Register a subcommand ``fake`` whose ``run`` the test sets with ``fake_command(fn)``."""
    module = types.ModuleType('rudder_fd.cli.fake')
    module.register = lambda subparsers: subparsers.add_parser('fake', help='test only')
    monkeypatch.setitem(sys.modules, module.__name__, module)
    monkeypatch.setattr(cli, 'COMMANDS', (*cli.COMMANDS, 'fake'))

    def set_run(run):
        module.run = run
    return set_run


def test_domain_error_is_one_error_line(fake_command, capsys):
    def failing_run(args):
        raise BagError('bag missing\n  (second line)')

    fake_command(failing_run)
    assert main(['fake']) == 2
    assert capsys.readouterr().err == 'ERROR: bag missing (second line)\n'


def test_run_return_code_is_passed_through(fake_command):
    fake_command(lambda args: 7)
    assert main(['fake']) == 7


def test_keyboard_interrupt_returns_130(fake_command):
    def interrupted_run(args):
        raise KeyboardInterrupt

    fake_command(interrupted_run)
    assert main(['fake']) == 130


def test_other_exceptions_are_one_line_unless_the_traceback_is_asked_for(fake_command, monkeypatch, capsys):
    def buggy_run(args):
        raise ZeroDivisionError('bug')

    fake_command(buggy_run)
    monkeypatch.delenv('RUDDER_FD_TRACEBACK', raising=False)
    assert main(['fake']) == 1
    assert capsys.readouterr().err.startswith('ERROR: internal error (ZeroDivisionError: bug)')
    monkeypatch.setenv('RUDDER_FD_TRACEBACK', '1')
    with pytest.raises(ZeroDivisionError):
        main(['fake'])


# --- package.xml -----------------------------------------------------------------------------

def setup_py_version() -> str:
    result = subprocess.run(
        [sys.executable, 'setup.py', '--version'],
        capture_output=True, text=True, timeout=60, cwd=REPO, check=True,
    )
    return result.stdout.strip().splitlines()[-1]


def test_package_xml_is_ament_python_format_3():
    root = ET.parse(REPO / 'package.xml').getroot()
    assert root.tag == 'package'
    assert root.get('format') == '3'
    assert root.findtext('name') == 'rudder_fd'
    assert root.findtext('export/build_type') == 'ament_python'
    assert root.findtext('license') == 'Apache-2.0'
    assert {e.text for e in root.findall('exec_depend')} >= EXEC_DEPENDS
    assert 'python3-pytest' in {e.text for e in root.findall('test_depend')}


def test_versions_agree():
    version = ET.parse(REPO / 'package.xml').getroot().findtext('version')
    assert version == rudder_fd.__version__
    assert setup_py_version() == rudder_fd.__version__


# --- colcon build ----------------------------------------------------------------------------

def find_colcon() -> Path:
    colcon = Path(sys.executable).parent / 'colcon'
    if not colcon.exists():
        found = shutil.which('colcon')
        if found is None:
            pytest.fail('colcon not found next to the interpreter nor on PATH')
        colcon = Path(found)
    return colcon


def build_leftovers() -> set[str]:
    """Names of colcon / setuptools output folders in the repo root."""
    return {p.name for p in REPO.iterdir()
            if p.name in ('build', 'install', 'log') or p.name.endswith('.egg-info')}


@pytest.mark.slow
def test_colcon_build_installs_a_runnable_command(tmp_path):
    before = build_leftovers()
    env = dict(os.environ, COLCON_HOME=str(tmp_path / 'colcon_home'))
    build = subprocess.run(
        [str(find_colcon()), '--log-base', str(tmp_path / 'log'), 'build',
         '--base-paths', str(REPO), '--packages-select', 'rudder_fd',
         '--build-base', str(tmp_path / 'build'), '--install-base', str(tmp_path / 'install')],
        capture_output=True, text=True, timeout=BUILD_TIMEOUT_S, cwd=tmp_path, env=env,
    )
    assert build.returncode == 0, build.stdout + build.stderr
    assert build_leftovers() <= before, 'colcon build left build files in the repo'

    prefix = tmp_path / 'install' / 'rudder_fd'
    assert (prefix / 'share/ament_index/resource_index/packages/rudder_fd').is_file()
    assert (prefix / 'share/rudder_fd/package.xml').is_file()
    site_packages = sorted(prefix.glob('lib/python3*/site-packages'))
    assert len(site_packages) == 1, site_packages

    run_env = dict(os.environ, PYTHONPATH=str(site_packages[0]))
    command = prefix / 'lib/rudder_fd/rudder-fd'
    result = subprocess.run(
        [str(command), '--help'], capture_output=True, text=True, timeout=120,
        cwd=tmp_path, env=run_env,
    )
    assert result.returncode == 0, result.stderr
    for name in COMMANDS:
        assert name in result.stdout

    # `ros2 run rudder_fd monitor`, and the files a launch of it needs
    monitor = subprocess.run([str(prefix / 'lib/rudder_fd/monitor'), '--help'], capture_output=True, text=True,
                             timeout=120, cwd=tmp_path, env=run_env)
    assert monitor.returncode == 0 and '--params-file' in monitor.stdout, monitor.stderr
    for installed in ('config/rudder_fd.yaml', 'launch/rudder_fd.launch.py', 'models/sailfish210.pt'):
        assert (prefix / 'share/rudder_fd' / installed).is_file(), installed
    # the shipped model is found through the share directory of the install
    found = subprocess.run(
        [sys.executable, '-c', 'from rudder_fd.analysis import default_model_path; print(default_model_path())'],
        capture_output=True, text=True, timeout=60, cwd=tmp_path, check=True,
        env=dict(run_env, AMENT_PREFIX_PATH=str(prefix)))
    assert Path(found.stdout.strip()).is_relative_to(prefix / 'share/rudder_fd/models'), found.stdout

    # The installed copy, not the source tree, is what ran.
    where = subprocess.run(
        [sys.executable, '-c', 'import rudder_fd.cli, msg_adapters; '
         'print(rudder_fd.cli.__file__); print(msg_adapters.__file__)'],
        capture_output=True, text=True, timeout=60, cwd=tmp_path, env=run_env, check=True,
    )
    for line in where.stdout.splitlines():
        assert Path(line).is_relative_to(site_packages[0]), line
