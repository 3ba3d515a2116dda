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
"""Print (and optionally save) the schedules published on a topic.

Stands in for `ros2 topic echo`, which the PyPI wheels lack:
    ros2 run carruthers_ros schedule_listener --count 1 --json out.json
"""

import argparse
import json
import sys

import rclpy
from rclpy.node import Node

from carruthers_interfaces.msg import Schedule

from carruthers_ros.interfaces.msg_json import message_to_dict
from carruthers_ros.nodes import spin_nodes
from carruthers_ros.interfaces.qos import LATCHED
from carruthers_ros.interfaces.topics import APPROVED_SCHEDULE


class ScheduleListener(Node):
    """Subscribes with the latched profile, so it gets the current schedule on joining."""

    def __init__(self, topic: str, count: int, json_path: str):
        super().__init__('schedule_listener')
        self.count = count
        self.json_path = json_path
        self.received = 0
        self.subscription = self.create_subscription(Schedule, topic, self.on_schedule, LATCHED)

    def on_schedule(self, msg: Schedule):
        self.received += 1
        images = sum(len(b.nfi_images) + len(b.wfi_images) for b in msg.blocks)
        print(f'schedule cycle={msg.planning_cycle_id} revision={msg.blackout_revision} '
              f'method={msg.method} blocks={len(msg.blocks)} images={images} cost={msg.cost}',
              flush=True)
        if self.json_path:
            with open(self.json_path, 'w', encoding='utf-8') as f:
                json.dump(message_to_dict(msg), f, indent=1)
        if self.count and self.received >= self.count:
            raise SystemExit(0)


def main(args=None):
    argv = rclpy.utilities.remove_ros_args(args if args is not None else sys.argv)[1:]
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--topic', default=APPROVED_SCHEDULE)
    parser.add_argument('--count', type=int, default=0, help='exit after N schedules (0: never)')
    parser.add_argument('--json', default='', help='write the latest schedule to this file')
    options = parser.parse_args(argv)
    spin_nodes('schedule_listener',
               lambda: [ScheduleListener(options.topic, options.count, options.json)], args)


if __name__ == '__main__':
    main()
