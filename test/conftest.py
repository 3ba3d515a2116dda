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

The markers are declared in setup.cfg: `slow` (which `make test-fast` leaves out) and the
groups, `unit`, `integration` and `system`, of which every test has exactly one
(test/test_groups.py checks). The helpers the tests share are in test/support/.
"""

import os
import tempfile

import pytest

from support.wait import wait_for  # noqa: F401  (the helper's old home, for older imports)

# One OpenBLAS thread, as the package sets (carruthers_ros/__init__.py), also for a test module
# that imports numpy before the package: numpy is not imported yet when this file runs.
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
# Set before any test imports rclpy: Fast DDS reads these at participant creation.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 100 + 1))
if os.environ.get('PYTEST_XDIST_WORKER', '').startswith('gw'):
    # Each pytest-xdist worker on a domain of its own: two node sets in one domain would hear
    # each other. Of N workers, worker k is k (100 // N) ids on, within 1..100.
    worker = int(os.environ['PYTEST_XDIST_WORKER'][2:])
    workers = int(os.environ.get('PYTEST_XDIST_WORKER_COUNT', '2'))
    base = int(os.environ['ROS_DOMAIN_ID']) - 1
    os.environ['ROS_DOMAIN_ID'] = str((base + (100 // workers) * worker) % 100 + 1)
if 'ROS_HOME' not in os.environ:
    os.environ['ROS_HOME'] = tempfile.mkdtemp(prefix='carruthers-test-ros-home-')
    os.environ['ROS_LOG_DIR'] = os.path.join(os.environ['ROS_HOME'], 'log')


@pytest.fixture
def ros_env():
    """Environment for child processes that join this test run's DDS domain."""
    from support.nodes import ros_env as environment
    return environment()


@pytest.fixture(scope='session')
def small_scenario():
    """Four days from the default start: the real model on a horizon tests can afford."""
    from support.scenarios import four_days
    return four_days()


# Modules whose tests start a Ray cluster: one at a time on this machine, so in one group.
RAY_MODULES = {'test_ray_rollout', 'test_sweep'}

# Seconds each group takes in a quiet `make test` here (the dear ones, rounded), for ordering
# the groups (below); a group not listed costs by its markers, a guess: its node-set tests 6 s
# each, its other slow tests 3 s, the rest 0.2 s. Only the order depends on these.
GROUP_COST_S = {
    'test_replanning': 190, 'test_planning_cycle': 115, 'ray': 100, 'test_node_set': 95,
    'test_heuristics': 75, 'test_bringup_shutdown': 65, 'test_wall_clock': 36,
    'test_mission_planning': 35, 'test_scheduling_env': 33, 'test_shipped_policy': 32,
    'test_cpsat': 20, 'test_audit': 19, 'test_replan_action': 18, 'test_faults': 16,
    'test_rolling': 16, 'test_slot_env': 12, 'test_lint': 11,
    'test_ops_simulate': 140, 'test_weekly_cycle': 55, 'test_constraint_update': 35,
}
MARKER_COST_S = {'system': 6.0, 'slow': 3.0}
OTHER_COST_S = 0.2


def group_of(item) -> str:
    """Return the xdist group of a test: its own `xdist_group` mark's, else its module's."""
    mark = item.get_closest_marker('xdist_group')
    if mark is not None:
        return str(mark.args[0] if mark.args else mark.kwargs.get('name', 'default'))
    module = item.module.__name__.rpartition('.')[2] if item.module else item.nodeid
    return 'ray' if module in RAY_MODULES else module


def guessed_cost(item) -> float:
    """Return a test's guessed cost (MARKER_COST_S): its dearest marker's."""
    return max([MARKER_COST_S[name] for name in MARKER_COST_S if item.get_closest_marker(name)]
               + [OTHER_COST_S])


def pytest_collection_modifyitems(config, items):
    """Under `pytest -n N --dist loadgroup` (make test) a group's tests stay on one worker.

    A group is a module, unless a test names its own with `pytest.mark.xdist_group` (a
    module whose tests share no fixture may split into groups that run side by side). A
    module's module-scoped fixtures (a node set, a trained policy) are then set up once per
    group, and the modules that start Ray share a worker.

    The groups are ordered by their rough cost, dearest first (make test passes
    --no-loadscope-reorder, so xdist hands them out in this order): a long group started
    last would leave one worker running it alone at the end.
    """
    groups = {}
    for item in items:
        name = group_of(item)
        if item.get_closest_marker('xdist_group') is None:
            item.add_marker(pytest.mark.xdist_group(name))
        groups[item] = name
    cost = {}
    for item, name in groups.items():
        cost[name] = cost.get(name, 0.0) + guessed_cost(item)
    cost.update({name: s for name, s in GROUP_COST_S.items() if name in cost})
    order = {item: n for n, item in enumerate(items)}
    items.sort(key=lambda item: (-cost[groups[item]], order[item]))
