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
"""Constraint changes at runtime: a signed ConstraintUpdate gives the next constraint set.

The model's part fast (which changes are accepted, with which reasons; the limits reach the
rules, and a changed limit changes the fingerprint a policy is matched by); then the node
set: POWER-2's limit from 8 h to 6 h, from the signed request to an approved plan that
holds the new limit, and bad requests refused with their reason while the plan in force
stays.
"""

import os
import signal
import subprocess
import sys
import time

import pytest
import yaml

from support.keys import operator_keys
from support.nodes import END, ROOT, START, ros_env, short_horizon_config

from carruthers_ros.model.constraint_changes import (ConstraintChange, ConstraintUpdateError,
                                                     apply_constraint_change)
from carruthers_ros.model.scenario import ScenarioError, load_config, load_scenario

HOUR = 3600
CYCLE = 240.0


@pytest.fixture(scope='module')
def config(tmp_path_factory):
    """The shipped config with the Moon as its one SCI-4 target.

    A horizon of days that must hold every target is packed with their sequences, and a
    campaign's repair does not move a required sequence.
    """
    path = short_horizon_config(tmp_path_factory.mktemp('constraints') / 'scenario.yaml')
    cfg = dict(yaml.safe_load(path.read_text()), calibration_targets=['moon'])
    path.write_text(yaml.safe_dump(cfg))
    return cfg, path


@pytest.mark.unit
@pytest.mark.slow
def test_a_limit_change_reaches_the_rules_and_the_fingerprint(config):
    cfg, _ = config
    changed = apply_constraint_change(
        cfg, ConstraintChange(1, (('power_negative_max', 6 * HOUR),)), 1)
    assert changed['limits'] == {'power_negative_max': 6 * HOUR} and 'limits' not in cfg
    before = load_scenario(config=cfg, start_utc=START, end_utc=END)
    after = load_scenario(config=changed, start_utc=START, end_utc=END)
    assert before.rules.limits.power_negative_max == 8 * HOUR
    assert after.rules.limits.power_negative_max == 6 * HOUR
    # A policy trained on the old constraints no longer fits: the fingerprint changed; the
    # configuration without a change keeps the fingerprint it always had.
    assert after.fingerprint() != before.fingerprint()
    assert load_scenario(config=load_config(), start_utc=START,
                         end_utc=END).fingerprint() == load_scenario(
        config=dict(load_config()), start_utc=START, end_utc=END).fingerprint()
    # The SCI-4 set: a target added, then removed; the last one cannot go.
    more = apply_constraint_change(cfg, ConstraintChange(1, add_calibration_targets=(
        'uranus',)), 1)
    assert more['calibration_targets'] == ['moon', 'uranus']
    again = apply_constraint_change(more, ConstraintChange(2, remove_calibration_targets=(
        'uranus',)), 2)
    assert again['calibration_targets'] == ['moon']
    with pytest.raises(ConstraintUpdateError, match='would be empty'):
        apply_constraint_change(again, ConstraintChange(3, remove_calibration_targets=(
            'moon',)), 3)


@pytest.mark.unit
@pytest.mark.parametrize('change, revision, reason', [
    (ConstraintChange(1, (('power_negative_max', 6 * HOUR),)), 2, 'stale constraint update'),
    (ConstraintChange(1), 1, 'changes nothing'),
    (ConstraintChange(1, (('power_negative_max', 13 * HOUR),)), 1, 'outside its physical range'),
    (ConstraintChange(1, (('power_negative_max', 0),)), 1, 'outside its physical range'),
    (ConstraintChange(1, (('regime2_per_day', 3600 + 15),)), 1, 'off the 30 s grid'),
    (ConstraintChange(1, (('max_image', 1800),)), 1, 'not a limit that may change'),
    (ConstraintChange(1, (('blackout_guard', HOUR), ('blackout_guard', 2 * HOUR))), 1,
     'set twice'),
    (ConstraintChange(1, add_calibration_targets=('pluto',)), 1, 'not a calibration target'),
    (ConstraintChange(1, add_calibration_targets=('moon',)), 1, 'already in the SCI-4 set'),
    (ConstraintChange(1, remove_calibration_targets=('jupiter',)), 1, 'not in the SCI-4 set'),
])
def test_a_change_the_mission_cannot_take_is_refused_with_its_reason(config, change, revision,
                                                                     reason):
    cfg, _ = config
    with pytest.raises(ConstraintUpdateError, match=reason):
        apply_constraint_change(cfg, change, revision)


