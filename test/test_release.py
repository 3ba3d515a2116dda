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
"""Release for uplink: the approval and two-team sign-off rules (`interfaces.release`), the key
file's teams, and the release node with the `signoff` command in separate processes."""

import json
import os
import subprocess
import sys
import time

import pytest

from carruthers_ros.interfaces.auth import (ApprovalVerifier, AuthError, load_key_file, new_key,
                                            sign, write_key_file)
from carruthers_ros.interfaces.release import ApprovedPlan, ReleaseBook

HASH_A, HASH_B = 'a' * 64, 'b' * 64
CONFIG_1, CONFIG_2 = '1' * 64, '2' * 64
APPROVER = 'mission_ops_validator'
OPERATORS = ('flight-director', 'science-lead', 'second-scientist', 'outsider', APPROVER)
TEAMS = {'mission_ops': {'flight-director'},
         'science_ops': {'science-lead', 'second-scientist'}}


@pytest.fixture
def keys():
    return {o: bytes.fromhex(new_key()) for o in OPERATORS}


_approvals = iter(range(1, 10**6))


def plan(schedule_id='4/2', content=HASH_A):
    return ApprovedPlan(schedule_id, content, 11.5, 320, 'heuristic-d-optimal',
                        blackout_revision=int(schedule_id.split('/')[1]))


def approval(keys, schedule_id='4/2', content=HASH_A, constraint=(1, CONFIG_1),
             approver=APPROVER, key_of=None, sequence=None, blackout_revision=None):
    """A ScheduleApproval's fields, signed as the approving validator signs them."""
    fields = {'header': {'stamp': {'sec': int(time.time()), 'nanosec': 0}, 'frame_id': ''},
              'approver_id': approver, 'schedule_id': schedule_id, 'content_sha256': content,
              'blackout_revision': (int(schedule_id.split('/')[1]) if blackout_revision is None
                                    else blackout_revision),
              'constraint_revision': constraint[0], 'constraint_sha256': constraint[1],
              'validators': ['mission_ops', 'science_ops'],
              'sequence': next(_approvals) if sequence is None else sequence}
    fields['signature'] = sign(fields, keys[key_of or approver])
    return fields


def approved_book(keys, **kw):
    """A book holding 4/2 (content A), approved for blackout revision 2, constraint set 1."""
    book = ReleaseBook(keys, TEAMS, approvers={APPROVER}, **kw)
    book.blackouts_in_force(2)
    book.constraints_in_force(1, CONFIG_1)
    assert book.approve(plan(), approval(keys)).accepted
    return book


@pytest.fixture
def book(keys):
    return approved_book(keys)


_sequence = iter(range(1, 10**6))


def signoff(keys, operator, team, schedule_id='4/2', content=HASH_A, age_s=0.0, key_of=None,
            sequence=None):
    now = time.time() - age_s
    fields = {'header': {'stamp': {'sec': int(now), 'nanosec': 0}, 'frame_id': ''},
              'operator_id': operator, 'team': team, 'schedule_id': schedule_id,
              'content_sha256': content,
              'sequence': next(_sequence) if sequence is None else sequence}
    fields['signature'] = sign(fields, keys[key_of or operator])
    return fields


@pytest.mark.unit
def test_one_sign_off_of_each_team_releases_the_schedule(book, keys):
    first = book.judge(signoff(keys, 'flight-director', 'mission_ops'), time.time())
    assert first.accepted and not first.released and 'waiting for science_ops' in first.reason
    second = book.judge(signoff(keys, 'science-lead', 'science_ops'), time.time())
    assert second.accepted and second.released and book.released
    assert book.status()[:2] == (['mission_ops', 'science_ops'],
                                 ['flight-director', 'science-lead'])


