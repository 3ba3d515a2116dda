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
"""The validator on a horizon that starts from the mission's history (rules.start).

SCI-5's Earth-imaging clock, POWER-3's UTC day and POWER-4's 4-week block carried into t0,
SCI-3's partial first day, and the SCI-4 sequences done before t0. The small schedules are
those of test/test_validator.py (its rules and helpers); the last tests use the real model:
a week planned from the mission start, advanced, and the next week's scenario judged on its
replayed history alone and against the stitched timeline.
"""

import dataclasses
from datetime import timedelta
import hashlib

import pytest

from carruthers_ros.model.rules import (DAY, HOUR, HorizonStart, ImageTemplate, Limits,
                                        StaticSequence)
from carruthers_ros.model.validator import ScheduleError, validate, validate_readings
from test_validator import (  # noqa: I100
    _seq2, assert_clean, assert_only, both, EARTH_SEQ2, img, make_rules, MOON_SEQ, run_on,
    sched)

pytestmark = pytest.mark.unit

H12 = 12 * HOUR


def started(rules, calibration_done_sequences=None, **start):
    """``rules`` judged from a history: HorizonStart(**start) at t0."""
    extra = {}
    if calibration_done_sequences is not None:
        extra['calibration_done_sequences'] = tuple(calibration_done_sequences)
    return dataclasses.replace(rules, start=HorizonStart(**start), **extra)


# ------------------------------------------------------------------------------ SCI-5


def _sci5_first(x):
    """Earth from 0, the calibration at x, Earth again after a slew (test_validator's)."""
    return sched(both(0, 600) + both(x, 600, 'blocked', 'cal:lamp') + both(x + 1200, 600))


def test_sci5_carried_earth_imaging_breaks_24h_before_the_first_calibration():
    # 21 h of Earth imaging before the calibration is fine from t0; with 5 h carried from
    # before t0 it is 26 h since the last calibration.
    rules = make_rules(30 * HOUR)
    assert_clean(validate(_sci5_first(21 * HOUR), rules))
    assert_clean(validate(_sci5_first(21 * HOUR), started(
        rules, earth_since_calibration_s=(('NFI', 3 * HOUR), ('WFI', 3 * HOUR)))))  # 24 h
    vs = assert_only(validate(_sci5_first(21 * HOUR), started(
        rules, earth_since_calibration_s=(('NFI', 5 * HOUR), ('WFI', 5 * HOUR)))),
        'SCI-5', 2 * HOUR, count=2)
    assert {v.time for v in vs} == {0}
    assert all('since the last calibration before t0' in v.message for v in vs)
    # per channel: the carry is only NFI's
    (v,) = assert_only(validate(_sci5_first(21 * HOUR), started(
        rules, earth_since_calibration_s=(('NFI', 3 * HOUR + 30),))), 'SCI-5', 30)
    assert v.message.startswith('NFI')


def test_sci5_the_21h_lower_bound_applies_to_the_sum():
    rules = make_rules(30 * HOUR)
    assert_only(validate(_sci5_first(17 * HOUR), rules), 'SCI-5', 4 * HOUR, count=2)
    carried = (('NFI', 4 * HOUR), ('WFI', 4 * HOUR))
    assert_clean(validate(_sci5_first(17 * HOUR), started(
        rules, earth_since_calibration_s=carried)))
    vs = assert_only(validate(_sci5_first(17 * HOUR - 30), started(
        rules, earth_since_calibration_s=carried)), 'SCI-5', 30, count=2)
    assert all('only' in v.message and 'before t0' in v.message for v in vs)


def test_sci5_carry_counts_when_no_calibration_follows():
    # test_validator's 24 h exactly to t_f; the carry alone makes it too much.
    rules = make_rules(26 * HOUR)
    assert_clean(validate(sched(both(7200, 600)), rules))
    assert_only(validate(sched(both(7200, 600)), started(
        rules, earth_since_calibration_s=(('NFI', 30),))), 'SCI-5', 30, count=1)
    # the carry is the first gap's only: after a calibration the clock starts again. 20 h
    # carried + 4 h before the calibration, then exactly 24 h from 4h20m to t_f.
    rules = make_rules(28 * HOUR + 1200)
    carried = (('NFI', 20 * HOUR), ('WFI', 20 * HOUR))
    assert_clean(validate(_sci5_first(4 * HOUR), started(
        rules, earth_since_calibration_s=carried)))
    assert_only(validate(_sci5_first(4 * HOUR), rules), 'SCI-5', 17 * HOUR, count=2)


