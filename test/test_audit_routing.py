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
"""Which file each message goes to: the audit recorder's rules, without DDS.

Messages are serialized as the node set sends them and fed to the recorder with a
fake clock, in the orders DDS can deliver them.
"""

import json

import pytest
import yaml

pytest.importorskip('rclpy')

from rclpy.serialization import serialize_message  # noqa: E402

from carruthers_interfaces.msg import (ApprovalDecision, BlackoutSet, BlackoutUpdate,  # noqa: E402
                                       ConstraintSet, PlanningCycle, PlanningStatus, Schedule)

from carruthers_ros.audit import bag_format, bag_reader, bag_recorder  # noqa: E402
from carruthers_ros.nodes.audit_recorder_node import (LATCHED_TOPICS, TOPICS,  # noqa: E402
                                                      qos_to_dict, route_of, type_name)
from carruthers_ros.interfaces.topics import (APPROVAL_DECISION, APPROVED_SCHEDULE,  # noqa: E402
                                              BLACKOUT_SET, BLACKOUT_UPDATE, CANDIDATE_SCHEDULE,
                                              CONSTRAINT_SET, PLANNING_CYCLE, PLANNING_STATUS)

S = 1_000_000_000


class Feed:
    def __init__(self, path):
        self.now = 1_800_000_000 * S

        def info(topic):
            cls, qos = TOPICS[topic]
            return bag_recorder.Topic(topic, type_name(cls), [qos_to_dict(qos)],
                               bag_format.type_hash(type_name(cls)))
        self.bag = bag_recorder.BagDirectory(path, info, fsync=False)
        self.rec = bag_recorder.CycleRecorder(self.bag, LATCHED_TOPICS, list(TOPICS), linger_s=1.0,
                                       idle_s=3.0, open_wait_s=0.5, clock=lambda: self.now,
                                       log=lambda _: None)

    def send(self, topic, msg, dt=0.1):
        self.now += int(dt * S)
        data = serialize_message(msg)
        self.rec.on_message(topic, data, self.now, self.now, 0, route_of(topic, data))
        self.rec.tick(self.now)

    def wait(self, seconds):
        for _ in range(int(seconds * 10)):
            self.now += S // 10
            self.rec.tick(self.now)

    def files(self):
        info = yaml.safe_load((self.bag.path / 'metadata.yaml').read_text())
        return info['rosbag2_bagfile_information']['relative_file_paths']

    def topics_in(self, name):
        found = bag_reader.scan(self.bag.path / name)
        return [found.channels[m.channel_id].topic for m in found.messages]


def started(cycle, revision=1):
    return PlanningCycle(planning_cycle_id=cycle, event='started', blackout_revision=revision,
                         planner='heuristic', seed=7)


def status(cycle, phase='training', revision=1):
    return PlanningStatus(planning_cycle_id=cycle, phase=phase, blackout_revision=revision)


def decided(cycle, approved=True, revision=1):
    return ApprovalDecision(planning_cycle_id=cycle, blackout_revision=revision,
                            approved=approved, reason='approved' if approved else 'rejected')


def test_a_cycle_file_holds_its_cycle_and_closes_after_the_decision(tmp_path):
    f = Feed(tmp_path / 'bag')
    f.send(CONSTRAINT_SET, ConstraintSet(revision=1, config_sha256='c' * 64))
    f.send(BLACKOUT_SET, BlackoutSet(revision=1))
    f.send(PLANNING_STATUS, status(1))          # DDS may deliver the status before the record
    f.send(PLANNING_CYCLE, started(1))
    f.send(CANDIDATE_SCHEDULE, Schedule(planning_cycle_id=1, blackout_revision=1))
    f.send(APPROVAL_DECISION, decided(1))
    f.send(APPROVED_SCHEDULE, Schedule(planning_cycle_id=1, blackout_revision=1), dt=0.3)
    assert f.files() == []                      # still open: the decision lingers 1 s
    f.send(BLACKOUT_UPDATE, BlackoutUpdate(update_id='u'), dt=0.3)   # the next cycle's
    f.wait(1.0)
    assert f.files() == ['bag_0.mcap']
    assert f.topics_in('bag_0.mcap') == [
        CONSTRAINT_SET, BLACKOUT_SET, PLANNING_STATUS, PLANNING_CYCLE, CANDIDATE_SCHEDULE,
        APPROVAL_DECISION, APPROVED_SCHEDULE]
    found = bag_reader.scan(tmp_path / 'bag' / 'bag_0.mcap')
    meta = found.meta(bag_format.CYCLE_METADATA)
    assert meta['opened_by'] == 'planning_cycle' and meta['seed'] == '7'
    assert found.meta(bag_format.END_METADATA)['outcome'] == 'approved'
    # The update waits for the next cycle, which starts from the latched state, carried.
    f.send(BLACKOUT_SET, BlackoutSet(revision=2))
    f.send(PLANNING_CYCLE, started(2, revision=2))
    f.send(APPROVAL_DECISION, decided(2, approved=False, revision=2))
    f.wait(1.5)
    assert f.files() == ['bag_0.mcap', 'bag_1.mcap']
    carried = bag_format.carried_topic
    assert f.topics_in('bag_1.mcap') == [
        carried(CONSTRAINT_SET), carried(APPROVED_SCHEDULE), BLACKOUT_UPDATE, BLACKOUT_SET,
        PLANNING_CYCLE, APPROVAL_DECISION]
    second = bag_reader.scan(tmp_path / 'bag' / 'bag_1.mcap')
    listed = json.loads(second.meta(bag_format.CYCLE_METADATA)['carried'])
    assert [r['topic'] for r in listed] == [CONSTRAINT_SET, APPROVED_SCHEDULE]
    assert [r['carried_topic'] for r in listed] == [carried(CONSTRAINT_SET),
                                                    carried(APPROVED_SCHEDULE)]
    assert second.meta(bag_format.END_METADATA)['outcome'] == 'not approved'
    from carruthers_ros.audit.review import read_cycle
    cycle = read_cycle(tmp_path / 'bag' / 'bag_1.mcap', 2)
    assert [m.carried for m in cycle.messages][:3] == [True, True, False]
    assert [m.topic for m in cycle.messages][:2] == [CONSTRAINT_SET, APPROVED_SCHEDULE]
    assert cycle.plan_in_force.planning_cycle_id == 1 and cycle.approved is None


