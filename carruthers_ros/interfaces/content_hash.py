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
"""The content hash of a schedule: what an operator's sign-off and the uplink product name.

The hash covers what would be uplinked and nothing else: every activity block (its
library id, kind, target, start and length) and every image of it (start, length,
channel, filter, target), in the schedule's order. It leaves out what describes the
plan rather than commands the spacecraft: the header stamp, the planning cycle id,
the blackout revision, the horizon, the cost, the method and the feasibility verdict.
Two cycles that produce the same blocks therefore produce the same hash.

Canonical form (version ``carruthers_ros/schedule-content/1``), then SHA-256 of its
UTF-8 bytes, as 64 lower-case hex digits::

    {"blocks":[{"duration_s":..,"id":"..","kind":"..","nfi_images":[{"channel":"NFI",
      "duration_s":..,"filter":"..","start_ns":..,"target":".."},..],"start_ns":..,
      "target":"..","wfi_images":[..]},..],"format":"carruthers_ros/schedule-content/1"}

JSON with sorted keys, no spaces (separators ``,`` and ``:``), ASCII only; times as
integer nanoseconds since the epoch (``sec * 10**9 + nanosec``), so no float formatting
enters the hash. Works on a `carruthers_interfaces/msg/Schedule` from rclpy, on one
decoded from a recording (mcap_ros2, rosbags), and on the JSON form of one
(`interfaces.msg_json.message_to_dict`): only field names are used, no ROS import.
"""

from __future__ import annotations

import hashlib
import json
from typing import Any, Dict, List

CONTENT_FORMAT = 'carruthers_ros/schedule-content/1'


def _field(value: Any, name: str) -> Any:
    if isinstance(value, dict):
        return value[name]
    return getattr(value, name)


def _ns(stamp: Any) -> int:
    """Return a builtin_interfaces/Time (message or dict) as integer nanoseconds."""
    return int(_field(stamp, 'sec')) * 1_000_000_000 + int(_field(stamp, 'nanosec'))


def _image(image: Any) -> Dict[str, Any]:
    return {'start_ns': _ns(_field(image, 'start')),
            'duration_s': int(_field(image, 'duration_s')),
            'channel': str(_field(image, 'channel')),
            'filter': str(_field(image, 'filter')),
            'target': str(_field(image, 'target'))}


def schedule_content(schedule: Any) -> Dict[str, Any]:
    """Return the canonical content of a schedule (see the module text): a plain dict."""
    blocks: List[Dict[str, Any]] = []
    for block in _field(schedule, 'blocks'):
        blocks.append({'id': str(_field(block, 'id')), 'kind': str(_field(block, 'kind')),
                       'target': str(_field(block, 'target')),
                       'start_ns': _ns(_field(block, 'start')),
                       'duration_s': int(_field(block, 'duration_s')),
                       'nfi_images': [_image(i) for i in _field(block, 'nfi_images')],
                       'wfi_images': [_image(i) for i in _field(block, 'wfi_images')]})
    return {'format': CONTENT_FORMAT, 'blocks': blocks}


def canonical_json(schedule: Any) -> bytes:
    """Return the bytes the hash is taken over."""
    return json.dumps(schedule_content(schedule), sort_keys=True, separators=(',', ':'),
                      ensure_ascii=True).encode('ascii')


def schedule_content_hash(schedule: Any) -> str:
    """SHA-256 (hex) of the schedule's canonical content: the hash a sign-off signs."""
    return hashlib.sha256(canonical_json(schedule)).hexdigest()