# ------------------------------------------------------------------------------ POWER-3/4


def test_power4_carried_regime3_use_counts_in_the_first_block():
    # 3000 s of star:C and its 600 s hold: 1 h of regime 3 in block 0.
    rules = make_rules(H12)
    s = sched(run_on(0, 3000, 'star:C', ('NFI',)))
    assert_clean(validate(s, rules))
    used = [('mission', 'NFI', 11 * HOUR), ('paper', 'NFI', 11 * HOUR)]
    assert_clean(validate(s, started(rules, regime3_used_s=tuple(used))))           # 12 h
    near = tuple((r, c, v + 30) for r, c, v in used)
    (v,) = assert_only(validate(s, started(rules, regime3_used_s=near)), 'POWER-4', 30)
    assert v.time == 0 and v.images == (0,) and 'used before t0' in v.message
    # t0 half an hour before its block ends: only 1800 s of the star lies in block 0
    off = 28 * DAY - 1800
    assert_clean(validate(s, started(rules, regime3_used_s=near, regime3_block_offset_s=off)))
    lim = Limits().regime3_per_period
    # the carry alone is too much even with no regime-3 pointing in the horizon
    (v,) = assert_only(validate(sched([]), started(
        rules, regime3_used_s=(('mission', 'WFI', lim + 60),))), 'POWER-4', 60)
    assert v.images == () and v.message.startswith('WFI')


def test_power4_carried_use_is_per_reading():
    rules = make_rules(H12)
    s = sched(run_on(0, 3000, 'star:C', ('NFI',)))
    paper_only = started(rules, regime3_used_s=(('paper', 'NFI', 11 * HOUR + 30),))
    assert_clean(validate(s, paper_only))
    rep = validate_readings(s, paper_only)
    assert rep.passed == ('mission',) and rep.constraints == ('POWER-4',)


def test_power3_carried_regime2_use_and_the_utc_day():
    # star:B 0 .. 28200 s on NFI + its hold: 8 h of regime 2 from t0.
    rules = make_rules(H12)
    s = sched(run_on(0, 28200, 'star:B', ('NFI',)))
    assert_clean(validate(s, rules))
    carry = (('mission', 'NFI', 4 * HOUR + 30),)
    (v,) = assert_only(validate(s, started(rules, regime2_used_s=carry)), 'POWER-3',
                       4 * HOUR + 30)
    assert v.images == tuple(range(8))
    # t0 is 20 h into its UTC day (which had its Earth sequence): the day ends at 4 h, and
    # the star's images from 4 h on are in day 1. Day 0 holds 4 h + 4 h 0 min 30 s.
    day = started(rules, regime2_used_s=carry, day_offset_s=20 * HOUR,
                  earth_sequence_today=True)
    (v,) = assert_only(validate(s, day), 'POWER-3', 30)
    assert v.images == (0, 1, 2, 3) and v.time == 0 and '[0, 14400)' in v.message
    assert 'used before t0' in v.message
    # without the carry, day 1 [4 h, 12 h) alone holds 4 h: fine
    assert_clean(validate(s, started(rules, day_offset_s=20 * HOUR,
                                     earth_sequence_today=True)))


def _power3_two_stretches(tail):
    """26 h: star:B 2 h .. 6 h (with its hold), an Earth sequence at 10 h, star:B again from
    16 h for 4 h + tail (with its hold)."""
    return sched(run_on(2 * HOUR, 4 * HOUR - 600, 'star:B') + both(10 * HOUR, 600)
                 + run_on(16 * HOUR, 4 * HOUR - 600 + tail, 'star:B'))


def test_power3_day_offset_moves_images_into_another_day():
    rules = make_rules(26 * HOUR)
    assert_clean(validate(_power3_two_stretches(0), rules))               # 8 h in day 0
    assert_only(validate(_power3_two_stretches(30), rules), 'POWER-3', 30, count=2)
    # t0 at 08:00 UTC: the day ends at 16 h, so the second stretch is in day 1
    utc = started(rules, day_offset_s=8 * HOUR)
    assert_clean(validate(_power3_two_stretches(30), utc))
    assert_clean(validate(_power3_two_stretches(4 * HOUR), utc))          # 8 h in day 1
    vs = assert_only(validate(_power3_two_stretches(4 * HOUR + 30), utc), 'POWER-3', 30,
                     count=2)
    assert {v.time for v in vs} == {16 * HOUR}
    assert all('day 1 [57600, 93600)' in v.message for v in vs)


