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
"""Release for uplink: the two-team sign-off rules (`interfaces.release`), the key file's teams,
and the release node with the `signoff` command in separate processes."""

import json
import os
import subprocess
import sys
import time

import pytest

from carruthers_ros.interfaces.auth import load_key_file, new_key, sign, write_key_file
from carruthers_ros.interfaces.release import ApprovedPlan, ReleaseBook

HASH_A, HASH_B = 'a' * 64, 'b' * 64
OPERATORS = ('flight-director', 'science-lead', 'second-scientist', 'outsider')


@pytest.fixture
def keys():
    return {o: bytes.fromhex(new_key()) for o in OPERATORS}


@pytest.fixture
def book(keys):
    teams = {'mission_ops': {'flight-director'},
             'science_ops': {'science-lead', 'second-scientist'}}
    book = ReleaseBook(keys, teams)
    book.approve(ApprovedPlan('4/2', HASH_A, 11.5, 320, 'heuristic-d-optimal'))
    return book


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


def test_one_sign_off_of_each_team_releases_the_schedule(book, keys):
    first = book.judge(signoff(keys, 'flight-director', 'mission_ops'), time.time())
    assert first.accepted and not first.released and 'waiting for science_ops' in first.reason
    second = book.judge(signoff(keys, 'science-lead', 'science_ops'), time.time())
    assert second.accepted and second.released and book.released
    assert book.status()[:2] == (['mission_ops', 'science_ops'],
                                 ['flight-director', 'science-lead'])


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


def test_a_replayed_or_second_sign_off_of_a_team_is_refused(book, keys):
    once = signoff(keys, 'science-lead', 'science_ops')
    assert book.judge(once, time.time()).accepted
    replayed = book.judge(once, time.time())
    assert not replayed.accepted and 'replayed sign-off' in replayed.reason
    again = book.judge(signoff(keys, 'second-scientist', 'science_ops'), time.time())
    assert not again.accepted and 'science_ops already signed 4/2 (science-lead)' in again.reason


def test_a_newer_approval_voids_the_earlier_sign_offs(book, keys):
    assert book.judge(signoff(keys, 'flight-director', 'mission_ops'), time.time()).accepted
    voided = book.approve(ApprovedPlan('5/3', HASH_B, 11.4, 318, 'heuristic-d-optimal'))
    assert [v['operator_id'] for v in voided] == ['flight-director'] and not book.signed
    old = book.judge(signoff(keys, 'science-lead', 'science_ops'), time.time())
    assert not old.accepted and 'the approved schedule is 5/3' in old.reason
    # The same approval delivered again (latched) voids nothing.
    assert book.judge(signoff(keys, 'science-lead', 'science_ops', '5/3', HASH_B),
                      time.time()).accepted
    assert book.approve(ApprovedPlan('5/3', HASH_B, 11.4, 318, 'heuristic-d-optimal')) == []
    assert 'science_ops' in book.signed


def test_a_book_needs_an_operator_of_every_team(keys):
    with pytest.raises(ValueError, match='no operator of team.*science_ops'):
        ReleaseBook(keys, {'mission_ops': {'flight-director'}})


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


# -- the release node and the sign command, as separate processes ------------------------------

