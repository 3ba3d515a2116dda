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
"""Blackout revisions: updates apply whole or not at all, each rejection says why."""

import math

import pytest

from carruthers_ros.model.blackouts import (BlackoutChange, BlackoutRules, BlackoutSet,
                                            BlackoutUpdateError, apply_change, cadence_windows,
                                            parse_utc)
from carruthers_ros.model.schedule import Blackout

pytestmark = pytest.mark.unit

RULES = BlackoutRules(horizon=10 * 86400)
CURRENT = BlackoutSet(3, (Blackout(3600, 7200, 'communications', 'comm-1'),
                          Blackout(86400, 3600, 'maneuver', 'sk-1')))


def test_add_remove_shift_make_the_next_revision():
    change = BlackoutChange(3, add=(Blackout(201600, 1800, 'momentum_dump', 'dump-1'),),
                            remove=('comm-1',), shift=(('sk-1', 3 * 86400),), reason='test')
    new = apply_change(CURRENT, change, RULES)
    assert new.revision == 4 and new.reason == 'test'
    assert [w.window_id for w in new.windows] == ['dump-1', 'sk-1']
    assert new.by_id()['sk-1'].start == 86400 + 3 * 86400
    assert CURRENT.revision == 3 and len(CURRENT.windows) == 2      # untouched


@pytest.mark.parametrize('change, reason', [
    (BlackoutChange(2, remove=('comm-1',)), 'stale update'),
    (BlackoutChange(3), 'empty update'),
    (BlackoutChange(3, remove=('nope',)), 'unknown window'),
    (BlackoutChange(3, shift=(('nope', 30),)), 'unknown window'),
    (BlackoutChange(3, shift=(('sk-1', 45),)), 'multiple of 30'),
    (BlackoutChange(3, shift=(('sk-1', math.nan),)), 'finite'),
    (BlackoutChange(3, add=(Blackout(7200, -30, 'x', 'neg'),)), 'end is not after start'),
    (BlackoutChange(3, add=(Blackout(10 * 86400 - 60, 120, 'x', 'late'),)), 'outside the horizon'),
    (BlackoutChange(3, add=(Blackout(-60, 120, 'x', 'early'),)), 'outside the horizon'),
    (BlackoutChange(3, add=(Blackout(5400, 3600, 'x', 'over'),)), 'overlap'),
    (BlackoutChange(3, add=(Blackout(20000, 3600, 'x', 'comm-1'),)), 'id is taken'),
    (BlackoutChange(3, add=(Blackout(math.nan, 3600, 'x', 'nan'),)), 'finite'),
    (BlackoutChange(3, add=(Blackout(20000, 3600, 'x', ''),)), 'needs an id'),
])
def test_bad_updates_are_rejected_with_a_reason(change, reason):
    with pytest.raises(BlackoutUpdateError, match=reason):
        apply_change(CURRENT, change, RULES)


def test_overlap_allowed_when_configured():
    rules = BlackoutRules(horizon=10 * 86400, allow_overlap=True)
    new = apply_change(CURRENT, BlackoutChange(3, add=(Blackout(5400, 3600, 'x', 'over'),)), rules)
    assert len(new.windows) == 3


def test_cadence_places_dated_windows_first_and_skips_colliding_repeats():
    t0 = parse_utc('2026-01-07T00:00:00Z')
    windows = cadence_windows(t0, 3 * 86400, [
        {'reason': 'communications', 'prefix': 'comm', 'duration_h': 4, 'every_h': 12},
        {'reason': 'maneuver', 'id': 'hoi', 'start_utc': '2026-01-08T06:00:00Z',
         'duration_h': 12}])
    ids = [w.window_id for w in windows]
    assert 'hoi' in ids
    hoi = next(w for w in windows if w.window_id == 'hoi')
    assert all(w is hoi or w.end <= hoi.start or hoi.end <= w.start for w in windows)
    assert all(w.end <= 3 * 86400 for w in windows)


def test_cadence_phase_before_t0_and_bad_durations():
    t0 = parse_utc('2026-01-07T00:00:00Z')

    def comm(**kw):
        return cadence_windows(t0, 86400, [dict({'reason': 'communications',
                                                 'duration_h': 4, 'every_h': 12}, **kw)])
    # a phase far before t0 is the same cadence as its first occurrence inside the horizon
    # (and is found at once: the fuzz test met first_h = -10^6 h, which walked 10^8 periods)
    far = comm(first_h=-1e6 * 12 - 6)
    assert [w.start for w in far] == [w.start for w in comm(first_h=6)] == [6 * 3600,
                                                                           18 * 3600]
    for bad in ({'duration_h': 0}, {'duration_h': -1}):
        with pytest.raises(ValueError, match='duration_h must be positive'):
            comm(**bad)