# ------------------------------------------------------------------------------ SCI-3


def _earth_day(t, seq=None):
    """An Earth sequence at t, then a regime-1 star that ends its Earth pointing (SCI-5)."""
    ims = _seq2(t) if seq else both(t, 600)
    end = t + (1230 if seq else 600)
    return ims + both(end + 600, 600, 'blocked', 'star:A')


def test_sci3_partial_first_day_needs_its_earth_sequence():
    # t0 at 06:00 UTC: day 0 is [0, 18 h); day 1 [18 h, 42 h) is a partial last day.
    rules = make_rules(30 * HOUR)
    s = sched(_earth_day(20 * HOUR))
    assert_clean(validate(s, rules))                    # from t0 day 0 is [0, 24 h)
    utc = started(rules, day_offset_s=6 * HOUR)
    (v,) = assert_only(validate(s, utc), 'SCI-3', 1)
    assert v.time == 0 and '[0, 64800)' in v.message and 'partial' in v.message
    assert_clean(validate(s, started(rules, day_offset_s=6 * HOUR, earth_sequence_today=True)))
    assert_clean(validate(sched(_earth_day(10 * HOUR) + _earth_day(20 * HOUR)), utc))


def test_sci3_partial_first_day_ends_at_utc_midnight():
    rules = make_rules(30 * HOUR, earth_sequence=EARTH_SEQ2)
    utc = started(rules, day_offset_s=6 * HOUR)
    assert_clean(validate(sched(_earth_day(18 * HOUR - 1230, seq=True)), utc))
    (v,) = assert_only(validate(sched(_earth_day(18 * HOUR - 1229, seq=True)), utc),
                       'SCI-3', 1)
    assert 'does not end inside the day' in v.message


def test_sci3_full_days_are_utc_days():
    # t0 at 22:00 UTC, two days: day 0 [0, 2 h), day 1 [2 h, 26 h), day 2 [26 h, 48 h) partial.
    rules = make_rules(2 * DAY)
    utc = started(rules, day_offset_s=22 * HOUR, earth_sequence_today=True)
    assert_clean(validate(sched(_earth_day(25 * HOUR)), utc))
    # 1 h is in day 0, which had its sequence: day 1 has none
    (v,) = assert_only(validate(sched(_earth_day(HOUR)), utc), 'SCI-3', 1)
    assert v.time == 2 * HOUR and 'day 1 [7200, 93600)' in v.message
    # from t0 the same schedules are judged on days [0, 24 h) and [24 h, 48 h)
    assert_clean(validate(sched(_earth_day(HOUR) + _earth_day(30 * HOUR)), rules))
    assert_only(validate(sched(_earth_day(25 * HOUR)), rules), 'SCI-3', 1)


# ------------------------------------------------------------------------------ SCI-4


def test_sci4_a_sequence_done_before_t0_is_refused():
    rules = make_rules(H12, calibration_sequences=())
    done = started(rules, calibration_done_sequences=(MOON_SEQ,),
                   calibrations_done=(MOON_SEQ.name,))
    assert_clean(validate(sched([]), done))             # never due again
    assert_clean(validate(sched(both(0, 600, target='cal:moon')), rules))
    (v,) = assert_only(validate(sched(both(3600, 600, target='cal:moon')), done), 'SCI-4', 1)
    assert v.time == 3600 and len(v.images) == 2 and 'done earlier in the mission' in v.message
    twice = sched(both(0, 600, target='cal:moon') + both(3600, 600, target='cal:moon'))
    (v,) = assert_only(validate(twice, done), 'SCI-4', 2)
    assert v.time == 0 and len(v.images) == 4
    # half a sequence is no occurrence
    assert_clean(validate(sched([img(0, 600, target='cal:moon')]), done))
    # still due and done are judged side by side
    both_kinds = started(make_rules(H12, calibration_sequences=(MOON_SEQ,)),
                         calibration_done_sequences=(dataclasses.replace(
                             MOON_SEQ, name='lamp', target='cal:lamp'),))
    rep = validate(sched(both(0, 600, target='cal:moon') + both(3600, 600, target='cal:lamp')),
                   both_kinds)
    (v,) = assert_only(rep, 'SCI-4', 1)
    assert "'lamp'" in v.message and v.time == 3600


