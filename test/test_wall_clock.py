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
"""The node set on the wall clock: the horizon that contains now, a first plan after now + the
uplink lead, and a replan through the action with mission time = now.

The rules themselves (cycle/horizon.py) are tested fast here too; the node set is brought up
once, by `bringup` with config/nodes.yaml's defaults (the horizon follows the clock), a
scenario config whose one SCI-4 target (the Moon, always near Earth from L1) is in reach on
any date, and the heuristic planner.
"""

import os
import signal
import subprocess
import sys
import time
from datetime import datetime, timedelta, timezone

import pytest
import yaml

from support.keys import operator_keys
from support.nodes import ROOT, node, ros_env
from support.wait import wait_for

from carruthers_ros.cycle.horizon import Span, clock_horizon, first_plan_start, windows_in
from carruthers_ros.model.mission import MissionDates, MissionStateError

DAY = 86400
LEAD = 86400                       # config/nodes.yaml uplink_lead_s
CYCLE = 300.0                      # seconds for a planning cycle of a month, loaded machine
UTC = timezone.utc


def _dates():
    return MissionDates(datetime(2025, 9, 24, tzinfo=UTC), datetime(2025, 11, 10, tzinfo=UTC),
                        datetime(2027, 9, 24, tzinfo=UTC))


# -- the rules, fast ------------------------------------------------------------------------

@pytest.mark.unit
def test_the_clock_horizon_starts_at_midnight_of_the_day_that_contains_now():
    now = datetime(2026, 12, 24, 13, 7, 5, tzinfo=UTC)
    span = clock_horizon(now, 30, _dates())
    assert span == Span(datetime(2026, 12, 24, tzinfo=UTC), datetime(2027, 1, 23, tzinfo=UTC))
    assert span.start <= now < span.end
    # The boundary: 00:00 exactly is the new day, a second before it the old one.
    midnight = datetime(2026, 12, 25, tzinfo=UTC)
    assert clock_horizon(midnight, 30, _dates()).start == midnight
    assert clock_horizon(midnight - timedelta(seconds=1), 30, _dates()).start == \
        datetime(2026, 12, 24, tzinfo=UTC)
    # Another zone's time is the same instant.
    east = datetime(2026, 12, 25, 1, 0, tzinfo=timezone(timedelta(hours=3)))
    assert clock_horizon(east, 4, _dates()).start == datetime(2026, 12, 24, tzinfo=UTC)


@pytest.mark.unit
def test_a_now_outside_the_mission_is_a_clear_error():
    for now in (datetime(2025, 9, 23, 23, 59, tzinfo=UTC), datetime(2027, 9, 24, tzinfo=UTC),
                datetime(2031, 1, 1, tzinfo=UTC)):
        with pytest.raises(MissionStateError, match='outside the mission'):
            clock_horizon(now, 30, _dates())
    # Near the end the horizon stops at the mission's end; less than a day left is an error.
    assert clock_horizon(datetime(2027, 9, 10, tzinfo=UTC), 30, _dates()).end == \
        datetime(2027, 9, 24, tzinfo=UTC)
    with pytest.raises(MissionStateError, match='at least a day'):
        clock_horizon(datetime(2026, 1, 1, tzinfo=UTC), 0, _dates())


@pytest.mark.unit
def test_a_first_plan_starts_at_the_first_midnight_after_now_plus_the_lead():
    horizon = Span(datetime(2026, 12, 24, tzinfo=UTC), datetime(2027, 1, 23, tzinfo=UTC))
    noon = datetime(2026, 12, 24, 12, tzinfo=UTC)
    assert first_plan_start(horizon, noon, LEAD).start == datetime(2026, 12, 26, tzinfo=UTC)
    # now + lead exactly at 00:00: that midnight.
    assert first_plan_start(horizon, datetime(2026, 12, 24, tzinfo=UTC), LEAD).start == \
        datetime(2026, 12, 25, tzinfo=UTC)
    # Mission time long before the horizon (a simulated clock not started): all of it.
    assert first_plan_start(horizon, datetime(1970, 1, 1, tzinfo=UTC), LEAD) == horizon
    assert first_plan_start(horizon, None, LEAD) == horizon
    with pytest.raises(ValueError, match='leaves nothing of the horizon'):
        first_plan_start(horizon, datetime(2027, 1, 22, 1, tzinfo=UTC), LEAD)
    # A horizon wholly in the past (the paper's month on today's clock): a reproduction, whole.
    assert first_plan_start(horizon, datetime(2027, 2, 1, tzinfo=UTC), LEAD) == horizon
    # The span's blackouts: the part of each window inside it.
    assert windows_in(2 * DAY, [(-7200, 3600, 'a', 'gone'), (-1800, 3600, 'b', 'cut'),
                                (600, 60, 'c', 'kept'), (2 * DAY - 60, 600, 'd', 'end')]) == (
        (0, 1800, 'b', 'cut'), (600, 60, 'c', 'kept'), (2 * DAY - 60, 60, 'd', 'end'))


