"""Build script of rudder_fd (ament_python: colcon and pip both use it).

Runtime dependencies are not listed in ``install_requires`` on purpose: torch must stay at
the pinned CPU build of ``requirements.txt``, and pip would otherwise resolve it on its own.
Install them with ``pip install -r requirements.txt`` and this package with
``pip install --no-deps --no-build-isolation -e .`` (what ``make venv`` does).
"""
from __future__ import annotations

import re
from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE_NAME = 'rudder_fd'
HERE = Path(__file__).resolve().parent


def read_version() -> str:
    """Return ``__version__`` of ``rudder_fd/__init__.py`` without importing the package."""
    text = (HERE / PACKAGE_NAME / '__init__.py').read_text(encoding='utf-8')
    match = re.search(r"^__version__ = '([^']+)'", text, re.MULTILINE)
    if match is None:
        raise RuntimeError(f'no __version__ in {PACKAGE_NAME}/__init__.py')
    return match.group(1)


def ros_data_files() -> list[tuple[str, list[str]]]:
    """Files colcon installs for ROS: index marker, manifest, and config / launch / models if present.

    Paths are relative to this file, as colcon and setuptools expect.
    """
    files = [
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE_NAME}']),
        (f'share/{PACKAGE_NAME}', ['package.xml']),
    ]
    for folder, pattern in (('config', '*.yaml'), ('launch', '*.py'), ('models', '*.pt'), ('models', '*.json')):
        found = sorted(glob(f'{folder}/{pattern}', root_dir=HERE))
        if found:
            files.append((f'share/{PACKAGE_NAME}/{folder}', found))
    return _merge(files)


def _merge(files: list[tuple[str, list[str]]]) -> list[tuple[str, list[str]]]:
    """One entry per target folder."""
    merged: dict[str, list[str]] = {}
    for target, names in files:
        merged.setdefault(target, []).extend(names)
    return list(merged.items())


setup(
    name=PACKAGE_NAME,
    version=read_version(),
    description=(
        'AUV rudder (fin) fault detection after the Sailfish-210 SVD-LSTM method, '
        'with an AUV simulator'
    ),
    long_description=(HERE / 'README.md').read_text(encoding='utf-8')
    if (HERE / 'README.md').exists() else '',
    long_description_content_type='text/markdown',
    maintainer='rudder_fd developers',
    license='Apache-2.0',
    python_requires='>=3.10',
    packages=find_packages(
        include=[PACKAGE_NAME, f'{PACKAGE_NAME}.*', 'msg_adapters', 'msg_adapters.*'],
    ),
    package_data={PACKAGE_NAME: ['data/*.yaml', 'data/**/*.yaml']},
    data_files=ros_data_files(),
    zip_safe=False,
    entry_points={
        'console_scripts': [
            'rudder-fd = rudder_fd.cli:main',
            # `ros2 run rudder_fd monitor` (colcon puts it in lib/rudder_fd, see setup.cfg)
            'monitor = rudder_fd.ros.monitor_node:main',
        ],
    },
    classifiers=[
        'Programming Language :: Python :: 3',
        'Operating System :: POSIX :: Linux',
        'Topic :: Scientific/Engineering',
    ],
)
