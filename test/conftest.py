# Copyright 2026 The carruthers_ros authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.
"""Test-session environment: DDS on loopback, a domain id and ROS_HOME of this run's own.

Also `wait_for`, the one way a test waits for a condition (the `slow` marker, which
`make test-fast` leaves out, is declared in setup.cfg).
"""

import os
import tempfile
import time

import pytest

# Set before any test imports rclpy: Fast DDS reads these at participant creation.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 100 + 1))
if 'ROS_HOME' not in os.environ:
    os.environ['ROS_HOME'] = tempfile.mkdtemp(prefix='carruthers-test-ros-home-')
    os.environ['ROS_LOG_DIR'] = os.path.join(os.environ['ROS_HOME'], 'log')


def wait_for(predicate, timeout, what):
    """Poll ``predicate`` until it returns something true (returned), or raise TimeoutError."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.05)
    raise TimeoutError(f'timed out after {timeout:.0f} s waiting for {what}')


@pytest.fixture
def ros_env():
    """Environment for child processes that join this test run's DDS domain."""
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['PYTHONUNBUFFERED'] = '1'
    return env


@pytest.fixture(scope='session')
def small_scenario():
    """Four days from the default start: the real model on a horizon tests can afford."""
    from carruthers_ros.model.scenario import load_scenario
    return load_scenario(start_utc='2025-11-10T00:00:00Z', end_utc='2025-11-14T00:00:00Z')
