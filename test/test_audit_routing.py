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

pytestmark = pytest.mark.unit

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
        [qos_to_dict(TOPICS[PLANNING_CYCLE][1])])})
    assert events.durability.name == 'VOLATILE' and events.depth == 100


def test_schema_text_is_the_root_then_each_dependency_once():
    text = bag_format.message_definition('carruthers_interfaces/msg/Schedule')
    names = [line[5:] for line in text.splitlines() if line.startswith('MSG: ')]
    assert names == sorted(set(names), key=names.index)        # each once
    assert set(names) == {'std_msgs/Header', 'builtin_interfaces/Time',
                          'carruthers_interfaces/ActivityBlock', 'carruthers_interfaces/Image',
                          'carruthers_interfaces/ScheduleApproval'}
    assert text.count('=' * 80 + '\nMSG: ') == len(names)
    from mcap_ros2._dynamic import generate_dynamic
    assert 'carruthers_interfaces/msg/Schedule' in generate_dynamic(
        'carruthers_interfaces/msg/Schedule', text)


# ------------------------------------------------------------------ a replan, reviewed

DAY = 86400
T0 = 1_799_539_200                      # the horizon start of the plans below: 2027-01-10
MISSION = T0 + 5 * DAY                  # mission time of the replan; the freeze a day later


def _time(t):
    from builtin_interfaces.msg import Time
    return Time(sec=int(t), nanosec=0)


def _block(k, start, kind='star'):
    from carruthers_interfaces.msg import ActivityBlock, Image
    bid = f'{kind}:hip{k}' if kind == 'star' else f'{kind}:day{k}'
    return ActivityBlock(
        id=bid, kind=kind, target=bid, start=_time(start), duration_s=1800,
        nfi_images=[Image(start=_time(start), duration_s=1200, channel='NFI', filter='LYA',
                          target=bid)],
        wfi_images=[Image(start=_time(start), duration_s=1800, channel='WFI', filter='LYA',
                          target=bid)])


def _plans():
    """The approved plan (40 blocks, one every 6 h) and a replan: two near-term changes
    (block 21 removed, 22 moved by +1 h: both before the freeze), one later move (block 30,
    +2 h) and one block added after the freeze."""
    import copy
    old = [_block(k, T0 + k * 6 * 3600) for k in range(40)]
    new = [copy.deepcopy(b) for b in old if b.id != 'star:hip21']
    for b in new:
        if b.id in ('star:hip22', 'star:hip30'):
            shift = 3600 if b.id == 'star:hip22' else 7200
            b.start = _time(b.start.sec + shift)
            for img in list(b.nfi_images) + list(b.wfi_images):
                img.start = _time(img.start.sec + shift)
    new.append(_block(7, T0 + 7 * DAY + 2 * 3600, kind='earth'))
    new.sort(key=lambda b: b.start.sec)
    return old, new


def _schedule(cycle, revision, blocks, cost):
    return Schedule(planning_cycle_id=cycle, blackout_revision=revision, blocks=blocks,
                    horizon_start=_time(T0), horizon_end=_time(T0 + 10 * DAY), cost=cost,
                    feasibility=1, method='heuristic-baseline')


def _blackouts(revision, maneuver_start):
    from carruthers_interfaces.msg import Blackout
    return BlackoutSet(revision=revision, reason='test', windows=[
        Blackout(id='eclipse-1', start=_time(T0 + 2 * DAY + 7200), duration_s=3 * 3600,
                 reason='eclipse'),
        Blackout(id='maneuver-1', start=_time(maneuver_start), duration_s=6 * 3600,
                 reason='maneuver')])


def _send_inputs(f):
    """The latched inputs of a ten-day horizon: constraint set and blackout revision 1."""
    f.send(CONSTRAINT_SET, ConstraintSet(revision=1, config_sha256='c' * 64,
                                         horizon_start=_time(T0),
                                         horizon_end=_time(T0 + 10 * DAY)))
    f.send(BLACKOUT_SET, _blackouts(1, T0 + 8 * DAY))


