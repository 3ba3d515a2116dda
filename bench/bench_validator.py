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
"""Time the exact validator on a synthetic, valid two-month schedule.

The schedule mirrors the paper's commissioning phase in size: 61 days, 350 targets in the
regime table (30 s cells), one blackout a day, ~4,700 images on the two channels, a daily Earth
sequence, a daily lamp calibration, one star block a day (regime 2 or 3) and two one-off
calibration sequences. It is built to satisfy all 19 constraints, so the benchmark also checks
that a realistic schedule validates clean.

    .venv/bin/python bench/bench_validator.py [--days 61] [--repeat 5]
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import time
from typing import List, Tuple

import numpy as np

# Judge the working tree, not an installed copy of the package.
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

from carruthers_ros.model.regimes import PowerRegimeTable  # noqa: E402
from carruthers_ros.model.rules import (DAY, HOUR, ImageTemplate, MissionRules,  # noqa: E402
                                        StaticSequence)
from carruthers_ros.model.schedule import Blackout, Image, Schedule  # noqa: E402
from carruthers_ros.model.validator import (BOTH, READINGS, validate,  # noqa: E402
                                            validate_readings)

STEP = 30
CHANNELS = ('NFI', 'WFI')
FILTERS = {'NFI': ('open', 'lya', 'oi', 'blocked'), 'WFI': ('open', 'lya', 'oi', 'blocked')}
BLOCKED = {'NFI': 'blocked', 'WFI': 'blocked'}
EARTH_SEQ = StaticSequence('earth-daily', 'earth', tuple(
    ImageTemplate(off, 600, c, f) for c in CHANNELS for off, f in ((0, 'open'), (630, 'lya'))))
CAL_SEQ = StaticSequence('lamp-cal', 'cal:lamp', tuple(
    ImageTemplate(0, 600, c, 'blocked') for c in CHANNELS))
ONE_OFF = tuple(StaticSequence(name, f'cal:{name}', tuple(
    ImageTemplate(0, 900, c, 'open') for c in CHANNELS)) for name in ('moon', 'jupiter'))

BLACKOUT_AT, BLACKOUT_LEN = 2 * HOUR, 1800      # day offsets
STAR_AT = 14 * HOUR
CAL_AT = 84000


def build(days: int = 61, n_targets: int = 350, seed: int = 0
          ) -> Tuple[Schedule, MissionRules]:
    rng = np.random.default_rng(seed)
    horizon = days * DAY
    n_cells = horizon // STEP
    fixed = ['earth', 'cal:lamp', 'cal:moon', 'cal:jupiter']
    stars = [f'star:HIP{1000 + n}' for n in range(n_targets - len(fixed))]
    targets = fixed + stars
    regime = np.ones((len(targets), n_cells), dtype=np.int8)
    images: List[Image] = []
    blackouts: List[Blackout] = []
    required = {}

    def put(t: int, dur: int, filt: str, target: str) -> int:
        for c in CHANNELS:
            images.append(Image(t, dur, c, filt, target))
        return t + dur

    def fill(t: int, until: int) -> int:
        """Earth imaging from t: dark, open, lya cycles with 30 s wheel gaps, ending <= until."""
        for dur, filt in [(300, 'blocked'), (3300, 'open'), (3300, 'lya')] * 40:
            if t + dur > until:
                break
            t = put(t, dur, filt, 'earth') + 30
        return t

    for day in range(days):
        d0 = day * DAY
        star = stars[day]
        t = put(d0, 600, 'open', 'earth') + 30                 # the Earth sequence
        t = put(t, 600, 'lya', 'earth') + 30
        t = fill(t, d0 + BLACKOUT_AT)
        blackouts.append(Blackout(d0 + BLACKOUT_AT, BLACKOUT_LEN, 'momentum dump',
                                  f'dump-{day}'))
        t = fill(d0 + BLACKOUT_AT + BLACKOUT_LEN + 30, d0 + STAR_AT - 600)
        s0 = d0 + STAR_AT
        if day in (10, 40):                                    # SCI-4 one-off calibrations
            seq = ONE_OFF[0 if day == 10 else 1]
            t = put(s0, 900, 'open', seq.target) + 600
        else:
            t = put(s0, 1200, 'open', star) + 30
            t = put(t, 1200, 'lya', star) + 30
            t = put(t, 1200, 'open', star) + 600
            # Power-negative while it is observed: regime 3 every fourth day, else regime 2.
            row = targets.index(star)
            regime[row, (s0 - HOUR) // STEP:(s0 + 2 * HOUR) // STEP] = 3 if day % 4 == 0 else 2
            for c in CHANNELS:
                required[(star, c, 'open')] = 2400
                required[(star, c, 'lya')] = 1200
        t = fill(t, d0 + CAL_AT - 600)
        put(d0 + CAL_AT, 600, 'blocked', 'cal:lamp')           # SCI-5 calibration
    # Texture for the regime rows of stars: forbidden and hot spells away from their own day.
    for row in range(len(fixed), len(targets)):
        own = row - len(fixed)
        for _ in range(12):
            a = int(rng.integers(0, n_cells - 1000))
            if abs(a * STEP - own * DAY) < 2 * DAY:
                continue
            regime[row, a:a + int(rng.integers(10, 1000))] = rng.choice([0, 2, 3])
    # Candidate stars nobody scheduled are not required (SCI-2).
    for star in stars[days:days + 50]:
        required[(star, 'NFI', 'open')] = 3600
    rules = MissionRules(horizon=horizon, regimes=PowerRegimeTable(targets, regime, STEP),
                         filters=FILTERS, blocked_filter=BLOCKED, earth_sequence=EARTH_SEQ,
                         calibration_sequences=ONE_OFF, cal_sequence=CAL_SEQ,
                         star_required=required)
    return Schedule(images=images, blackouts=blackouts), rules


def _time(label: str, schedule: Schedule, rules: MissionRules, repeat: int) -> None:
    """Best and median wall time of each reading and of both together."""
    for readings in READINGS + (BOTH,):
        times = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            report = (validate_readings(schedule, rules) if readings == BOTH
                      else validate(schedule, rules, readings=readings))
            times.append(time.perf_counter() - t0)
        print(f'{label}, {readings}: best {min(times) * 1e3:.0f} ms, median '
              f'{sorted(times)[len(times) // 2] * 1e3:.0f} ms over {repeat} runs; '
              f'{"OK" if report.ok else report.constraints}')


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--days', type=int, default=61)
    ap.add_argument('--repeat', type=int, default=5)
    ap.add_argument('--schedule', default='', help='also time a saved schedule message JSON '
                    '(plan --out writes <method>.schedule_msg.json)')
    ap.add_argument('--horizon', default='two_month', help="the --schedule's horizon")
    args = ap.parse_args()
    schedule, rules = build(args.days)
    per_ch = {c: sum(1 for i in schedule.images if i.channel == c) for c in CHANNELS}
    print(f'{args.days} days, {len(schedule.images)} images {per_ch}, '
          f'{len(schedule.blackouts)} blackouts, regime table {rules.regimes.regime.shape}')
    print(validate(schedule, rules).summary())
    _time('synthetic', schedule, rules, args.repeat)
    # One injected violation per family, to time the reporting path too.
    bad = Schedule(images=list(schedule.images), blackouts=list(schedule.blackouts))
    first = bad.images[0]
    bad.images[0] = Image(first.start, 3601, first.channel, first.filter, first.target)
    t0 = time.perf_counter()
    report = validate(bad, rules)
    print(f'with an injected fault: {(time.perf_counter() - t0) * 1e3:.0f} ms, '
          f'{len(report.violations)} violations {report.constraints}')
    if args.schedule:
        from carruthers_ros.model.scenario import load_scenario
        from paired_j import schedule_images
        scenario = load_scenario(args.horizon)
        _, images, _, _ = schedule_images(scenario, pathlib.Path(args.schedule))
        real = Schedule(images, list(scenario.blackouts.windows))
        _time(f'{args.schedule} ({len(images)} images)', real, scenario.rules, args.repeat)


if __name__ == '__main__':
    main()
