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
"""bringup's params files overlay config/nodes.yaml: a file of one parameter changes that one.

Before, a caller's --params-file replaced the defaults, so every parameter it left out fell
back to the code's default (the heuristic planner, no warm start) instead of nodes.yaml's.
"""

import os
import signal
import subprocess
import sys

import pytest
import yaml

from carruthers_ros.nodes.bringup import node_args

rclpy = pytest.importorskip('rclpy')


@pytest.mark.unit
def test_the_defaults_come_before_every_parameter_the_caller_gives():
    args = node_args(['bringup', '--ros-args', '--params-file', 'one.yaml', '-p', 'x:=1'])
    at = args.index('--ros-args')
    assert args[at + 1] == '--params-file' and args[at + 2].endswith('config/nodes.yaml')
    assert args[at + 3:] == ['--params-file', 'one.yaml', '-p', 'x:=1']
    plain = node_args(['bringup'])
    assert plain[1:3] == ['--ros-args', '--params-file'] and len(plain) == 4


@pytest.mark.slow
@pytest.mark.system
def test_a_partial_params_file_overlays_the_defaults(tmp_path, ros_env):
    from rcl_interfaces.srv import GetParameters
    from carruthers_ros.interfaces.auth import new_key, write_key_file
    keys = write_key_file(tmp_path / 'keys.yaml', {'a': new_key(), 'b': new_key()},
                          {'mission_ops': ['a'], 'science_ops': ['b']})
    one = tmp_path / 'one.yaml'
    one.write_text(yaml.safe_dump({
        'scheduler_node': {'ros__parameters': {'seed': 7, 'autostart': False}},
        'constraint_input_node': {'ros__parameters': {'operator_keys': str(keys)}},
        'audit_recorder_node': {'ros__parameters': {'directory': str(tmp_path / 'audit')}},
        'release_node': {'ros__parameters': {'operator_keys': str(keys),
                                             'uplink_dir': str(tmp_path / 'uplink')}}}))
    log = open(tmp_path / 'bringup.log', 'w')
    proc = subprocess.Popen([sys.executable, '-m', 'carruthers_ros.nodes.bringup', '--ros-args',
                             '--params-file', str(one)], env=ros_env, stdout=log,
                            stderr=subprocess.STDOUT, start_new_session=True)
    rclpy.init()
    node = rclpy.create_node('params_overlay_test')
    try:
        client = node.create_client(GetParameters, '/scheduler_node/get_parameters')
        assert client.wait_for_service(timeout_sec=120), (tmp_path / 'bringup.log').read_text()
        future = client.call_async(GetParameters.Request(
            names=['seed', 'planner', 'warm_start_steps', 'autostart']))
        rclpy.spin_until_future_complete(node, future, timeout_sec=30)
        seed, planner, warm, autostart = future.result().values
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGINT)
        code = proc.wait(timeout=30)
        log.close()
    assert seed.integer_value == 7                         # the given file
    assert planner.string_value == 'drl'                   # nodes.yaml (the code says heuristic)
    assert warm.integer_value == 30000                     # nodes.yaml (the code says 0)
    assert autostart.bool_value is False
    assert code == 0, (tmp_path / 'bringup.log').read_text()[-3000:]
