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
"""The weekly cycle: the horizon rolls on, each period planned after the executed history.

Fast: the model's part (`executed_state`: the released plan before a period is the history
of the next) and a planning cycle from a mission state. Then the node set on a simulated
clock, periods of 2 days on a 4-day horizon (the weekly cycle shortened): each period's plan
is approved, signed off by both teams and released; the clock reaches the next period's
planning lead, and the next constraint set carries the mission state its plan starts from.
The stitched executed timeline passes the validator in both readings.
"""

import json
import os
import signal
import subprocess
import sys
from datetime import datetime, timedelta, timezone

import pytest
import yaml

from support.nodes import ROOT, ros_env, short_horizon_config
from support.wait import wait_for

from carruthers_ros.interfaces.auth import APPROVER_TEAM, new_key, write_key_file
from carruthers_ros.model.mission import (MissionState, MissionStateError, RecordedBlackout,
                                          executed_state)
from carruthers_ros.model.scenario import load_config, load_scenario
from carruthers_ros.model.schedule import Blackout, schedule_of
from carruthers_ros.model.validator import validate_readings

UTC = timezone.utc
DAY = 86400
T0 = datetime(2025, 11, 10, tzinfo=UTC)
CYCLE = 240.0                      # seconds for a planning cycle of 4 days, loaded machine
SIGNERS = (('flight', 'mission_ops'), ('science', 'science_ops'))
APPROVER = 'mission_ops_validator'


def _text(t):
    return t.strftime('%Y-%m-%dT%H:%M:%SZ')


def _utc(t):
    return datetime.fromtimestamp(t.sec + t.nanosec * 1e-9, UTC)


@pytest.fixture(scope='module')
def config(tmp_path_factory):
    path = short_horizon_config(tmp_path_factory.mktemp('weekly') / 'scenario.yaml')
    return yaml.safe_load(path.read_text()), path


def _plan(config, start, end, state=None, revision=1):
    """A heuristic planning cycle of [start, end) (from ``state``); the CycleResult."""
    from carruthers_ros.cycle.planning_cycle import run_planning_cycle
    from carruthers_ros.cycle.request import CycleRequest, PlannerSettings
    scenario = load_scenario(config=config, start_utc=_text(start), end_utc=_text(end))
    request = CycleRequest(
        config=config, start_utc=_text(start), end_utc=_text(end),
        blackouts=tuple((w.start, w.duration, w.reason, w.window_id)
                        for w in scenario.blackouts.windows), revision=revision,
        settings=PlannerSettings(planner='heuristic', heuristic='baseline', variants=1),
        mission_state=None if state is None else state.to_json())
    return scenario, run_planning_cycle(request, lambda *a: None)


def _blocks(schedule):
    return [(b['id'], datetime.fromtimestamp(b['start']['sec'], UTC))
            for b in schedule['blocks']]


@pytest.mark.slow
@pytest.mark.integration
def test_a_period_planned_from_the_mission_state_continues_the_released_plan(config):
    cfg, _ = config
    scenario, first = _plan(cfg, T0, T0 + timedelta(days=4))
    assert first.feasible
    released = _blocks(first.schedule)
    windows = [RecordedBlackout(T0 + timedelta(seconds=w.start), w.duration, w.reason,
                                w.window_id) for w in scenario.blackouts.windows]
    until = T0 + timedelta(days=2)
    state = executed_state(MissionState.mission_start(T0), released, windows, until, cfg)
    # The released blocks before the period are its history, and nothing after.
    assert state.at == until and state.history_start == T0
    assert [(b.block_id, b.start) for b in state.executed] == [
        (i, s) for i, s in released if s < until]
    # The next period, planned from it: its message starts at the period, no history in it.
    _, second = _plan(cfg, until, until + timedelta(days=4), state, revision=2)
    assert second.feasible, second.violations
    assert datetime.fromtimestamp(second.schedule['horizon_start']['sec'], UTC) == until
    planned = _blocks(second.schedule)
    assert planned and min(s for _, s in planned) >= until
    # The stitched timeline, judged whole: every rule that looks back holds across the seam.
    whole = load_scenario(config=cfg, start_utc=_text(T0), end_utc=_text(until + 4 * DAY_T))
    whole = whole.with_blackouts(_stitched_windows(whole, scenario.blackouts.windows, T0,
                                                   _period_windows(cfg, until), until))
    index = {b.block_id: n for n, b in enumerate(whole.blocks)}
    timeline = [(index[i], int((s - T0).total_seconds()))
                for i, s in [(i, s) for i, s in released if s < until] + planned]
    report = validate_readings(schedule_of(whole, timeline), whole.rules)
    assert report.ok, [f'{v.constraint}: {v.message}' for v in report.violations[:5]]