def _t(text):
    from datetime import datetime
    return datetime.fromisoformat(text.replace('Z', '+00:00'))


# Inside the span the node set's first plan covers (from 2025-11-12: its clock starts at
# 00:00, so the first 00:00 after now + the 24 h lead is two days on).
STORM = ('storm-1', _t('2025-11-12T06:00:00Z'), _t('2025-11-13T06:00:00Z'), 6 * HOUR)


@pytest.mark.unit
def test_a_storm_campaign_starts_and_is_called_off(config):
    cfg, _ = config
    started = apply_constraint_change(cfg, ConstraintChange(1, add_campaigns=(STORM,)), 1,
                                      _t('2025-11-10T12:00:00Z'))
    assert started['campaigns'] == [{'id': 'storm-1', 'start_utc': '2025-11-12T06:00:00Z',
                                     'end_utc': '2025-11-13T06:00:00Z', 'every_h': 6.0}]
    scenario = load_scenario(config=started, start_utc=START, end_utc=END)
    (campaign,) = scenario.rules.campaigns
    assert campaign.slots()[:2] == [(54 * HOUR, 60 * HOUR), (60 * HOUR, 66 * HOUR)]
    assert len(campaign.slots()) == 4
    off = apply_constraint_change(started, ConstraintChange(2, remove_campaigns=('storm-1',)),
                                  2)
    assert off['campaigns'] == []


@pytest.mark.integration
@pytest.mark.slow
def test_the_change_of_a_constraint_is_where_the_plan_in_force_breaks_it(config):
    # A constraint change has no window: for "kept away from the change", the change is where
    # the approved plan breaks the new constraint set (plan_changes.broken_spans).
    from carruthers_ros.model.plan_changes import broken_spans
    from carruthers_ros.model.validator import validate_readings
    from carruthers_ros.model.schedule import schedule_of
    from carruthers_ros.planners.heuristics import HeuristicPlanner
    cfg, _ = config
    scenario = load_scenario(config=cfg, start_utc=START, end_utc=END)
    plan = HeuristicPlanner(scenario, 'baseline', seed=0).plan_variant(0)
    assert plan.feasible
    approved = [(scenario.blocks[b].block_id, s) for b, s in plan.placements]
    assert broken_spans(scenario, approved) == []                 # it holds: no change
    tight = load_scenario(config=apply_constraint_change(
        cfg, ConstraintChange(1, (('power_negative_max', 2 * HOUR),)), 1),
        start_utc=START, end_utc=END)
    index = {b.block_id: n for n, b in enumerate(tight.blocks)}
    broken = validate_readings(schedule_of(tight, [(index[b], s) for b, s in approved]),
                               tight.rules).violations
    spans = broken_spans(tight, approved)
    assert broken and len(spans) == len(broken)
    assert {a for a, _ in spans} == {v.time for v in broken}
    assert {v.constraint for v in broken} == {'POWER-2'}
    # A storm campaign the plan leaves uncovered: its whole span is the change.
    storm = load_scenario(config=apply_constraint_change(
        cfg, ConstraintChange(1, add_campaigns=(STORM,)), 1, _t('2025-11-10T12:00:00Z')),
        start_utc=START, end_utc=END)
    (campaign,) = storm.rules.campaigns
    assert (campaign.start_s, campaign.end_s) in broken_spans(storm, approved)


