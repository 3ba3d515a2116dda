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
"""The node set as separate processes on loopback: replanning on a blackout update.

One module-scoped node set (constraint inputs, scheduler, two validators) on a
four-day horizon; the tests drive it as an operator would, in order.
"""

import os
import signal
import subprocess
import sys
import time

import pytest
import yaml

rclpy = pytest.importorskip('rclpy')

from carruthers_interfaces.msg import Blackout, Schedule  # noqa: E402

from support.keys import operator_keys  # noqa: E402
from support.nodes import (END, HARD_CHECKS, SCIENCE_CHECKS, START, node,  # noqa: E402
                           ros_env, short_horizon_config)
from support.wait import still_after, wait_for  # noqa: E402

# Every test here starts ROS processes, trains or solves for seconds: not in `make test-fast`.
pytestmark = pytest.mark.slow

CYCLE = 240.0   # seconds allowed for one planning cycle on a loaded 2-core machine
# The operator command's runs in a row: each kind of outcome twice in the suite (a rejected
# update, a shift later and one earlier); the soak, bench/soak.py, runs 20
# (CARRUTHERS_OPERATOR_RUNS, even) and records them.
OPERATOR_RUNS = int(os.environ.get('CARRUTHERS_OPERATOR_RUNS', '4'))


@pytest.fixture(scope='module')
def node_set(tmp_path_factory):
    path = short_horizon_config(tmp_path_factory.mktemp('cfg') / 'scenario.yaml')
    env = ros_env()
    keys, key = operator_keys(tmp_path_factory.mktemp('keys') / 'operator_keys.yaml',
                              'test-operator', 'other-operator')
    # The test's client listens before any node exists: reports are volatile, and one sent
    # before DDS discovery matched a reader never reaches it (under load that takes seconds).
    rclpy.init()
    from carruthers_ros.tools.operator_client import OperatorClient
    client = OperatorClient('test_operator', operator_id='test-operator',
                            key=bytes.fromhex(key['test-operator']))
    procs = {
        'constraint_input_node': node('constraint_input_node', f'scenario_config:={path}',
                                      f'start_utc:={START}', f'end_utc:={END}',
                                      'authentication:=true', f'operator_keys:={keys}', env=env),
        # Mission time from /clock (none yet: time 0, before the horizon, nothing frozen).
        'scheduler_node': node('scheduler_node', 'variants:=1', 'heuristic:=baseline',
                               'use_sim_time:=true', env=env),
        'mission_ops': node('validator_node', 'validator_name:=mission_ops',
                            f'checks:={HARD_CHECKS}',
                            'approver:=true', 'required_validators:=[mission_ops,science_ops]',
                            'readings:=paper', env=env),
        'science_ops': node('validator_node', 'validator_name:=science_ops',
                            f'checks:={SCIENCE_CHECKS}', env=env),
    }
    client.keys_path = str(keys)             # for the operator command's runs
    yield client, procs
    client.close()
    rclpy.try_shutdown()
    for p in procs.values():
        if p.poll() is None:
            p.kill()


@pytest.mark.system
def test_first_approved_schedule(node_set):
    client, _ = node_set
    blackouts = client.current_blackouts(timeout=60)
    approved = client.approved_for(blackouts.revision, CYCLE)
    assert approved.feasibility == Schedule.FEASIBILITY_FEASIBLE
    assert len(approved.blocks) > 10
    reports = {r.validator: r for r in client.reports if r.planning_cycle_id ==
               approved.planning_cycle_id}
    assert set(reports) == {'mission_ops', 'science_ops'} and all(r.ok for r in reports.values())
    # mission ops judges by the paper's reading here, science ops by the mission planner's
    assert (reports['mission_ops'].readings, reports['science_ops'].readings) == ('paper',
                                                                                 'mission')


@pytest.mark.system
@pytest.mark.parametrize('bad, reason', [
    (dict(add=[Blackout(id='x', duration_s=0)]), 'end is not after start'),
    (dict(remove=['no-such-window']), 'unknown window'),
    (dict(base_revision=0, remove=['no-such-window']), 'stale update'),
    (dict(add=[Blackout(id='late', duration_s=3600)], late=True), 'outside the horizon'),
])
def test_malformed_update_is_rejected_and_the_approved_plan_stays(node_set, bad, reason):
    client, _ = node_set
    before = client.current_blackouts()
    approved_before = len(client.approved)
    bad = dict(bad)
    if bad.pop('late', False):
        bad['add'][0].start.sec = 1762732800 + 10 * 86400
    result = client.send_update(**bad)
    assert not result.accepted and reason in result.reason, result.reason
    assert result.revision == before.revision
    # An absence (no new revision, no new plan: the old one stays) has no event to wait for:
    # watched for a second.
    still_after(lambda: client.current_blackouts().revision == before.revision
                and len(client.approved) == approved_before, 1.0,
                'a rejected update changed the revision or the plan')


