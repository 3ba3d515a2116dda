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
"""Planning a horizon from the mission's history: week 1, advance, week 2 from that state.

Every heuristic plans week 2 around week 1's executed history (frozen, unchanged), starts
nothing before the planned horizon, and keeps the clocks the history carries (SCI-5's Earth
imaging, POWER-3's UTC days, POWER-4's block) in the builder's bookkeeping; each plan is
validator-clean in both readings. A scenario without history plans exactly as before.
"""

import dataclasses

import numpy as np
import pytest

from carruthers_ros.drl.env import ScheduleEnv
from carruthers_ros.model.blocks import CALIBRATION_SEQUENCE
from carruthers_ros.model.builder import KeptPlan, MaskTables, ScheduleBuilder
from carruthers_ros.model.cost import ScienceCost
from carruthers_ros.model.mission import (MissionState, _earth_since_calibration, advance,
                                          horizon_scenario, mission_cost)
from carruthers_ros.model.rules import DAY, HorizonStart
from carruthers_ros.model.scenario import load_scenario
from carruthers_ros.model.schedule import CHANNELS, schedule_of
from carruthers_ros.model.validator import validate_readings
from carruthers_ros.planners.cpsat import CpsatConfig, plan_cpsat
from carruthers_ros.planners.heuristics import RULES, HeuristicPlanner

pytestmark = pytest.mark.unit

# Week 1 is planned a day past the week (as the rolling chain plans each horizon): POWER-5's
# 24 h windows that start in the week are then judged inside its plan, and the history it
# leaves can meet them in week 2's scenario.
WEEK_1 = ('2025-11-10T00:00:00Z', '2025-11-17T00:00:00Z', '2025-11-18T00:00:00Z')
WEEK_2_END = '2025-11-25T00:00:00Z'
MAX_STARS = 40


class _Weeks(dict):
    """Per heuristic, planned on first use: (week-1 scenario, its plan, week-2 state,
    scenario, its plan)."""

    def __missing__(self, rule):
        state = MissionState.mission_start(WEEK_1[0])
        sc1 = horizon_scenario(state, WEEK_1[2], max_stars=MAX_STARS)
        r1 = HeuristicPlanner(sc1, rule, mission_cost(sc1, state)).plan(1)
        state2 = advance(state, sc1, r1.placements, WEEK_1[1])
        sc2 = horizon_scenario(state2, WEEK_2_END, max_stars=MAX_STARS)
        r2 = HeuristicPlanner(sc2, rule, mission_cost(sc2, state2)).plan(1)
        self[rule] = (sc1, r1, state2, sc2, r2)
        return self[rule]


@pytest.fixture(scope='module')
def weeks():
    return _Weeks()


