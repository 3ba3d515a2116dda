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
"""Faults: SIGKILL each node in the middle of a planning cycle and start it again.

The approved schedule stays available to a late joiner (latched, and restored from
the audit trail by a restarted approver), the blackout revision survives a restarted
constraint node (state file), an interrupted cycle is redone, and everything recorded
before a kill is still readable.
"""

import os
import signal
import subprocess

import pytest

rclpy = pytest.importorskip('rclpy')

from support.keys import operator_keys  # noqa: E402
from support.nodes import (END, HARD_CHECKS as HARD, SCIENCE_CHECKS, START, node,  # noqa: E402
                           ros_env, short_horizon_config)
from support.wait import wait_for  # noqa: E402

# Every test here starts ROS processes, trains or solves for seconds: not in `make test-fast`.
pytestmark = [pytest.mark.slow, pytest.mark.system]

CYCLE = 240.0


class NodeSet:
    def __init__(self, tmp, env):
        self.config = short_horizon_config(tmp / 'scenario.yaml')
        self.keys, keys = operator_keys(tmp / 'keys.yaml', 'ops')
        self.key = keys['ops']
        self.audit = tmp / 'audit'
        self.state = tmp / 'blackouts.json'
        self.env = env
        self.args = {
            'audit_recorder_node': ['audit_recorder_node', f'directory:={self.audit}',
                                    'session:=faults'],
            'constraint_input_node': ['constraint_input_node', f'scenario_config:={self.config}',
                                      f'start_utc:={START}', f'end_utc:={END}',
                                      f'operator_keys:={self.keys}', f'state_file:={self.state}'],
            # Mission time from /clock (none: time 0, before the horizon, nothing frozen).
            'scheduler_node': ['scheduler_node', 'variants:=1', 'heuristic:=baseline',
                               'use_sim_time:=true'],
            'mission_ops': ['validator_node', 'validator_name:=mission_ops', f'checks:={HARD}',
                            'approver:=true', 'required_validators:=[mission_ops,science_ops]',
                            f'restore_from:={self.audit}'],
            'science_ops': ['validator_node', 'validator_name:=science_ops',
                            f'checks:={SCIENCE_CHECKS}'],
        }
        self.procs = {}
        for name in self.args:
            self.start(name)

    def start(self, name):
        module, *params = self.args[name]
        self.procs[name] = node(module, *params, env=self.env)

    def kill(self, name):
        p = self.procs[name]
        os.killpg(p.pid, signal.SIGKILL)     # the node and any planning process it started
        p.communicate(timeout=30)

    def stop(self):
        for p in self.procs.values():
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGINT)
        for p in self.procs.values():
            try:
                p.communicate(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)


@pytest.fixture(scope='module')
def nodes(tmp_path_factory):
    ns = NodeSet(tmp_path_factory.mktemp('faults'), ros_env())
    rclpy.init()
    yield ns
    ns.stop()
    rclpy.try_shutdown()


def client(ns, name):
    from carruthers_ros.tools.operator_client import OperatorClient
    return OperatorClient(name, operator_id='ops', key=bytes.fromhex(ns.key))


def test_kill_each_node_mid_cycle_and_restart(nodes):
    ops = client(nodes, 'ops')
    try:
        first = ops.approved_for(ops.current_blackouts(60).revision, CYCLE)
        window = ops.current_blackouts().windows[0]
        result = ops.send_update(shift=[(window.id, 7200)], reason='fault test')
        assert result.accepted, result.reason
        revision = result.revision
        # The scheduler dies while planning the new revision; started again, it redoes it.
        ops.wait(lambda: any(s.blackout_revision == revision and s.phase != 'done'
                             for s in ops.statuses), 60, 'the cycle for the new revision')
        nodes.kill('scheduler_node')
        nodes.start('scheduler_node')
        approved = ops.approved_for(revision, CYCLE)
        assert approved.planning_cycle_id >= 1 and approved is not first
    finally:
        ops.close()

    # The approver dies: the plan must come back when it restarts, from the audit trail.
    # The recorder has the approval on disk (what a restarted approver restores from).
    from carruthers_ros.audit.bag_reader import latest_message
    from carruthers_interfaces.msg import Schedule
    from rclpy.serialization import deserialize_message

    def on_disk():
        data = latest_message(str(nodes.audit), '/carruthers/schedule/approved')
        return data is not None and deserialize_message(data, Schedule).blackout_revision \
            == approved.blackout_revision
    wait_for(on_disk, 30, 'the approval in the audit trail')
    nodes.kill('mission_ops')
    nodes.start('mission_ops')
    late = client(nodes, 'late_joiner')
    try:
        restored = late.approved_for(revision, 60)
        assert restored.blackout_revision == revision
        assert len(restored.blocks) == len(approved.blocks)
    finally:
        late.close()

    # The constraint node dies: the revision in force survives it.
    nodes.kill('constraint_input_node')
    nodes.start('constraint_input_node')
    again = client(nodes, 'after_restart')
    try:
        assert again.current_blackouts(60).revision == revision
        shifted = next(w for w in again.current_blackouts().windows if w.id == window.id)
        assert shifted.start.sec == window.start.sec + 7200
    finally:
        again.close()

    # The recorder dies mid-file: every cycle recorded before it is still readable.
    nodes.kill('audit_recorder_node')
    from carruthers_ros.audit.review import read_recording
    cycles = read_recording(nodes.audit / 'faults')
    approved_revisions = {c.approved.blackout_revision for c in cycles if c.approved is not None}
    assert {1, revision} <= approved_revisions
    nodes.start('audit_recorder_node')
