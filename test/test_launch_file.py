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
"""The launch file describes the node set that bringup runs (checked without launch_ros),
and its params layering starts a node set that plans (the installed executables)."""

import ast
import os
import pathlib
import signal
import subprocess

import pytest
import yaml

from test_install_layout import declared_executables  # noqa: I100

ROOT = pathlib.Path(__file__).resolve().parents[1]


def launch_nodes():
    tree = ast.parse((ROOT / 'launch' / 'carruthers_launch.py').read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and any(getattr(t, 'id', '') == 'NODES'
                                                for t in node.targets):
            return ast.literal_eval(node.value)
    raise AssertionError('launch file has no NODES table')


def test_launch_file_starts_installed_executables_with_configured_names():
    nodes = launch_nodes()
    executables = set(declared_executables())
    params = yaml.safe_load((ROOT / 'config' / 'nodes.yaml').read_text())
    assert {e for e, _ in nodes} <= executables
    assert {n for _, n in nodes} == set(params)
    for name in params:
        assert 'ros__parameters' in params[name]


def test_bringup_hosts_the_same_nodes():
    source = (ROOT / 'carruthers_ros' / 'nodes' / 'bringup.py').read_text()
    for _, name in launch_nodes():
        if name.endswith('_validator'):
            assert f"ValidatorNode('{name}')" in source


def test_launch_file_layers_an_overrides_file_on_the_installed_defaults():
    source = (ROOT / 'launch' / 'carruthers_launch.py').read_text()
    assert "DeclareLaunchArgument('overrides_file'" in source
    assert 'parameters=[params, overrides]' in source          # later files win
    demo = yaml.safe_load((ROOT / 'config' / 'demo_nodes.yaml').read_text())
    params = yaml.safe_load((ROOT / 'config' / 'nodes.yaml').read_text())
    for node, values in demo.items():                          # an overlay, not a full set
        assert set(values['ros__parameters']) <= set(params[node]['ros__parameters'])


@pytest.mark.slow
def test_the_demo_overlay_layered_on_the_defaults_starts_a_node_set_that_approves(
        tmp_path, ros_env):
    """Each node as the launch file starts it: the installed executable, its name, and the
    params files in order (installed defaults, the demo overlay, then this test's own small
    horizon). The demo layer must take effect: an unsigned update is accepted."""
    rclpy = pytest.importorskip('rclpy')
    from ament_index_python.packages import get_package_prefix
    from carruthers_interfaces.msg import ReleaseStatus, Schedule
    from carruthers_ros.interfaces.qos import LATCHED
    from carruthers_ros.interfaces.topics import RELEASE_STATUS
    from carruthers_ros.tools.operator_client import OperatorClient
    exe_dir = pathlib.Path(get_package_prefix('carruthers_ros')) / 'lib' / 'carruthers_ros'
    from carruthers_ros.model.scenario import load_config
    config = load_config()
    # Three days cannot hold Jupiter's SCI-4 sequence (in reach from Nov 29): meet the rest.
    targets = yaml.safe_load((ROOT / 'config' / 'calibration_targets.yaml').read_text())
    config['calibration_targets'] = [t['name'] for t in targets['targets']
                                     if t['name'] != 'jupiter']
    scenario = tmp_path / 'scenario.yaml'
    scenario.write_text(yaml.safe_dump(config))
    small = tmp_path / 'test_nodes.yaml'
    small.write_text(yaml.safe_dump({
        'constraint_input_node': {'ros__parameters': {
            'scenario_config': str(scenario),
            'start_utc': '2025-11-10T00:00:00Z', 'end_utc': '2025-11-13T00:00:00Z'}},
        'scheduler_node': {'ros__parameters': {'planner': 'heuristic', 'heuristic': 'baseline',
                                               'variants': 1}},
        'audit_recorder_node': {'ros__parameters': {'directory': str(tmp_path / 'audit')}},
        'release_node': {'ros__parameters': {'uplink_dir': str(tmp_path / 'uplink')}}}))
    layers = [ROOT / 'config' / 'nodes.yaml', ROOT / 'config' / 'demo_nodes.yaml', small]
    procs = []
    for executable, name in launch_nodes():
        command = [str(exe_dir / executable), '--ros-args', '-r', f'__node:={name}']
        for layer in layers:
            command += ['--params-file', str(layer)]
        procs.append(subprocess.Popen(command, env=ros_env, stdout=subprocess.PIPE,
                                      stderr=subprocess.STDOUT, text=True,
                                      start_new_session=True))
    rclpy.init()
    client = OperatorClient('overlay_test', operator_id='demo-operator')
    statuses = []
    client.node.create_subscription(ReleaseStatus, RELEASE_STATUS, statuses.append, LATCHED)
    try:
        blackouts = client.current_blackouts(timeout=120)
        approved = client.approved_for(blackouts.revision, 300)
        assert approved.feasibility == Schedule.FEASIBILITY_FEASIBLE
        # nodes.yaml turns authentication on; the demo layer turns it off.
        unsigned = client.send_update(sign=False, shift=[(blackouts.windows[0].id, 60)],
                                      reason='demo overlay')
        assert unsigned.accepted, unsigned.reason
        # The release node runs without a key file there: it refuses the (unsigned) approval
        # and every sign-off, and says so.
        status = client.wait(lambda: statuses and statuses[-1].refused_schedule_id
                             and statuses[-1], 60, 'the release status')
        assert 'no operator key file' in status.message and not status.released
        assert not status.schedule_id, status
    finally:
        client.close()
        rclpy.try_shutdown()
        for p in procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGINT)
        logs = [p.communicate(timeout=60)[0] for p in procs]
        for (_, name), log in zip(launch_nodes(), logs):
            print(f'--- {name}\n{log[-3000:]}')      # shown when the test fails
    for (executable, name), p, log in zip(launch_nodes(), procs, logs):
        assert 'Traceback' not in log, (name, log[-3000:])