@pytest.mark.unit
@pytest.mark.parametrize('case, reason', [
    ('another hash', 'not the plan that would be uplinked'),
    ('another schedule', 'but the approved schedule is 4/2'),
    ('unknown operator', 'unknown operator'),
    ('wrong team', "wrong team: 'flight-director' is not in science_ops"),
    ('unknown team', "unknown team 'flight_ops'"),
    ('forged', 'forged or corrupted sign-off'),
    ('stale', 'stale sign-off'),
    ('unsigned', 'unsigned sign-off'),
])
def test_a_bad_sign_off_is_refused_with_its_reason(book, keys, case, reason):
    make = {
        'another hash': lambda: signoff(keys, 'flight-director', 'mission_ops', content=HASH_B),
        'another schedule': lambda: signoff(keys, 'flight-director', 'mission_ops',
                                            schedule_id='3/1'),
        'unknown operator': lambda: dict(signoff(keys, 'outsider', 'mission_ops'),
                                         operator_id='mallory'),
        'wrong team': lambda: signoff(keys, 'flight-director', 'science_ops'),
        'unknown team': lambda: signoff(keys, 'flight-director', 'flight_ops'),
        'forged': lambda: signoff(keys, 'flight-director', 'mission_ops', key_of='outsider'),
        'stale': lambda: signoff(keys, 'flight-director', 'mission_ops', age_s=3600),
        'unsigned': lambda: dict(signoff(keys, 'flight-director', 'mission_ops'),
                                 signature=''),
    }[case]
    verdict = book.judge(make(), time.time())
    assert not verdict.accepted and reason in verdict.reason, verdict.reason
    assert not book.signed and not book.released


@pytest.mark.unit
def test_a_replayed_or_second_sign_off_of_a_team_is_refused(book, keys):
    once = signoff(keys, 'science-lead', 'science_ops')
    assert book.judge(once, time.time()).accepted
    replayed = book.judge(once, time.time())
    assert not replayed.accepted and 'replayed sign-off' in replayed.reason
    again = book.judge(signoff(keys, 'second-scientist', 'science_ops'), time.time())
    assert not again.accepted and 'science_ops already signed 4/2 (science-lead)' in again.reason


@pytest.mark.unit
def test_a_newer_approval_voids_the_earlier_sign_offs(book, keys):
    assert book.judge(signoff(keys, 'flight-director', 'mission_ops'), time.time()).accepted
    book.blackouts_in_force(3)
    newer = approval(keys, '5/3', HASH_B)
    taken = book.approve(plan('5/3', HASH_B), newer)
    assert taken.accepted, taken.reason
    assert [v['operator_id'] for v in taken.voided] == ['flight-director'] and not book.signed
    old = book.judge(signoff(keys, 'science-lead', 'science_ops'), time.time())
    assert not old.accepted and 'the approved schedule is 5/3' in old.reason
    # The same approval delivered again (latched) voids nothing.
    assert book.judge(signoff(keys, 'science-lead', 'science_ops', '5/3', HASH_B),
                      time.time()).accepted
    again = book.approve(plan('5/3', HASH_B), newer)
    assert again.accepted and again.voided == () and 'again' in again.reason
    assert 'science_ops' in book.signed


@pytest.mark.unit
def test_the_same_sign_off_sent_again_changes_nothing_and_is_marked_a_duplicate(book, keys):
    once = signoff(keys, 'flight-director', 'mission_ops')
    first = book.judge(once, time.time())
    assert first.accepted and not first.duplicate
    again = book.judge(dict(once), time.time())
    assert not again.accepted and again.duplicate, again
    assert 'judged before: accepted' in again.reason, again.reason
    assert list(book.signed) == ['mission_ops']
    # A forged one that copies the accepted signature is not that sign-off again.
    copied = dict(once, team='science_ops')
    forged = book.judge(copied, time.time())
    assert not forged.accepted and not forged.duplicate and 'forged' in forged.reason


# -- the approval: only a verified one, for the revisions in force, is signed and released -----