@pytest.fixture
def replan(tmp_path):
    """A recording of two planning cycles and a third left unfinished, without DDS:
    the latched inputs come first (an idle file), cycle 1 is approved, cycle 2 (a replan
    after the maneuver moved into the near term) starts while cycle 1's file lingers and
    is approved, cycle 3 starts and the recorder stops."""
    from carruthers_interfaces.msg import ValidationReport
    f = Feed(tmp_path / 'rec')
    old, new = _plans()
    _send_inputs(f)
    f.wait(3.5)                                          # -> an idle file
    f.send(PLANNING_CYCLE, started(1))
    first = _schedule(1, 1, old, 11.6)
    f.send(CANDIDATE_SCHEDULE, first)
    f.send(VALIDATION_REPORT_TOPIC, ValidationReport(validator='mission_ops',
                                                     planning_cycle_id=1, blackout_revision=1,
                                                     ok=True))
    f.send(PLANNING_CYCLE, PlanningCycle(planning_cycle_id=1, event='finished',
                                         blackout_revision=1, planner='drl',
                                         policy_path='/policies/one-month.pt',
                                         policy_sha256='p' * 64, cost=11.6, method='drl'))
    f.send(APPROVAL_DECISION, decided(1))
    f.send(APPROVED_SCHEDULE, first)
    f.send(BLACKOUT_UPDATE, BlackoutUpdate(update_id='u1', operator_id='ops',
                                           reason='maneuver moved'), dt=0.05)
    f.send(BLACKOUT_SET, _blackouts(2, T0 + 5 * DAY + 12 * 3600), dt=0.05)
    f.send(PLANNING_CYCLE, started(2, revision=2), dt=0.05)   # cycle 1's file still lingers
    assert len(f.bag.open_files) == 2
    second = _schedule(2, 2, new, 11.7)
    f.send(CANDIDATE_SCHEDULE, second)
    changes = {'counts': {}, 'blocks': {}, 'freeze_s': 6 * DAY, 'cost_before': 11.6,
               'cost_after': 11.7}
    f.send(PLANNING_CYCLE, PlanningCycle(planning_cycle_id=2, event='finished',
                                         blackout_revision=2, planner='drl', cost=11.7,
                                         policy_path='/policies/one-month.pt',
                                         policy_sha256='p' * 64, mission_time=_time(MISSION),
                                         uplink_lead_s=DAY, plan_changes='1 removed',
                                         plan_changes_json=json.dumps(changes)))
    f.wait(1.2)
    f.send(APPROVAL_DECISION, decided(2, revision=2))
    f.send(APPROVED_SCHEDULE, second)
    f.wait(2.0)
    f.send(PLANNING_CYCLE, started(3, revision=2))
    f.send(PLANNING_STATUS, status(3, 'training', revision=2))
    f.rec.close()
    return f, first, second


VALIDATION_REPORT_TOPIC = '/carruthers/validation_report'


def _by_cycle(f):
    """metadata.yaml's files by planning cycle (None: idle)."""
    out = {}
    for name in f.files():
        meta = bag_reader.scan(f.bag.path / name).meta(bag_format.CYCLE_METADATA)
        out[int(meta['planning_cycle_id']) if meta.get('planning_cycle_id') else None] = name
    return out


def _review(capsys, *argv):
    from carruthers_ros.audit.review import main
    code = main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_file_names_follow_rosbag2_and_previous_file_is_the_one_opened_before(replan):
    f, _, _ = replan
    names = f.files()
    assert names == [f'rec_{k}.mcap' for k in range(4)]          # idle, cycles 1, 2, 3
    assert all(bag_format.ROSBAG2_FILE_PATTERN.fullmatch(n) for n in names)
    assert not bag_format.ROSBAG2_FILE_PATTERN.fullmatch('rec_2.recovered.mcap')  # reindex skips
    info = yaml.safe_load((f.bag.path / 'metadata.yaml').read_text())
    info = info['rosbag2_bagfile_information']
    assert info['relative_file_paths'] == [x['path'] for x in info['files']] == names
    assert info['custom_data']['carruthers_ros.in_progress'] == ''
    by = _by_cycle(f)
    assert by == {None: 'rec_0.mcap', 1: 'rec_1.mcap', 2: 'rec_2.mcap', 3: 'rec_3.mcap'}
    meta = {c: bag_reader.scan(f.bag.path / n).meta(bag_format.CYCLE_METADATA)
            for c, n in by.items()}
    # Cycle 2 opened while cycle 1's file lingered: its previous file is cycle 1's, not
    # the idle file (the last one closed then).
    assert meta[2]['previous_file'] == 'rec_1.mcap'
    assert meta[2]['previous_cycle_file'] == 'rec_1.mcap' and meta[2]['previous_cycle_id'] == '1'
    assert meta[1]['previous_file'] == 'rec_0.mcap' and 'previous_cycle_file' not in meta[1]
    assert 'previous_file' not in meta[None]


