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
"""Replans through the scheduler node's Replan action: quiet ones, then a frozen change.

A node set on four days (constraint inputs, the heuristic scheduler with mission time from
/clock, two validators), driven by an operator client. The repairs themselves are judged in
test_replanning.py, off the nodes.
"""

import subprocess

import pytest

from support.nodes import END, HARD_CHECKS, SCIENCE_CHECKS, START, node, ros_env, \
    short_horizon_config

pytestmark = [pytest.mark.slow, pytest.mark.system]

H = 3600
NOW = 12 * H                             # mission time: noon on day 0
NODE_T0 = 1762732800                     # START, seconds since the epoch
NODE_CYCLE = 240.0                       # seconds for one planning cycle on a loaded machine


@pytest.fixture(scope='module')
def replan_nodes(tmp_path_factory):
    """Constraint inputs, the scheduler (heuristic, mission time from /clock) and two validators
    on four days, driven by an operator client through the Replan action."""
    rclpy = pytest.importorskip('rclpy')
    from carruthers_ros.interfaces.auth import new_key, write_key_file
    from carruthers_ros.tools.operator_client import OperatorClient
    path = short_horizon_config(tmp_path_factory.mktemp('cfg') / 'scenario.yaml')
    key = new_key()
    keys = write_key_file(tmp_path_factory.mktemp('keys') / 'operator_keys.yaml',
                          {'test-operator': key})
    env = ros_env()

    def start(module, *params):
        return node(module, *params, env=env, stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL)
    rclpy.init()
    client = OperatorClient('test_frozen_operator', operator_id='test-operator',
                            key=bytes.fromhex(key))
    procs = [
        start('constraint_input_node', f'scenario_config:={path}', f'start_utc:={START}',
              f'end_utc:={END}', 'authentication:=true', f'operator_keys:={keys}'),
        start('scheduler_node', 'variants:=1', 'heuristic:=baseline', 'use_sim_time:=true'),
        start('validator_node', 'validator_name:=mission_ops', 'approver:=true',
              f'checks:={HARD_CHECKS}', 'required_validators:=[mission_ops,science_ops]'),
        start('validator_node', 'validator_name:=science_ops', f'checks:={SCIENCE_CHECKS}'),
    ]
    try:
        # The first plan before the horizon (no /clock yet: mission time 0) covers all of it;
        # then noon on day 0, by /clock: a replan freezes until noon on day 1.
        client.approved_for(client.current_blackouts(timeout=60).revision, NODE_CYCLE)
        client.mission_clock(NODE_T0 + NOW)
        yield client, key
    finally:
        client.close()
        rclpy.try_shutdown()
        for p in procs:
            if p.poll() is None:
                p.kill()
            p.wait(timeout=10)


def _signed(client, key, change_frozen=False, **change):
    """An update against the revision in force, with the consent flag, signed."""
    from carruthers_ros.interfaces.auth import sign
    from carruthers_ros.interfaces.msg_json import message_to_dict
    msg = client.make_update(sign=False, **change)
    msg.change_frozen = bool(change_frozen)
    msg.signature = sign(message_to_dict(msg), bytes.fromhex(key))
    return msg


def test_quiet_replans_and_a_frozen_change_through_the_replan_action(replan_nodes):
    client, key = replan_nodes
    window = client.current_blackouts().windows[-1].id
    for run in range(3):                                  # a 0 s shift: nothing has to move
        update = _signed(client, key, shift=[(window, 0)], reason=f'quiet {run}')
        end, result = client.replan_result(client.send_replan(update), NODE_CYCLE)
        assert end == 'succeeded' and result.approved, (run, end, result.outcome)
        assert result.fallback == '' and list(result.frozen_changes) == [], result
        client.approved_for(result.revision, 30)
    # A 2 h safe mode 6 h after mission time, without consent to change the frozen day.
    from carruthers_interfaces.msg import Blackout as BlackoutMsg
    safe = BlackoutMsg(id='safe-1', duration_s=2 * H, reason='safe mode')
    safe.start.sec = NODE_T0 + NOW + 6 * H
    update = _signed(client, key, add=[safe], reason='safe mode in the frozen day')
    end, result = client.replan_result(client.send_replan(update), NODE_CYCLE)
    assert result.accepted and result.planning_cycle_id, result.outcome
    lines = list(result.frozen_changes)
    assert lines and all(x.startswith('removed frozen block') for x in lines), lines
    assert any('blackout safe-1 (safe mode' in x for x in lines), lines
    done = [s for s in client.statuses if s.planning_cycle_id == result.planning_cycle_id
            and s.phase == 'done']
    assert done and 'frozen window: ' in done[-1].message and lines[0] in done[-1].message
    if result.approved:
        assert 'change(s) inside the frozen window' in result.outcome, result.outcome
