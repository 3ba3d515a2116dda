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

Parameters come from config/nodes.yaml, overlaid by the params files and ``-p`` rules given
(in command-line order, the later wins parameter by parameter), as the launch file layers
them. The
scheduler, a lifecycle node, is configured and activated in the process unless
``-p scheduler_node:autostart:=false``. For a real ROS 2 install,
launch/carruthers_launch.py starts the same nodes as processes.
"""

import sys

from carruthers_ros.model.paths import find_data_file
from carruthers_ros.nodes import spin_nodes
from carruthers_ros.nodes.audit_recorder_node import AuditRecorderNode
from carruthers_ros.nodes.release_node import ReleaseNode
from carruthers_ros.nodes.scheduler_node import SchedulerNode
from carruthers_ros.nodes.validator_node import ValidatorNode


def node_args(argv):
    """Return argv with the default parameters file ahead of every parameter the caller gave.

    rcl applies params files and ``-p`` rules in command-line order, so the defaults go
    right after the first ``--ros-args``: a caller's file overlays them, it does not replace
    them.
    """
    argv = list(argv)
    defaults = ['--params-file', str(find_data_file('config/nodes.yaml'))]
    if '--ros-args' not in argv:
        return argv + ['--ros-args'] + defaults
    at = argv.index('--ros-args') + 1
    return argv[:at] + defaults + argv[at:]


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
