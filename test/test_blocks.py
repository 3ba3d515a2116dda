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
"""Activity blocks: structure, tier-1 certification, and the property that certified
blocks placed without overlap and outside blackouts never break INST-1..8."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from carruthers_ros.model.blocks import (MIN_EXPOSURE, ActivityBlock, sequence_from_steps,
                                         split_exposure, star_block, wheel_order)
from carruthers_ros.model.certification import certify_block, certify_library
from carruthers_ros.model.regimes import PowerRegimeTable
from carruthers_ros.model.rules import ImageTemplate, Limits, MissionRules
from carruthers_ros.model.schedule import Blackout, Schedule
from carruthers_ros.model.validator import validate

pytestmark = pytest.mark.unit

WHEEL = {'NFI': {'DARK': 0, 'A': 1, 'B': 2, 'C': 3, 'D': 4, 'E': 5},
         'WFI': {'DARK': 0, 'A': 1, 'B': 2, 'C': 3, 'D': 4, 'E': 5}}
BLOCKED = {'NFI': 'DARK', 'WFI': 'DARK'}
LIMITS = Limits()


def rules_for(targets, horizon, blocks=()):
    earth = sequence_from_steps('earth', 'earth', {'both': [['DARK', 300], ['A', 600]]})
    cal = sequence_from_steps('calibration', 'earth', {'both': [['DARK', 600], ['B', 300]]})
    table = PowerRegimeTable(['earth'] + list(targets),
                             np.ones((len(targets) + 1, horizon // 30), dtype=np.int8))
    return MissionRules(horizon=horizon, regimes=table,
                        filters={c: tuple(w) for c, w in WHEEL.items()},
                        blocked_filter=BLOCKED, earth_sequence=earth,
                        calibration_sequences=(), cal_sequence=cal)


def star(name, seconds):
    required = {(c, f): seconds[n % len(seconds)]
                for c in ('NFI', 'WFI') for n, f in enumerate('ABCDE')}
    return star_block(name, required, WHEEL, BLOCKED)


def test_exposures_split_to_an_hour_and_at_least_min_exposure():
    assert split_exposure(7300, LIMITS) == [2460, 2460, 2460]
    assert split_exposure(30, LIMITS) == [MIN_EXPOSURE]
    assert all(d <= 3600 and d % 30 == 0 for d in split_exposure(12345, LIMITS))


def test_wheel_order_takes_the_shorter_direction():
    positions = {'DARK': 0, 'A': 1, 'B': 2, 'C': 3, 'D': 4, 'E': 5}
    assert wheel_order(positions, 'DARK', ['E', 'D']) == ['E', 'D']
    assert wheel_order(positions, 'DARK', ['B', 'A']) == ['A', 'B']


def test_star_block_shape():
    b = star('star:HIP1', [4000, 900, 600, 300, 60])
    assert b.first_image_offset == LIMITS.slew_gap
    for channel in ('NFI', 'WFI'):
        images = b.images_on(channel)
        assert images[0].filter == 'DARK' and images[0].duration >= LIMITS.dark_min
        assert all(i.duration <= LIMITS.max_image for i in images)
        got = b.integration()
        assert got[(channel, 'A')] >= 4000 and got[(channel, 'E')] >= 60
    assert certify_block(b, rules_for([b.target], 4 * b.duration)).ok


def test_a_long_star_gets_a_second_dark_before_three_hours():
    b = star('star:HIP2', [3 * 3600, 3600])
    darks = [i for i in b.images_on('NFI') if i.filter == 'DARK']
    assert len(darks) >= 2
    assert certify_block(b, rules_for([b.target], 4 * b.duration)).ok


@pytest.mark.parametrize('broken, constraint', [
    # 29 s between different filters: INST-5.
    ((ImageTemplate(600, 300, 'NFI', 'DARK'), ImageTemplate(929, 300, 'NFI', 'A')), 'INST-5'),
    # No dark image at all and 3 h of open-filter imaging: SCI-1.
    (tuple(ImageTemplate(600 + 3600 * k, 3600, 'NFI', 'A') for k in range(3)), 'SCI-1'),
    # No lead-in: flush against a neighbour of another target, no slew time: INST-6.
    ((ImageTemplate(0, 600, 'NFI', 'DARK'),), 'INST-6'),
    # A 61-minute image: INST-3.
    ((ImageTemplate(600, 3660, 'NFI', 'DARK'),), 'INST-3'),
])
def test_certification_rejects_a_broken_block(broken, constraint):
    block = ActivityBlock('bad', 'star', 'star:HIP9', broken)
    cert = certify_block(block, rules_for(['star:HIP9'], 4 * block.duration))
    assert not cert.ok
    assert constraint in {v.constraint for v in cert.violations}


@pytest.mark.slow
def test_every_block_of_the_default_library_is_certified(small_scenario):
    certs = certify_library(small_scenario.blocks, small_scenario.rules)
    assert certs and all(c.ok for c in certs.values()), [
        (k, c.violations[:2]) for k, c in certs.items() if not c.ok]


LIBRARY = [star(f'star:HIP{n}', s) for n, s in enumerate(
    [[300], [2000, 600], [3700, 30, 900], [60], [5000, 1200, 300, 300, 300]])]
INST = tuple(f'INST-{k}' for k in range(1, 9))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(0, len(LIBRARY) - 1), st.integers(0, 40)),
                min_size=1, max_size=12),
       st.lists(st.tuples(st.integers(0, 200), st.integers(1, 20)), max_size=3))
def test_certified_blocks_without_overlap_outside_blackouts_never_break_inst(picks, windows):
    # Blocks one after another with random idle gaps (in 30 s cells), blackouts placed in gaps.
    t = 0
    images, blackouts, cursor = [], [], 0
    for n, (k, gap) in enumerate(picks):
        t += gap * 30
        block = LIBRARY[k]
        images += block.place(t)
        t += block.duration
    horizon = t + 3600
    # Blackouts only where they touch no image (INST-8 by construction).
    for start_cells, length_cells in windows:
        s, e = cursor + start_cells * 30, cursor + (start_cells + length_cells) * 30
        if e <= horizon and all(e <= i.start or i.end <= s for i in images):
            blackouts.append(Blackout(s, e - s, 'test', f'b{len(blackouts)}'))
            cursor = e
    rules = rules_for([b.target for b in LIBRARY], horizon + 30 * (-horizon % 30))
    report = validate(Schedule(images, blackouts), rules, checks=INST)
    assert report.ok, report.summary()