def test_sci4_done_sequence_on_a_target_the_table_left_out():
    gone = StaticSequence('cal:gone', 'cal:gone', (ImageTemplate(0, 600, 'NFI', 'open'),))
    done = started(make_rules(H12), calibration_done_sequences=(gone,))
    assert_clean(validate(sched(both(0, 600)), done))
    with pytest.raises(ScheduleError, match='unknown target'):
        validate(sched([img(0, 600, target='cal:gone')]), done)
    bad = dataclasses.replace(gone, images=(ImageTemplate(0, 600, 'XUV', 'open'),))
    with pytest.raises(ScheduleError, match='unknown channel'):
        validate(sched([]), started(make_rules(H12), calibration_done_sequences=(bad,)))


@pytest.mark.parametrize('start,match', [
    (dict(day_offset_s=DAY), 'day_offset_s'),
    (dict(day_offset_s=-30), 'day_offset_s'),
    (dict(regime3_block_offset_s=28 * DAY), 'regime3_block_offset_s'),
    (dict(regime2_used_s=(('mission', 'NFI', -1),)), 'negative'),
    (dict(earth_since_calibration_s=(('NFI', 1.5),)), 'integer'),
])
def test_a_start_that_cannot_be_applied_is_a_rules_error(start, match):
    with pytest.raises(ScheduleError, match=match):
        validate(sched([]), started(make_rules(H12), **start))


# ------------------------------------------------------------------------------ the real model


def _recorded_schedule(scenario):
    """Hand-placed blocks of the four-day scenario that break POWER-2..5 and SCI-3..5."""
    from carruthers_ros.model.schedule import schedule_of
    idx = {b.block_id: n for n, b in enumerate(scenario.blocks)}
    earth, cal = idx['earth'], idx['calibration']
    r2, r3 = idx['star:HIP2903'], idx['star:HIP1030']       # regime 2 and regime 3 rows
    placements = [(earth, 0), (earth, DAY + 2 * HOUR), (earth, 2 * DAY + 6 * HOUR),
                  (cal, 20 * HOUR), (cal, 3 * DAY),
                  *[(r2, 3 * HOUR + k * 5790) for k in range(6)],
                  *[(r3, 2 * DAY + 9 * HOUR + k * 10710) for k in range(5)],
                  (idx['cal:moon'], DAY + 12 * HOUR), (idx['cal:moon'], 3 * DAY + 12 * HOUR)]
    return schedule_of(scenario, placements)


# The verdicts before rules.start existed (validator of commit 0c8a9a0): rows as
# (constraint, time, amount, images, windows) in the mission reading, and a digest of every
# field of every row (messages included) per reading and of validate_readings.
RECORDED_MISSION = (
    [('POWER-2', 11400, 4740, 2, 0), ('POWER-2', 205800, 23550, 2, 0),
     ('POWER-2', 11400, 4170, 2, 0), ('POWER-2', 205800, 22380, 2, 0),
     ('POWER-3', 0, 2340, 36, 0), ('POWER-4', 0, 7350, 40, 0), ('POWER-4', 0, 1500, 35, 0),
     ('POWER-5', 177001, 12075, 0, 0), ('POWER-5', 177001, 11490, 0, 0),
     ('SCI-3', 259200, 1, 0, 0), ('SCI-4', 303000, 1, 24, 0)]
    + [('SCI-4', 0, 1, 0, 0)] * 17
    + [('SCI-5', 0, 64800, 0, 0), ('SCI-5', 75180, 51000, 0, 0)] * 2)
RECORDED_DIGESTS = {
    'mission': 'f601685e438a195b23ce22a4cb8c9620a9c57584b458c3f96a33665eef827ed5',
    'paper': 'ff7066e15f18ea7968b0c58021ac51df506cbf032f74aeaf90a7222f30ee9e41',
    'both': '9141d2e1fef9e1609d12723c7954c04dd14791e372dabf4e5b751b40b27829b9',
}


def _digest(report, with_reading=False):
    rows = [(v.constraint, v.message, v.images, v.windows, v.time, v.amount)
            + ((v.only_in,) if with_reading else ()) for v in report.violations]
    return hashlib.sha256(repr(rows).encode()).hexdigest()