def test_carried_inputs_are_on_channels_of_their_own(replan):
    f, first, _ = replan
    from rosbags.rosbag2 import Reader
    second = bag_reader.scan(f.bag.path / _by_cycle(f)[2])
    channels = {c.topic: dict(c.metadata) for c in second.channels.values()}
    carried = bag_format.carried_topic(APPROVED_SCHEDULE)
    assert channels[carried][bag_format.CARRIED_FROM] == APPROVED_SCHEDULE
    assert channels[bag_format.carried_topic(CONSTRAINT_SET)][bag_format.CARRIED_FROM] == \
        CONSTRAINT_SET
    # Live channels are not marked; what is carried is not on the live topic.
    assert bag_format.CARRIED_FROM not in channels[BLACKOUT_SET]
    live = [m for m in second.messages if second.channels[m.channel_id].topic == APPROVED_SCHEDULE]
    assert [deserialize(m.data).planning_cycle_id for m in live] == [2]
    # Playing the whole directory (rosbags reads it as `ros2 bag play` would) publishes the
    # revision-1 approved schedule on the approved topic once: when it was approved.
    with Reader(f.bag.path) as reader:
        on_topic = [deserialize(raw).planning_cycle_id for c, _, raw in reader.messages()
                    if c.topic == APPROVED_SCHEDULE]
        assert on_topic == [1, 2]
        assert any(c.topic == carried for c in reader.connections)
    # And the restored state of a restarted validator is the newest approval.
    assert deserialize(bag_reader.latest_message(f.bag.path, APPROVED_SCHEDULE)) \
        .planning_cycle_id == 2


def deserialize(data):
    from rclpy.serialization import deserialize_message
    return deserialize_message(data, Schedule)


def test_the_record_has_the_policy_the_cycle_finished_with(replan, capsys):
    f, _, _ = replan
    path = f.bag.path / _by_cycle(f)[2]
    found = bag_reader.scan(path)
    assert found.meta(bag_format.CYCLE_METADATA)['policy_sha256'] == ''   # not known at start
    end = found.meta(bag_format.END_METADATA)
    assert end['policy_sha256'] == 'p' * 64 and end['policy_path'] == '/policies/one-month.pt'
    from carruthers_ros.audit.review import read_recording
    cycle = next(c for c in read_recording(f.bag.path) if c.cycle_id == 2)
    assert cycle.record['policy_sha256'] == 'p' * 64
    code, out, err = _review(capsys, f.bag.path, 3)
    assert code == 0, err
    assert f'policy /policies/one-month.pt sha256 {"p" * 64}' in out
    assert 'previous file rec_1.mcap, previous cycle 1 in rec_1.mcap' in out