DAY_T = timedelta(days=1)


def _period_windows(cfg, start):
    s = load_scenario(config=cfg, start_utc=_text(start),
                      end_utc=_text(start + 4 * DAY_T))
    return s.blackouts.windows


def _stitched_windows(whole, before, t0_before, after, t0_after):
    """The blackouts of a stitched timeline: ``before``'s up to the seam, then ``after``'s."""
    from carruthers_ros.model.blackouts import BlackoutSet
    seam = int((t0_after - whole.t0).total_seconds())
    shift_b = int((t0_before - whole.t0).total_seconds())
    out = {}
    for w in before:
        a, b = w.start + shift_b, min(w.end + shift_b, seam)
        if b > a:
            out[(a, w.window_id)] = Blackout(a, b - a, w.reason, w.window_id)
    for w in after:
        a = w.start + seam
        if w.start == 0 and any(v.window_id == w.window_id and v.end == seam
                                for v in out.values()):
            # one window across the seam: join its parts
            prev = next(v for v in out.values() if v.window_id == w.window_id and v.end == seam)
            del out[(prev.start, prev.window_id)]
            a, end = prev.start, seam + w.end
        else:
            end = a + w.duration
        out[(a, w.window_id)] = Blackout(a, end - a, w.reason, w.window_id)
    windows = tuple(sorted(out.values(), key=lambda w: w.start))
    return BlackoutSet(1, tuple(w for w in windows if w.end <= whole.horizon), 'stitched')


@pytest.mark.unit
def test_an_executed_timeline_that_does_not_fit_the_mission_is_refused(config):
    cfg, _ = config
    state = MissionState.mission_start(T0)
    with pytest.raises(MissionStateError, match='not after'):
        executed_state(state, [], [], T0, cfg)
    with pytest.raises(MissionStateError, match='not an activity block'):
        executed_state(state, [('star:no-such-star', T0 + timedelta(hours=1))], [],
                       T0 + DAY_T, cfg)


# -- the node set on a simulated clock -------------------------------------------------------

@pytest.fixture(scope='module')
def weekly(tmp_path_factory, config):
    rclpy = pytest.importorskip('rclpy')
    from carruthers_interfaces.msg import ConstraintSet
    from carruthers_ros.interfaces.qos import LATCHED
    from carruthers_ros.interfaces.topics import CONSTRAINT_SET
    from carruthers_ros.tools.operator_client import OperatorClient
    tmp = tmp_path_factory.mktemp('weekly_nodes')
    _, scenario_path = config
    keys = write_key_file(tmp / 'operator_keys.yaml',
                          {'test-operator': new_key(), APPROVER: new_key(),
                           **{o: new_key() for o, _ in SIGNERS}},
                          {APPROVER_TEAM: [APPROVER], **{team: [o] for o, team in SIGNERS}})
    params = tmp / 'test_nodes.yaml'
    params.write_text(yaml.safe_dump({
        'constraint_input_node': {'ros__parameters': {
            'scenario_config': str(scenario_path), 'operator_keys': str(keys),
            'horizon': 'clock', 'horizon_days': 4, 'planning_period_days': 2,
            'planning_lead_s': 36 * 3600, 'use_sim_time': True, 'clock_wait_s': 120.0}},
        # An uplink lead under a day: the first plan, made a few seconds after the clock
        # starts at 00:00, starts on the second day.
        'scheduler_node': {'ros__parameters': {'planner': 'heuristic', 'variants': 1,
                                               'heuristic': 'baseline', 'use_sim_time': True,
                                               'uplink_lead_s': 80000,
                                               'policy_dir': str(tmp / 'drl')}},
        'mission_ops_validator': {'ros__parameters': {'approver_keys': str(keys),
                                                      'approver_id': APPROVER}},
        'audit_recorder_node': {'ros__parameters': {'directory': str(tmp / 'audit')}},
        'release_node': {'ros__parameters': {'operator_keys': str(keys),
                                             'uplink_dir': str(tmp / 'uplink')}}}))
    rclpy.init()
    client = OperatorClient('weekly_operator')
    constraints = []
    client.node.create_subscription(ConstraintSet, CONSTRAINT_SET, constraints.append, LATCHED)
    client.mission_clock(T0.timestamp(), rate=1.0)
    log = open(tmp / 'bringup.log', 'w')
    proc = subprocess.Popen([sys.executable, '-m', 'carruthers_ros.nodes.bringup', '--ros-args',
                             '--params-file', str(ROOT / 'config' / 'nodes.yaml'),
                             '--params-file', str(params)], env=ros_env(), stdout=log,
                            stderr=subprocess.STDOUT, start_new_session=True, cwd=tmp)
    try:
        yield dict(client=client, constraints=constraints, keys=keys, proc=proc,
                   log=tmp / 'bringup.log')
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


