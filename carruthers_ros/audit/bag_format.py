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
"""The audit trail's recording format: what a ROS 2 MCAP file of this project holds.

Conventions (what `ros2 bag info`/`ros2 bag play`, rosbags and Foxglove expect):
header profile ``ros2``; message encoding ``cdr``; schema encoding ``ros2msg`` whose data
is the root .msg text followed by each dependency once, after a line of 80 ``=`` and
``MSG: pkg/Type``; channel metadata ``offered_qos_profiles`` (rosbag2 metadata version 9
YAML) and ``topic_type_hash`` (RIHS01); a Statistics record in the summary; and
metadata.yaml (rosbag2 version 9) listing the closed files; storage files named as
rosbag2's writer names them, ``<bag directory name>_<index>.mcap`` from index 0 (what
``ros2 bag reindex`` looks for).
"""

from __future__ import annotations

import json
import os
import re
import sys
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Dict, List, Sequence, Tuple

import yaml

PROFILE = 'ros2'
MESSAGE_ENCODING = 'cdr'
SCHEMA_ENCODING = 'ros2msg'
SEPARATOR = '=' * 80
METADATA_VERSION = 9                       # rosbag2 metadata.yaml version of ROS 2 Jazzy
CYCLE_METADATA = 'carruthers_ros/planning_cycle'   # written first, at the start of each file
END_METADATA = 'carruthers_ros/segment_end'       # written last, when the file is closed
RECOVERY_METADATA = 'carruthers_ros/recovery'
# A latched value a file restates from before it opened (the constraint set, blackout
# revision and approved schedule a cycle starts from) goes on a topic of its own, so that
# `ros2 bag play` of the directory does not republish old state as new; its channel names
# the topic it was received on.
CARRIED_PREFIX = '/carruthers/audit/carried'
CARRIED_FROM = 'carruthers_ros.carried_from'     # channel metadata key: the source topic
LIBRARY = 'carruthers_ros audit_recorder'

_PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
               'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}
_INFINITE = {'sec': 9223372036, 'nsec': 854775807}   # RMW_DURATION_INFINITE as rosbag2 writes it


def utc(ns: int) -> str:
    """Nanoseconds since the epoch as ISO-8601 UTC (ms)."""
    if not ns:
        return ''
    text = datetime.fromtimestamp(ns / 1e9, timezone.utc).strftime('%Y-%m-%dT%H:%M:%S.%f')
    return text[:-3] + 'Z'


def storage_file_name(bag_name: str, index: int) -> str:
    """Return a storage file's name as rosbag2 names split files: `<bag>_<index>.mcap`."""
    return f'{bag_name}_{int(index)}.mcap'


# What rosbag2's reindexer matches (Reindexer::regex_bag_pattern_, rosbag2_cpp).
ROSBAG2_FILE_PATTERN = re.compile(r'.+_(\d+)\.([a-zA-Z0-9])+')


def carried_topic(topic: str) -> str:
    """Return the topic a latched value carried into a later file is recorded on."""
    return CARRIED_PREFIX + topic


def source_topic(channel_topic: str, channel_metadata=None) -> str:
    """Return the topic a recorded channel's messages were received on.

    A carried channel names it in its metadata; any other channel is its own.
    """
    meta = dict(channel_metadata or {})
    if meta.get(CARRIED_FROM):
        return meta[CARRIED_FROM]
    if channel_topic.startswith(CARRIED_PREFIX + '/'):
        return channel_topic[len(CARRIED_PREFIX):]
    return channel_topic


# ------------------------------------------------------------------ message definitions

def _share_dirs() -> List[Path]:
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    return [Path(p) / 'share' for p in prefixes + [sys.prefix]]


def _split_type(name: str, package: str = '') -> Tuple[str, str]:
    """'pkg/msg/Type', 'pkg/Type' or (in package) 'Type' -> (pkg, Type)."""
    parts = name.split('/')
    if len(parts) == 3:
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    return package, parts[0]


def _msg_file(package: str, name: str, suffix: str = '.msg') -> Path:
    for share in _share_dirs():
        path = share / package / 'msg' / f'{name}{suffix}'
        if path.is_file():
            return path
    raise FileNotFoundError(f'no installed definition of {package}/msg/{name} '
                            '(is AMENT_PREFIX_PATH set? source setup_env.sh)')


def _dependencies(text: str, package: str) -> List[Tuple[str, str]]:
    """Return the message types a .msg text uses, in order of first use, each once."""
    out: List[Tuple[str, str]] = []
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        token = line.split()[0]
        token = re.sub(r'\[.*\]$', '', token)            # arrays: T[], T[3], T[<=3]
        token = re.sub(r'<=\d+$', '', token)             # bounded strings
        if token in _PRIMITIVES:
            continue
        dep = _split_type(token, package)
        if dep not in out:
            out.append(dep)
    return out


def message_definition(type_name: str) -> str:
    """Return the ros2msg schema text of a type (the text rosbag2 stores).

    The root definition, then each dependency once, after a line of 80 '=' and 'MSG: pkg/Type'.
    """
    package, name = _split_type(type_name)
    root = _msg_file(package, name).read_text()
    seen = {(package, name)}
    parts = [root.rstrip('\n')]

    def visit(pkg: str, text: str) -> None:
        for dep in _dependencies(text, pkg):
            if dep in seen:
                continue
            seen.add(dep)
            dep_text = _msg_file(*dep).read_text()
            parts.append(f'{SEPARATOR}\nMSG: {dep[0]}/{dep[1]}\n{dep_text.rstrip(chr(10))}')
            visit(dep[0], dep_text)

    visit(package, root)
    return '\n'.join(parts) + '\n'


def type_hash(type_name: str) -> str:
    """Return the RIHS01 type hash the rosidl generators computed for the installed type."""
    package, name = _split_type(type_name)
    try:
        data = json.loads(_msg_file(package, name, '.json').read_text())
    except (FileNotFoundError, ValueError):
        return ''
    full = f'{package}/msg/{name}'
    return next((h['hash_string'] for h in data.get('type_hashes', ())
                 if h.get('type_name') == full), '')


# ------------------------------------------------------------------ QoS as rosbag2 writes it

def qos_dict(history: str, depth: int, reliability: str, durability: str,
             liveliness: str = 'automatic', deadline=None, lifespan=None, lease=None,
             avoid_ros_namespace_conventions: bool = False) -> Dict[str, Any]:
    """One offered QoS profile in rosbag2's version-9 form (enum names in lower case)."""
    return {'history': history, 'depth': int(depth), 'reliability': reliability,
            'durability': durability, 'deadline': dict(deadline or _INFINITE),
            'lifespan': dict(lifespan or _INFINITE), 'liveliness': liveliness,
            'liveliness_lease_duration': dict(lease or _INFINITE),
            'avoid_ros_namespace_conventions': bool(avoid_ros_namespace_conventions)}


def qos_yaml(profiles: Sequence[Dict[str, Any]]) -> str:
    """Return the offered_qos_profiles channel metadata value: a YAML list of profiles."""
    if not profiles:
        return ''
    return yaml.safe_dump(list(profiles), default_flow_style=False, sort_keys=False).strip()
