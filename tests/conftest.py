"""pytest configuration for tests/: loads the ROS integration harness (tests/ros_harness.py).

Importing ros_harness here (before any test module) sets ROS_DOMAIN_ID (one per session)
and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST. run_tests.sh also loads it with
``-p ros_harness`` so that src/*/test gets the same fixtures and environment.
"""

import sys
from pathlib import Path

_HERE = str(Path(__file__).resolve().parent)
if _HERE not in sys.path:
    sys.path.insert(0, _HERE)

import ros_harness  # noqa: E402  (sets the ROS environment at import)


def pytest_configure(config):
    if not config.pluginmanager.has_plugin('ros_harness'):
        config.pluginmanager.register(ros_harness, 'ros_harness')