def _release(weekly, schedule):
    """Both teams sign ``schedule`` with the `signoff` command; its ReleasedSchedule."""
    from carruthers_ros.interfaces.content_hash import schedule_content_hash
    schedule_id = f'{schedule.planning_cycle_id}/{schedule.blackout_revision}'
    for operator, team in SIGNERS:
        done = subprocess.run(
            [sys.executable, '-m', 'carruthers_ros.tools.signoff_cli', '--keys',
             str(weekly['keys']), '--operator', operator, '--team', team, '--yes',
             '--schedule-id', schedule_id, '--content-sha256', schedule_content_hash(schedule)],
            env=ros_env(), capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stdout + done.stderr
    return weekly['client'].released_for(schedule_id, 60)


@pytest.mark.slow
@pytest.mark.system
def test_each_period_is_planned_after_the_released_plan_and_the_timeline_holds(weekly, config):
    cfg, _ = config
    client, constraints = weekly['client'], weekly['constraints']
    first_set = wait_for(lambda: constraints and constraints[-1], 120, 'the constraint set')
    assert not first_set.mission_state_json            # the first period: a fresh spacecraft
    blackouts = client.current_blackouts(timeout=60)
    first = client.wait(lambda: weekly['proc'].poll() is not None or next(
        (s for s in client.approved if s.blackout_revision == blackouts.revision), None),
        CYCLE, 'the first approved schedule')
    assert weekly['proc'].poll() is None, weekly['log'].read_text()[-3000:]
    # Now + the uplink lead: the first plan starts on the second day.
    assert _utc(first.horizon_start) == T0 + DAY_T
    released = [_release(weekly, first)]
    timeline = [(b.id, _utc(b.start)) for b in first.blocks]
    windows = {w.id: w for w in blackouts.windows}
    plans = [first]
    for period in (1, 2):
        start = T0 + timedelta(days=2 * period)
        # The clock reaches the period's planning lead (36 h before it): the horizon rolls.
        client.mission_clock((start - timedelta(hours=36)).timestamp() + 60, rate=1.0)
        rolled = wait_for(lambda: next((c for c in reversed(constraints)
                                        if _utc(c.horizon_start) == start), None),
                          60, f'the constraint set of the period from {start}')
        assert _utc(rolled.horizon_end) == start + timedelta(days=4)
        state = MissionState.from_json(json.loads(rolled.mission_state_json))
        assert state.at == start
        executed = [(b.block_id, b.start) for b in state.executed]
        # The history is the released plan's blocks before the period (the last 2 days).
        assert executed == [(i, s) for i, s in timeline
                            if state.history_start <= s < start], (executed[:3], timeline[:3])
        assert executed, 'the released plan put blocks before the period'
        bs = client.wait(lambda: client.blackouts is not None and client.blackouts.revision
                         > plans[-1].blackout_revision and client.blackouts, 60,
                         'the blackout set of the new period')
        plan = client.wait(lambda: weekly['proc'].poll() is not None or next(
            (s for s in client.approved if s.blackout_revision == bs.revision), None),
            CYCLE, f'the approved plan of the period from {start}')
        assert weekly['proc'].poll() is None, weekly['log'].read_text()[-3000:]
        assert _utc(plan.horizon_start) == start and plan.blocks
        assert min(_utc(b.start) for b in plan.blocks) >= start   # no history in the plan
        released.append(_release(weekly, plan))
        timeline = [(i, s) for i, s in timeline if s < start] + [
            (b.id, _utc(b.start)) for b in plan.blocks]
        for w in bs.windows:
            windows.setdefault(w.id, w)
        plans.append(plan)
    assert [r.schedule_id for r in released] == [
        f'{p.planning_cycle_id}/{p.blackout_revision}' for p in plans]
    # The executed timeline of the three periods and the plan in force, judged whole.
    t0, end = T0 + DAY_T, T0 + timedelta(days=8)
    whole = load_scenario(config=cfg, start_utc=_text(t0), end_utc=_text(end))
    from carruthers_ros.model.blackouts import BlackoutSet
    seen = []
    for w in windows.values():
        a = int((_utc(w.start) - t0).total_seconds())
        a, b = max(a, 0), min(a + int(w.duration_s), whole.horizon)
        if b > a and not any(x.start < b and a < x.end for x in seen):
            seen.append(Blackout(a, b - a, w.reason, w.id))
    whole = whole.with_blackouts(BlackoutSet(1, tuple(sorted(seen, key=lambda w: w.start)),
                                             'as in force'))
    index = {b.block_id: n for n, b in enumerate(whole.blocks)}
    report = validate_readings(schedule_of(whole, [
        (index[i], int((s - t0).total_seconds())) for i, s in timeline]), whole.rules)
    assert report.ok, [f'{v.constraint}: {v.message}' for v in report.violations[:5]]
    assert 'Traceback' not in weekly['log'].read_text()


@pytest.mark.unit
def test_nodes_yaml_runs_the_weekly_cycle_by_default():
    params = yaml.safe_load((ROOT / 'config' / 'nodes.yaml').read_text())[
        'constraint_input_node']['ros__parameters']
    assert params['horizon'] == 'clock' and params['planning_period_days'] == 7
    assert params['planning_lead_s'] > yaml.safe_load((ROOT / 'config' / 'nodes.yaml')
                                                      .read_text())['scheduler_node'][
        'ros__parameters']['uplink_lead_s']
    assert load_config()['mission']['history_days'] >= 1


@pytest.mark.slow
@pytest.mark.integration
def test_a_restart_continues_the_period_its_history_and_the_constraint_changes(
        tmp_path, config):
    """The state file keeps the period in force, its mission state and the constraint
    updates: a restarted constraint node publishes the same constraint set."""
    rclpy = pytest.importorskip('rclpy')
    from rclpy.parameter import Parameter
    from carruthers_interfaces.msg import ConstraintUpdate
    from carruthers_ros.nodes.constraint_input_node import ConstraintInputNode
    _, scenario_path = config
    params = [Parameter('scenario_config', value=str(scenario_path)),
              Parameter('horizon', value='clock'), Parameter('horizon_days', value=4),
              Parameter('planning_period_days', value=2), Parameter('authentication', value=False),
              Parameter('state_file', value=str(tmp_path / 'state.json'))]
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        first = ConstraintInputNode(context=context, parameter_overrides=params)
        start = first.next_period
        first.roll(start)                         # nothing released: a fresh spacecraft there
        change = ConstraintUpdate(update_id='p2-6h', base_revision=2,
                                  limit_names=['power_negative_max'],
                                  limit_values_s=[6 * 3600], operator_id='ops')
        assert first.judge_constraints(change, 'constraint_update').accepted
        before = first.constraint_set
        first.destroy_node()
        again = ConstraintInputNode(context=context, parameter_overrides=params)
        after = again.constraint_set
        assert again.next_period == start + timedelta(days=2)
        assert (after.revision, after.horizon_start, after.horizon_end, after.config_sha256,
                after.mission_state_json) == (before.revision, before.horizon_start,
                                              before.horizon_end, before.config_sha256,
                                              before.mission_state_json)
        assert _utc(after.horizon_start) == start and after.revision == 3
        assert again.scenario.rules.limits.power_negative_max == 6 * 3600
        # The same update sent again is its first verdict, and changes nothing.
        repeat = again.judge_constraints(change, 'constraint_update')
        assert repeat.accepted and repeat.revision == 3
        assert again.constraint_set.revision == 3
        again.destroy_node()
    finally:
        rclpy.shutdown(context=context)
