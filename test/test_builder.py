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
"""The dynamic action mask against the independent validator.

A schedule the mask allowed and the validator rejects (on INST/POWER) is a bug in
one of them; these policies are chosen to push the mask's limits.
"""

import numpy as np
import pytest

from carruthers_ros.model.builder import MaskTables, ScheduleBuilder, _diff
from carruthers_ros.model.validator import MISSION, PAPER, validate

pytestmark = pytest.mark.unit

HARD = tuple(f'INST-{k}' for k in range(1, 9)) + tuple(f'POWER-{k}' for k in range(1, 7))


@pytest.fixture(scope='module')
def tables(small_scenario):
    return MaskTables(small_scenario)


def run(builder, choose, rng):
    while True:
        builder.skip_to_opportunity()
        if builder.done:
            return builder
        mask = builder.mask()
        b = choose(builder, mask, rng)
        if b is None:
            builder.wait(int(rng.integers(1, 40)))
        else:
            builder.execute(b)


def random_policy(builder, mask, rng):
    if mask.any() and rng.random() < 0.7:
        return int(rng.choice(np.flatnonzero(mask)))
    return None


def power_hungry_policy(builder, mask, rng):
    """Always the allowed block with the most Regime-2/3 pointing: budgets are hit first."""
    t = builder.tables
    ok = np.flatnonzero(mask)
    if not len(ok):
        return None
    c = builder.cell
    rows, s, e = t.target_index[ok], c + t.first[ok], c + t.end[ok] + t.tail
    hungry = _diff(t.cum[2], rows, s, e) + 2 * _diff(t.cum[3], rows, s, e)
    return int(ok[np.argmax(hungry + rng.random(len(ok)))])


@pytest.mark.parametrize('policy', [random_policy, power_hungry_policy])
@pytest.mark.parametrize('seed', [0, 1, 2])
def test_mask_made_schedules_pass_the_validator(small_scenario, tables, policy, seed):
    builder = run(ScheduleBuilder(small_scenario, tables), policy, np.random.default_rng(seed))
    assert len(builder.placements) > 10
    report = validate(builder.schedule(), small_scenario.rules, checks=HARD)
    assert report.ok, report.summary()


def test_the_mask_is_not_vacuous(small_scenario, tables):
    # The power-hungry policy must meet the dynamic limits: blocks the static tables allow
    # get masked by POWER-2..5 state at some point.
    builder = ScheduleBuilder(small_scenario, tables)
    rng = np.random.default_rng(0)
    dynamic_masked = 0
    while True:
        builder.skip_to_opportunity()
        if builder.done:
            break
        mask = builder.mask()
        dynamic_masked += int((tables.static_ok[builder.cell] & ~mask).sum())
        b = power_hungry_policy(builder, mask, rng)
        builder.wait() if b is None else builder.execute(b)
    assert dynamic_masked > 0


def test_executing_a_masked_block_is_refused(small_scenario, tables):
    builder = ScheduleBuilder(small_scenario, tables)
    builder.skip_to_opportunity()
    masked = np.flatnonzero(~builder.mask())
    assert len(masked)
    with pytest.raises(ValueError, match='masked'):
        builder.execute(int(masked[0]))


def test_sci4_blocks_run_once(small_scenario, tables):
    builder = ScheduleBuilder(small_scenario, tables)
    sci4 = np.flatnonzero(tables.is_sci4)
    while not builder.done:
        builder.skip_to_opportunity()
        if builder.done:
            break
        mask = builder.mask()
        ok = [b for b in sci4 if mask[b]]
        if ok:
            builder.execute(ok[0])
        else:
            builder.wait(10)
    assert builder.executed[sci4].max() <= 1
    assert builder.executed[sci4].sum() > 0


def idling_power_hungry_policy(builder, mask, rng):
    """The power-hungry choice, but half the time idle instead, as long as idling is free.

    With ``hold_to_next_event`` idling on a star outside Regime 1 past its charge is not
    free (`idle_holds_star`): then a block ends the hold, as the environment's mask makes
    the policy do.
    """
    if not mask.any() or (rng.random() < 0.5 and not builder.idle_holds_star()):
        return None
    return power_hungry_policy(builder, mask, rng)


def run_idling(builder, rng):
    while True:
        builder.skip_to_opportunity()
        if builder.done:
            return builder
        b = idling_power_hungry_policy(builder, builder.mask(), rng)
        if b is not None:
            builder.execute(b)
            continue
        for _ in range(int(rng.integers(1, 120))):        # up to an hour, a cell at a time
            builder.wait(1)
            if builder.done or builder.idle_holds_star():
                break


