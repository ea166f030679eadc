"""Environment shared by the whole test suite; set before any test imports rclpy."""
from __future__ import annotations

import os
import random
import sys

# Wrong field types in ROS messages raise instead of being coerced (see DESIGN.md).
os.environ.setdefault('ROS_PYTHON_CHECK_FIELDS', '1')
# One random domain per session keeps parallel runs on one machine from hearing each other.
os.environ.setdefault('ROS_DOMAIN_ID', str(random.SystemRandom().randint(1, 100)))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
# The PyPI ROS packages register themselves in the ament index under the env's prefix.
os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)
os.environ.setdefault('MPLBACKEND', 'Agg')

from hypothesis import settings  # noqa: E402

# Property tests draw the same examples on every run (CI included): a failure is reproducible.
settings.register_profile('seeded', derandomize=True)
settings.load_profile('seeded')


def pytest_configure(config):
    config.addinivalue_line('markers', 'slow: takes more than a few seconds (builds, long runs)')