@pytest.mark.slow
def test_review_flags_the_near_term_first_and_writes_the_diff_and_the_overlay(replan, capsys,
                                                                            tmp_path):
    f, first, second = replan
    from carruthers_ros.interfaces.content_hash import schedule_content_hash
    diff_file, png, page = tmp_path / 'diff.json', tmp_path / 'overlay.png', tmp_path / 'r.html'
    code, out, err = _review(capsys, f.bag.path, 3, '--diff', diff_file, '--png', png,
                             '--html', page)
    assert code == 0, err
    lines = out.splitlines()
    near = next(k for k, line in enumerate(lines) if 'NEAR TERM' in line)
    assert 'NEAR TERM 2027-01-15 00:00:00 .. 2027-01-16 00:00:00 UTC (until the freeze: ' \
        'mission time + uplink lead 24 h): 3 change(s), listed first' in lines[near]
    flagged = [line for line in lines[near + 1:] if line.startswith('  ! ')]
    assert flagged == [
        '  ! blackout moved: maneuver-1 (maneuver) 2027-01-18 00:00:00 UTC for 6.0 h -> '
        '2027-01-15 12:00:00 UTC for 6.0 h',
        '  ! removed: star:hip21 at 2027-01-15 06:00:00 UTC (30 min)',
        '  ! moved: star:hip22: 2027-01-15 12:00:00 -> 2027-01-15 13:00:00 UTC (+1.00 h)']
    assert 'blocks: 1 added, 1 removed, 2 moved (2 distinct activity blocks), 37 kept; ' \
        'J 11.600 -> 11.700' in out
    assert '    moved: star:hip30' in out and '    added: earth:day7' in out
    digest = schedule_content_hash(second)
    assert f'release: content sha256 {digest} (the approved schedule of planning cycle 2' in out
    assert '  sign-off: not signed' in out
    data = json.loads(diff_file.read_text())
    assert data['content_sha256'] == digest
    assert data['base_content_sha256'] == schedule_content_hash(first)
    assert data['counts'] == {'added': 1, 'removed': 1, 'moved': 2, 'kept': 37, 'near_term': 3}
    assert [(b['change'], b['block_id'], b['near_term']) for b in data['blocks']] == [
        ('removed', 'star:hip21', True), ('moved', 'star:hip22', True),     # near term first
        ('added', 'earth:day7', False), ('moved', 'star:hip30', False)]     # then by time
    assert data['blackouts'][0]['window_id'] == 'maneuver-1'
    assert data['near_term']['end_utc'] == '2027-01-16 00:00:00'
    from PIL import Image
    with Image.open(png) as picture:
        assert picture.size[0] > 1500 and picture.size[1] > 400
    text = page.read_text()
    assert 'data:image/png;base64,' in text and 'NEAR' in text and digest in text


def test_an_unfinished_cycle_reads_as_unfinished(replan, capsys, tmp_path):
    f, _, _ = replan
    code, listing, _ = _review(capsys, f.bag.path)
    assert code == 0
    row = next(line for line in listing.splitlines() if line.startswith('4 '))
    assert 'incomplete, no plan' in row
    png, diff_file = tmp_path / 'o.png', tmp_path / 'd.json'
    code, out, err = _review(capsys, f.bag.path, 4, '--png', png, '--diff', diff_file)
    assert code == 0, err
    assert png.stat().st_size > 10000                     # the plan in force, drawn alone
    data = json.loads(diff_file.read_text())
    assert data['new_plan'] is False and data['blocks'] == [] and data['content_sha256'] == ''
    assert 'UNFINISHED: no plan of this cycle in the file' in out
    assert 'NO NEW PLAN: the cycle is incomplete' in out
    assert 'the plan in force stays planning cycle 2 (J 11.700)' in out
    assert 'removed' not in out.split('changes against', 1)[1]
    assert 'release: no plan in this file, nothing to sign' in out


