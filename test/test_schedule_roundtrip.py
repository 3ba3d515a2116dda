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
"""Two separate processes exchange a nested Schedule over DDS; every field survives."""

import json
import pathlib
import subprocess
import sys

import pytest
from ament_index_python.packages import get_package_prefix
from builtin_interfaces.msg import Time
from carruthers_interfaces.msg import ActivityBlock, Image, Schedule, ScheduleApproval

from carruthers_ros.interfaces.msg_json import dict_to_message, message_to_dict

T0 = 1762732800  # 2025-11-10T00:00:00Z


def make_schedule():
    blocks = []
    for b in range(4):
        start = T0 + 3600 * b
        block = ActivityBlock(id=f'star-HIP{1000 + b}', kind=ActivityBlock.KIND_STAR,
                              target=f'star:HIP{1000 + b}', start=Time(sec=start, nanosec=b + 1),
                              duration_s=1800 + 30 * b)
        for k in range(3):
            block.nfi_images.append(Image(start=Time(sec=start + 600 * k, nanosec=7),
                                          duration_s=300 + 30 * k, channel='NFI',
                                          filter=f'F{k}', target=block.target))
            block.wfi_images.append(Image(start=Time(sec=start + 600 * k + 30, nanosec=9),
                                          duration_s=270 + 30 * k, channel='WFI',
                                          filter=f'G{k}', target=block.target))
        blocks.append(block)
    msg = Schedule(planning_cycle_id=42, blackout_revision=7, blocks=blocks, cost=256.98,
                   feasibility=Schedule.FEASIBILITY_FEASIBLE, method='heuristic-a-optimal',
                   horizon_start=Time(sec=T0), horizon_end=Time(sec=T0 + 30 * 86400))
    msg.header.stamp = Time(sec=T0 - 60, nanosec=123)
    msg.header.frame_id = 'carruthers'
    msg.approval = ScheduleApproval(
        approver_id='mission_ops_validator', schedule_id='42/7', content_sha256='c' * 64,
        blackout_revision=7, constraint_revision=3, constraint_sha256='d' * 64,
        validators=['mission_ops', 'science_ops'], sequence=1762732800123456, signature='e' * 64)
    msg.approval.header.stamp = Time(sec=T0 - 30, nanosec=5)
    msg.approval.header.frame_id = 'carruthers'
    return msg


def leaves(d, path=''):
    """Every (path, value) leaf of a nested dict/list."""
    if isinstance(d, dict):
        for k, v in d.items():
            yield from leaves(v, f'{path}.{k}')
    elif isinstance(d, list):
        for n, v in enumerate(d):
            yield from leaves(v, f'{path}[{n}]')
    else:
        yield path, d


@pytest.mark.unit
def test_every_field_is_set_in_the_test_message():
    # A default-valued field would survive a round trip even if it were dropped.
    sent = message_to_dict(make_schedule())
    defaults = [p for p, v in leaves(sent) if v in (0, '', 0.0) and not p.endswith('nanosec')]
    assert defaults == ['.horizon_start.nanosec'] or not defaults, defaults


@pytest.mark.unit
def test_json_form_round_trips():
    sent = message_to_dict(make_schedule())
    assert message_to_dict(dict_to_message(json.loads(json.dumps(sent)), Schedule)) == sent


@pytest.mark.integration
@pytest.mark.slow
def test_two_processes_exchange_a_nested_schedule(tmp_path, ros_env):
    sent = message_to_dict(make_schedule())
    plan = tmp_path / 'plan.json'
    plan.write_text(json.dumps(sent))
    received = tmp_path / 'received.json'
    lib = pathlib.Path(get_package_prefix('carruthers_ros')) / 'lib' / 'carruthers_ros'
    topic = '/carruthers/test/schedule'
    publisher = subprocess.Popen(
        [str(lib / 'schedule_publisher'), '--ros-args', '-p', f'file:={plan}',
         '-p', f'topic:={topic}'], env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        text=True)
    try:
        # The listener starts after the publisher has published: TRANSIENT_LOCAL must deliver.
        listener = subprocess.run(
            [sys.executable, '-m', 'carruthers_ros.nodes.schedule_listener', '--topic', topic,
             '--count', '1', '--json', str(received)],
            env=ros_env, capture_output=True, text=True, timeout=60)
    finally:
        publisher.terminate()
        publisher_output = publisher.communicate(timeout=30)[0]
    assert listener.returncode == 0, listener.stderr + publisher_output
    assert 'blocks=4 images=24' in listener.stdout
    got = json.loads(received.read_text())
    assert dict(leaves(got)) == dict(leaves(sent))


@pytest.mark.unit
def test_message_times_as_iso_utc():
    from builtin_interfaces.msg import Time
    from carruthers_ros.interfaces.convert import iso_utc
    assert iso_utc(Time(sec=1762732800, nanosec=0)) == '2025-11-10T00:00:00Z'
    assert iso_utc(Time(sec=1762732800, nanosec=999_000_000)) == '2025-11-10T00:00:00Z'