def assert_idling_plan_keeps_both_readings(builder, scenario):
    assert len(builder.placements) > 20
    for reading in (MISSION, PAPER):
        report = validate(builder.schedule(), scenario.rules, checks=HARD, readings=reading)
        assert report.ok, (reading, report.summary())


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_held_pointing_in_the_mask_keeps_the_papers_reading(small_scenario, tables, seed):
    # Idle spells after stars hold their pointing to the next image in the paper's reading
    # (no 600 s cap): with hold_to_next_event the mask charges them, in both readings.
    builder = run_idling(ScheduleBuilder(small_scenario, tables, hold_to_next_event=True),
                         np.random.default_rng(seed))
    assert_idling_plan_keeps_both_readings(builder, small_scenario)


def test_without_the_held_pointing_idling_breaks_the_papers_reading(small_scenario, tables):
    # The same policy with the mission reading's 600 s tail only: the mission reading holds,
    # the paper's does not (what the option is for).
    broken = []
    for seed in (0, 1, 2):
        builder = run_idling(ScheduleBuilder(small_scenario, tables),
                             np.random.default_rng(seed))
        sched = builder.schedule()
        assert validate(sched, small_scenario.rules, checks=HARD, readings=MISSION).ok
        broken.append(not validate(sched, small_scenario.rules, checks=HARD,
                                   readings=PAPER).ok)
    assert all(broken)


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_a_replans_mask_keeps_the_papers_reading_around_idle_time(small_scenario, tables, seed):
    # A repair leaves idle time that a plan from scratch does not, and its mask is not the
    # held-pointing one: it charges a block's target held until the next event when that
    # event comes, and checks the hold it may cause (POWER-3/4/6), and restarts a POWER-5
    # stretch only at an event. The idling policy that breaks the paper's reading above
    # keeps both readings here.
    from carruthers_ros.model.builder import KeptPlan
    builder = run_idling(ScheduleBuilder(small_scenario, tables, kept=KeptPlan(())),
                         np.random.default_rng(seed))
    assert_idling_plan_keeps_both_readings(builder, small_scenario)


def test_a_star_the_horizon_end_leaves_no_room_after_is_charged_to_it(small_scenario, tables):
    # No Earth sequence fits after it: the paper's reading holds the star to the end.
    t = tables
    star = next(b for b in range(t.n_blocks) if not t.is_earth_target[b])
    earth_len = int(t.end[t.earth_block])
    start = t.n_cells - int(t.end[star]) - earth_len // 2
    assert int(t.held_span_end(start, star)) == t.n_cells
    assert int(t.held_span_end(start, t.earth_block)) == start + earth_len + t.tail
    early = int(np.flatnonzero(t.static_ok[:, t.earth_block])[0])
    # Where an Earth sequence can start right after the star, the 600 s tail is all.
    ends = t.hold_ends()
    assert ends[early] == early


def test_an_image_before_the_charged_end_hands_the_hold_back(small_scenario, tables):
    # A forced hold is charged when its star is placed (to where an Earth sequence could
    # start); a block whose first image comes sooner takes back exactly the Regime-2/3 cells
    # of the hold it cut off, and is charged its own span.
    builder = ScheduleBuilder(small_scenario, tables, hold_to_next_event=True)
    t = tables
    rng = np.random.default_rng(3)

    def cells(row, a, e):
        row, a, e = np.array([row]), np.array([a]), np.array([e])
        return int(_diff(t.cum[2], row, a, e)[0] + _diff(t.cum[3], row, a, e)[0])

    while not builder.done:
        builder.skip_to_opportunity()
        if builder.done:
            break
        mask = builder.mask()
        c = builder.cell
        soon = [b for b in np.flatnonzero(mask) if c + t.first[b] < builder.charged_until]
        if builder.hold_row is not None and soon:
            b = int(soon[0])
            cut = max(c + t.first[b], builder.hold_tail_end)
            back = cells(builder.hold_row, cut, builder.charged_until)
            own = cells(t.target_index[b], c + t.first[b], int(t.held_span_end(c, b)))
            if back:
                used = int(builder.used2.sum() + builder.used3.sum())
                builder.execute(b)
                assert int(builder.used2.sum() + builder.used3.sum()) - used == own - back
                return
        b = power_hungry_policy(builder, mask, rng)
        builder.wait() if b is None else builder.execute(b)
    pytest.fail('no forced hold cut short by a block in this scenario')


def test_a_replan_keeps_the_mission_readings_mask(small_scenario, tables):
    # With kept blocks the held-pointing mode is not in the mask (docs/drl/env.md): it
    # charges no hold as it passes; the repair's own look-ahead does (the test above).
    from carruthers_ros.model.builder import KeptPlan
    builder = ScheduleBuilder(small_scenario, tables, kept=KeptPlan(()),
                              hold_to_next_event=True)
    rng = np.random.default_rng(0)
    while not builder.done:
        builder.skip_to_opportunity()
        if builder.done:
            break
        b = idling_power_hungry_policy(builder, builder.mask(), rng)
        builder.wait(int(rng.integers(1, 120))) if b is None else builder.execute(b)
    assert builder.charged_until == 0 and builder.hold_row is None