@pytest.mark.system
def test_unsigned_forged_replayed_and_stale_updates_are_rejected(node_set):
    from carruthers_ros.interfaces.auth import sign
    from carruthers_ros.interfaces.msg_json import message_to_dict
    client, _ = node_set
    before = client.current_blackouts()
    window = before.windows[0]
    move = dict(shift=[(window.id, 3600)], reason='auth test')
    unsigned = client.send_update(sign=False, **move)
    assert not unsigned.accepted and 'unsigned update' in unsigned.reason
    other = client.send_update(operator_id='other-operator', **move)   # signed with the wrong key
    assert not other.accepted and 'forged' in other.reason
    stranger = client.send_update(operator_id='mallory', **move)
    assert not stranger.accepted and 'unknown operator' in stranger.reason
    # A valid update is accepted once; its replay (same bytes) is rejected.
    good = client.send_update(**move)
    assert good.accepted, good.reason
    replay = client.last_sent
    replay.update_id = replay.update_id + '-again'        # a new id needs a new signature ...
    forged_replay = client.publish_raw(replay)
    assert not forged_replay.accepted and 'forged' in forged_replay.reason
    replay.update_id = replay.update_id + '-resigned'
    replay.signature = sign(message_to_dict(replay), client.key)   # ... and is then a replay
    replayed = client.publish_raw(replay)
    assert not replayed.accepted and 'replayed' in replayed.reason
    # A correctly signed but old update is stale.
    old = client.make_update(sign=False, **move)
    old.header.stamp.sec -= 3600
    old.signature = sign(message_to_dict(old), client.key)
    stale = client.publish_raw(old)
    assert not stale.accepted and 'stale' in stale.reason
    # Undo the accepted move so later tests start from a known set.
    back = client.send_update(shift=[(window.id, -3600)], reason='undo')
    assert back.accepted
    client.approved_for(back.revision, CYCLE)


@pytest.mark.system
def test_update_replans_a_validated_schedule_for_the_new_revision(node_set):
    client, _ = node_set
    blackouts = client.current_blackouts()
    first = blackouts.windows[0]
    result = client.send_update(shift=[(first.id, 6 * 3600)], reason='test shift')
    assert result.accepted, result.reason
    approved = client.approved_for(result.revision, CYCLE)
    assert approved.blackout_revision == result.revision
    shifted_start = first.start.sec + 6 * 3600
    for block in approved.blocks:
        for image in list(block.nfi_images) + list(block.wfi_images):
            assert (image.start.sec + image.duration_s <= shifted_start
                    or image.start.sec >= shifted_start + first.duration_s)


@pytest.mark.system
def test_two_quick_updates_end_with_a_schedule_for_the_latest(node_set):
    client, _ = node_set
    base = client.current_blackouts()
    window = base.windows[-1]
    one = client.send_update(shift=[(window.id, -3600)], reason='first')
    two = client.send_update(base_revision=one.revision, shift=[(window.id, -3600)],
                             reason='second')
    assert one.accepted and two.accepted and two.revision == base.revision + 2
    approved = client.approved_for(two.revision, CYCLE)
    assert approved.blackout_revision == two.revision
    # Whatever happened to the first revision's cycle (cancelled, finished, or never started
    # because the latched topic delivered only the newest set), nothing older is approved after.
    last = client.approved[-1]
    assert last.blackout_revision == two.revision


def rss_kib(pid):
    with open(f'/proc/{pid}/status') as f:
        return next(int(line.split()[1]) for line in f if line.startswith('VmRSS'))