def _replay(scenario, placements):
    """Replay placements in a fresh builder; return SCI-5 at each calibration and the budgets.

    SCI-5: (start s, min and max Earth imaging over the channels at its first image, the carry
    included). The builder executes the history itself.
    """
    builder = ScheduleBuilder(scenario)
    history = set(scenario.history)
    assert [(p.block, p.start) for p in builder.placements] == sorted(
        history, key=lambda p: p[1])
    cals = []
    for b, s in sorted((p for p in placements if p not in history), key=lambda p: p[1]):
        while builder.time < s:
            builder.wait(s // scenario.step - builder.cell)
        assert builder.time == s
        block = scenario.blocks[b]
        if block.kind == CALIBRATION_SEQUENCE:
            e = builder.earth_imaging(s + block.first_image_offset)
            cals.append((s, min(e.values()), max(e.values())))
        builder.execute(b)
    return builder, cals


@pytest.mark.slow
@pytest.mark.parametrize('rule', RULES)
def test_week_two_is_planned_around_week_one(weeks, rule):
    sc1, r1, state2, sc2, r2 = weeks[rule]
    # Week 1 starts the mission: no history, nothing carried, a clean plan in both readings.
    assert not sc1.history and sc1.plan_start_s == 0 and sc1.rules.start.is_mission_start
    assert r1.feasible, r1.report.violations[:5]
    assert validate_readings(r1.schedule, sc1.rules).ok
    # Week 2 replays week 1's last days as frozen history, unchanged, and starts nothing
    # new before the planned horizon.
    assert sc2.history and sc2.plan_start_s > 0
    placed = set(r2.placements)
    assert set(sc2.history) <= placed
    history_ids = [(sc2.blocks[b].block_id, s) for b, s in sc2.history]
    assert history_ids == [(b.block_id, int((b.start - sc2.t0).total_seconds()))
                           for b in state2.executed]
    new = [(b, s) for b, s in r2.placements if (b, s) not in set(sc2.history)]
    assert new and min(s for _, s in new) >= sc2.plan_start_s
    # Both readings of the validator pass it, the clocks carried into t0 counted.
    report = validate_readings(r2.schedule, sc2.rules)
    assert report.ok, report.violations[:5]
    assert r2.feasible


def _sci5_from_the_timeline(scenario, placements):
    """SCI-5 at each calibration after the history, counted as model/mission.py counts it.

    (start s, min and max over the channels of the Earth imaging, image to next event, since
    the last calibration or, before the first, since t0 plus the carry): the mission state's
    own arithmetic, which shares no code with the builder.
    """
    order = sorted(placements, key=lambda p: p[1])
    out = []
    for n, (b, s) in enumerate(order):
        block = scenario.blocks[b]
        if block.kind != CALIBRATION_SEQUENCE or s < scenario.plan_start_s:
            continue
        done = order[:n + 1]
        at = s + block.first_image_offset
        schedule = schedule_of(scenario, done)
        e = [_earth_since_calibration(scenario, schedule, done, c, at) for c in CHANNELS]
        out.append((s, min(e), max(e)))
    return out


@pytest.mark.slow
@pytest.mark.parametrize('rule', RULES)
def test_week_two_keeps_the_clocks_week_one_left(weeks, rule):
    _, _, state2, sc2, r2 = weeks[rule]
    start = sc2.rules.start
    assert start == dataclasses.replace(state2.start, day_offset_s=start.day_offset_s,
                                        regime3_block_offset_s=start.regime3_block_offset_s)
    carried = {c: start.earth_since_calibration(c) for c in CHANNELS}
    assert min(carried.values()) > 0                  # week 1 left Earth imaging to count
    tables = MaskTables(sc2)
    # UTC days: the planned horizon starts at 00:00 UTC, a day boundary of the tables.
    assert tables.day_start(tables.day_of(tables.plan_cell)) == tables.plan_cell
    assert tables.plan_cell * sc2.step == sc2.plan_start_s
    builder, cals = _replay(sc2, r2.placements)
    limits = sc2.rules.limits
    # SCI-5 at each calibration of week 2, the carry counted: within [21 h, 24 h].
    assert cals
    for s, lo, hi in cals:
        assert limits.earth_cal_min <= lo and hi <= limits.earth_cal_max, (s, lo, hi)
    assert [s for s, _, _ in cals] == [s for s, _, _ in _sci5_from_the_timeline(
        sc2, r2.placements)]
    for s, lo, hi in _sci5_from_the_timeline(sc2, r2.placements):
        assert limits.earth_cal_min <= lo and hi <= limits.earth_cal_max, (s, lo, hi)
    # POWER-3 / POWER-4 budgets with what was used before t0, and SCI-3 in every full UTC
    # day of the planned horizon.
    assert (builder.used2 <= builder.r2_max).all() and (builder.used3 <= builder.r3_max).all()
    assert builder.used3[0] >= -(-start.regime3_used_most() // sc2.step)
    full = [d for d in range(tables.n_day_slots)
            if tables.day_start(d) >= tables.plan_cell
            and tables.day_start(d + 1) <= tables.n_cells]
    assert len(full) == (sc2.horizon - sc2.plan_start_s) // DAY and set(full) <= builder.earth_days


def test_history_blocks_are_executed_first_and_never_dropped():
    """The builder runs the history whatever the mask says; the clock starts after it."""
    state = MissionState.mission_start(WEEK_1[0])
    sc1 = horizon_scenario(state, WEEK_1[2], max_stars=MAX_STARS)
    r1 = HeuristicPlanner(sc1, 'baseline').plan(1)
    state2 = advance(state, sc1, r1.placements, WEEK_1[1])
    sc2 = horizon_scenario(state2, WEEK_2_END, max_stars=MAX_STARS)
    builder = ScheduleBuilder(sc2)
    assert [(p.block, p.start) for p in builder.placements] == list(sc2.history)
    assert builder.time >= sc2.plan_start_s
    # The Earth imaging carried into t0 counts (SCI-5's clock), up to a calibration.
    if not any(sc2.blocks[b].kind == CALIBRATION_SEQUENCE for b, _ in sc2.history):
        imaging = builder.earth_imaging()
        assert all(imaging[c] >= sc2.rules.start.earth_since_calibration(c) > 0
                   for c in CHANNELS)
    # A replan's copies of the history are the history, not approved blocks to judge.
    kept = KeptPlan(tuple(sc2.history), freeze_s=0)
    replan = ScheduleBuilder(sc2, kept=kept)
    assert [(p.block, p.start) for p in replan.placements] == list(sc2.history)
    assert not replan.dropped and replan.freeze_cell * sc2.step >= sc2.plan_start_s
    # An approved block before the planned horizon that is not in the history never ran.
    cal = MaskTables(sc2).cal_block
    stale = (cal, sc2.plan_start_s - 600)
    replan = ScheduleBuilder(sc2, kept=KeptPlan(tuple(sc2.history) + (stale,)))
    assert [(d.block, d.start, d.frozen) for d in replan.dropped] == [stale + (True,)]
    assert 'before the planned horizon' in replan.dropped[0].reason
    # A heuristic repair never gives the history up.
    result = HeuristicPlanner(sc2, 'baseline').repair(kept)
    assert set(sc2.history) <= set(result.placements)
    assert min(s for p in result.placements if p not in set(sc2.history)
               for s in [p[1]]) >= sc2.plan_start_s


@pytest.mark.slow
def test_an_episode_on_a_scenario_with_history_starts_after_it(weeks):
    _, _, state2, sc2, _ = weeks['baseline']
    env = ScheduleEnv(scenario=sc2, tables=MaskTables(sc2), cost=mission_cost(sc2, state2))
    obs, info = env.reset(seed=0)
    assert env.builder.time >= sc2.plan_start_s
    assert set(sc2.history) <= {(p.block, p.start) for p in env.builder.placements}
    rng = np.random.default_rng(0)
    done = False
    for _ in range(400):
        allowed = np.flatnonzero(env.action_masks())
        obs, reward, done, _, info = env.step(int(rng.choice(allowed)))
        assert np.isfinite(reward) and np.isfinite(obs).all()
        if done:
            break
    new = [p for p in env.builder.placements if (p.block, p.start) not in set(sc2.history)]
    assert new and min(p.start for p in new) >= sc2.plan_start_s


@pytest.mark.slow
def test_cpsat_plans_week_two_around_the_history(weeks):
    """CP-SAT on a scenario with history: the repair model with the history frozen."""
    _, _, state2, sc2, _ = weeks['baseline']
    result = plan_cpsat(sc2, mission_cost(sc2, state2), time_limit_s=10,
                        config=CpsatConfig(repair_heuristic='baseline'))
    assert any('mission history' in n and 'frozen kept blocks' in n for n in result.notes)
    history = set(sc2.history)
    assert history <= set(result.placements)
    new = [(b, s) for b, s in result.placements if (b, s) not in history]
    assert new and min(s for _, s in new) >= sc2.plan_start_s
    # Its verdict is the validator's (never a silent wrong one): clean, in both readings,
    # and SCI-5 holds with the carry counted, as the mission state counts it.
    assert result.report == validate_readings(result.schedule, sc2.rules)
    assert result.feasible, result.report.violations[:5]
    limits = sc2.rules.limits
    cals = _sci5_from_the_timeline(sc2, result.placements)
    assert cals
    for s, lo, hi in cals:
        assert limits.earth_cal_min <= lo and hi <= limits.earth_cal_max, (s, lo, hi)


@pytest.mark.slow
def test_a_scenario_without_history_plans_as_before():
    """The first week of the paper's month through MissionState plans exactly as the plain
    scenario (a week: the A-optimal rule on the month takes 10 s a plan here)."""
    plain = load_scenario(start_utc='2025-11-10T00:00:00Z', end_utc='2025-11-17T00:00:00Z')
    state = MissionState.mission_start(plain.t0)
    mission = horizon_scenario(state, plain.t_end)
    assert not mission.history and mission.plan_start_s == 0
    assert mission.rules.start == plain.rules.start == HorizonStart()
    cost = ScienceCost(plain.instrument, plain.stars, seed=0)
    a = HeuristicPlanner(plain, 'a_optimal', cost).plan_variant(0)
    b = HeuristicPlanner(mission, 'a_optimal', cost).plan_variant(0)
    assert a.placements == b.placements and a.feasible == b.feasible
