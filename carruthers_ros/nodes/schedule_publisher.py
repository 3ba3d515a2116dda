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
"""Publish a schedule from a JSON file (message form) on a latched topic.

The operator's way to inject or re-announce a schedule without the `ros2` CLI:
    ros2 run carruthers_ros schedule_publisher --ros-args -p file:=plan.json
"""

import json

from rclpy.node import Node

from carruthers_interfaces.msg import Schedule

from carruthers_ros.interfaces.msg_json import dict_to_message
from carruthers_ros.nodes import read_only, spin_nodes
from carruthers_ros.interfaces.qos import LATCHED
from carruthers_ros.interfaces.topics import APPROVED_SCHEDULE


class SchedulePublisher(Node):
    """Reads one schedule file and keeps it published (latched) until shut down."""

    def __init__(self):
        super().__init__('schedule_publisher')
        # Read once at start: published latched, so a later `param set` would change nothing.
        path = self.declare_parameter('file', '', read_only(
            'JSON file holding a Schedule message')).value
        topic = self.declare_parameter('topic', APPROVED_SCHEDULE, read_only(
            'topic to publish the schedule on')).value
        if not path:
            raise ValueError('parameter "file" is required (a JSON Schedule)')
        with open(path, encoding='utf-8') as f:
            self.schedule = dict_to_message(json.load(f), Schedule)
        self.publisher = self.create_publisher(Schedule, topic, LATCHED)
        self.publisher.publish(self.schedule)
        self.get_logger().info(
            f'published schedule of cycle {self.schedule.planning_cycle_id} '
            f'({len(self.schedule.blocks)} blocks) on {topic}')


def main(args=None):
    spin_nodes('schedule_publisher', lambda: [SchedulePublisher()], args,
               bad_input=(OSError, ValueError), bad_input_exit=1)


if __name__ == '__main__':
    main()