def _every_sci4(scenario):
    """The scenario's rules with the SCI-4 sequences of the targets not visible in it put back
    (in the configured order), as every target was due before SCI-4 became the mission's."""
    import numpy as np
    from carruthers_ros.model import sky
    from carruthers_ros.model.blocks import sequence_from_steps
    from carruthers_ros.model.regimes import PowerRegimeTable
    rules = scenario.rules
    steps = scenario.config['sequences']['calibration_target']['steps']
    unseen = scenario.sci4_not_visible
    by = {q.name: q for q in rules.calibration_sequences}
    by.update({t: sequence_from_steps(t, t, steps, rules.limits) for t in unseen})
    specs = sky.load_calibration_targets()
    iso = '%Y-%m-%dT%H:%M:%S'
    extra = sky.build_regime_table(scenario.t0.strftime(iso), scenario.t_end.strftime(iso),
                                   {t: specs[t] for t in unseen}, step=scenario.step)
    table = rules.regimes
    regimes = PowerRegimeTable(list(table.targets) + list(unseen),
                               np.vstack([table.regime, extra.regime]), step=table.step)
    return dataclasses.replace(rules, regimes=regimes, calibration_sequences=tuple(
        by[t] for t in specs if t in by))


def test_mission_start_gives_the_recorded_verdicts(small_scenario):
    s = _recorded_schedule(small_scenario)
    rules = _every_sci4(small_scenario)
    assert rules.start.is_mission_start and not rules.calibration_done_sequences
    for r in (rules, started(rules), started(rules, regime2_used_s=(('mission', 'NFI', 0),))):
        mission = validate(s, r)
        assert [(v.constraint, v.time, v.amount, len(v.images), len(v.windows))
                for v in mission.violations] == RECORDED_MISSION
        assert _digest(mission) == RECORDED_DIGESTS['mission']
        assert _digest(validate(s, r, readings='paper')) == RECORDED_DIGESTS['paper']
    assert _digest(validate_readings(s, rules), True) == RECORDED_DIGESTS['both']


@pytest.fixture(scope='module')
def two_weeks():
    """A week planned from the mission start, and the next week's scenario built from the
    state it leaves (history replayed, nothing planned yet)."""
    from carruthers_ros.model.mission import (advance, horizon_scenario, mission_cost,
                                              MissionState)
    from carruthers_ros.planners.heuristics import HeuristicPlanner
    state = MissionState.mission_start('2025-11-10T00:00:00Z')
    end = state.at + timedelta(days=7)
    first = horizon_scenario(state, end)
    plan = HeuristicPlanner(first, 'a_optimal', mission_cost(first, state)).plan(1)
    state2 = advance(state, first, plan.placements, end)
    second = horizon_scenario(state2, end + timedelta(days=7))
    return first, plan.placements, second


def _truncated(scenario, schedule):
    """The history alone on [t0, plan start): the part of the stitched timeline it replays."""
    T = scenario.plan_start_s
    return (dataclasses.replace(schedule, blackouts=[w for w in schedule.blackouts
                                                     if w.start < T]),
            dataclasses.replace(scenario.rules, horizon=T))


