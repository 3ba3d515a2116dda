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

    ros2 launch carruthers_ros carruthers_launch.py [overrides_file:=my_overrides.yaml]
                                                    [params_file:=my_nodes.yaml]

`params_file` is the base (default: the installed config/nodes.yaml); `overrides_file` is
layered on top of it, key by key, as ROS 2 packages usually do: the demo overlay is
`overrides_file:=$(ros2 pkg prefix carruthers_ros)/share/carruthers_ros/config/demo_nodes.yaml`.

The same nodes and parameters as `ros2 run carruthers_ros bringup` (one process).
The PyPI wheels this project builds on have no launch packages, so the test suite
checks this file's description (executables, node names, parameters) without running it.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, SetEnvironmentVariable
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

# (executable, node name): the node set; names key the parameters in config/nodes.yaml.
NODES = (
    ('constraint_input_node', 'constraint_input_node'),
    ('scheduler_node', 'scheduler_node'),
    ('validator_node', 'mission_ops_validator'),
    ('validator_node', 'science_ops_validator'),
    ('audit_recorder_node', 'audit_recorder_node'),
    ('release_node', 'release_node'),
)


def generate_launch_description():
    default_params = os.path.join(get_package_share_directory('carruthers_ros'), 'config',
                                  'nodes.yaml')
    params = LaunchConfiguration('params_file')
    overrides = LaunchConfiguration('overrides_file')
    return LaunchDescription([
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='node parameters (config/nodes.yaml form)'),
        # Layered after params_file (later files win per parameter); by default the same
        # file again, which changes nothing.
        DeclareLaunchArgument('overrides_file', default_value=default_params,
                              description='parameters layered on top of params_file'),
        # DDS discovery stays on this machine unless the operator says otherwise.
        SetEnvironmentVariable('ROS_AUTOMATIC_DISCOVERY_RANGE',
                               os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')),
    ] + [
        Node(package='carruthers_ros', executable=executable, name=name,
             parameters=[params, overrides], output='screen')
        for executable, name in NODES
    ])