@pytest.mark.unit
@pytest.mark.parametrize('campaign, reason', [
    (('storm-1', _t('2025-11-10T00:00:00Z'), _t('2025-11-10T20:00:00Z'), 6 * HOUR),
     'in the past or inside the frozen near term'),
    (('storm-1', _t('2025-11-11T12:00:00Z'), _t('2025-11-12T12:00:00Z'), HOUR),
     'the cadence is 3-24 h'),
    (('storm-1', _t('2025-11-12T12:00:00Z'), _t('2025-11-11T12:00:00Z'), 6 * HOUR),
     'ends before it starts'),
    (('', _t('2025-11-11T12:00:00Z'), _t('2025-11-12T12:00:00Z'), 6 * HOUR), 'needs an id'),
])
def test_a_campaign_that_cannot_be_planned_is_refused(config, campaign, reason):
    cfg, _ = config
    with pytest.raises(ConstraintUpdateError, match=reason):
        apply_constraint_change(cfg, ConstraintChange(1, add_campaigns=(campaign,)), 1,
                                _t('2025-11-10T21:00:00Z'))
    with pytest.raises(ConstraintUpdateError, match='not in force'):
        apply_constraint_change(cfg, ConstraintChange(1, remove_campaigns=('storm-9',)), 1)


@pytest.mark.unit
def test_a_limit_in_the_scenario_config_is_checked_like_an_update(config):
    cfg, _ = config
    with pytest.raises(ScenarioError, match='limits: power_negative_max.*physical range'):
        load_scenario(config=dict(cfg, limits={'power_negative_max': 99 * HOUR}),
                      start_utc=START, end_utc=END)


# -- the node set ---------------------------------------------------------------------------

@pytest.fixture(scope='module')
def node_set(tmp_path_factory, config):
    rclpy = pytest.importorskip('rclpy')
    from carruthers_interfaces.msg import ConstraintSet
    from carruthers_ros.interfaces.qos import LATCHED
    from carruthers_ros.interfaces.topics import CONSTRAINT_SET
    from carruthers_ros.tools.operator_client import OperatorClient
    tmp = tmp_path_factory.mktemp('constraint_nodes')
    _, scenario_path = config
    keys, key = operator_keys(tmp / 'operator_keys.yaml', 'test-operator', 'outsider',
                              'flight', 'science',
                              teams={'mission_ops': ['flight'], 'science_ops': ['science']})
    params = tmp / 'test_nodes.yaml'
    params.write_text(yaml.safe_dump({
        'constraint_input_node': {'ros__parameters': {
            'scenario_config': str(scenario_path), 'operator_keys': str(keys),
            'start_utc': START, 'end_utc': END, 'use_sim_time': True}},
        'scheduler_node': {'ros__parameters': {'planner': 'heuristic', 'variants': 1,
                                               'heuristic': 'baseline', 'use_sim_time': True,
                                               'policy_dir': str(tmp / 'drl')}},
        'audit_recorder_node': {'ros__parameters': {'directory': str(tmp / 'audit')}},
        'release_node': {'ros__parameters': {'operator_keys': str(keys),
                                             'uplink_dir': str(tmp / 'uplink')}}}))
    rclpy.init()
    client = OperatorClient('constraint_operator', operator_id='test-operator',
                            key=bytes.fromhex(key['test-operator']))
    client.sign_on_mission_clock = True        # the constraint node judges ages on /clock
    constraints, cycles = [], []
    client.node.create_subscription(ConstraintSet, CONSTRAINT_SET, constraints.append, LATCHED)
    from carruthers_interfaces.msg import PlanningCycle
    from carruthers_ros.interfaces.qos import EVENTS
    from carruthers_ros.interfaces.topics import PLANNING_CYCLE
    client.node.create_subscription(PlanningCycle, PLANNING_CYCLE, cycles.append, EVENTS)
    from datetime import datetime
    client.mission_clock(datetime.fromisoformat(START.replace('Z', '+00:00')).timestamp())
    log = open(tmp / 'bringup.log', 'w')
    proc = subprocess.Popen([sys.executable, '-m', 'carruthers_ros.nodes.bringup', '--ros-args',
                             '--params-file', str(ROOT / 'config' / 'nodes.yaml'),
                             '--params-file', str(params)], env=ros_env(), stdout=log,
                            stderr=subprocess.STDOUT, start_new_session=True, cwd=tmp)
    try:
        blackouts = client.current_blackouts(timeout=120)
        first = client.wait(lambda: proc.poll() is not None or next(
            (s for s in client.approved if s.blackout_revision == blackouts.revision), None),
            CYCLE, 'the first approved schedule')
        assert proc.poll() is None, (tmp / 'bringup.log').read_text()[-3000:]
        yield dict(client=client, constraints=constraints, cycles=cycles, first=first,
                   proc=proc,
                   outsider=bytes.fromhex(key['outsider']), log=tmp / 'bringup.log')
    finally:
        client.close()
        rclpy.try_shutdown()
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGINT)
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
        log.close()


