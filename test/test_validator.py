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
"""The exact validator, one boundary pair per paper constraint.

Every test builds a tiny synthetic scenario: six targets with hand-made regime rows, a short
horizon, one- or two-image static sequences. For each of the 19 constraints there is a schedule
that sits exactly on the legal side of a boundary (it must pass all 19 checks) and one that is
one step past it (it must be flagged by that constraint only). Horizons under 24 h make SCI-3
and POWER-5 vacuous on purpose; tests that need full days build the daily Earth sequence in.
"""

import numpy as np
import pytest

from carruthers_ros.model.regimes import PowerRegimeTable
from carruthers_ros.model.rules import (DAY, HOUR, ImageTemplate, Limits, MissionRules,
                                        StaticSequence)
from carruthers_ros.model.schedule import Blackout, Image, Schedule
from carruthers_ros.model.validator import (BOTH, CHECK_IDS, ScheduleError, validate,
                                            validate_readings, ValidationReport, Violation)

pytestmark = pytest.mark.unit


STEP = 30
TARGETS = ('earth', 'star:A', 'star:B', 'star:C', 'cal:moon', 'cal:lamp')
# Default regime of each target over the whole table: Earth and star:A power-positive, star:B
# in regime 2, star:C in regime 3, both calibration targets in regime 1.
DEFAULT_REGIME = {'earth': 1, 'star:A': 1, 'star:B': 2, 'star:C': 3, 'cal:moon': 1,
                  'cal:lamp': 1}
FILTERS = {'NFI': ('open', 'lya', 'blocked'), 'WFI': ('open', 'lya', 'blocked')}
BLOCKED = {'NFI': 'blocked', 'WFI': 'blocked'}

# SCI-3 default: 600 s of Earth in 'open' on both channels at once.
EARTH_SEQ = StaticSequence('earth-daily', 'earth', (
    ImageTemplate(0, 600, 'NFI', 'open'), ImageTemplate(0, 600, 'WFI', 'open')))
# SCI-5: a dark lamp calibration on both channels.
CAL_SEQ = StaticSequence('lamp-cal', 'cal:lamp', (
    ImageTemplate(0, 600, 'NFI', 'blocked'), ImageTemplate(0, 600, 'WFI', 'blocked')))
# SCI-4: a one-off Moon sequence.
MOON_SEQ = StaticSequence('moon', 'cal:moon', (
    ImageTemplate(0, 600, 'NFI', 'open'), ImageTemplate(0, 600, 'WFI', 'open')))


