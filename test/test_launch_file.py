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
import importlib.util
import os
import pathlib
import signal
import subprocess
import sys
import types

import pytest
import yaml

from test_install_layout import declared_executables  # noqa: I100

pytestmark = pytest.mark.integration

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


def load_launch_file(monkeypatch):
    """Import the launch file against stand-ins for launch and launch_ros (not installed here).

    Each stand-in action keeps what it was given, so a test reads the description back.
    """
    class Action:
        def __init__(self, *args, **kwargs):
            self.args, self.kwargs = args, kwargs

    class LaunchConfiguration(Action):
        def perform(self, context):
            return context.launch_configurations.get(self.args[0], '')

    def actions(*names):
        return {n: type(n, (Action,), {}) for n in names}
    modules = {
        'launch': {'LaunchDescription': Action},
        'launch.actions': actions('DeclareLaunchArgument', 'EmitEvent', 'OpaqueFunction',
                                  'RegisterEventHandler', 'SetEnvironmentVariable'),
        'launch.event_handlers': actions('OnProcessStart'),
        'launch.events': {'matches_action': lambda action: ('matches', action)},
        'launch.substitutions': {'LaunchConfiguration': LaunchConfiguration},
        'launch_ros': {}, 'launch_ros.actions': actions('LifecycleNode', 'Node'),
        'launch_ros.event_handlers': actions('OnStateTransition'),
        'launch_ros.events': {}, 'launch_ros.events.lifecycle': actions('ChangeState'),
    }
    for name, attributes in modules.items():
        module = types.ModuleType(name)
        module.__dict__.update(attributes)
        monkeypatch.setitem(sys.modules, name, module)
    spec = importlib.util.spec_from_file_location('carruthers_launch',
                                                  ROOT / 'launch' / 'carruthers_launch.py')
    launch_file = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(launch_file)
    return launch_file


def launched(monkeypatch, **arguments):
    """The launch file's actions for these launch arguments, and the module."""
    launch_file = load_launch_file(monkeypatch)
    description = launch_file.generate_launch_description()
    opaque = next(a for a in description.args[0] if type(a).__name__ == 'OpaqueFunction')
    context = types.SimpleNamespace(launch_configurations=arguments)
    return opaque.kwargs['function'](context, **opaque.kwargs['kwargs']), launch_file


@pytest.mark.parametrize('arguments, overlays', [
    ({}, []),
    ({'params_file': 'one.yaml'}, ['one.yaml']),
    ({'overrides_file': 'demo.yaml'}, ['demo.yaml']),
    ({'params_file': 'one.yaml', 'overrides_file': 'two.yaml'}, ['one.yaml', 'two.yaml']),
])
def test_params_file_overlays_the_installed_defaults(monkeypatch, arguments, overlays):
    actions, launch_file = launched(monkeypatch, **arguments)
    nodes = [a for a in actions if type(a).__name__ in ('Node', 'LifecycleNode')]
    assert [n.kwargs['name'] for n in nodes] == [name for _, name in launch_file.NODES]
    for node in nodes:
        files = [p for p in node.kwargs['parameters'] if isinstance(p, str)]
        # The defaults first, then each file given: later files win, so given ones count.
        assert files[0].endswith(os.path.join('config', 'nodes.yaml')), files
        assert files[1:] == overlays, (node.kwargs['name'], files)


def test_the_launch_drives_the_scheduler_to_active_as_a_lifecycle_node(monkeypatch):
    actions, _ = launched(monkeypatch)
    scheduler = next(a for a in actions if a.kwargs.get('name') == 'scheduler_node')
    assert type(scheduler).__name__ == 'LifecycleNode' and scheduler.kwargs['namespace'] == ''
    assert {'autostart': False} in scheduler.kwargs['parameters']     # the launch drives it
    handlers = [a.args[0] for a in actions if type(a).__name__ == 'RegisterEventHandler']
    on_start = next(h for h in handlers if type(h).__name__ == 'OnProcessStart')
    assert on_start.kwargs['target_action'] is scheduler
    configure = on_start.kwargs['on_start'][0].kwargs['event'].kwargs
    assert configure['transition_id'] == 1                        # TRANSITION_CONFIGURE
    assert configure['lifecycle_node_matcher'] == ('matches', scheduler)
    configured = next(h for h in handlers if type(h).__name__ == 'OnStateTransition')
    assert configured.kwargs['target_lifecycle_node'] is scheduler
    assert (configured.kwargs['start_state'], configured.kwargs['goal_state']) == (
        'configuring', 'inactive')                   # not after a deliberate deactivate
    activate = configured.kwargs['entities'][0].kwargs['event'].kwargs
    assert activate['transition_id'] == 3                         # TRANSITION_ACTIVATE
    others = [a for a in actions if type(a).__name__ == 'Node']
    assert len(others) == 5 and all('autostart' not in str(n.kwargs) for n in others)


def test_the_demo_overlay_is_a_partial_file_of_known_parameters():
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
        logs, unstopped = [], []
        for (_, name), p in zip(launch_nodes(), procs):
            try:
                logs.append(p.communicate(timeout=60)[0])
            except subprocess.TimeoutExpired:
                # Never left running (it would spin on after the suite): killed, and named.
                unstopped.append(name)
                os.killpg(p.pid, signal.SIGKILL)
                logs.append(p.communicate(timeout=30)[0])
        for (_, name), log in zip(launch_nodes(), logs):
            print(f'--- {name}\n{log[-3000:]}')      # shown when the test fails
    assert not unstopped, f'still running 60 s after SIGINT: {unstopped}'
    for (executable, name), p, log in zip(launch_nodes(), procs, logs):
        assert 'Traceback' not in log, (name, log[-3000:])
