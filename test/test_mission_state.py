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
"""The mission state carried from one horizon to the next (model/mission.py)."""

import dataclasses
import json
from datetime import timedelta

import pytest

from carruthers_ros.model.blackouts import parse_utc
from carruthers_ros.model.blocks import CALIBRATION_TARGET, STAR
from carruthers_ros.model.cost import ScienceCost
from carruthers_ros.model.mission import (ExecutedBlock, MissionState, MissionStateError,
                                          advance, horizon_scenario, load_dates, mission_cost)
from carruthers_ros.model.scenario import load_scenario
from carruthers_ros.planners.heuristics import HeuristicPlanner

pytestmark = pytest.mark.unit

WEEK1 = '2025-11-10T00:00:00Z'
WEEK2 = '2025-11-17T00:00:00Z'
WEEK3 = '2025-11-24T00:00:00Z'


@pytest.fixture(scope='module')
def week1():
    state = MissionState.mission_start(WEEK1)
    scenario = horizon_scenario(state, WEEK2)
    result = HeuristicPlanner(scenario, 'baseline').plan(1)
    return state, scenario, result, advance(state, scenario, result.placements, WEEK2)


def test_the_first_horizon_of_the_mission_is_the_scenario_of_its_dates():
    state = MissionState.mission_start('2025-11-10T00:00:00Z')
    first = horizon_scenario(state, '2025-12-10T00:00:00Z', max_stars=20)
    named = load_scenario('one_month', max_stars=20)
    assert first.fingerprint() == named.fingerprint()
    assert first.name == named.name and first.history == () and first.plan_start_s == 0
    assert first.rules.start.is_mission_start


def test_the_state_holds_the_last_days_as_history_and_the_rest_as_clocks(week1):
    state, scenario, result, after = week1
    dates = load_dates()
    assert after.at == parse_utc(WEEK2)
    assert after.at - after.history_start >= timedelta(days=dates.history_days)
    h = int((after.history_start - scenario.t0).total_seconds())
    # No executed block straddles the history start; the history is every block after it.
    assert not any(s < h < s + scenario.blocks[b].duration for b, s in result.placements)
    assert [x.block_id for x in after.executed] == [
        scenario.blocks[b].block_id for b, s in sorted(result.placements, key=lambda p: p[1])
        if s >= h]
    # Star seconds are conserved: before the history in star_data, the rest replayed.
    blocked = {(c.name, c.blocked_filter.name) for c in scenario.instrument.channels}
    total = sum(i.duration for i in result.schedule.images if i.target.startswith('star:')
                and (i.channel, i.filter) not in blocked)
    replayed = sum(i.duration for b, s in result.placements if s >= h
                   for i in scenario.blocks[b].place(s) if i.target.startswith('star:')
                   and (i.channel, i.filter) not in blocked)
    assert sum(d.seconds for d in after.star_data) + replayed == total
    done = {scenario.blocks[b].block_id for b, s in result.placements
            if scenario.blocks[b].kind == CALIBRATION_TARGET}
    assert set(after.sci4_done) == done
    assert after.start.day_offset_s == (after.history_start.hour * 3600
                                        + after.history_start.minute * 60
                                        + after.history_start.second)
    assert after.start.regime3_block_offset_s == int(
        (after.history_start - dates.epoch).total_seconds()) % (28 * 86400)


def test_the_state_survives_json_and_refuses_malformed_or_contradictory_input(week1):
    after = week1[3]
    again = MissionState.from_json(json.loads(json.dumps(after.to_json())))
    assert again == after
    broken = after.to_json()
    del broken['start']
    with pytest.raises(MissionStateError, match='malformed'):
        MissionState.from_json(broken)
    late = after.to_json()
    late['executed'][0]['start'] = '2025-11-18T00:00:00'
    with pytest.raises(MissionStateError, match='outside its history'):
        MissionState.from_json(late)


def test_the_next_horizon_replays_the_history_and_drops_done_calibrations(week1):
    _, _, _, after = week1
    nxt = horizon_scenario(after, WEEK3)
    assert nxt.t0 == after.history_start and nxt.plan_start == after.at
    assert [nxt.blocks[b].block_id for b, _ in nxt.history] == [
        x.block_id for x in after.executed]
    due = {s.name for s in nxt.rules.calibration_sequences}
    assert not due & set(after.start.calibrations_done)
    assert {s.name for s in nxt.rules.calibration_done_sequences} == set(
        after.start.calibrations_done)
    assert all(nxt.blocks[b].kind != CALIBRATION_TARGET
               or nxt.blocks[b].block_id not in after.start.calibrations_done
               for b in range(len(nxt.blocks)))


@pytest.mark.slow
def test_a_history_that_contradicts_the_scenario_is_refused(week1):
    after = week1[3]
    unknown = dataclasses.replace(after, executed=after.executed + (
        ExecutedBlock('star:HIP0', after.at - timedelta(hours=1)),))
    with pytest.raises(MissionStateError, match='not an activity block'):
        horizon_scenario(unknown, WEEK3)
    first = after.executed[0]
    overlapping = dataclasses.replace(after, executed=(first, ExecutedBlock(
        first.block_id, first.start + timedelta(seconds=30))) + after.executed[1:])
    with pytest.raises(MissionStateError, match='starts inside'):
        horizon_scenario(overlapping, WEEK3)
    off_grid = dataclasses.replace(after, executed=(ExecutedBlock(
        first.block_id, first.start + timedelta(seconds=7)),) + after.executed[1:])
    with pytest.raises(MissionStateError, match='grid'):
        horizon_scenario(off_grid, WEEK3)


@pytest.mark.parametrize('start, end, why', [
    ('2025-09-01T00:00:00Z', '2025-10-01T00:00:00Z', 'outside the mission'),
    ('2027-09-01T00:00:00Z', '2027-10-01T00:00:00Z', 'outside the mission'),
    ('2026-02-01T00:00:00Z', '2026-02-01T12:00:00Z', 'shorter than a day'),
    ('2026-02-01T06:00:00Z', '2026-03-01T00:00:00Z', '00:00 UTC'),
])
def test_a_horizon_outside_the_mission_or_too_short_is_refused(start, end, why):
    with pytest.raises(MissionStateError, match=why):
        horizon_scenario(MissionState.mission_start(start), end)


def test_the_mission_cost_counts_the_earlier_star_data(week1):
    _, scenario, result, after = week1
    nxt = horizon_scenario(after, WEEK3, max_stars=40)
    cost = mission_cost(nxt, after, seed=3)
    stars = {s.target: s for s in list(scenario.stars) + list(nxt.stars)}
    plain = ScienceCost(nxt.instrument, list(stars.values()), seed=3)
    earlier = after.star_observations()
    assert cost.J({}) == pytest.approx(plain.J(earlier))
    assert cost.J({}) < plain.J({})
    assert any(b.kind == STAR for b in nxt.blocks)