@pytest.mark.unit
@pytest.mark.parametrize('case, reason', [
    ('unsigned', "unsigned approval from 'mission_ops_validator': no signature"),
    ('no approver', 'unsigned approval: no approver id'),
    ('forged', "forged or corrupted approval from 'mission_ops_validator'"),
    ('unknown approver', "unknown approver 'mallory'"),
    ('an operator, not an approver', "'flight-director' is not an approver"),
    ('another content', 'not the plan that was approved'),
    ('another schedule', "an approval of schedule '3/2' came with schedule 4/2"),
    ('another blackout revision', 'approval for blackout revision 1, but schedule 4/2'),
    ('older blackout revision', 'an old approval: 4/1 was approved for blackout revision 1, '
                                'but revision 2 is in force'),
    ('older constraint revision', 'approved for constraint set revision 1, but revision 2'),
    ('other configuration', 'the one in force has configuration 222222222222'),
])
def test_an_approval_that_fails_a_check_is_refused_and_nothing_can_be_signed(keys, case,
                                                                            reason):
    book = ReleaseBook(keys, TEAMS, approvers={APPROVER})
    book.blackouts_in_force(2)
    book.constraints_in_force(*{'older constraint revision': (2, CONFIG_2),
                                'other configuration': (1, CONFIG_2)}.get(case, (1, CONFIG_1)))
    offered, fields = {
        'unsigned': lambda: (plan(), dict(approval(keys), signature='')),
        'no approver': lambda: (plan(), dict(approval(keys), approver_id='')),
        'forged': lambda: (plan(), approval(keys, key_of='outsider')),
        'unknown approver': lambda: (plan(), dict(approval(keys), approver_id='mallory')),
        'an operator, not an approver': lambda: (plan(), approval(keys,
                                                                  approver='flight-director')),
        'another content': lambda: (plan(), approval(keys, content=HASH_B)),
        'another schedule': lambda: (plan(), approval(keys, '3/2')),
        'another blackout revision': lambda: (plan(), approval(keys, blackout_revision=1)),
        'older blackout revision': lambda: (plan('4/1'), approval(keys, '4/1')),
        'older constraint revision': lambda: (plan(), approval(keys, constraint=(1, CONFIG_1))),
        'other configuration': lambda: (plan(), approval(keys)),
    }[case]()
    verdict = book.approve(offered, fields)
    assert not verdict.accepted and reason in verdict.reason, verdict.reason
    assert book.plan is None and book.refused == (offered.schedule_id, verdict.reason)
    assert reason in book.status()[2]
    for operator, team in (('flight-director', 'mission_ops'), ('science-lead', 'science_ops')):
        refused = book.judge(signoff(keys, operator, team, offered.schedule_id,
                                     offered.content_sha256), time.time())
        assert not refused.accepted and 'no approved schedule to sign yet' in refused.reason
    assert not book.released


@pytest.mark.unit
def test_a_replayed_or_older_approval_leaves_the_plan_held(book, keys):
    held = book.approval
    replayed = approval(keys, '3/2', HASH_B, sequence=held.sequence - 1)
    verdict = book.approve(plan('3/2', HASH_B), replayed)
    assert not verdict.accepted and 'replayed or older approval' in verdict.reason
    assert book.plan.schedule_id == '4/2' and book.approval == held
    assert book.refused[0] == '3/2' and 'refused an approval of 3/2' in book.status()[2]
    # The same sequence number with other content is not the held approval again.
    same_number = approval(keys, '3/2', HASH_B, sequence=held.sequence)
    assert 'replayed or older' in book.approve(plan('3/2', HASH_B), same_number).reason
    # The plan held still signs and releases.
    for operator, team in (('flight-director', 'mission_ops'), ('science-lead', 'science_ops')):
        assert book.judge(signoff(keys, operator, team), time.time()).accepted
    assert book.released and book.plan.schedule_id == '4/2'


@pytest.mark.unit
def test_a_newer_revision_in_force_makes_the_plan_stale_until_a_plan_for_it_is_approved(
        book, keys):
    assert book.judge(signoff(keys, 'flight-director', 'mission_ops'), time.time()).accepted
    book.blackouts_in_force(3)
    assert book.stale
    stale = book.judge(signoff(keys, 'science-lead', 'science_ops'), time.time())
    assert not stale.accepted and not book.released
    assert stale.reason.startswith('stale: 4/2 was approved for blackout revision 2, but '
                                   'revision 3 is in force and no plan for it is approved yet')
    assert 'sign-offs refused: stale' in book.status()[2]
    # An older blackout set heard later (a replay) does not make the old revision current.
    book.blackouts_in_force(2)
    assert book.in_force.blackout_revision == 3 and book.stale
    # A plan for revision 3 is approved: no longer stale, and it signs and releases.
    assert book.approve(plan('5/3', HASH_B), approval(keys, '5/3', HASH_B)).accepted
    assert not book.stale
    for operator, team in (('flight-director', 'mission_ops'), ('science-lead', 'science_ops')):
        assert book.judge(signoff(keys, operator, team, '5/3', HASH_B), time.time()).accepted
    assert book.released
    # A constraint set reloaded after the release: stale again, and the status says so.
    book.constraints_in_force(2, CONFIG_2)
    assert book.stale and 'released for uplink; now stale' in book.status()[2]