@pytest.mark.integration
@pytest.mark.slow
def test_a_simulated_clock_outside_the_mission_stops_the_constraint_node_with_the_reason(
        tmp_path):
    """With use_sim_time the horizon follows /clock: a date outside the mission exits 2."""
    rclpy = pytest.importorskip('rclpy')
    from rosgraph_msgs.msg import Clock
    env = ros_env()
    proc = node('constraint_input_node', 'horizon:=clock', 'use_sim_time:=true',
                'authentication:=false', 'clock_wait_s:=60.0', env=env)
    context = rclpy.Context()
    rclpy.init(context=context)
    clock_node = rclpy.create_node('wall_clock_test_clock', context=context)
    try:
        publisher = clock_node.create_publisher(Clock, '/clock', 10)
        msg = Clock()
        msg.clock.sec = int(datetime(2030, 6, 1, 12, tzinfo=UTC).timestamp())

        def exited():
            publisher.publish(msg)          # again until it exits: /clock is not latched
            return proc.poll() is not None
        wait_for(exited, 90, 'the constraint input node to exit', interval=0.2)
        out = proc.communicate(timeout=30)[0]
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        clock_node.destroy_node()
        rclpy.shutdown(context=context)
    assert proc.returncode == 2, out[-2000:]
    assert 'outside the mission' in out and '2030-06-01T12:00:00Z' in out, out[-2000:]
    assert 'Traceback' not in out, out[-3000:]


# -- the node set on the wall clock ---------------------------------------------------------

@pytest.fixture(scope='module')
def wall_clock(tmp_path_factory):
    rclpy = pytest.importorskip('rclpy')
    from carruthers_interfaces.msg import ConstraintSet, PlanningCycle
    from carruthers_ros.interfaces.qos import EVENTS, LATCHED
    from carruthers_ros.interfaces.topics import CONSTRAINT_SET, PLANNING_CYCLE
    from carruthers_ros.model.scenario import load_config
    from carruthers_ros.tools.operator_client import OperatorClient
    tmp = tmp_path_factory.mktemp('wall_clock')
    cfg = load_config()
    cfg['calibration_targets'] = ['moon']
    (tmp / 'scenario.yaml').write_text(yaml.safe_dump(cfg))
    keys, key = operator_keys(tmp / 'operator_keys.yaml', 'test-operator', 'flight', 'science',
                              teams={'mission_ops': ['flight'], 'science_ops': ['science']})
    params = tmp / 'test_nodes.yaml'
    params.write_text(yaml.safe_dump({
        # No horizon, start or end: config/nodes.yaml's default, the horizon of the clock.
        'constraint_input_node': {'ros__parameters': {
            'scenario_config': str(tmp / 'scenario.yaml'), 'operator_keys': str(keys)}},
        'scheduler_node': {'ros__parameters': {'planner': 'heuristic', 'variants': 1,
                                               'policy_dir': str(tmp / 'drl')}},
        'mission_ops_validator': {'ros__parameters': {'approver_keys': ''}},
        'audit_recorder_node': {'ros__parameters': {'directory': str(tmp / 'audit')}},
        'release_node': {'ros__parameters': {'operator_keys': str(keys),
                                             'uplink_dir': str(tmp / 'uplink')}}}))
    rclpy.init()
    client = OperatorClient('wall_clock_operator', operator_id='test-operator',
                            key=bytes.fromhex(key['test-operator']))
    seen = {'constraints': [], 'cycles': []}
    client.node.create_subscription(ConstraintSet, CONSTRAINT_SET,
                                    seen['constraints'].append, LATCHED)
    client.node.create_subscription(PlanningCycle, PLANNING_CYCLE, seen['cycles'].append, EVENTS)
    log = open(tmp / 'bringup.log', 'w')
    started_at = datetime.now(UTC)
    started = time.monotonic()
    proc = subprocess.Popen([sys.executable, '-m', 'carruthers_ros.nodes.bringup', '--ros-args',
                             '--params-file', str(params)], env=ros_env(), stdout=log,
                            stderr=subprocess.STDOUT, start_new_session=True, cwd=tmp)
    try:
        blackouts = client.current_blackouts(timeout=120)
        first = client.wait(lambda: proc.poll() is not None or next(
            (s for s in client.approved if s.blackout_revision == blackouts.revision), None),
            CYCLE, 'the first approved schedule')
        assert proc.poll() is None, (tmp / 'bringup.log').read_text()[-3000:]
        took = time.monotonic() - started
        print(f'bringup to the first approved schedule on the wall clock: {took:.1f} s')
        yield dict(client=client, seen=seen, first=first, started_at=started_at,
                   approved_at=datetime.now(UTC), log=tmp / 'bringup.log')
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