def _judged(approved, config_yaml, blackouts):
    """The validator's report on an approved plan, on the span it covers, judged here."""
    from carruthers_ros.cycle.horizon import windows_in
    from carruthers_ros.interfaces.convert import iso_utc, placements_from_msg
    from carruthers_ros.model.blackouts import BlackoutSet
    from carruthers_ros.model.schedule import Blackout, schedule_of
    from carruthers_ros.model.validator import validate_readings
    scenario = load_scenario(config=yaml.safe_load(config_yaml),
                             start_utc=iso_utc(approved.horizon_start), end_utc=END)
    t0 = approved.horizon_start.sec
    scenario = scenario.with_blackouts(BlackoutSet(2, tuple(
        Blackout(*w) for w in windows_in(scenario.horizon, [
            (w.start.sec - t0, w.duration_s, w.reason, w.id) for w in blackouts.windows])),
        'in force'))
    return validate_readings(schedule_of(scenario, placements_from_msg(scenario, approved)),
                             scenario.rules)


@pytest.mark.slow
@pytest.mark.system
def test_power2_from_8_to_6_hours_is_approved_within_a_minute_and_holds(node_set):
    """8 h to 6 h (the issue's change), then to 4 h, which the plan in force breaks."""
    client, first = node_set['client'], node_set['first']
    assert first.approval.constraint_revision == 1
    in_force = first
    for revision, hours in ((2, 6), (3, 4)):
        limit = [('power_negative_max', hours * HOUR)]
        sent = time.monotonic()
        result = client.apply_constraint_update(client.make_constraint_update(
            base_revision=revision - 1, limits=limit,
            reason=f'battery ageing: POWER-2 to {hours} h'))
        assert result.accepted and result.revision == revision, result.reason
        assert f'power_negative_max (POWER-2) {hours * HOUR} s' in result.reason
        approved = client.wait(lambda: next((s for s in reversed(client.approved)
                                             if s.approval.constraint_revision == revision),
                                            None),
                               CYCLE, f'the plan approved for constraint revision {revision}')
        took = time.monotonic() - sent
        print(f'constraint update POWER-2 to {hours} h: signed request to approved plan '
              f'{took:.1f} s')
        assert took <= 60.0, took
        cs = node_set['constraints'][-1]
        assert cs.revision == revision and yaml.safe_load(cs.config_yaml)['limits'] == {
            'power_negative_max': hours * HOUR}
        # The plan covers the same span (the first plan's: from the first 00:00 UTC after
        # mission time + the lead) and holds the new limit, judged independently here.
        assert approved.horizon_start == first.horizon_start
        blackouts = client.current_blackouts()
        report = _judged(approved, cs.config_yaml, blackouts)
        assert report.ok, [f'{v.constraint}: {v.message}' for v in report.violations[:5]]
        if hours == 4:
            # The plan in force before broke it: the replan is what made it hold.
            before = _judged(in_force, cs.config_yaml, blackouts)
            assert {v.constraint for v in before.violations} == {'POWER-2'}, \
                [v.message for v in before.violations[:3]]
        in_force = approved