def test_review_exits_non_zero_on_damaged_and_foreign_files(replan, capsys, tmp_path):
    f, _, _ = replan
    data = (f.bag.path / _by_cycle(f)[2]).read_bytes()
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(data[:len(data) // 2])
    code, out, err = _review(capsys, cut)
    assert code == 1 and 'TRUNCATED' in out
    assert 'review: ' in err and 'cut.mcap: truncated' in err and 'recovered' in err
    flipped = bytearray(data)
    flipped[_first_chunk(data) + 60] ^= 0xFF
    bad = tmp_path / 'bad.mcap'
    bad.write_bytes(bytes(flipped))
    code, out, err = _review(capsys, bad)
    assert code == 1 and 'bad.mcap: corrupt' in err and 'chunk at byte' in err
    junk = tmp_path / 'junk.mcap'
    junk.write_bytes(b'PK\x03\x04 not a recording at all')
    code, out, err = _review(capsys, junk)
    assert code == 2 and 'junk.mcap: foreign: not an MCAP file' in err
    assert 'it starts with bytes 50 4b 03 04' in err
    assert 'FOREIGN' in out and 'idle' not in out
    # One foreign file in a recording directory: listed as such, the rest still read.
    (f.bag.path / 'rec_9.mcap').write_bytes(b'PK\x03\x04 not a recording at all')
    code, out, err = _review(capsys, f.bag.path)
    assert code == 2 and 'rec_9.mcap: foreign' in err
    assert out.count('approved') >= 2


def _first_chunk(data):
    import struct
    pos = 8
    while pos + 9 <= len(data):
        (length,) = struct.unpack_from('<Q', data, pos + 1)
        if data[pos] == 0x06:
            return pos
        pos += 9 + length
    raise AssertionError('no chunk')


def test_a_recovered_file_records_what_was_lost(replan, tmp_path):
    import hashlib
    import struct
    f, _, _ = replan
    data = (f.bag.path / _by_cycle(f)[2]).read_bytes()
    chunks = []
    pos = 8
    while pos + 9 <= len(data):
        (length,) = struct.unpack_from('<Q', data, pos + 1)
        if data[pos] == 0x06:
            chunks.append(pos)
        pos += 9 + length
    assert len(chunks) >= 2
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(data[:chunks[-1] + 40])                # inside the last chunk's body
    out, found = bag_reader.recover(cut, tmp_path / 'cut.recovered.mcap')
    assert found.chunks_lost == 1 and found.chunks == len(chunks) - 1
    record = bag_reader.scan(out).meta(bag_format.RECOVERY_METADATA)
    assert record['chunks_lost'] == '1' and record['chunks_recovered'] == str(len(chunks) - 1)
    assert record['source_sha256'] == hashlib.sha256(cut.read_bytes()).hexdigest()
    assert record['source_size'] == str(len(data[:chunks[-1] + 40]))
    lost = json.loads(record['lost'])
    assert lost[0]['what'] == 'chunk' and lost[0]['byte'] == chunks[-1]
    assert lost[0]['message_start_ns'] > 0 and lost[0]['why'] == 'cut off'
    assert record['messages_lost'].startswith('unknown')      # no Statistics survived
    # A damaged chunk in a closed file: the summary's Statistics say how many were lost.
    flipped = bytearray(data)
    flipped[chunks[0] + 60] ^= 0xFF
    bad = tmp_path / 'bad.mcap'
    bad.write_bytes(bytes(flipped))
    out, found = bag_reader.recover(bad, tmp_path / 'bad.recovered.mcap')
    record = bag_reader.scan(out).meta(bag_format.RECOVERY_METADATA)
    whole = bag_reader.scan(f.bag.path / _by_cycle(f)[2])
    assert record['chunks_lost'] == '1'
    assert int(record['messages_lost']) == len(whole.messages) - len(found.messages) > 0
    assert json.loads(record['lost'])[0]['why'].startswith('damaged')


def test_sign_off_verdicts_and_the_release_are_matched_by_hash(replan, capsys):
    """The review reads the release node's verdicts on /carruthers/signoff and the release on
    /carruthers/schedule/released (decoded with the definitions stored with them), and counts
    those naming the plan's content hash."""
    from mcap_ros2.writer import Writer
    from carruthers_ros.interfaces.content_hash import schedule_content_hash
    from carruthers_ros.interfaces.topics import RELEASED_SCHEDULE, SIGNOFF
    f, _, second = replan
    digest = schedule_content_hash(second)
    with open(f.bag.path / 'rec_4.mcap', 'wb') as stream:
        writer = Writer(stream)
        verdict = writer.register_msgdef(
            'carruthers_interfaces/msg/SignOffDecision', 'string operator_id\nstring team\n'
            'string content_sha256\nstring verdict\nbool accepted\nstring reason\n')
        for sha, team, who, said in ((digest, 'mission_ops', 'alice', 'accepted'),
                                     (digest, 'science_ops', 'carol', 'refused'),
                                     ('0' * 64, 'science_ops', 'bob', 'accepted')):
            writer.write_message(SIGNOFF, verdict, {
                'content_sha256': sha, 'team': team, 'operator_id': who, 'verdict': said,
                'accepted': said == 'accepted', 'reason': f'{who} {said}'},
                log_time=1_800_000_100 * S)
        writer.finish()
    code, out, err = _review(capsys, f.bag.path, 3)
    # Written here, not by the recorder: flagged as not the recording's (exit 2), still read.
    assert code == 2 and 'rec_4.mcap: not a file of this recording' in err, err
    assert 'sign-off: NOT RELEASED; accepted so far: alice for mission_ops' in out
    assert 'accepted alice (mission_ops): alice accepted  [rec_4.mcap]' in out
    assert 'refused carol (science_ops): carol refused' in out
    code, out, err = _review(capsys, f.bag.path, 2)        # cycle 1's plan: signed by no one
    assert '  sign-off: not signed (3 sign-off verdict(s) for other hashes)' in out
    with open(f.bag.path / 'rec_5.mcap', 'wb') as stream:
        writer = Writer(stream)
        sign_off = 'string operator_id\nstring team\nstring content_sha256\n'
        released = writer.register_msgdef(
            'carruthers_interfaces/msg/ReleasedSchedule',
            'string schedule_id\nstring content_sha256\nSignOff[] signoffs\n'
            '================================================================================\n'
            'MSG: carruthers_interfaces/SignOff\n' + sign_off)
        writer.write_message(RELEASED_SCHEDULE, released, {
            'schedule_id': '2/2', 'content_sha256': digest, 'signoffs': [
                {'operator_id': 'alice', 'team': 'mission_ops', 'content_sha256': digest},
                {'operator_id': 'dave', 'team': 'science_ops', 'content_sha256': digest}]},
            log_time=1_800_000_200 * S)
        writer.finish()
    code, out, err = _review(capsys, f.bag.path, 3)
    assert ('sign-off: RELEASED for uplink as 2/2 (alice for mission_ops, dave for '
            'science_ops)') in out, out


def test_the_content_hash_is_the_blocks_alone_in_every_form(replan):
    import copy
    import hashlib
    from carruthers_ros.audit.review import read_recording
    from carruthers_ros.interfaces.content_hash import canonical_json, schedule_content_hash
    from carruthers_ros.interfaces.msg_json import message_to_dict
    f, first, second = replan
    digest = schedule_content_hash(second)
    assert len(digest) == 64 and digest == hashlib.sha256(canonical_json(second)).hexdigest()
    assert schedule_content_hash(message_to_dict(second)) == digest           # the JSON form
    recorded = next(c for c in read_recording(f.bag.path) if c.cycle_id == 2).approved
    assert type(recorded) is not Schedule and schedule_content_hash(recorded) == digest
    # What describes the plan is not in it; what commands the spacecraft is.
    other = copy.deepcopy(second)
    other.planning_cycle_id, other.cost, other.method, other.blackout_revision = 9, 1.0, 'x', 7
    assert schedule_content_hash(other) == digest
    other.blocks[3].wfi_images[0].filter = 'DARK'
    assert schedule_content_hash(other) != digest
    assert schedule_content_hash(first) != digest
    assert canonical_json(second).startswith(b'{"blocks":[{"duration_s":1800,"id":"star:hip0"')


def test_replay_carries_the_starting_state_of_one_cycle_but_not_into_the_whole(replan):
    from carruthers_ros.audit.replay import to_replay
    from carruthers_ros.audit.review import read_recording
    f, _, _ = replan
    cycles = read_recording(f.bag.path)
    whole = to_replay(cycles)
    assert not any(m.carried for m in whole)
    approved = [m.msg.planning_cycle_id for m in whole if m.topic == APPROVED_SCHEDULE]
    assert approved == [1, 2]                       # each approval once, when it was made
    one = to_replay(cycles, '3', [CONSTRAINT_SET, APPROVED_SCHEDULE, BLACKOUT_SET])
    assert [(m.topic, m.carried) for m in one][:2] == [(CONSTRAINT_SET, True),
                                                       (APPROVED_SCHEDULE, True)]
    assert one[1].msg.planning_cycle_id == 1        # the plan in force when cycle 2 started


def test_review_pairs_moves_as_the_scheduler_does():
    from carruthers_ros.audit import review
    from carruthers_ros.model import plan_changes
    assert review.MOVE_MAX_S == plan_changes.MOVE_MAX_S
    old = _schedule(1, 1, [_block(1, T0), _block(1, T0 + 3 * DAY, kind='earth')], 1.0)
    new = _schedule(2, 1, [_block(1, T0 + 3600), _block(1, T0 + 5 * DAY, kind='earth')], 1.0)
    changes, kept = review.block_changes(old, new)
    assert kept == 0
    assert sorted((c.change, c.block_id) for c in changes) == [
        ('added', 'earth:day1'), ('moved', 'star:hip1'), ('removed', 'earth:day1')]


# ------------------------------------------------------------------ operator requests

def _request(request_id, revision, accepted=True, operator='flight-director', kind='replan_goal',
             duplicate=False, reason='', **fields):
    from carruthers_interfaces.msg import OperatorRequest
    content = dict({'update_id': request_id, 'operator_id': operator, 'base_revision': 1,
                    'add': [], 'remove': [], 'shift_ids': ['maneuver-1'],
                    'shift_by_s': [-3600], 'reason': 'maneuver moved', 'change_frozen': False,
                    'sequence': 5, 'signature': 'ab' * 32}, **fields)
    return OperatorRequest(kind=kind, request_id=request_id, operator_id=operator,
                           signature=content['signature'],
                           fields_json=json.dumps(content, sort_keys=True), accepted=accepted,
                           duplicate=duplicate, reason=reason, revision=revision)


def test_an_accepted_request_is_filed_with_the_cycle_that_plans_its_revision(tmp_path):
    from carruthers_interfaces.msg import BlackoutUpdateResult
    from carruthers_ros.interfaces.topics import BLACKOUT_UPDATE_RESULT, OPERATOR_REQUEST
    f = Feed(tmp_path / 'bag')
    f.send(CONSTRAINT_SET, ConstraintSet(revision=1, config_sha256='c' * 64))
    f.send(BLACKOUT_SET, BlackoutSet(revision=1))
    f.send(PLANNING_CYCLE, started(1))
    # While cycle 1 plans revision 1: a refused request stays in its file, an accepted one
    # (revision 2) and its result wait for the cycle that plans revision 2.
    f.send(OPERATOR_REQUEST, _request('bad', 1, accepted=False, reason='unknown window'))
    f.send(OPERATOR_REQUEST, _request('fd-1', 2))
    f.send(BLACKOUT_UPDATE_RESULT, BlackoutUpdateResult(update_id='fd-1', accepted=True,
                                                        revision=2))
    f.send(BLACKOUT_SET, BlackoutSet(revision=2))
    f.send(PLANNING_STATUS, status(1, 'cancelled'))
    f.send(PLANNING_CYCLE, started(2, revision=2))
    # A repeat of the request (revision 2, the one cycle 2 plans) goes into cycle 2's file.
    f.send(OPERATOR_REQUEST, _request('fd-1', 2, duplicate=True, kind='apply_update'))
    f.send(APPROVAL_DECISION, decided(2, revision=2))
    f.wait(2.0)
    f.rec.close()
    by_cycle = _by_cycle(f)
    assert f.topics_in(by_cycle[1]).count(OPERATOR_REQUEST) == 1
    assert BLACKOUT_UPDATE_RESULT not in f.topics_in(by_cycle[1])
    second = f.topics_in(by_cycle[2])
    assert second.count(OPERATOR_REQUEST) == 2 and second.count(BLACKOUT_UPDATE_RESULT) == 1
    assert second.index(OPERATOR_REQUEST) < second.index(PLANNING_CYCLE)   # waited, then filed


def test_review_names_who_asked_approved_and_signed_and_fills_the_method(tmp_path, capsys):
    from carruthers_interfaces.msg import CandidateResult, ScheduleApproval, ValidationReport
    from carruthers_ros.interfaces.topics import OPERATOR_REQUEST
    f = Feed(tmp_path / 'rec')
    old, new = _plans()
    _send_inputs(f)
    # A rollout's episodes name no method of their own: the cycle's is shown for them.
    episodes = [CandidateResult(index=k, seed=k, method='', cost=11.6 + k, feasible=True,
                                n_blocks=40) for k in range(2)]
    for cycle, revision, plan, cost in ((1, 1, old, 11.6), (2, 2, new, 11.7)):
        if cycle == 2:
            f.send(OPERATOR_REQUEST, _request('fd-7', 2))
            f.send(OPERATOR_REQUEST, _request('fd-7', 2, kind='apply_update'))
            f.send(OPERATOR_REQUEST, _request('fd-7', 2, kind='apply_update', duplicate=True,
                                              reason='repeat of update'))
            f.send(BLACKOUT_SET, _blackouts(2, T0 + 5 * DAY + 12 * 3600))
        f.send(PLANNING_CYCLE, started(cycle, revision=revision))
        schedule = _schedule(cycle, revision, plan, cost)
        f.send(CANDIDATE_SCHEDULE, schedule)
        f.send(PLANNING_CYCLE, PlanningCycle(
            planning_cycle_id=cycle, event='finished', blackout_revision=revision,
            planner='drl', method='drl', cost=cost, candidates=episodes, chosen_candidate=0,
            mission_time=_time(MISSION), uplink_lead_s=DAY))
        for name in ('mission_ops', 'science_ops'):
            f.send(VALIDATION_REPORT_TOPIC, ValidationReport(
                validator=name, planning_cycle_id=cycle, blackout_revision=revision, ok=True))
        f.send(APPROVAL_DECISION, ApprovalDecision(
            planning_cycle_id=cycle, blackout_revision=revision, approved=True,
            reason='approved', validators=['mission_ops', 'science_ops'],
            verdicts=[True, True], approval=ScheduleApproval(
                approver_id='mission_ops_validator', signature='cd' * 32,
                content_sha256='e' * 64, blackout_revision=revision)))
        f.send(APPROVED_SCHEDULE, schedule)
        f.wait(2.0)
    f.rec.close()
    page = tmp_path / 'review.html'
    code, out, err = _review(capsys, f.bag.path, 'last', '--html', page)
    assert code == 0, err
    assert ('  flight-director: request fd-7 (replan action, apply service) at ' in out
            and '-> blackout revision 2; shift maneuver-1 -3600 s; reason: maneuver moved'
            in out), out
    assert 'signature verified (HMAC-SHA256 abababababab..., key of flight-director); sent 1 ' \
        'more time(s), answered with its first verdict' in out
    assert '*   0  seed 0      drl ' in out          # the text's candidates name the method
    text = page.read_text()
    # The first screen: what changed, who asked, who approved, who signed, the near term;
    # the raw record below them.
    heads = [text.index(f'<h2>{h}</h2>') for h in ('What changed', 'Who asked', 'Who approved',
                                                  'Who signed', 'Near term (frozen)', 'Record')]
    assert heads == sorted(heads)
    asked = text[heads[1]:heads[2]]
    assert 'flight-director' in asked and 'fd-7' in asked and 'maneuver moved' in asked
    assert 'verified' in asked and '+1 repeat' in asked
    approved = text[heads[2]:heads[3]]
    assert 'APPROVED' in approved and 'mission_ops' in approved and 'science_ops' in approved
    assert 'Signed by the approver mission_ops_validator (HMAC-SHA256 cdcdcdcdcdcd...)' in approved
    assert 'not signed' in text[heads[3]:heads[4]]
    near = text[heads[4]:heads[5]]
    assert 'star:hip21' in near and 'star:hip22' in near        # the near-term changes, flagged
    candidates = text[text.index('<h2>Candidates</h2>'):]
    assert candidates[:candidates.index('</table>')].count('<td>drl</td>') == 2
    # Cycle 1 planned the configured blackouts: nobody asked.
    code, out, err = _review(capsys, f.bag.path, 1)
    assert 'asked by: no recorded operator request made blackout revision 1' in out, out