def make_rules(horizon, regime=None, earth_sequence=EARTH_SEQ, calibration_sequences=(),
               cal_sequence=CAL_SEQ, star_required=None, limits=None, table_horizon=None):
    """MissionRules over ``horizon`` s; ``regime`` maps target -> [(start_s, end_s, k)]."""
    n_steps = -(-(table_horizon or horizon) // STEP)
    arr = np.zeros((len(TARGETS), n_steps), dtype=np.int8)
    for n, t in enumerate(TARGETS):
        arr[n, :] = DEFAULT_REGIME[t]
        for a, b, k in (regime or {}).get(t, ()):
            assert a % STEP == 0 and b % STEP == 0
            arr[n, a // STEP:b // STEP] = k
    return MissionRules(horizon=horizon, regimes=PowerRegimeTable(TARGETS, arr, STEP),
                        filters=FILTERS, blocked_filter=BLOCKED, earth_sequence=earth_sequence,
                        calibration_sequences=tuple(calibration_sequences),
                        cal_sequence=cal_sequence, star_required=dict(star_required or {}),
                        limits=limits or Limits())


def img(start, duration, channel='NFI', filt='open', target='earth'):
    return Image(start=start, duration=duration, channel=channel, filter=filt, target=target)


def both(start, duration, filt='open', target='earth'):
    """The same image on both (co-aligned) channels."""
    return [img(start, duration, 'NFI', filt, target), img(start, duration, 'WFI', filt, target)]


def sched(images, blackouts=()):
    return Schedule(images=list(images), blackouts=list(blackouts))


def bo(start, duration, wid=''):
    return Blackout(start=start, duration=duration, window_id=wid)


def assert_clean(report):
    assert report.checks_run == CHECK_IDS
    assert report.ok, report.summary()


def assert_only(report, cid, amount=None, count=None):
    assert report.constraints == (cid,), report.summary()
    if amount is not None:
        assert {v.amount for v in report.violations} == {amount}, report.summary()
    if count is not None:
        assert len(report.violations) == count, report.summary()
    return report.violations


H6 = 6 * HOUR
H12 = 12 * HOUR


# ------------------------------------------------------------------------------ INST-1..8


def test_inst1_overlap_on_one_channel():
    rules = make_rules(H6)
    assert_clean(validate(sched([img(0, 600), img(600, 600)]), rules))
    (v,) = assert_only(validate(sched([img(0, 600), img(599, 600)]), rules), 'INST-1', 1)
    assert v.images == (0, 1) and v.time == 599


def test_inst2_inside_horizon():
    rules = make_rules(H6)
    assert_clean(validate(sched([img(H6 - 600, 600)]), rules))
    (v,) = assert_only(validate(sched([img(H6 - 599, 600)]), rules), 'INST-2', 1)
    assert v.images == (0,)
    assert_only(validate(sched([img(-1, 600)]), rules), 'INST-2', 1)


def test_inst3_max_one_hour():
    rules = make_rules(H6)
    assert_clean(validate(sched([img(0, 3600)]), rules))
    assert_only(validate(sched([img(0, 3601)]), rules), 'INST-3', 1)


def test_inst4_concurrent_images_share_target():
    rules = make_rules(H6)
    ok = sched([img(0, 600), img(600, 600, 'WFI', target='star:A')])
    assert_clean(validate(ok, rules))
    bad = sched([img(0, 600), img(599, 600, 'WFI', target='star:A')])
    (v,) = assert_only(validate(bad, rules), 'INST-4', 1)
    assert v.images == (0, 1)
    # Concurrent on the same target is fine.
    assert_clean(validate(sched(both(0, 600)), rules))


def test_inst5_filter_change_needs_30s():
    rules = make_rules(H6)
    assert_clean(validate(sched([img(0, 600), img(630, 600, filt='lya')]), rules))
    (v,) = assert_only(validate(sched([img(0, 600), img(629, 600, filt='lya')]), rules),
                       'INST-5', 1)
    assert v.images == (0, 1)


def test_inst5_judges_all_pairs_not_only_neighbours():
    # B lies inside A (an INST-1 overlap); C changes filter 10 s after A ends. In start order
    # the neighbours are (A, B) and (B, C), which are fine for INST-5; the pair (A, C) is not.
    rules = make_rules(H6)
    s = sched([img(0, 600), img(100, 100), img(610, 600, filt='lya')])
    rep = validate(s, rules)
    assert rep.constraints == ('INST-1', 'INST-5'), rep.summary()
    (v,) = rep.by_constraint()['INST-5']
    assert v.images == (0, 2) and v.amount == 20


def test_inst6_target_change_needs_600s():
    rules = make_rules(H6)
    assert_clean(validate(sched([img(0, 600), img(1200, 600, target='star:A')]), rules))
    assert_only(validate(sched([img(0, 600), img(1199, 600, target='star:A')]), rules),
                'INST-6', 1)


def test_inst7_combined_block_of_consecutive_images():
    rules = make_rules(H6)
    ok = sched([img(0, 300), img(300, 299), img(600, 300)])
    assert_clean(validate(ok, rules))
    bad = sched([img(0, 300), img(300, 299), img(599, 300)])
    (v,) = assert_only(validate(bad, rules), 'INST-7', 1)
    assert v.images == (0, 1)


def test_inst7_next_event_may_be_a_blackout():
    rules = make_rules(H6)
    assert_clean(validate(sched([img(0, 300), img(300, 290)], [bo(600, 600)]), rules))
    assert_only(validate(sched([img(0, 300), img(300, 290)], [bo(599, 600)]), rules),
                'INST-7', 1)


def test_inst8_no_imaging_in_blackouts():
    rules = make_rules(H6)
    assert_clean(validate(sched([img(600, 600)], [bo(1200, 600, 'dump-1')]), rules))
    (v,) = assert_only(validate(sched([img(601, 600)], [bo(1200, 600, 'dump-1')]), rules),
                       'INST-8', 1)
    assert v.windows == (0,) and v.images == (0,)
    assert 'dump-1' in v.message


# ------------------------------------------------------------------------------ POWER-1..6


def test_power1_no_forbidden_second_partial_cell():
    # star:A is forbidden in the single cell [1200, 1230).
    rules = make_rules(H6, regime={'star:A': [(1200, 1230, 0)]})
    assert_clean(validate(sched([img(600, 600, target='star:A')]), rules))
    (v,) = assert_only(validate(sched([img(601, 600, target='star:A')]), rules), 'POWER-1', 1)
    assert v.time == 1200
    # 29 s into the cell, from inside it
    assert_only(validate(sched([img(1201, 28, target='star:A')]), rules), 'POWER-1', 28)


def _power2_schedule(last_start):
    """Eight 1 h dark images on regime-3 star:C from 0, then a slew to Earth."""
    ims = [img(n * 3600, 3600, filt='blocked', target='star:C') for n in range(7)]
    ims.append(img(last_start, 3600, filt='blocked', target='star:C'))
    ims.append(img(last_start + 3600 + 600, 600, filt='blocked'))
    return sched(ims)


def test_power2_power_negative_stretch_at_most_8h():
    rules = make_rules(H12)
    assert_clean(validate(_power2_schedule(25200), rules))        # exactly 8 h: allowed
    (v,) = assert_only(validate(_power2_schedule(25201), rules), 'POWER-2', 1)
    assert v.images == (0, 7) and v.time == 0


def test_power2_one_power_positive_second_breaks_the_stretch():
    # A single regime-1 cell inside image 4 [14400, 18000) gives it p_1 > 0.
    rules = make_rules(H12, regime={'star:C': [(14400, 14430, 1)]})
    assert_clean(validate(_power2_schedule(25201), rules))


def run_on(start, total, target, chans=('NFI', 'WFI'), filt='blocked'):
    """Back-to-back images of at most 1 h on ``target`` covering [start, start + total).

    Blocked-filter by default, so they neither accumulate SCI-1 imaging nor need dark frames.
    """
    ims = []
    t = start
    while t < start + total:
        d = min(HOUR, start + total - t)
        ims += [img(t, d, c, filt, target) for c in chans]
        t += d
    return ims


def test_power3_regime2_per_day_sticky_time_counts():
    # 28200 s of star:B imaging plus the 600 s hold after it = 8 h; then idle (Earth) to t_f.
    rules = make_rules(H12)
    assert_clean(validate(sched(run_on(0, 28200, 'star:B', ('NFI',))), rules))
    (v,) = assert_only(validate(sched(run_on(0, 28230, 'star:B', ('NFI',))), rules),
                       'POWER-3', 30)                             # 8 h 0 min 30 s
    assert v.images == tuple(range(8)) and v.time == 0


def _power3_days(shift):
    """30 h: star:B from 15h40m (+ shift) for 3 h, a slew to an Earth image, back to star:B
    across midnight for 7 h. Day 0 holds 3 h + 600 s + (24 h - 19h10m) = 8 h (at shift 0)."""
    s_a = 56400 + shift
    ims = run_on(s_a, 3 * HOUR, 'star:B')
    e_a = s_a + 3 * HOUR
    ims += both(e_a + 600, 600)                                   # also SCI-3 for day 0
    ims += run_on(e_a + 1800, 7 * HOUR, 'star:B')                 # 19h10m .. 26h10m
    return sched(ims)


def test_power3_blocks_are_fixed_days_from_t0():
    # 30 h horizon: day 0 full, day 1 partial. The second star:B stretch straddles midnight, so
    # both its pointing and the blocks are split there: day 0 gets exactly 8 h, day 1 2h20m.
    # (A sliding 24 h window from 15h40m would see 10h20m.)
    rules = make_rules(30 * HOUR)
    assert_clean(validate(_power3_days(0), rules))
    vs = assert_only(validate(_power3_days(-30), rules), 'POWER-3', 30, count=2)  # per channel
    assert {v.time for v in vs} == {0}


def _power4_two_stretches(tail):
    """star:C 0..6 h, slew, an Earth image, slew, star:C again for 5h40m + tail: two
    power-negative stretches (POWER-2 allows 8 h each) whose regime-3 time adds up."""
    ims = run_on(0, 6 * HOUR, 'star:C', ('NFI',))
    ims.append(img(22200, 600))
    ims += run_on(23400, 20400 + tail, 'star:C', ('NFI',))
    return sched(ims)


def test_power4_regime3_per_four_weeks():
    # 21600 + 600 + 20400 + 600 = 12 h of regime 3 (image time plus each stretch's hold).
    rules = make_rules(20 * HOUR)
    assert_clean(validate(_power4_two_stretches(0), rules))      # 12 h 0 min 0 s
    assert_only(validate(_power4_two_stretches(30), rules), 'POWER-4', 30)


def test_power4_blocks_split_sticky_pointing():
    # 4 h blocks, 1 h each. star:C 3 h..4h50m in three images, the second straddling 4 h; with
    # the 600 s hold, block 1 holds exactly 1 h (to 5 h).
    lim = Limits(regime3_period=4 * HOUR, regime3_per_period=HOUR)
    rules = make_rules(H6, limits=lim)

    def s(last):
        return sched([img(3 * HOUR, 2400, filt='blocked', target='star:C'),
                      img(13200, 3600, filt='blocked', target='star:C'),
                      img(16800, last, filt='blocked', target='star:C')])
    assert_clean(validate(s(600), rules))                         # 1 h in each block
    (v,) = assert_only(validate(s(630), rules), 'POWER-4', 30)
    assert v.time == 4 * HOUR and v.images == (1, 2)


def _power5_day(earth_end):
    """24 h: Earth (idle) to 7h40m, star:B 7h40m..7h50m held to 8 h, an Earth image at 8 h and
    Earth to earth_end, star:C from earth_end for 10 min and its 10 min hold, then Earth (idle)
    to t_f."""
    return sched(both(27600, 600, 'blocked', 'star:B') + both(28800, 600)
                 + both(earth_end, 600, 'blocked', 'star:C'))


def test_power5_eight_hour_regime1_stretch_per_window():
    # The regime-1 stretches either side (7h40m and 7h40m + 30 s) are just too short.
    rules = make_rules(DAY)
    assert_clean(validate(_power5_day(57600), rules))             # exactly 8 h
    vs = assert_only(validate(_power5_day(57570), rules), 'POWER-5', 30, count=2)
    assert {v.time for v in vs} == {0}


def test_power5_sliding_windows_not_only_fixed_days():
    # 30 h: Earth 0..8 h, star:B (regime 2) 8..16 h (7h50m of images + the hold: POWER-3's
    # 8 h exactly), star:A 16..24 h, Earth 24..30 h. star:A is in regime 1 for the first
    # 10 min of its first image (so POWER-2 sees a power-positive event between the two
    # stretches) and in regime 3 after that. The window from t=0 is served by [0, 8 h]; the
    # one from t=1 s is not.
    rules = make_rules(30 * HOUR, regime={'star:A': [(58200, DAY, 3)]})
    s = sched(both(0, 600) + run_on(28800, 28200, 'star:B')
              + run_on(57600, 28200, 'star:A') + both(DAY, 600))
    vs = assert_only(validate(s, rules), 'POWER-5', count=2)
    assert {v.time for v in vs} == {1}
    # worst window starts at 4 h: 4 h of regime 1 at each end of the window
    assert {v.amount for v in vs} == {4 * HOUR}


def test_power5_vacuous_below_24h():
    rules = make_rules(H12)
    assert_clean(validate(sched([img(0, 600, filt='blocked', target='star:B'),
                                 img(H6, 600, filt='blocked', target='star:C')]), rules))


def test_power6_regime1_before_blackout():
    # star:B [0, 600) is held to 1200, then Earth (idle). The 8 h window before the blackout
    # starts at 1200 (clean) or 1170 (30 s of the hold inside it).
    rules = make_rules(10 * HOUR)
    ok = sched([img(0, 600, filt='blocked', target='star:B')], [bo(30000, 600)])
    assert_clean(validate(ok, rules))
    bad = sched([img(0, 600, filt='blocked', target='star:B')], [bo(29970, 600)])
    (v,) = assert_only(validate(bad, rules), 'POWER-6', 30)
    assert v.images == (0,) and v.windows == (0,) and v.time == 1170


def test_power6_regime1_after_blackout():
    rules = make_rules(10 * HOUR)
    ok = sched([img(0, 300), img(30000, 600, filt='blocked', target='star:B')],
               [bo(600, 600)])
    assert_clean(validate(ok, rules))
    bad = sched([img(0, 300), img(29970, 600, filt='blocked', target='star:B')],
                [bo(600, 600)])
    (v,) = assert_only(validate(bad, rules), 'POWER-6', 30)
    assert v.images == (1,) and v.time == 29970


def test_power6_a_safe_mode_guards_only_the_recovery_after_it():
    # A safe mode is unplanned: the 8 h before it were never plannable (rules.py,
    # UNPLANNED_BLACKOUT_REASONS); the 8 h after it are the recovery, guarded as any window's.
    rules = make_rules(10 * HOUR)
    before = [img(0, 600, filt='blocked', target='star:B')]
    planned = Blackout(start=29970, duration=600, reason='maneuver')
    safe = Blackout(start=29970, duration=600, reason='safe mode')
    assert_only(validate(sched(before, [planned]), rules), 'POWER-6', 30)
    assert_clean(validate(sched(before, [safe]), rules))
    assert_clean(validate(sched(before, [Blackout(start=29970, duration=600,
                                                  reason='Safe_Mode')]), rules))
    after = [img(0, 300), img(29970, 600, filt='blocked', target='star:B')]
    safe_early = Blackout(start=600, duration=600, reason='safe mode')
    (v,) = assert_only(validate(sched(after, [safe_early]), rules), 'POWER-6', 30)
    assert v.images == (1,) and v.time == 29970


# ------------------------------------------------------------------------------ held pointing
# After an image a channel stays on its target until min(s_c(i), e_i + slew_gap), then points
# at Earth until its next event.


def test_held_pointing_idle_after_image_counts_only_the_slew_allowance():
    # 2 h idle after a regime-2 image: 600 s of image + 600 s of hold, not 2h10m.
    rules = make_rules(H6, limits=Limits(regime2_per_day=1200))
    ok = sched([img(0, 600, filt='blocked', target='star:B'), img(600 + 2 * HOUR, 600)])
    assert_clean(validate(ok, rules))
    bad = sched([img(0, 630, filt='blocked', target='star:B'), img(630 + 2 * HOUR, 600)])
    (v,) = assert_only(validate(bad, rules), 'POWER-3', 30)
    assert v.images == (0,)
    # the same with nothing after the image (idle to t_f)
    assert_clean(validate(sched([img(0, 600, filt='blocked', target='star:B')]), rules))
    assert_only(validate(sched([img(0, 630, filt='blocked', target='star:B')]), rules),
                'POWER-3', 30)


def test_held_pointing_next_event_ends_the_hold():
    # A blackout 300 s after the image: the hold is 300 s, not 600 s (600 + 300 = 900 fits the
    # 900 s budget; 600 + 600 would not). POWER-3 alone: the image is also within 8 h of the
    # blackout, which POWER-6 forbids for a regime-2 target.
    rules = make_rules(H6, limits=Limits(regime2_per_day=900))
    s = sched([img(0, 600, filt='blocked', target='star:B')], [bo(900, 300)])
    assert validate(s, rules, checks=['POWER-3']).ok
    s = sched([img(0, 600, filt='blocked', target='star:B')], [bo(930, 300)])
    (v,) = validate(s, rules, checks=['POWER-3']).violations
    assert v.amount == 30
    # The same through POWER-6: star:A is in regime 1 during its image and in regime 2 for the
    # next 10 min; only the 300 s it is held before the blackout are outside regime 1.
    rules = make_rules(H6, regime={'star:A': [(600, 1200, 2)]})
    s = sched([img(0, 600, filt='blocked', target='star:A')], [bo(900, 300)])
    (v,) = assert_only(validate(s, rules), 'POWER-6', 300)
    assert v.images == (0,) and v.windows == (0,) and v.time == 600
    # a blackout right at the end of the hold sees the whole 600 s of it
    s = sched([img(0, 600, filt='blocked', target='star:A')], [bo(1200, 300)])
    assert_only(validate(s, rules), 'POWER-6', 600)


def _power5_after_hold(c_start):
    """24 h: Earth (idle) to 7h30m, star:B [7h30m, 7h40m) held to 7h50m, then idle Earth (one
    Earth image at 11h07m serves SCI-3 and POWER-2) until star:C at c_start, held 10 min, then
    idle Earth to t_f. No Earth image starts the regime-1 stretch: the hold's end does."""
    return sched(both(27000, 600, 'blocked', 'star:B') + both(40020, 600)
                 + both(c_start, 600, 'blocked', 'star:C'))


def test_power5_regime1_stretch_starts_when_the_hold_ends():
    # star:B ends at 27600; regime 1 from 28200 (not 27600): 8 h exactly needs star:C at 57000.
    rules = make_rules(DAY)
    assert_clean(validate(_power5_after_hold(57000), rules))
    vs = assert_only(validate(_power5_after_hold(56970), rules), 'POWER-5', 30, count=2)
    assert {v.time for v in vs} == {0}


# ------------------------------------------------------------------------------ SCI-1..5


def test_sci1_dark_before_three_hours_of_imaging():
    rules = make_rules(H6)
    assert_clean(validate(sched([img(0, 3600), img(3600, 3600), img(7200, 3570)]), rules))
    (v,) = assert_only(validate(sched([img(0, 3600), img(3600, 3600), img(7200, 3600)]),
                                rules), 'SCI-1', 1)
    assert v.images == (0, 1, 2) and v.time == 10800


def test_sci1_is_judged_on_the_wall_clock_span_wheel_gaps_included():
    rules = make_rules(H6)
    # 10,770 s of span passes ...
    assert_clean(validate(sched([img(0, 3600), img(3600, 3600), img(7200, 3570)]), rules))
    # ... but 10,770 s of exposure whose 30 s filter-wheel gap makes it 10,800 s fails.
    (v,) = assert_only(validate(sched([img(0, 3600), img(3600, 3600),
                                       img(7230, 3570, filt='lya')]), rules), 'SCI-1', 1)
    assert v.images == (0, 1, 2) and v.time == 10800
    assert '03:00:00' in v.message


def test_sci1_a_five_minute_dark_resets():
    rules = make_rules(H6)

    def s(dark):
        return sched([img(0, 3600), img(3600, 3600), img(7230, dark, filt='blocked'),
                      img(7560, 3600), img(11160, 3600)])
    assert_clean(validate(s(300), rules))
    # A 299 s dark does not count: the span runs from 0 to 14,760 s.
    (v,) = assert_only(validate(s(299), rules), 'SCI-1', 14760 - 3 * 3600 + 1)
    assert v.images == (0, 1, 2, 3, 4)


def test_sci1_idle_between_blocks_opened_by_darks_is_legal():
    rules = make_rules(H12)
    # Two blocks 10 h apart, each opened by its dark: the second block's dark overlaps any
    # span that reaches into it, so the idle time is legal.
    block = [(0, 300, 'blocked'), (330, 3600, 'open')]
    images = [img(t0 + t, d, filt=f) for t0 in (0, 10 * HOUR) for t, d, f in block]
    assert_clean(validate(sched(images), rules))
    # Without the darks the wall clock runs through the idle time: 11 h with no dark.
    (v,) = assert_only(validate(sched([img(0, 3600), img(10 * HOUR, 3600)]), rules),
                       'SCI-1', 11 * HOUR - 3 * HOUR + 1)
    assert v.images == (0, 1)


def test_sci1_counts_each_dark_free_stretch_once_per_channel():
    rules = make_rules(H12)
    run = [img(0, 3600), img(3600, 3600), img(7200, 3600),          # 3 h: one row
           img(10830, 300, filt='blocked'),
           img(11160, 3600), img(14760, 3600)]                       # 2 h: legal
    (v,) = assert_only(validate(sched(run + [img(0, 3600, channel='WFI')]), rules), 'SCI-1', 1)
    assert v.message.startswith('NFI') and v.images == (0, 1, 2)


def test_sci2_star_integration():
    req = {('star:A', 'NFI', 'open'): 1200, ('star:B', 'NFI', 'open'): 5000}
    rules = make_rules(H6, star_required=req)
    ok = sched([img(0, 600, target='star:A'), img(600, 600, target='star:A')])
    assert_clean(validate(ok, rules))                 # star:B never scheduled: not required
    bad = sched([img(0, 600, target='star:A'), img(600, 570, target='star:A')])
    (v,) = assert_only(validate(bad, rules), 'SCI-2', 30)
    assert v.images == (0, 1)


def test_sci2_every_key_of_a_scheduled_star():
    req = {('star:A', 'NFI', 'open'): 600, ('star:A', 'WFI', 'lya'): 600}
    rules = make_rules(H6, star_required=req)
    (v,) = assert_only(validate(sched([img(0, 600, target='star:A')]), rules), 'SCI-2', 600)
    assert 'WFI/lya' in v.message


# SCI-3 sequence with a filter change: the 30 s wheel gap is part of the templates.
EARTH_SEQ2 = StaticSequence('earth-daily-2', 'earth', (
    ImageTemplate(0, 600, 'NFI', 'open'), ImageTemplate(630, 600, 'NFI', 'lya'),
    ImageTemplate(0, 600, 'WFI', 'open'), ImageTemplate(630, 600, 'WFI', 'open')))


def _seq2(t, nfi2_filter='lya', drop_wfi2=False):
    ims = [img(t, 600, 'NFI'), img(t + 630, 600, 'NFI', nfi2_filter),
           img(t, 600, 'WFI')]
    if not drop_wfi2:
        ims.append(img(t + 630, 600, 'WFI'))
    return ims


def test_sci3_daily_earth_sequence_inside_the_day():
    rules = make_rules(30 * HOUR, earth_sequence=EARTH_SEQ2)
    assert_clean(validate(sched(_seq2(DAY - 1230)), rules))      # ends exactly at midnight
    (v,) = assert_only(validate(sched(_seq2(DAY - 1229)), rules), 'SCI-3', 1)
    assert v.time == 0


@pytest.mark.parametrize('variant', ['filter', 'missing', 'blackout-between', 'none'])
def test_sci3_sequence_must_match_exactly_and_contiguously(variant):
    rules = make_rules(30 * HOUR, earth_sequence=EARTH_SEQ2)
    t = DAY - 1230
    blackouts = []
    if variant == 'filter':
        ims = _seq2(t, nfi2_filter='open')
    elif variant == 'missing':
        ims = _seq2(t, drop_wfi2=True)
    elif variant == 'blackout-between':
        ims = _seq2(t)
        blackouts = [bo(t + 600, 30)]                             # inside the wheel gap
    else:
        ims = [img(t, 600, filt='lya')]
    assert_only(validate(sched(ims, blackouts), rules), 'SCI-3', 1, count=1)


def test_sci4_calibration_sequence_exactly_once():
    rules = make_rules(H6, calibration_sequences=(MOON_SEQ,))
    assert_clean(validate(sched(both(0, 600, target='cal:moon')), rules))
    (v,) = assert_only(validate(sched(both(0, 600, target='cal:moon')
                                      + both(1200, 600, target='cal:moon')), rules),
                       'SCI-4', 1)
    assert v.time == 1200 and len(v.images) == 4
    assert_only(validate(sched([]), rules), 'SCI-4', 1)
    # half a sequence is no occurrence
    assert_only(validate(sched([img(0, 600, target='cal:moon')]), rules), 'SCI-4', 1)


def test_sci5_earth_imaging_at_most_24h_without_calibration():
    rules = make_rules(26 * HOUR)
    assert_clean(validate(sched(both(7200, 600)), rules))          # exactly 24 h sticky Earth
    vs = assert_only(validate(sched(both(7170, 600)), rules), 'SCI-5', 30, count=2)
    assert {v.time for v in vs} == {0}


def _sci5_first(x):
    """Earth from 0, the calibration at x, Earth again after a slew."""
    return sched(both(0, 600) + both(x, 600, 'blocked', 'cal:lamp') + both(x + 1200, 600))


@pytest.mark.parametrize('ok_x,bad_x,amount', [(DAY, DAY + 30, 30),
                                               (21 * HOUR, 21 * HOUR - 30, 30)])
def test_sci5_first_calibration_between_21h_and_24h(ok_x, bad_x, amount):
    rules = make_rules(30 * HOUR)
    assert_clean(validate(_sci5_first(ok_x), rules))
    assert_only(validate(_sci5_first(bad_x), rules), 'SCI-5', amount, count=2)


def test_sci5_every_gap_but_the_last_needs_21h():
    rules = make_rules(2 * DAY)

    def s(x2):
        return sched(both(0, 600) + both(79200, 600, 'blocked', 'cal:lamp')
                     + both(80400, 600) + both(x2, 600, 'blocked', 'cal:lamp')
                     + both(x2 + 1200, 600))
    assert_clean(validate(s(156000), rules))          # gap 1 = 21 h; last gap 4 h 20 min
    assert_only(validate(s(155970), rules), 'SCI-5', 30, count=2)


# SCI-5 with an Earth-pointed calibration (as in the mission config): dark Earth frames.
EARTH_CAL_SEQ = StaticSequence('earth-dark-cal', 'earth', (
    ImageTemplate(0, 600, 'NFI', 'blocked'), ImageTemplate(0, 600, 'WFI', 'blocked')))


def test_sci5_earth_pointed_calibration_span_is_not_earth_imaging():
    # 50 h: Earth imaging from 0 to the calibration at 22 h (gap 0 = 22 h), then idle on Earth
    # for 3h50m after the calibration, then Earth imaging from y to t_f. The calibration
    # images' own sticky span [22h10m, y) is not counted, so gap 1 = t_f - y: exactly 24 h at
    # y = 26 h. (Counting it would make gap 1 27h50m.)
    rules = make_rules(50 * HOUR, cal_sequence=EARTH_CAL_SEQ)

    def s(y):
        return sched(both(0, 600) + both(22 * HOUR, 600, 'blocked') + both(y, 600))
    assert_clean(validate(s(26 * HOUR), rules))
    vs = assert_only(validate(s(26 * HOUR - 30), rules), 'SCI-5', 30, count=2)
    assert {v.time for v in vs} == {22 * HOUR + 600}


# ------------------------------------------------------------------------------ malformed input


@pytest.mark.parametrize('schedule,match', [
    (sched([img(0, -600)]), 'duration must be positive'),
    (sched([img(0, 0)]), 'duration must be positive'),
    (sched([img(0, 600, target='star:Z')]), 'unknown target'),
    (sched([img(0, 600, channel='XUV')]), 'unknown channel'),
    (sched([img(0, 600, filt='halpha')]), 'unknown filter'),
    (sched([img(1.5, 600)]), 'integer'),
    (sched([img(0.0, 600)]), 'integer'),
    (sched([img('0', 600)]), 'integer'),
    (sched([img(0, True)]), 'integer'),
    (sched([], [bo(0, 600), bo(599, 600)]), 'overlap'),
    (sched([], [bo(0, -1)]), 'duration must be positive'),
    (sched([], [bo(0.5, 30)]), 'integer'),
    (Schedule(images=[object()]), 'not an Image'),
])
def test_malformed_input_raises_schedule_error(schedule, match):
    with pytest.raises(ScheduleError, match=match):
        validate(schedule, make_rules(H6))


def test_schedule_error_is_a_value_error():
    assert issubclass(ScheduleError, ValueError)


def test_touching_blackouts_and_numpy_ints_are_fine():
    rules = make_rules(H6)
    s = sched([img(np.int64(0), np.int32(600))], [bo(1200, 600), bo(1800, 600)])
    assert_clean(validate(s, rules))


def test_regime_table_shorter_than_horizon_is_a_rules_error():
    rules = make_rules(H6, table_horizon=H6 - 30)
    with pytest.raises(ScheduleError, match='regime table'):
        validate(sched([]), rules)


def test_out_of_horizon_is_a_violation_not_an_error():
    rules = make_rules(H6)
    assert_only(validate(sched([img(H6 + 600, 600)]), rules), 'INST-2', 600)


# ------------------------------------------------------------------------------ paper reading
# readings='paper' follows the text where docs/validator.md reads it otherwise: the pointing is
# held on an image's target until the next event begins (no 600 s cap), and POWER-5 needs
# consecutive events whose whole spans are in regime 1.


def test_paper_reading_holds_the_pointing_until_the_next_event():
    # 600 s of regime-2 imaging, then 2 h idle: the mission reading counts 600 s of hold, the
    # paper's the whole 2 h up to the next event.
    rules = make_rules(H6, limits=Limits(regime2_per_day=1200))
    s = sched([img(0, 600, filt='blocked', target='star:B'), img(600 + 2 * HOUR, 600)])
    assert_clean(validate(s, rules))
    rep = validate(s, rules, readings='paper')
    assert rep.readings == 'paper' and rep.constraints == ('POWER-3',)
    assert {v.amount for v in rep.violations} == {600 + 2 * HOUR - 1200}
    # the image flush against the next event: no idle, so the readings agree
    flush = sched([img(0, 600, filt='blocked', target='star:B'), img(1200, 600)])
    assert validate(flush, rules, readings='paper').ok


def test_paper_reading_of_power6_judges_the_whole_hold():
    # star:B held from 600 s until the blackout at 5 h: every second of it is within 8 h of
    # the blackout and outside regime 1; the mission reading sees only the image and 600 s.
    rules = make_rules(10 * HOUR)
    s = sched([img(0, 600, filt='blocked', target='star:B')], [bo(5 * HOUR, 600)])
    mission = validate(s, rules, checks=['POWER-6'])
    paper = validate(s, rules, checks=['POWER-6'], readings='paper')
    assert {v.amount for v in mission.violations} == {1200}
    assert {v.amount for v in paper.violations} == {5 * HOUR}


def test_paper_reading_of_power5_needs_whole_event_spans_in_regime1():
    # star:A images of 600 s every 4 h, each held in the paper's reading until the next one.
    # star:A leaves regime 1 for 30 s just after each 600 s hold allowance: the mission reading
    # points at Earth then (one regime-1 day), the paper's holds star:A through it, so no
    # event's whole span is in regime 1.
    starts = [k * 4 * HOUR for k in range(6)]
    rules = make_rules(DAY, regime={'star:A': [(a + 1200, a + 1230, 2) for a in starts]})
    s = sched([i for a in starts for i in both(a, 600, 'blocked', 'star:A')])
    assert validate(s, rules, checks=['POWER-5']).ok
    rep = validate(s, rules, checks=['POWER-5'], readings='paper')
    assert {v.amount for v in rep.violations} == {8 * HOUR} and len(rep.violations) == 2
    # the idle Earth before the first event is no event: 7 h of Earth events do not serve it
    late = sched(both(17 * HOUR, 600))
    assert validate(late, rules, checks=['POWER-5']).ok
    assert not validate(late, rules, checks=['POWER-5'], readings='paper').ok
    assert validate(sched(both(16 * HOUR, 600)), rules, checks=['POWER-5'],
                    readings='paper').ok


def test_validate_readings_says_which_readings_pass():
    rules = make_rules(H6, limits=Limits(regime2_per_day=1200))
    both_ok = validate_readings(sched([img(0, 600)]), rules)
    assert both_ok.ok and both_ok.passed == ('mission', 'paper') and both_ok.readings == BOTH
    idle = sched([img(0, 600, filt='blocked', target='star:B'), img(600 + 2 * HOUR, 600)])
    one = validate_readings(idle, rules)
    assert not one.ok and one.passed == ('mission',)
    (v,) = one.violations
    assert v.constraint == 'POWER-3' and v.message.endswith('[paper reading only]')
    neither = validate_readings(sched([img(0, 3601)]), rules)
    assert neither.passed == () and neither.constraints == ('INST-3',)
    with pytest.raises(ValueError, match='unknown readings'):
        validate(sched([]), rules, readings='lenient')


# ------------------------------------------------------------------------------ report API


def test_report_api_and_summary():
    rules = make_rules(H6)
    ok = validate(sched([img(0, 600)]), rules)
    assert isinstance(ok, ValidationReport) and ok.ok
    assert ok.checks_run == CHECK_IDS and len(CHECK_IDS) == 19
    assert 'OK' in ok.summary()
    bad = validate(sched([img(0, 3601), img(3601, 600, filt='lya')]), rules)
    assert not bad.ok
    assert bad.constraints == ('INST-3', 'INST-5')
    text = bad.summary()
    assert 'INST-3' in text and 'INST-5' in text and 'INVALID' in text
    assert all(isinstance(v, Violation) for v in bad.violations)
    rows = bad.rows()
    assert rows[0]['constraint'] == 'INST-3' and rows[0]['amount'] == 1


def test_checks_subset_and_unknown_id():
    rules = make_rules(H6)
    rep = validate(sched([img(0, 3601)]), rules, checks=['INST-1', 'INST-2'])
    assert rep.ok and rep.checks_run == ('INST-1', 'INST-2')
    with pytest.raises(ValueError, match='unknown check'):
        validate(sched([]), rules, checks=['INST-9'])


def test_empty_schedule_on_a_short_horizon_is_valid():
    assert_clean(validate(sched([]), make_rules(H6)))