@pytest.mark.slow
def test_next_weeks_history_passes_but_for_the_missing_plan(two_weeks):
    from carruthers_ros.model.schedule import schedule_of
    _, _, second = two_weeks
    rules = second.rules
    assert second.history and second.plan_start_s > 0
    history = schedule_of(second, second.history)
    rep = validate_readings(history, rules)
    due = {s.name for s in rules.calibration_sequences}
    off = rules.start.day_offset_s
    for v in rep.violations:
        if v.constraint == 'SCI-3':          # a day after the history: nothing planned yet
            assert v.time >= second.plan_start_s, v.message
        elif v.constraint.startswith('POWER-'):
            # Judged over the plan, empty yet: the paper's reading holds the last history
            # star's pointing over it, and a POWER-5 day that reaches into it finds no
            # recovery there. The truncated check below judges the history alone.
            assert v.only_in == 'paper' or (v.constraint == 'POWER-5' and
                                            v.time + DAY > second.plan_start_s), v.message
        else:
            assert v.constraint == 'SCI-4' and 'never occurs' in v.message, v.message
            assert v.message.split("'")[1] in due
    planned_days = {k for k in range((rules.horizon + off) // DAY)
                    if k * DAY - off >= second.plan_start_s}
    assert len([v for v in rep.violations if v.constraint == 'SCI-3']) == len(planned_days)
    # The history alone up to the plan's start passes but for the SCI-4 sequences due.
    short = validate_readings(*_truncated(second, history))
    assert {v.constraint for v in short.violations} <= {'SCI-4'}, short.summary()
    # The clocks carried into t0 are judged: a longer SCI-5 clock breaks the 24 h limit.
    clock = tuple((c, v + 25 * HOUR) for c, v in
                  ((c, rules.start.earth_since_calibration(c)) for c in ('NFI', 'WFI')))
    longer = dataclasses.replace(rules, start=dataclasses.replace(
        rules.start, earth_since_calibration_s=clock))
    sci5 = validate(history, longer, checks=['SCI-5']).violations
    assert sci5 and all('before t0' in v.message for v in sci5)


def _rows(report, shift, keep):
    return {(v.constraint, v.message.split(':')[0], max(v.time - shift, 0), v.amount)
            for v in report.violations if keep(v)}


def _power_negative_extras(first, second, shift):
    """The same two star blocks added to the history in both frames (week-1 and week-2 block
    indices): one on t0's UTC day and one a day later, after the history's first block (so
    the pointing held across t0, which the carried clocks account for, is not cut short).
    The star is the one with the most regime-2 and regime-3 time there: the history's own
    blocks may have none."""
    ids1 = {b.block_id: n for n, b in enumerate(first.blocks)}
    b0, s0 = min(second.history, key=lambda p: p[1])
    step = second.step
    at = -(-(s0 + second.blocks[b0].duration + 600) // step) * step
    table = second.regimes
    stars = [n for n, b in enumerate(second.blocks)
             if b.kind == 'star' and b.block_id in ids1]

    def negative(n):
        row = table.regime[table.index[second.blocks[n].target]]
        span = second.blocks[n].duration + 600
        return sum(int(((row[a // step:(a + span) // step] == 2)
                        | (row[a // step:(a + span) // step] == 3)).sum())
                   for a in (at, at + DAY))
    best = max(stars, key=negative)
    starts = [at, at + DAY]
    assert all(a + second.blocks[best].duration < second.plan_start_s for a in starts)
    extra2 = [(best, a) for a in starts]
    extra1 = [(ids1[second.blocks[best].block_id], a + shift) for a in starts]
    return extra1, extra2


@pytest.mark.slow
@pytest.mark.parametrize('readings', ['mission', 'paper'])
def test_next_weeks_history_is_judged_as_the_stitched_timeline(two_weeks, readings):
    """With limits so tight that every day, block and SCI-5 gap is reported with its exact
    total, the history judged inside the next scenario (clocks carried into its t0) and the
    same seconds judged inside the week that planned them agree."""
    from carruthers_ros.model.blocks import CALIBRATION_SEQUENCE, EARTH_KIND
    from carruthers_ros.model.schedule import schedule_of
    first, placements, second = two_weeks
    shift = int((second.t0 - first.t0).total_seconds())
    assert first.horizon - shift == second.plan_start_s
    tight = Limits(regime2_per_day=0, regime3_per_period=0, earth_cal_max=0,
                   earth_cal_min=10 ** 9)
    checks = ['POWER-3', 'POWER-4', 'SCI-5']
    extra1, extra2 = _power_negative_extras(first, second, shift)
    stitched = validate(schedule_of(first, list(placements) + extra1),
                        dataclasses.replace(first.rules, limits=tight), checks=checks,
                        readings=readings)
    history, rules = _truncated(second, schedule_of(second, list(second.history) + extra2))
    mine = validate(history, dataclasses.replace(rules, limits=tight), checks=checks,
                    readings=readings)
    # The SCI-5 gap under way at the history's start begins at the last calibration before it.
    cals = [s + first.blocks[b].duration for b, s in placements
            if first.blocks[b].kind == CALIBRATION_SEQUENCE and s + first.blocks[b].duration
            <= shift]
    gap = max(cals, default=0)
    r3 = first.rules.start.regime3_block_offset_s
    period = tight.regime3_period

    def reaches_history(v):
        if v.constraint == 'POWER-3':
            return v.time + DAY > shift
        if v.constraint == 'POWER-4':
            return (v.time + r3) // period * period - r3 + period > shift
        return v.time >= gap
    want = _rows(stitched, shift, reaches_history)
    assert {r[0] for r in want} == {'POWER-3', 'POWER-4', 'SCI-5'}
    assert _rows(mine, 0, lambda v: True) == want
    # SCI-3: without the history's Earth sequences both frames miss the same UTC days.
    no_earth = [(b, s) for b, s in placements if first.blocks[b].kind != EARTH_KIND
                or s < shift]
    stitched = validate(schedule_of(first, no_earth), first.rules, checks=['SCI-3'])
    kept = [(b, s) for b, s in second.history if second.blocks[b].kind != EARTH_KIND]
    mine = validate(*_truncated(second, schedule_of(second, kept)), checks=['SCI-3'])
    want = {max(v.time - shift, 0) for v in stitched.violations if v.time + DAY > shift}
    assert want and {v.time for v in mine.violations} == want