@pytest.mark.system
def test_a_burst_of_100_updates_is_applied_in_order(node_set):
    client, procs = node_set
    base = client.current_blackouts()
    window = base.windows[0]
    rss_before = rss_kib(procs['constraint_input_node'].pid)
    sent, expected_revision = [], base.revision
    started = time.monotonic()
    for k in range(100):
        if k % 5 == 4:       # every fifth one is bad: it must be rejected, not dropped
            msg = client.make_update(base_revision=expected_revision, remove=[f'nope-{k}'],
                                     reason=f'burst {k}')
        else:
            msg = client.make_update(base_revision=expected_revision,
                                     shift=[(window.id, 30 if k % 2 else -30)],
                                     reason=f'burst {k}')
            expected_revision += 1
        client.publish_raw(msg, wait=0)
        sent.append(msg)
    burst_s = time.monotonic() - started
    results = [client.wait(lambda m=m: client.results.get(m.update_id), 60, m.update_id)
               for m in sent]
    assert burst_s < 10
    accepted = [r for r in results if r.accepted]
    assert len(accepted) == 80 and all(not r.accepted for r in results[4::5])
    assert [r.revision for r in accepted] == list(range(base.revision + 1, expected_revision + 1))
    approved = client.approved_for(expected_revision, CYCLE)
    assert approved.blackout_revision == expected_revision
    grown = rss_kib(procs['constraint_input_node'].pid) - rss_before
    assert grown < 50 * 1024, f'constraint node grew by {grown} KiB over the burst'
    print(f'burst: 100 updates in {burst_s:.2f} s, constraint node RSS +{grown} KiB')


@pytest.mark.system
def test_parameters_are_checked_refused_when_read_only_and_applied_from_the_next_cycle(
        node_set):
    client, _ = node_set

    def set_on(node_name, name, value):
        return _set_parameter(client, node_name, name, value)

    bogus = set_on('scheduler_node', 'planner', 'bogus_planner')
    assert not bogus.successful and 'bogus_planner' in bogus.reason
    negative = set_on('scheduler_node', 'rollouts', 0)
    assert not negative.successful and 'rollouts' in negative.reason
    locked = set_on('constraint_input_node', 'authentication', False)
    assert not locked.successful and 'read-only' in locked.reason.lower(), locked.reason
    applied = set_on('scheduler_node', 'heuristic', 'a_optimal')
    assert applied.successful, applied.reason
    base = client.current_blackouts()
    result = client.send_update(shift=[(base.windows[0].id, 1800)], reason='new heuristic')
    assert result.accepted, result.reason
    approved = client.approved_for(result.revision, CYCLE)
    assert approved.method == 'heuristic-a-optimal'