@pytest.mark.unit
def test_a_plan_is_not_signed_before_the_revisions_in_force_are_known(keys):
    book = ReleaseBook(keys, TEAMS, approvers={APPROVER})
    assert book.approve(plan(), approval(keys)).accepted        # its approval arrived first
    waiting = book.judge(signoff(keys, 'flight-director', 'mission_ops'), time.time())
    assert not waiting.accepted and 'revisions in force are not known yet' in waiting.reason
    book.blackouts_in_force(2)
    book.constraints_in_force(1, CONFIG_1)
    assert book.judge(signoff(keys, 'flight-director', 'mission_ops'), time.time()).accepted
    # An approval for a revision not yet in force waits for it.
    book.approve(plan('5/3', HASH_B), approval(keys, '5/3', HASH_B))
    ahead = book.judge(signoff(keys, 'flight-director', 'mission_ops', '5/3', HASH_B),
                       time.time())
    assert not ahead.accepted and 'revision 2 is in force: waiting for it' in ahead.reason


@pytest.mark.unit
def test_a_re_approval_of_the_same_plan_keeps_its_sign_offs(book, keys):
    assert book.judge(signoff(keys, 'flight-director', 'mission_ops'), time.time()).accepted
    renewed = book.approve(plan(), approval(keys))             # e.g. a restarted approver
    assert renewed.accepted and renewed.voided == () and 'mission_ops' in book.signed


@pytest.mark.unit
def test_the_newest_approval_held_survives_a_restart_of_the_release_node(keys, tmp_path):
    state = tmp_path / 'approvals.json'
    first = approval(keys)
    book = ReleaseBook(keys, TEAMS, approvers={APPROVER}, approval_state_path=str(state))
    assert book.approve(plan(), first).accepted
    newer = approval(keys, '5/2', HASH_B)
    assert book.approve(plan('5/2', HASH_B), newer).accepted
    restarted = ReleaseBook(keys, TEAMS, approvers={APPROVER}, approval_state_path=str(state))
    replay = restarted.approve(plan(), first)
    assert not replay.accepted and 'replayed or older approval' in replay.reason
    assert restarted.approve(plan('5/2', HASH_B), newer).accepted     # the latched one again
    state.write_text('{"mission_ops_validator": 7}')
    with pytest.raises(AuthError, match='approval replay state'):
        ApprovalVerifier(keys, {APPROVER}, state_path=state)


@pytest.mark.unit
def test_a_book_needs_an_operator_of_every_team(keys):
    with pytest.raises(ValueError, match='no operator of team.*science_ops'):
        ReleaseBook(keys, {'mission_ops': {'flight-director'}})


@pytest.mark.integration
def test_keygen_enters_operators_in_teams_and_keeps_their_keys(tmp_path):
    path = tmp_path / 'keys.yaml'
    command = [sys.executable, '-m', 'carruthers_ros.tools.operator_keygen', '--keys', str(path)]
    made = subprocess.run(command + ['--operator', 'flight-director', '--team', 'mission_ops'],
                          capture_output=True, text=True, timeout=60)
    assert made.returncode == 0 and 'signs releases for mission_ops' in made.stdout, made.stderr
    key_before = load_key_file(path)[0]['flight-director']
    joined = subprocess.run(command + ['--operator', 'flight-director', '--team', 'science_ops'],
                            capture_output=True, text=True, timeout=60)
    assert joined.returncode == 0, joined.stderr
    keys, teams = load_key_file(path)
    assert keys['flight-director'] == key_before
    assert teams == {'mission_ops': {'flight-director'}, 'science_ops': {'flight-director'}}
    assert os.stat(path).st_mode & 0o777 == 0o600