def _utc(t):
    return datetime.fromtimestamp(t.sec + t.nanosec * 1e-9, UTC)


@pytest.mark.slow
@pytest.mark.system
def test_bringup_plans_the_horizon_that_contains_now_and_nothing_before_now_plus_the_lead(
        wall_clock):
    seen, first = wall_clock['seen'], wall_clock['first']
    cs = wait_for(lambda: seen['constraints'] and seen['constraints'][-1], 30,
                  'the constraint set')
    now = datetime.now(UTC)
    start, end = _utc(cs.horizon_start), _utc(cs.horizon_end)
    assert start <= now < end, (start, now, end)
    assert start == wall_clock['started_at'].replace(hour=0, minute=0, second=0,
                                                     microsecond=0) or now.date() > \
        wall_clock['started_at'].date()           # a run across midnight: the day it began
    assert end - start == timedelta(days=30)
    from carruthers_interfaces.msg import Schedule
    assert first.feasibility == Schedule.FEASIBILITY_FEASIBLE and first.blocks
    # The first plan covers the horizon from the first 00:00 UTC after its now + 24 h.
    plan_start = _utc(first.horizon_start)
    assert _utc(first.horizon_end) == end
    assert plan_start.hour == plan_start.minute == plan_start.second == 0
    assert wall_clock['started_at'] + timedelta(seconds=LEAD) <= plan_start < \
        wall_clock['approved_at'] + timedelta(seconds=LEAD + DAY)
    earliest = min(_utc(b.start) for b in first.blocks)
    assert earliest >= plan_start and earliest >= wall_clock['approved_at'], earliest


@pytest.mark.slow
@pytest.mark.system
def test_a_replan_through_the_action_succeeds_on_the_wall_clock(wall_clock):
    from carruthers_interfaces.msg import Blackout, PlanningCycle
    client, seen, first = wall_clock['client'], wall_clock['seen'], wall_clock['first']
    window = Blackout(id='wall-clock-safe-mode', duration_s=2 * 3600, reason='safe mode')
    window.start.sec = first.horizon_start.sec + DAY + 6 * 3600
    update = client.make_update(add=[window], reason='a safe mode on the second planned day')
    sent = datetime.now(UTC)
    end, result = client.replan_result(client.send_replan(update), CYCLE)
    done = datetime.now(UTC)
    assert end == 'succeeded' and result.accepted and result.approved, (end, result.outcome)
    record = wait_for(lambda: next((c for c in seen['cycles']
                                    if c.planning_cycle_id == result.planning_cycle_id
                                    and c.event == PlanningCycle.EVENT_FINISHED), None),
                      30, 'the replan cycle record')
    # Mission time of the replan is now: the wall clock, inside the horizon.
    mission = _utc(record.mission_time)
    assert sent - timedelta(seconds=5) <= mission <= done, (sent, mission, done)
    assert _utc(record.horizon_start) <= mission < _utc(record.horizon_end)
    replanned = client.approved_for(result.revision, 60)
    assert replanned.horizon_start == first.horizon_start      # the same span, repaired
    assert min(_utc(b.start) for b in replanned.blocks) >= done
    assert window.id in {w.id for w in client.current_blackouts().windows}


@pytest.mark.slow
@pytest.mark.system
def test_the_node_set_log_has_no_traceback(wall_clock):
    text = wall_clock['log'].read_text()
    assert 'the horizon follows the clock' in text and 'Traceback' not in text, text[-3000:]


ROOT_CONFIG = ROOT / 'config' / 'nodes.yaml'


@pytest.mark.unit
def test_nodes_yaml_follows_the_clock_by_default():
    params = yaml.safe_load(ROOT_CONFIG.read_text())['constraint_input_node']['ros__parameters']
    assert params['horizon'] == 'clock' and params['horizon_days'] == 30
    assert not params['start_utc'] and not params['end_utc']