@pytest.mark.system
def test_the_operator_command_exits_by_the_outcome_runs_in_a_row(node_set, ros_env):
    client, _ = node_set
    window = client.current_blackouts().windows[0].id
    codes = []
    for run in range(OPERATOR_RUNS):
        # Even runs: an unknown window (rejected, 1); odd runs: a real shift, replanned and
        # approved (0).
        change = (['--remove', 'no-such-window'] if run % 2 == 0 else
                  ['--shift', window, str(60 if run % 4 == 1 else -60)])
        proc = subprocess.run(
            [sys.executable, '-m', 'carruthers_ros.tools.blackout_update_cli', '--keys',
             client.keys_path, '--operator', 'test-operator', '--reason', f'run {run}',
             *change], env=ros_env, capture_output=True, text=True, timeout=300)
        assert 'terminate called' not in proc.stderr, proc.stderr
        codes.append(proc.returncode)
        if proc.returncode not in (0, 1):
            print(f'run {run}: exit {proc.returncode}: {proc.stderr[-1500:]}')
    assert codes == [1, 0] * (OPERATOR_RUNS // 2), codes
    client.approved_for(client.current_blackouts().revision, CYCLE)


@pytest.mark.system
def test_the_replan_action_sends_feedback_and_ends_with_the_approval(node_set):
    client, _ = node_set
    base = client.current_blackouts()
    feedback = []
    update = client.make_update(shift=[(base.windows[0].id, 1800)], reason='replan action')
    handle = client.send_replan(update, on_feedback=feedback.append)
    end, result = client.replan_result(handle, CYCLE)
    assert end == 'succeeded' and result.accepted and result.approved, result.outcome
    assert result.revision == base.revision + 1
    approved = client.approved_for(result.revision, 30)
    assert result.schedule_id == f'{approved.planning_cycle_id}/{approved.blackout_revision}'
    assert result.planning_cycle_id == approved.planning_cycle_id
    assert result.cost == pytest.approx(approved.cost) and result.n_blocks == len(approved.blocks)
    # Feedback is the status of the cycle that planned the revision, to its end.
    assert feedback and {f.planning_cycle_id for f in feedback} == {result.planning_cycle_id}
    assert feedback[-1].phase == 'done' and feedback[-1].best_cost == pytest.approx(result.cost)


@pytest.mark.system
def test_the_replan_action_aborts_on_a_rejected_update_with_its_reason(node_set):
    client, _ = node_set
    before = client.current_blackouts()
    handle = client.send_replan(client.make_update(remove=['no-such-window']))
    end, result = client.replan_result(handle, 60)
    assert end == 'aborted' and not result.accepted and not result.approved
    assert 'unknown window' in result.reason and result.revision == before.revision
    assert result.planning_cycle_id == 0


@pytest.mark.system
def test_cancelling_a_replan_goal_cancels_its_cycle_and_the_plan_stays(node_set):
    client, _ = node_set
    slow = _set_parameter(client, 'scheduler_node', 'variants', 12)   # a cycle worth cancelling
    assert slow.successful, slow.reason
    try:
        base = client.current_blackouts()
        approved_before = client.approved[-1]
        feedback = []
        handle = client.send_replan(client.make_update(shift=[(base.windows[0].id, -1800)],
                                                       reason='to be cancelled'),
                                    on_feedback=feedback.append)
        client.wait(lambda: any(f.phase == 'rollout' for f in feedback), CYCLE,
                    'the cycle to be under way')
        assert client.cancel_replan(handle)
        end, result = client.replan_result(handle, 60)
        assert end == 'canceled' and result.accepted and not result.approved, result.outcome
        assert 'cancelled by the operator' in result.outcome
        cancelled = client.wait(lambda: next((s for s in client.statuses
                                              if s.phase == 'cancelled' and s.planning_cycle_id
                                              == result.planning_cycle_id), None), 30,
                                'the cancelled status')
        assert 'cancelled by the operator' in cancelled.message
        # The update stays applied, its revision unplanned; the last approved plan stays.
        assert client.current_blackouts().revision == result.revision == base.revision + 1
        assert client.approved[-1] is approved_before
    finally:
        assert _set_parameter(client, 'scheduler_node', 'variants', 1).successful
    # The next update plans again (and holds the cancelled one's change too).
    again = client.send_update(shift=[(base.windows[0].id, 1800)], reason='after the cancel')
    assert again.accepted, again.reason
    client.approved_for(again.revision, CYCLE)


@pytest.mark.system
def test_the_apply_service_judges_an_update_at_once(node_set):
    client, _ = node_set
    base = client.current_blackouts()
    good = client.apply_update(client.make_update(shift=[(base.windows[0].id, 60)],
                                                  reason='service'))
    assert good.accepted and good.revision == base.revision + 1, good.reason
    bad = client.apply_update(client.make_update(remove=['no-such-window']))
    assert not bad.accepted and 'unknown window' in bad.reason and bad.revision == good.revision
    client.approved_for(good.revision, CYCLE)


def _recorded_requests(path):
    """The OperatorRequest records of a recording, read as `review` reads it (files still
    being written included, as far as they are on disk)."""
    from carruthers_ros.audit.review import read_recording
    from carruthers_ros.interfaces.topics import OPERATOR_REQUEST
    if not path.is_dir() or not list(path.glob('*.mcap')):
        return []
    return [m.msg for c in read_recording(path) for m in c.on(OPERATOR_REQUEST)]


@pytest.mark.system
def test_every_request_is_recorded_and_the_same_request_twice_changes_the_revision_once(
        node_set, ros_env, tmp_path):
    """Updates by service, action and topic, each sent twice, reach the audit recording with
    their operator, fields and signature; each changes the revision once."""
    import json
    from carruthers_interfaces.msg import OperatorRequest
    from carruthers_ros.interfaces.msg_json import message_to_dict
    from carruthers_ros.interfaces.topics import OPERATOR_REQUEST
    client, _ = node_set
    recorder = node('audit_recorder_node', f'directory:={tmp_path}', 'session:=requests',
                    'linger_s:=0.5', 'flush_s:=0.5', 'fsync:=false', env=ros_env)
    try:
        # The recorder records before any request is sent: its subscription on the graph is
        # not yet its match with both publishers (seconds under load), so rejected goals (the
        # scheduler's record and the constraint node's) are sent until both are recorded.
        client.wait(lambda: client.node.count_subscribers(OPERATOR_REQUEST) >= 2, 60,
                    'the recorder to subscribe')
        def warmed_up():
            return {'replan_goal', 'apply_update'} <= {
                r.kind for r in _recorded_requests(tmp_path / 'requests')
                if r.request_id.startswith('warm-up')}
        deadline = time.monotonic() + 90
        while True:
            warm = client.make_update(remove=['no-such-window'], reason='warm-up',
                                      update_id=f'warm-up-{time.monotonic_ns()}')
            client.replan_result(client.send_replan(warm), 30)
            try:                     # on disk within a flush (0.5 s), if it was recorded
                wait_for(warmed_up, 3, 'the warm-up records')
                break
            except TimeoutError:
                assert time.monotonic() < deadline, 'the recorder records no request'
        base = client.current_blackouts()
        window = base.windows[0].id
        # By service, twice: the repeat is answered with the first verdict, nothing changes.
        by_service = client.make_update(shift=[(window, 60)], reason='idempotent service')
        first, again = client.apply_update(by_service), client.apply_update(by_service)
        assert first.accepted and first.revision == base.revision + 1, first.reason
        assert again.accepted and again.revision == first.revision, again.reason
        assert 'repeat of update' in again.reason
        # The same id with other content is refused, with the reason.
        other = client.make_update(base_revision=first.revision, shift=[(window, -60)],
                                   update_id=by_service.update_id, reason='other content')
        refused = client.apply_update(other)
        assert not refused.accepted and 'different update' in refused.reason, refused.reason
        assert refused.revision == first.revision
        # By action, and the goal retried: one revision, the same approved schedule.
        by_action = client.make_update(base_revision=first.revision, shift=[(window, -60)],
                                       reason='idempotent action')
        end1, r1 = client.replan_result(client.send_replan(by_action), CYCLE)
        end2, r2 = client.replan_result(client.send_replan(by_action), CYCLE)
        assert (end1, end2) == ('succeeded', 'succeeded'), (r1.outcome, r2.outcome)
        assert r1.revision == r2.revision == first.revision + 1
        assert r2.schedule_id == r1.schedule_id
        # By topic, resent as it was (the same sequence number: not a replay now).
        by_topic = client.make_update(base_revision=r1.revision, shift=[(window, 60)],
                                      reason='idempotent topic')
        t1 = client.publish_raw(by_topic)
        assert t1.accepted and t1.revision == r1.revision + 1, t1.reason
        client.publish_raw(by_topic, wait=0)
        client.wait(lambda: sum(m.request_id == by_topic.update_id for m in client.requests) == 2,
                    30, 'the repeat on the topic to be judged')
        assert client.wait(lambda: client.blackouts.revision == t1.revision, 30,
                           'the latched revision')
        client.approved_for(t1.revision, CYCLE)

        def count(update, kind):
            return sum(r.request_id == update.update_id and r.kind == kind
                       for r in _recorded_requests(tmp_path / 'requests'))
        K = OperatorRequest
        wait_for(lambda: count(by_service, K.KIND_APPLY_UPDATE) >= 3
                 and count(by_action, K.KIND_REPLAN_GOAL) >= 2
                 and count(by_action, K.KIND_APPLY_UPDATE) >= 2
                 and count(by_topic, K.KIND_BLACKOUT_UPDATE) >= 2, 30,
                 'every request record on disk')
    finally:
        recorder.send_signal(signal.SIGINT)
        out = recorder.communicate(timeout=30)[0]
    assert 'Traceback' not in out, out[-3000:]
    assert client.current_blackouts().revision == t1.revision == base.revision + 3
    recorded = _recorded_requests(tmp_path / 'requests')
    K = OperatorRequest

    def records(update, kind):
        return [r for r in recorded if r.request_id == update.update_id and r.kind == kind]
    for update, kind in ((by_service, K.KIND_APPLY_UPDATE), (by_action, K.KIND_REPLAN_GOAL),
                         (by_action, K.KIND_APPLY_UPDATE), (by_topic, K.KIND_BLACKOUT_UPDATE)):
        found = records(update, kind)
        assert len(found) >= 2, (kind, [(r.kind, r.request_id) for r in recorded])
        sent, repeat = found[:2]
        assert (sent.operator_id, sent.signature) == ('test-operator', update.signature)
        assert json.loads(sent.fields_json) == message_to_dict(update)
        assert (sent.accepted, sent.duplicate, repeat.accepted, repeat.duplicate) == (
            True, False, True, True), (kind, sent.reason, repeat.reason)
        assert repeat.revision == sent.revision and repeat.fields_json == sent.fields_json
    service = records(by_service, K.KIND_APPLY_UPDATE)
    assert [(r.accepted, r.duplicate) for r in service] == [(True, False), (True, True),
                                                             (False, False)]
    assert json.loads(service[2].fields_json) == message_to_dict(other)
    assert 'different update' in service[2].reason


@pytest.mark.system
def test_a_lost_goal_response_is_confirmed_and_the_goal_resent_applying_the_update_once(
        node_set):
    """rclpy's goal-response race, simulated: the goal reaches the scheduler but its response
    never reaches the client. The client confirms the update by resending it (harmless) and
    sends the goal again; the revision moves once and the goal ends approved."""
    from rclpy.task import Future
    from carruthers_ros.tools import operator_client
    client, _ = node_set
    base = client.current_blackouts()
    update = client.make_update(shift=[(base.windows[0].id, -60)], reason='lost response')
    real, sent, logged = client.replan_client.send_goal_async, [], []

    def drop_the_first_response(goal, **kwargs):
        sent.append(real(goal, **kwargs))
        return Future() if len(sent) == 1 else sent[-1]
    client.replan_client.send_goal_async = drop_the_first_response
    saved_log, client.log, client.goal_response_s = client.log, logged.append, 3.0
    try:
        end, result = client.replan_result(client.send_replan(update, timeout=60), CYCLE)
    finally:
        del client.replan_client.send_goal_async
        client.log, client.goal_response_s = saved_log, operator_client.GOAL_RESPONSE_S
    assert len(sent) == 2 and (end, result.approved) == ('succeeded', True), result.outcome
    assert result.revision == base.revision + 1
    assert len(logged) == 1 and f'applied, blackout revision {result.revision}' in logged[0]
    assert 'sending the same goal again' in logged[0]
    # An absence (no second revision) has no event to wait for: watched for a second.
    still_after(lambda: client.current_blackouts().revision == base.revision + 1, 1.0,
                'the resent goal moved the revision again')


@pytest.mark.system
def test_a_late_joiner_gets_the_planning_status_and_the_last_reports(node_set):
    from carruthers_interfaces.msg import PlanningStatus, ValidationReport
    from carruthers_ros.interfaces.qos import STATE, STATE_READER
    from carruthers_ros.interfaces.topics import PLANNING_STATUS, VALIDATION_REPORT
    client, _ = node_set
    # Planned and approved: the node set is idle, and 'done' was its last status.
    approved = client.approved_for(client.current_blackouts().revision, CYCLE)
    seen = {'status': [], 'report': []}
    late = rclpy.create_node('late_display')
    late.create_subscription(PlanningStatus, PLANNING_STATUS, seen['status'].append, STATE)
    # Two validators publish reports: a depth-1 reader would keep one of their latched samples.
    late.create_subscription(ValidationReport, VALIDATION_REPORT, seen['report'].append,
                             STATE_READER)
    try:
        deadline = time.monotonic() + 90     # discovery of a new node, on a loaded machine
        while time.monotonic() < deadline and not (
                seen['status'] and {r.validator for r in seen['report']} >= {'mission_ops',
                                                                              'science_ops'}):
            rclpy.spin_once(late, timeout_sec=0.2)
    finally:
        late.destroy_node()
    assert [s.phase for s in seen['status']] == ['done']
    assert seen['status'][0].planning_cycle_id == approved.planning_cycle_id
    # Each validator's newest report (DDS may hand a late joiner one sample twice): the cycle
    # that was approved.
    last = {r.validator: r for r in seen['report']}
    assert set(last) == {'mission_ops', 'science_ops'}
    assert {r.planning_cycle_id for r in last.values()} == {approved.planning_cycle_id}


@pytest.mark.system
def test_a_signed_update_printed_as_yaml_is_accepted_as_published(node_set, ros_env):
    from carruthers_interfaces.msg import BlackoutUpdate
    from carruthers_ros.interfaces.msg_json import dict_to_message
    client, _ = node_set
    base = client.current_blackouts()
    printed = {}
    for form in ('topic', 'service'):
        proc = subprocess.run(
            [sys.executable, '-m', 'carruthers_ros.tools.blackout_update_cli', '--keys',
             client.keys_path, '--operator', 'test-operator', '--sign-only', '--for', form,
             '--base-revision', str(base.revision), '--update-id', f'yaml-{form}',
             '--shift', base.windows[0].id, '-60', '--reason', 'typed by hand'],
            env=ros_env, capture_output=True, text=True, timeout=60)
        assert proc.returncode == 0, proc.stderr
        printed[form] = yaml.safe_load(proc.stdout)
    # What `ros2 topic pub` would publish from the YAML: the message, as printed.
    msg = dict_to_message(printed['topic'], BlackoutUpdate)
    assert msg.signature and msg.base_revision == base.revision
    result = client.publish_raw(msg)
    assert result.accepted, result.reason
    # The service form wraps the same kind of message; this one is stale now (revision moved).
    stale = client.apply_update(dict_to_message(printed['service']['update'], BlackoutUpdate))
    assert not stale.accepted and 'stale' in stale.reason
    client.approved_for(result.revision, CYCLE)


def _set_parameter(client, node_name, name, value):
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    params = AsyncParameterClient(client.node, node_name)
    assert params.wait_for_services(timeout_sec=30)
    future = params.set_parameters([Parameter(name, value=value)])
    return client.wait(lambda: future.done() and future.result(), 30, f'set {name}').results[0]


@pytest.mark.system
def test_a_replan_after_the_horizon_end_fails_with_its_reason_and_the_plan_stays(node_set):
    client, _ = node_set
    approved_before = len(client.approved)
    client.mission_clock(1763078400 + 86400)               # a day after END, by /clock
    base = client.current_blackouts()
    result = client.send_update(shift=[(base.windows[0].id, 1800)], reason='too late')
    assert result.accepted, result.reason
    failed = client.wait(lambda: next((s for s in client.statuses if s.phase == 'failed'
                                       and s.blackout_revision == result.revision), None),
                         CYCLE, 'the failed replan')
    assert 'after the horizon end' in failed.message, failed.message
    assert len(client.approved) == approved_before          # the last approved plan stays
    # Back to a mission time before the horizon, and a plan for the current revision again.
    client.mission_clock(1762732800 - 86400)
    again = client.send_update(shift=[(base.windows[0].id, -1800)], reason='in time again')
    assert again.accepted, again.reason
    client.approved_for(again.revision, CYCLE)


@pytest.mark.system
def test_sigint_shuts_every_node_down_cleanly(node_set):
    client, procs = node_set
    # Every node up and spinning (an approved plan for the current revision needs them all):
    # a SIGINT still inside `import` is not the shutdown this test is about.
    client.approved_for(client.current_blackouts(timeout=60).revision, CYCLE)
    for p in procs.values():
        assert p.poll() is None, p.communicate()[0][-2000:]
        os.killpg(p.pid, signal.SIGINT)
    for name, p in procs.items():
        out = p.communicate(timeout=60)[0]
        assert p.returncode in (0, -signal.SIGINT, 130), (name, p.returncode, out[-2000:])
        assert 'Traceback' not in out, (name, out[-3000:])
    # No planning process outlives the scheduler.
    left = subprocess.run(['pgrep', '-f', 'planning_cycle|multiprocessing.spawn'],
                          capture_output=True, text=True).stdout.split()
    assert not [pid for pid in left if int(pid) in _children_of(procs['scheduler_node'].pid)]


def _children_of(pid):
    out = subprocess.run(['pgrep', '-P', str(pid)], capture_output=True, text=True).stdout
    return {int(x) for x in out.split()}


@pytest.mark.integration
@pytest.mark.parametrize('param, reason', [('readings:=lenient', 'unknown readings'),
                                           ('checks:=[INST-9]', 'unknown check ids')])
def test_validator_node_refuses_a_bad_parameter_with_a_reason(ros_env, param, reason):
    proc = node('validator_node', 'validator_name:=mission_ops', param, env=ros_env)
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 2 and reason in out, out


@pytest.mark.integration
@pytest.mark.parametrize('param, reason', [('planner:=bogus_planner', 'bogus_planner'),
                                           ('rollouts:=0', 'rollouts must be >= 1'),
                                           ('rollout_gain_prior:=-1.0',
                                            'rollout_gain_prior must be a finite number >= 0'),
                                           ('policy_path:=/no/such.zip', 'is not a file')])
def test_scheduler_node_refuses_a_bad_parameter_with_a_reason(ros_env, param, reason):
    proc = node('scheduler_node', param, env=ros_env)
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 2 and reason in out, out