@pytest.mark.unit
def test_keygen_enters_the_approving_validator_in_the_approvers_team(tmp_path, capsys):
    from carruthers_ros.tools.operator_keygen import main
    path = tmp_path / 'keys.yaml'
    assert main(['--operator', 'flight-director', '--team', 'mission_ops',
                 '--keys', str(path)]) == 0
    assert main(['--operator', APPROVER, '--team', 'approvers', '--keys', str(path)]) == 0
    out = capsys.readouterr().out
    assert f'mission_ops_validator:approver_keys:={path}' in out, out
    assert f'mission_ops_validator:approver_id:={APPROVER}' in out, out
    keys, teams = load_key_file(path)
    assert teams == {'mission_ops': {'flight-director'}, 'approvers': {APPROVER}}
    # The approver's key signs approvals the release book takes, and no sign-off.
    book = ReleaseBook(keys, dict(teams, science_ops={'flight-director'}),
                       approvers=teams['approvers'])
    assert book.approve(plan(), approval(keys)).accepted
    refused = book.judge(signoff(keys, APPROVER, 'mission_ops'), time.time())
    assert not refused.accepted and "wrong team: 'mission_ops_validator'" in refused.reason


# -- the release node and the sign command, as separate processes ------------------------------

class ReleaseNodeRun:
    """A release node in its own process, and this test's node: the approver's and the
    constraint node's topics (latched), and the release node's verdicts."""

    def __init__(self, tmp_path, ros_env):
        import rclpy
        from carruthers_interfaces.msg import (BlackoutSet, ConstraintSet, OperatorRequest,
                                               ReleasedSchedule, ReleaseStatus, Schedule,
                                               SignOffDecision)
        from carruthers_ros.interfaces.qos import EVENTS, LATCHED
        from carruthers_ros.interfaces.topics import (APPROVED_SCHEDULE, BLACKOUT_SET,
                                                      CONSTRAINT_SET, OPERATOR_REQUEST,
                                                      RELEASE_STATUS, RELEASED_SCHEDULE, SIGNOFF)
        self.rclpy, self.env = rclpy, ros_env
        self.key_file = write_key_file(
            tmp_path / 'keys.yaml', {o: new_key() for o in OPERATORS},
            {'mission_ops': ['flight-director'], 'science_ops': ['science-lead'],
             'approvers': [APPROVER]})
        self.keys = load_key_file(self.key_file)[0]
        self.uplink = tmp_path / 'uplink'
        self.node = subprocess.Popen(
            [sys.executable, '-m', 'carruthers_ros.nodes.release_node', '--ros-args',
             '-p', f'operator_keys:={self.key_file}', '-p', f'uplink_dir:={self.uplink}'],
            env=dict(ros_env, PYTHONFAULTHANDLER='1'), stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT, text=True)
        rclpy.init()
        self.test = rclpy.create_node('release_test')
        self.decisions, self.released, self.statuses, self.requests = [], [], [], []
        self.test.create_subscription(ReleaseStatus, RELEASE_STATUS, self.statuses.append,
                                      LATCHED)
        self.test.create_subscription(SignOffDecision, SIGNOFF, self.decisions.append, EVENTS)
        self.test.create_subscription(OperatorRequest, OPERATOR_REQUEST, self.requests.append,
                                      EVENTS)
        self.test.create_subscription(ReleasedSchedule, RELEASED_SCHEDULE, self.released.append,
                                      LATCHED)
        self.approver = self.test.create_publisher(Schedule, APPROVED_SCHEDULE, LATCHED)
        self.blackouts = self.test.create_publisher(BlackoutSet, BLACKOUT_SET, LATCHED)
        self.constraints = self.test.create_publisher(ConstraintSet, CONSTRAINT_SET, LATCHED)
        self.log = ''
        # The verdicts are volatile: this test hears them only once it has met their publisher.
        self.spin_until(lambda: self.test.count_publishers(SIGNOFF) >= 1, 60, 'the release node')

    def spin_until(self, done, timeout, what):
        deadline = time.monotonic() + timeout
        while not done():
            assert time.monotonic() < deadline, f'timed out waiting for {what}'
            assert self.node.poll() is None, self.node.communicate()[0][-3000:]
            self.rclpy.spin_once(self.test, timeout_sec=0.1)

    def status_where(self, predicate, what, timeout=30):
        self.spin_until(lambda: self.statuses and predicate(self.statuses[-1]), timeout, what)
        return self.statuses[-1]

    def in_force(self, blackout_revision, constraint=(1, CONFIG_1)):
        """Publish the revisions in force, as the constraint node does, and wait for them."""
        from carruthers_interfaces.msg import BlackoutSet, ConstraintSet
        self.constraints.publish(ConstraintSet(revision=constraint[0],
                                               config_sha256=constraint[1]))
        self.blackouts.publish(BlackoutSet(revision=blackout_revision))
        return self.status_where(
            lambda s: (s.blackout_revision_in_force, s.constraint_revision_in_force)
            == (blackout_revision, constraint[0]),
            f'blackout revision {blackout_revision} in force')

    def schedule(self, cycle, revision, start):
        from carruthers_interfaces.msg import ActivityBlock, Schedule
        msg = Schedule(planning_cycle_id=cycle, blackout_revision=revision, cost=11.5,
                       method='heuristic-d-optimal', feasibility=Schedule.FEASIBILITY_FEASIBLE,
                       blocks=[ActivityBlock(id='earth-nfi-1', kind='earth', duration_s=1800)])
        msg.blocks[0].start.sec = start
        return msg

    def approve(self, cycle, revision, start, constraint=(1, CONFIG_1), key_of=APPROVER,
                approver=APPROVER, sequence=None):
        """Publish a schedule with its approval, signed as the approving validator signs it."""
        from carruthers_ros.interfaces.content_hash import schedule_content_hash
        from carruthers_ros.interfaces.msg_json import message_to_dict
        msg = self.schedule(cycle, revision, start)
        a = msg.approval
        a.approver_id, a.schedule_id = approver, f'{cycle}/{revision}'
        a.content_sha256, a.blackout_revision = schedule_content_hash(msg), revision
        a.constraint_revision, a.constraint_sha256 = constraint
        a.validators = ['mission_ops', 'science_ops']
        a.sequence = time.time_ns() // 1000 if sequence is None else sequence
        a.header.stamp.sec = int(time.time())
        a.signature = sign(message_to_dict(a), self.keys[key_of])
        self.approver.publish(msg)
        return msg

    def sign_command(self, operator, team, *extra):
        proc = subprocess.Popen(
            [sys.executable, '-m', 'carruthers_ros.tools.signoff_cli', '--keys',
             str(self.key_file), '--operator', operator, '--team', team, '--yes', *extra],
            env=self.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.spin_until(lambda: proc.poll() is not None, 60, f'signoff by {operator}')
        return proc.returncode, proc.stdout.read() + proc.stderr.read()

    def close(self):
        import signal
        self.test.destroy_node()
        self.rclpy.try_shutdown()
        self.node.terminate()
        try:
            self.log = self.node.communicate(timeout=30)[0]
        except subprocess.TimeoutExpired:
            self.node.send_signal(signal.SIGABRT)         # faulthandler: where it hangs
            self.log = self.node.communicate(timeout=30)[0]
            raise AssertionError(f'the release node did not exit on SIGTERM:\n'
                                 f'{self.log[-6000:]}')
        return self.log


@pytest.mark.integration
@pytest.mark.slow
def test_the_release_node_releases_a_schedule_signed_by_both_teams(tmp_path, ros_env):
    pytest.importorskip('rclpy')
    from rclpy.serialization import deserialize_message
    from carruthers_interfaces.msg import ReleasedSchedule
    from carruthers_ros.interfaces.content_hash import schedule_content_hash
    run = ReleaseNodeRun(tmp_path, ros_env)
    try:
        run.in_force(2)
        first = run.approve(4, 2, 1762732800)
        run.status_where(lambda s: s.schedule_id == '4/2',
                         'the release node to have the approved schedule')
        code, out = run.sign_command('flight-director', 'mission_ops')
        assert code == 0 and 'approved schedule 4/2' in out, out
        assert 'waiting for science_ops' in out, out
        assert schedule_content_hash(first) in out           # shown before it signs
        assert f'approved by {APPROVER} (signature verified' in out, out
        assert 'approved for blackout revision 2, constraint revision 1' in out, out
        # A newer approval voids it; a sign-off of the old schedule is then refused.
        run.in_force(3)
        second = run.approve(5, 3, 1762736400)
        run.spin_until(lambda: any(d.verdict == 'void' for d in run.decisions), 30,
                       'the void record')
        code, out = run.sign_command('science-lead', 'science_ops', '--schedule-id', '4/2',
                                     '--content-sha256', schedule_content_hash(first))
        assert code == 1 and 'REFUSED' in out and 'the approved schedule is 5/3' in out, out
        code, out = run.sign_command('science-lead', 'mission_ops')
        assert code == 1 and 'wrong team' in out, out
        assert not run.released
        for operator, team in (('flight-director', 'mission_ops'),
                               ('science-lead', 'science_ops')):
            code, out = run.sign_command(operator, team)
            assert code == 0, out
        assert 'RELEASED' in out
        run.spin_until(lambda: run.released, 30, 'the released schedule')
        run.spin_until(lambda: len(run.requests) == 5, 30, 'the request records')
    finally:
        log = run.close()
    digest = schedule_content_hash(second)
    uplink, decisions = run.uplink, run.decisions
    msg = run.released[-1]
    assert msg.schedule_id == '5/3' and msg.content_sha256 == digest
    assert schedule_content_hash(msg.schedule) == digest
    assert msg.schedule.approval.signature == second.approval.signature
    assert [(s.operator_id, s.team) for s in msg.signoffs] == [
        ('flight-director', 'mission_ops'), ('science-lead', 'science_ops')]
    # Every sign-off and refusal is on the audit topic, with its verdict.
    assert [d.verdict for d in decisions] == [
        'accepted', 'void', 'refused', 'refused', 'accepted', 'accepted'], [
        d.reason for d in decisions]
    # ... and each sign-off request as received, with who asked, every field and the signature.
    assert [(r.kind, r.operator_id, r.accepted, r.duplicate) for r in run.requests] == [
        ('signoff', 'flight-director', True, False), ('signoff', 'science-lead', False, False),
        ('signoff', 'science-lead', False, False), ('signoff', 'flight-director', True, False),
        ('signoff', 'science-lead', True, False)]
    for request, decision in zip(run.requests, [d for d in decisions if d.verdict != 'void']):
        fields = json.loads(request.fields_json)
        assert fields['signature'] == request.signature == decision.signature
        assert request.request_id == fields['schedule_id'] == decision.schedule_id
        assert request.reason == decision.reason
    # The uplink product: JSON and the message, the hash matching what was signed.
    product = json.loads((uplink / f'5_3_{digest[:12]}.json').read_text())
    assert product['content_sha256'] == digest
    assert {s['content_sha256'] for s in product['signoffs']} == {digest}
    assert all(s['signature'] for s in product['signoffs'])
    assert schedule_content_hash(product['schedule']) == digest
    assert product['schedule']['approval']['approver_id'] == APPROVER
    cdr = deserialize_message((uplink / f'5_3_{digest[:12]}.cdr').read_bytes(), ReleasedSchedule)
    assert cdr.content_sha256 == digest and len(cdr.signoffs) == 2
    assert 'released 5/3 for uplink' in log


@pytest.mark.integration
@pytest.mark.slow
def test_a_forged_or_old_approval_is_never_released_and_the_status_says_why(tmp_path, ros_env):
    """Forged (bad signature, unknown approver, an operator's key), replayed (an earlier
    approval again) and old (for a blackout revision older than the one in force) approvals:
    the plan held stays, the status says why each was refused, and nothing of them is
    released; a stale plan cannot be signed; the plan approved for the revision in force can."""
    pytest.importorskip('rclpy')
    from carruthers_interfaces.srv import SignSchedule
    from carruthers_ros.interfaces.topics import SIGN_SCHEDULE
    from carruthers_ros.tools.signoff_cli import make_signoff
    run = ReleaseNodeRun(tmp_path, ros_env)

    def refused(schedule_id):
        return run.status_where(lambda s: s.refused_schedule_id == schedule_id, f'the refusal '
                                f'of {schedule_id}')

    refusals = {}
    try:
        run.in_force(2)
        earlier = run.approve(4, 2, 1762732800)
        run.status_where(lambda s: s.schedule_id == '4/2', 'the approved schedule 4/2')
        run.approve(5, 2, 1762736400)
        held = run.status_where(lambda s: s.schedule_id == '5/2', 'the approved schedule 5/2')
        assert held.approver_id == APPROVER and not held.stale and not held.refused_reason
        for cycle, kw in ((6, {'key_of': 'outsider'}),                      # bad signature
                          (7, {'approver': 'mallory', 'key_of': 'outsider'}),  # unknown
                          (8, {'approver': 'flight-director', 'key_of': 'flight-director'})):
            run.approve(cycle, 2, 1762740000 + cycle, **kw)
            refusals[cycle] = refused(f'{cycle}/2')
        run.approver.publish(earlier)                    # the earlier approval, replayed
        refusals[4] = refused('4/2')
        # A newer blackout revision is in force: the plan held is stale.
        stale = run.in_force(3)
        assert stale.stale and stale.schedule_id == '5/2', stale
        assert 'stale: 5/2 was approved for blackout revision 2, but revision 3 is in ' \
               'force and no plan for it is approved yet' in stale.message, stale.message
        run.approve(9, 2, 1762749000)                    # a new approval, for revision 2
        refusals[9] = refused('9/2')
        code, out = run.sign_command('flight-director', 'mission_ops')
        assert code == 1 and 'REFUSED: stale: 5/2' in out and 'STALE' in out, out
        # The same sign-off sent twice: the second changes nothing and is marked a duplicate.
        client = run.test.create_client(SignSchedule, SIGN_SCHEDULE)
        assert client.wait_for_service(timeout_sec=30)
        request = SignSchedule.Request(signoff=make_signoff(
            'science-lead', 'science_ops', run.keys['science-lead'], '5/2',
            held.content_sha256))
        answers = []
        for _ in range(2):
            future = client.call_async(request)
            run.spin_until(future.done, 30, 'the answer to a sign-off')
            answers.append(future.result())
        assert not any(a.accepted for a in answers) and not any(a.status.released
                                                                for a in answers)
        run.spin_until(lambda: len(run.requests) == 3, 30, 'the request records')
        assert [r.duplicate for r in run.requests] == [False, False, True]
        assert not run.released
        # The plan for revision 3, approved: it alone is signed and released.
        run.approve(10, 3, 1762750000)
        run.status_where(lambda s: s.schedule_id == '10/3' and not s.stale, 'plan 10/3')
        for operator, team in (('flight-director', 'mission_ops'),
                               ('science-lead', 'science_ops')):
            code, out = run.sign_command(operator, team)
            assert code == 0, out
        run.spin_until(lambda: run.released, 30, 'the released schedule')
    finally:
        log = run.close()
    expected = {6: "forged or corrupted approval from 'mission_ops_validator'",
                7: "unknown approver 'mallory'",
                8: "'flight-director' is not an approver",
                4: 'replayed or older approval',
                9: 'an old approval: 9/2 was approved for blackout revision 2, but revision 3 '
                   'is in force'}
    for cycle, reason in expected.items():
        status = refusals[cycle]
        assert reason in status.refused_reason and reason in status.message, status
        assert status.schedule_id == '5/2', status                  # the plan held stays
        assert f'REFUSED the approval of {cycle}/' in log and reason in log
    assert [m.schedule_id for m in run.released] == ['10/3']
    assert [p.name for p in sorted(run.uplink.iterdir())] == sorted(
        p.name for p in run.uplink.glob('10_3_*'))


@pytest.mark.unit
def test_the_signoff_status_says_which_teams_a_release_still_needs():
    from carruthers_interfaces.msg import ReleaseStatus
    from carruthers_ros.tools.signoff_cli import describe
    status = ReleaseStatus(schedule_id='3/2', required_teams=['mission_ops', 'science_ops'],
                           signed_teams=['mission_ops'], signed_operators=['ops-fd'])
    text = describe(status)
    assert 'signed: mission_ops by ops-fd; still needs science_ops' in text, text
    status.signed_teams.append('science_ops')
    status.signed_operators.append('ops-sci')
    assert 'every team has signed' in describe(status)
    assert 'still needs mission_ops, science_ops' in describe(ReleaseStatus(
        schedule_id='3/2', required_teams=['mission_ops', 'science_ops']))
