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
"""The whole node set in one process.

Constraint inputs, scheduler, two validators, the release authority (two-team sign-off) and
the audit recorder (every planning cycle to MCAP under out/audit/, docs/audit.md).

    ros2 run carruthers_ros bringup [--ros-args --params-file my_nodes.yaml]

Parameters come from config/nodes.yaml unless a params file is given. For a real
ROS 2 install, launch/carruthers_launch.py starts the same nodes as processes.
"""

import sys

from carruthers_ros.model.paths import find_data_file
from carruthers_ros.nodes import spin_nodes
from carruthers_ros.nodes.audit_recorder_node import AuditRecorderNode
from carruthers_ros.nodes.release_node import ReleaseNode
from carruthers_ros.nodes.scheduler_node import SchedulerNode
from carruthers_ros.nodes.validator_node import ValidatorNode


def node_args(argv):
    """Return argv with the default parameters file unless the caller passed one."""
    argv = list(argv)
    if '--params-file' not in argv:
        extra = ['--params-file', str(find_data_file('config/nodes.yaml'))]
        argv += extra if '--ros-args' in argv else ['--ros-args'] + extra
    return argv


def main(args=None):
    # lazy: loads astropy (through the scenario), which node_args() alone does not need
    from carruthers_ros.nodes.constraint_input_node import ConstraintInputNode

    def node_set():
        # The recorder first, so it hears the node set from its first message.
        yield AuditRecorderNode()
        yield ConstraintInputNode()
        yield SchedulerNode()
        yield ValidatorNode('mission_ops_validator')
        yield ValidatorNode('science_ops_validator')
        yield ReleaseNode()

    spin_nodes('bringup', node_set, threads=4,
               context_args=node_args(args if args is not None else sys.argv))


if __name__ == '__main__':
    main()
