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
"""The scheduler as a managed node: its lifecycle services, and use_sim_time held fixed.

`ros2 lifecycle get /scheduler_node` is a GetState call; `ros2 lifecycle set` a ChangeState
call; `ros2 param set` a SetParameters call: each is made here as those commands make it,
from an rclpy client. The scheduler plans a four-day horizon beside a constraint input node.
"""

import copy
import os
import signal
import subprocess
import sys

import pytest
import yaml

rclpy = pytest.importorskip('rclpy')

from lifecycle_msgs.msg import Transition  # noqa: E402
from lifecycle_msgs.srv import ChangeState, GetState  # noqa: E402
from support.wait import wait_for  # noqa: E402

pytestmark = [pytest.mark.slow, pytest.mark.system]

START, END = '2025-11-10T00:00:00Z', '2025-11-14T00:00:00Z'
CYCLE_S = 240.0


def start(module, *params, env, log):
    """Start a node; its output goes to a file (a pipe nobody reads would fill and block it)."""
    command = [sys.executable, '-m', f'carruthers_ros.nodes.{module}', '--ros-args']
    for p in params:
        command += ['-p', p]
    with open(log, 'w') as out:
        return subprocess.Popen(command, env=env, stdout=out, stderr=subprocess.STDOUT,
                                start_new_session=True)


@pytest.fixture(scope='module')
def nodes(tmp_path_factory):
    from carruthers_ros.model.scenario import load_config
    cfg = copy.deepcopy(load_config())
    targets = yaml.safe_load(open(os.path.join(os.path.dirname(__file__), '..', 'config',
                                               'calibration_targets.yaml')))['targets']
    cfg['calibration_targets'] = [t['name'] for t in targets if t['name'] != 'jupiter']
    tmp = tmp_path_factory.mktemp('lifecycle')
    (tmp / 'scenario.yaml').write_text(yaml.safe_dump(cfg))
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1')
    rclpy.init()
    from carruthers_ros.tools.operator_client import OperatorClient
    client = OperatorClient('lifecycle_test')
    procs = [start('constraint_input_node', f'scenario_config:={tmp / "scenario.yaml"}',
                   f'start_utc:={START}', f'end_utc:={END}', 'authentication:=false', env=env,
                   log=tmp / 'constraint_input_node.log'),
             # Many variants: a cycle runs long enough to be caught running.
             start('scheduler_node', 'heuristic:=baseline', 'variants:=400',
                   f'policy_dir:={tmp / "drl"}', env=env, log=tmp / 'scheduler_node.log')]
    yield client, procs, tmp, env
    client.close()
    rclpy.try_shutdown()
    for p in procs:
        if p.poll() is None:
            p.kill()
        p.wait(timeout=30)
    for log in sorted(tmp.glob('*.log')):
        print(f'--- {log.name}\n{log.read_text()[-3000:]}')      # shown when a test fails


def call(client, srv_type, name, request, timeout=30.0):
    service = client.node.create_client(srv_type, name)
    try:
        assert service.wait_for_service(timeout_sec=timeout), f'no {name} service'
        return client._done(service.call_async(request), timeout, f'the answer of {name}')
    finally:
        client.node.destroy_client(service)


def state_of(client):
    return call(client, GetState, '/scheduler_node/get_state', GetState.Request()).current_state


def change(client, transition_id):
    request = ChangeState.Request(transition=Transition(id=transition_id))
    return call(client, ChangeState, '/scheduler_node/change_state', request).success


def set_use_sim_time(client, value):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    request = SetParameters.Request(parameters=[Parameter(
        name='use_sim_time', value=ParameterValue(type=ParameterType.PARAMETER_BOOL,
                                                  bool_value=value))])
    return call(client, SetParameters, '/scheduler_node/set_parameters', request).results[0]


def running_cycle(client, after=0):
    """The status of a cycle after `after` that is in flight now (its newest status says so).

    Not any running status of the history: under load a cycle seen running a while ago may
    have ended since.
    """
    def in_flight():
        newest = client.statuses[-1] if client.statuses else None
        if newest is not None and newest.planning_cycle_id > after \
                and newest.phase in ('training', 'rollout'):
            return newest
        return None
    return client.wait(in_flight, CYCLE_S, 'a planning cycle in flight')


def test_the_scheduler_reports_its_lifecycle_state_and_starts_active(nodes):
    client = nodes[0]
    state = state_of(client)
    assert (state.id, state.label) == (3, 'active')


def test_use_sim_time_is_refused_with_a_reason_while_a_cycle_runs(nodes):
    client = nodes[0]
    status = running_cycle(client)
    result = set_use_sim_time(client, True)
    assert not result.successful
    assert 'use_sim_time is fixed' in result.reason and 'planning cycle' in result.reason, \
        result.reason
    # The clock did not switch under the cycle: its reports keep the wall clock's stamps.
    later = client.wait(lambda: next((s for s in reversed(client.statuses)
                                      if s.planning_cycle_id == status.planning_cycle_id
                                      and s is not status), None), CYCLE_S, 'a later status')
    assert later.header.stamp.sec > 1_700_000_000, later.header.stamp


def test_deactivate_cancels_the_cycle_and_activate_plans_again(nodes):
    client = nodes[0]
    status = running_cycle(client)
    assert change(client, Transition.TRANSITION_DEACTIVATE)
    assert state_of(client).label == 'inactive'
    cancelled = client.wait(lambda: next((s for s in client.statuses
                                          if s.planning_cycle_id == status.planning_cycle_id
                                          and s.phase == 'cancelled'), None),
                            30, 'the cancelled cycle')
    assert 'deactivated' in cancelled.message
    assert change(client, Transition.TRANSITION_ACTIVATE)
    assert state_of(client).label == 'active'
    again = running_cycle(client, after=status.planning_cycle_id)
    assert again.blackout_revision == status.blackout_revision


def test_cleanup_and_configure_again_then_use_sim_time_may_change(nodes):
    client = nodes[0]
    assert change(client, Transition.TRANSITION_DEACTIVATE)
    last = max(s.planning_cycle_id for s in client.statuses)
    assert change(client, Transition.TRANSITION_CLEANUP)
    assert state_of(client).label == 'unconfigured'
    assert set_use_sim_time(client, False).successful           # not configured: allowed
    assert change(client, Transition.TRANSITION_CONFIGURE)
    assert change(client, Transition.TRANSITION_ACTIVATE)
    assert state_of(client).label == 'active'
    running_cycle(client, after=last)          # the inputs arrive again, and are planned


def test_autostart_false_waits_unconfigured_for_its_transitions(nodes):
    client, procs, tmp, env = nodes
    # The module's scheduler is taken down first: one /scheduler_node at a time.
    procs[1].send_signal(signal.SIGINT)
    assert procs[1].wait(timeout=30) == 0
    procs.append(start('scheduler_node', 'autostart:=false', 'heuristic:=baseline', env=env,
                       log=tmp / 'scheduler_node_unconfigured.log'))
    wait_for(lambda: state_of(client).label == 'unconfigured', 60,   # the old one may answer
             'an unconfigured scheduler', interval=0.5)                  # at first
    assert change(client, Transition.TRANSITION_CONFIGURE)
    assert state_of(client).label == 'inactive'
    assert change(client, Transition.TRANSITION_ACTIVATE)
    assert state_of(client).label == 'active'
