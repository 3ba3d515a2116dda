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
"""Start the carruthers_ros node set as separate processes on a real ROS 2 install.

    ros2 launch carruthers_ros carruthers_launch.py [params_file:=my_nodes.yaml]
                                                    [overrides_file:=more.yaml]

Every node reads the installed config/nodes.yaml first; `params_file` and then
`overrides_file` overlay it, parameter by parameter (the later file wins), so either may hold
just the parameters it changes. The demo overlay, for example:
`params_file:=$(ros2 pkg prefix carruthers_ros)/share/carruthers_ros/config/demo_nodes.yaml`.

The scheduler is a lifecycle node. It is launched with `autostart:=false`, and this launch
configures it once its process runs and activates it once configured, as launch_ros's
LifecycleNode events allow; `ros2 lifecycle set /scheduler_node ...` drives it after that.

The same nodes and parameters as `ros2 run carruthers_ros bringup` (one process).
The PyPI wheels this project builds on have no launch packages, so the test suite
checks this file's description (executables, node names, parameter layers) without running it.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import (DeclareLaunchArgument, EmitEvent, OpaqueFunction,
                            RegisterEventHandler, SetEnvironmentVariable)
from launch.event_handlers import OnProcessStart
from launch.events import matches_action
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import LifecycleNode, Node
from launch_ros.event_handlers import OnStateTransition
from launch_ros.events.lifecycle import ChangeState
from lifecycle_msgs.msg import Transition

# (executable, node name): the node set; names key the parameters in config/nodes.yaml.
NODES = (
    ('constraint_input_node', 'constraint_input_node'),
    ('scheduler_node', 'scheduler_node'),
    ('validator_node', 'mission_ops_validator'),
    ('validator_node', 'science_ops_validator'),
    ('audit_recorder_node', 'audit_recorder_node'),
    ('release_node', 'release_node'),
)
# The managed (lifecycle) nodes among them: this launch drives them to active.
MANAGED = ('scheduler_node',)


def generate_launch_description():
    defaults = os.path.join(get_package_share_directory('carruthers_ros'), 'config',
                            'nodes.yaml')
    return LaunchDescription([
        DeclareLaunchArgument('params_file', default_value='',
                              description='parameters overlaid on the installed '
                                          'config/nodes.yaml (empty: none)'),
        DeclareLaunchArgument('overrides_file', default_value='',
                              description='parameters overlaid on params_file (empty: none)'),
        # DDS discovery stays on this machine unless the operator says otherwise.
        SetEnvironmentVariable('ROS_AUTOMATIC_DISCOVERY_RANGE',
                               os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')),
        OpaqueFunction(function=node_set, kwargs={'defaults': defaults}),
    ])


def parameter_layers(defaults, *overlays):
    """Return the params files in the order a node reads them: later files win."""
    return [defaults] + [path for path in overlays if path]


def node_set(context, defaults):
    """Return the node actions, each with the parameter layers the arguments name."""
    layers = parameter_layers(defaults, LaunchConfiguration('params_file').perform(context),
                              LaunchConfiguration('overrides_file').perform(context))
    actions = []
    for executable, name in NODES:
        if name not in MANAGED:
            actions.append(Node(package='carruthers_ros', executable=executable, name=name,
                                parameters=layers, output='screen'))
            continue
        node = LifecycleNode(package='carruthers_ros', executable=executable, name=name,
                             namespace='', parameters=layers + [{'autostart': False}],
                             output='screen')
        actions += [
            node,
            RegisterEventHandler(OnProcessStart(target_action=node, on_start=[
                EmitEvent(event=ChangeState(lifecycle_node_matcher=matches_action(node),
                                            transition_id=Transition.TRANSITION_CONFIGURE))])),
            # Only after configuring: a later `ros2 lifecycle set ... deactivate` stays so.
            RegisterEventHandler(OnStateTransition(
                target_lifecycle_node=node, start_state='configuring', goal_state='inactive',
                entities=[EmitEvent(event=ChangeState(
                    lifecycle_node_matcher=matches_action(node),
                    transition_id=Transition.TRANSITION_ACTIVATE))])),
        ]
    return actions