@pytest.mark.slow
def test_the_release_node_releases_a_schedule_signed_by_both_teams(tmp_path, ros_env):
    rclpy = pytest.importorskip('rclpy')
    from rclpy.serialization import deserialize_message
    from carruthers_interfaces.msg import (ActivityBlock, ReleasedSchedule, ReleaseStatus,
                                           Schedule, SignOffDecision)
    from carruthers_ros.interfaces.content_hash import schedule_content_hash
    from carruthers_ros.interfaces.qos import EVENTS, LATCHED
    from carruthers_ros.interfaces.topics import (APPROVED_SCHEDULE, RELEASE_STATUS,
                                                  RELEASED_SCHEDULE, SIGNOFF)
    keys = write_key_file(tmp_path / 'keys.yaml', {o: new_key() for o in OPERATORS},
                          {'mission_ops': ['flight-director'], 'science_ops': ['science-lead']})
    uplink = tmp_path / 'uplink'
    node = subprocess.Popen([sys.executable, '-m', 'carruthers_ros.nodes.release_node',
                             '--ros-args', '-p', f'operator_keys:={keys}',
                             '-p', f'uplink_dir:={uplink}'], env=ros_env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    rclpy.init()
    test = rclpy.create_node('release_test')
    decisions, released, statuses = [], [], []
    test.create_subscription(ReleaseStatus, RELEASE_STATUS, statuses.append, LATCHED)
    test.create_subscription(SignOffDecision, SIGNOFF, decisions.append, EVENTS)
    test.create_subscription(ReleasedSchedule, RELEASED_SCHEDULE, released.append, LATCHED)
    approver = test.create_publisher(Schedule, APPROVED_SCHEDULE, LATCHED)

    def spin_until(done, timeout, what):
        deadline = time.monotonic() + timeout
        while not done():
            assert time.monotonic() < deadline, f'timed out waiting for {what}'
            assert node.poll() is None, node.communicate()[0][-3000:]
            rclpy.spin_once(test, timeout_sec=0.1)

    def approve(cycle, revision, start):
        msg = Schedule(planning_cycle_id=cycle, blackout_revision=revision, cost=11.5,
                       method='heuristic-d-optimal', feasibility=Schedule.FEASIBILITY_FEASIBLE,
                       blocks=[ActivityBlock(id='earth-nfi-1', kind='earth', duration_s=1800)])
        msg.blocks[0].start.sec = start
        approver.publish(msg)
        return msg

    def sign_command(operator, team, *extra):
        proc = subprocess.Popen(
            [sys.executable, '-m', 'carruthers_ros.tools.signoff_cli', '--keys', str(keys),
             '--operator', operator, '--team', team, '--yes', *extra], env=ros_env,
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        spin_until(lambda: proc.poll() is not None, 60, f'signoff by {operator}')
        return proc.returncode, proc.stdout.read() + proc.stderr.read()

    try:
        # The verdicts are volatile: this test hears them only once it has met their publisher.
        spin_until(lambda: test.count_publishers(SIGNOFF) >= 1, 60, 'the release node')
        first = approve(4, 2, 1762732800)
        spin_until(lambda: statuses and statuses[-1].schedule_id == '4/2', 60,
                   'the release node to have the approved schedule')
        code, out = sign_command('flight-director', 'mission_ops')
        assert code == 0 and 'approved schedule 4/2' in out, out
        assert 'waiting for science_ops' in out, out
        assert schedule_content_hash(first) in out           # shown before it signs
        # A newer approval voids it; a sign-off of the old schedule is then refused.
        second = approve(5, 3, 1762736400)
        spin_until(lambda: any(d.verdict == 'void' for d in decisions), 30, 'the void record')
        code, out = sign_command('science-lead', 'science_ops', '--schedule-id', '4/2',
                                 '--content-sha256', schedule_content_hash(first))
        assert code == 1 and 'REFUSED' in out and 'the approved schedule is 5/3' in out, out
        code, out = sign_command('science-lead', 'mission_ops')
        assert code == 1 and 'wrong team' in out, out
        assert not released
        for operator, team in (('flight-director', 'mission_ops'),
                               ('science-lead', 'science_ops')):
            code, out = sign_command(operator, team)
            assert code == 0, out
        assert 'RELEASED' in out
        spin_until(lambda: released, 30, 'the released schedule')
    finally:
        test.destroy_node()
        rclpy.try_shutdown()
        node.terminate()
        log = node.communicate(timeout=30)[0]
    digest = schedule_content_hash(second)
    msg = released[-1]
    assert msg.schedule_id == '5/3' and msg.content_sha256 == digest
    assert schedule_content_hash(msg.schedule) == digest
    assert [(s.operator_id, s.team) for s in msg.signoffs] == [
        ('flight-director', 'mission_ops'), ('science-lead', 'science_ops')]
    # Every sign-off and refusal is on the audit topic, with its verdict.
    assert [d.verdict for d in decisions] == [
        'accepted', 'void', 'refused', 'refused', 'accepted', 'accepted'], [
        d.reason for d in decisions]
    # The uplink product: JSON and the message, the hash matching what was signed.
    product = json.loads((uplink / f'5_3_{digest[:12]}.json').read_text())
    assert product['content_sha256'] == digest
    assert {s['content_sha256'] for s in product['signoffs']} == {digest}
    assert all(s['signature'] for s in product['signoffs'])
    assert schedule_content_hash(product['schedule']) == digest
    cdr = deserialize_message((uplink / f'5_3_{digest[:12]}.cdr').read_bytes(), ReleasedSchedule)
    assert cdr.content_sha256 == digest and len(cdr.signoffs) == 2
    assert 'released 5/3 for uplink' in log