@pytest.mark.slow
@pytest.mark.system
def test_bad_constraint_updates_are_refused_with_a_reason_and_the_plan_stays(node_set):
    from carruthers_interfaces.msg import OperatorRequest
    from carruthers_ros.tools.operator_client import make_constraint_update
    client = node_set['client']
    revision = node_set['constraints'][-1].revision
    in_force = client.approved[-1]
    forged = make_constraint_update(operator_id='test-operator', key=node_set['outsider'],
                                    base_revision=revision, update_id='forged-1',
                                    limits=[('blackout_guard', 4 * HOUR)])
    old = client.make_constraint_update(base_revision=revision, limits=[('recovery_min',
                                                                         6 * HOUR)])
    old.header.stamp.sec -= 3600
    from carruthers_ros.interfaces.auth import sign
    from carruthers_ros.interfaces.msg_json import message_to_dict
    old.signature = sign(message_to_dict(old), client.key)
    cases = {
        'unsigned': (client.make_constraint_update(base_revision=revision, sign=False,
                                                   limits=[('blackout_guard', 4 * HOUR)]),
                     'unsigned'),
        'forged': (forged, 'forged'),
        'stale': (old, 'stale'),
        'an older revision': (client.make_constraint_update(
            base_revision=revision - 1, limits=[('blackout_guard', 4 * HOUR)]),
            'stale constraint update'),
        'outside its range': (client.make_constraint_update(
            base_revision=revision, limits=[('power_negative_max', 20 * HOUR)]),
            'physical range'),
        'an unknown target': (client.make_constraint_update(
            base_revision=revision, add_calibration_targets=['pluto']),
            'not a calibration target'),
    }
    for name, (msg, reason) in cases.items():
        result = client.apply_constraint_update(msg)
        assert not result.accepted and reason in result.reason, (name, result.reason)
        assert result.revision == revision, name
    # Nothing changed (each verdict came before its answer): the constraint set in force
    # and the approved plan stay.
    assert node_set['constraints'][-1].revision == revision
    assert client.approved[-1] is in_force
    # Every request is in the record with its verdict and reason.
    records = client.wait(lambda: [r for r in client.requests
                                   if r.kind == OperatorRequest.KIND_APPLY_CONSTRAINT_UPDATE]
                          if len([r for r in client.requests if r.kind ==
                                  OperatorRequest.KIND_APPLY_CONSTRAINT_UPDATE])
                          >= len(cases) + 2 else None, 30, 'the request records')
    # The two changes of the test before, then these.
    assert [r.accepted for r in records] == [True, True] + [False] * len(cases)
    assert all(r.reason for r in records)
    assert 'Traceback' not in node_set['log'].read_text()


@pytest.mark.slow
@pytest.mark.system
def test_a_storm_campaign_is_planned_outside_the_frozen_near_term_with_its_cost(node_set):
    """Science ops' campaign: the replan covers >= 90 % of its slots, and says what it cost."""
    from carruthers_interfaces.msg import PlanningCycle
    from carruthers_ros.interfaces.convert import iso_utc, placements_from_msg
    from carruthers_ros.model.campaigns import campaign_coverage
    client = node_set['client']
    revision = node_set['constraints'][-1].revision
    before = client.approved[-1]
    name, start, end, every = STORM
    result = client.apply_constraint_update(client.make_constraint_update(
        base_revision=revision, reason='geomagnetic storm: Kp 7 forecast',
        add_campaigns=[(name, start.timestamp(), end.timestamp(), every)]))
    assert result.accepted, result.reason
    assert 'storm campaign storm-1 2025-11-12T06:00:00Z..2025-11-13T06:00:00Z every 6 h' in \
        result.reason
    approved = client.wait(lambda: next((s for s in reversed(client.approved)
                                         if s.approval.constraint_revision == result.revision),
                                        None), CYCLE, 'the plan approved with the campaign')
    cs = node_set['constraints'][-1]
    scenario = load_scenario(config=yaml.safe_load(cs.config_yaml),
                             start_utc=iso_utc(approved.horizon_start), end_utc=END)
    (coverage,) = campaign_coverage(scenario, placements_from_msg(scenario, approved))
    assert coverage.slots == 4 and coverage.share >= 0.9, coverage
    # The cycle's record names the coverage and both plans' J: the cost of the campaign.
    record = client.wait(lambda: next(
        (c for c in node_set['cycles'] if c.event == PlanningCycle.EVENT_FINISHED
         and c.constraint_revision == result.revision), None), 30, 'the cycle record')
    assert any('storm campaign storm-1: 4/4 slots covered' in n for n in record.notes), \
        record.notes
    print(f'storm campaign: {coverage.line()}; J {before.cost:.4f} -> {approved.cost:.4f}')