def test_cancelled_superseded_idle_and_shutdown(tmp_path):
    f = Feed(tmp_path / 'bag')
    f.send(PLANNING_CYCLE, started(1))
    f.send(PLANNING_STATUS, status(1, 'cancelled'))
    f.send(PLANNING_CYCLE, started(2, revision=2))
    f.send(PLANNING_CYCLE, started(3, revision=3))       # supersedes 2 (no end seen)
    f.wait(1.5)
    assert f.files() == ['bag_0.mcap', 'bag_1.mcap']
    ends = [bag_reader.scan(tmp_path / 'bag' / n).meta(bag_format.END_METADATA)['outcome']
            for n in f.files()]
    assert ends == ['cancelled', 'superseded']
    f.send(APPROVAL_DECISION, decided(3, revision=3))
    f.wait(1.5)
    # A rejected update and nothing else: it goes to an idle file after 3 s.
    f.send(BLACKOUT_UPDATE, BlackoutUpdate(update_id='rejected'))
    f.wait(3.5)
    assert f.bag.in_progress == 'bag_3.mcap'
    # A recorder that joins mid-cycle sees only a status: the file opens after 0.5 s.
    f.send(PLANNING_STATUS, status(9, 'rollout'))
    f.wait(1.0)
    assert f.files()[-1] == 'bag_3.mcap' and f.bag.in_progress == 'bag_4.mcap'
    f.rec.close()
    last = bag_reader.scan(tmp_path / 'bag' / 'bag_4.mcap')
    assert last.status == 'ok'
    assert last.meta(bag_format.CYCLE_METADATA)['opened_by'].startswith('planning_status')
    assert last.meta(bag_format.END_METADATA)['outcome'] == 'incomplete'
    assert f.bag.in_progress is None and f.files()[-1] == 'bag_4.mcap'


def test_an_update_after_the_schedule_is_out_leads_to_the_next_cycle(tmp_path):
    f = Feed(tmp_path / 'bag')
    f.send(PLANNING_CYCLE, started(1))
    f.send(CANDIDATE_SCHEDULE, Schedule(planning_cycle_id=1, blackout_revision=1))
    f.send(PLANNING_STATUS, status(1, 'done'))
    f.send(BLACKOUT_UPDATE, BlackoutUpdate(update_id='u'))       # while cycle 1 is judged
    f.send(BLACKOUT_SET, BlackoutSet(revision=2))
    f.send(PLANNING_CYCLE, started(2, revision=2))
    f.send(APPROVAL_DECISION, decided(1, approved=False))        # late, in cycle 1's file
    f.wait(1.5)
    assert f.topics_in('bag_0.mcap') == [PLANNING_CYCLE, CANDIDATE_SCHEDULE,
                                         PLANNING_STATUS, APPROVAL_DECISION]
    first = bag_reader.scan(tmp_path / 'bag' / 'bag_0.mcap').meta(bag_format.END_METADATA)
    assert first['outcome'] == 'not approved'
    f.rec.close()
    assert f.topics_in('bag_1.mcap') == [BLACKOUT_UPDATE, BLACKOUT_SET, PLANNING_CYCLE]


def test_replay_keeps_the_recorded_spacing_divided_by_the_rate():
    from carruthers_ros.audit.replay import plan, qos_from_metadata
    times = [(1_000 * S, None), (1_002 * S, None), (1_010 * S, None)]
    assert plan(times, 1.0) == [0.0, 2.0, 10.0]
    assert plan(times, 4.0) == [0.0, 0.5, 2.5]
    assert plan(times, 0) == [0.0, 0.0, 0.0]
    latched = qos_from_metadata({'offered_qos_profiles': bag_format.qos_yaml(
        [qos_to_dict(TOPICS[CONSTRAINT_SET][1])])})
    assert latched.durability.name == 'TRANSIENT_LOCAL' and latched.depth == 1
    events = qos_from_metadata({'offered_qos_profiles': bag_format.qos_yaml(
        [qos_to_dict(TOPICS[PLANNING_STATUS][1])])})
    assert events.durability.name == 'VOLATILE' and events.depth == 100


def test_schema_text_is_the_root_then_each_dependency_once():
    text = bag_format.message_definition('carruthers_interfaces/msg/Schedule')
    names = [line[5:] for line in text.splitlines() if line.startswith('MSG: ')]
    assert names == sorted(set(names), key=names.index)        # each once
    assert set(names) == {'std_msgs/Header', 'builtin_interfaces/Time',
                          'carruthers_interfaces/ActivityBlock', 'carruthers_interfaces/Image'}
    assert text.count('=' * 80 + '\nMSG: ') == len(names)
    from mcap_ros2._dynamic import generate_dynamic
    assert 'carruthers_interfaces/msg/Schedule' in generate_dynamic(
        'carruthers_interfaces/msg/Schedule', text)
