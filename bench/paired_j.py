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
r"""Held-out J of saved schedules, as paired differences over many noise seeds.

    .venv/bin/python bench/paired_j.py --horizon one_month [--start S --end E] \
        A.schedule_msg.json B.schedule_msg.json ...

Each file is a Schedule message as JSON (`plan --out` writes `<method>.schedule_msg.json`).
Its images are read as they are, so schedules made with another block library (an older
commit) compare fairly. J is computed on every noise seed of `--seeds` (default 1-40, which
no planner selects on) and reported per schedule with its mean, and for every schedule after
the first as the paired difference to the first, with a 95 % interval (Student t). Each
schedule is also judged by the validator in both readings. One seed's noise (sigma ~ 0.10)
is larger than most planner differences; a difference inside its interval is a tie.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
from typing import List, Sequence

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def parse_seeds(text: str) -> List[int]:
    out: List[int] = []
    for part in text.split(','):
        if '-' in part:
            a, b = part.split('-')
            out += list(range(int(a), int(b) + 1))
        elif part:
            out.append(int(part))
    if not out:
        raise ValueError(f'no seeds in {text!r}')
    return out


def schedule_images(scenario, path: pathlib.Path):
    from carruthers_ros.model.schedule import Image
    msg = json.loads(path.read_text())
    t0 = int(scenario.t0.timestamp())
    images, stars, star_time = [], set(), 0
    for block in msg['blocks']:
        mine = [Image(im['start']['sec'] - t0, int(im['duration_s']), im['channel'],
                      im['filter'], im['target'])
                for im in block['nfi_images'] + block['wfi_images']]
        images += mine
        if block['kind'] == 'star' and mine:
            stars.add(block['target'])
            # time on stars as the paper's table counts it: first image to last image end
            star_time += max(i.end for i in mine) - min(i.start for i in mine)
    return msg.get('method', path.stem), images, len(stars), 100.0 * star_time / scenario.horizon


def interval(diff: Sequence[float]) -> float:
    from scipy import stats
    d = np.asarray(diff, float)
    return float(stats.t.ppf(0.975, len(d) - 1) * d.std(ddof=1) / np.sqrt(len(d)))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('schedules', nargs='+', type=pathlib.Path)
    parser.add_argument('--horizon', default='one_month')
    parser.add_argument('--start', default=None,
                        help='custom horizon start (UTC ISO-8601, with --end; as plan --start)')
    parser.add_argument('--end', default=None, help='custom horizon end (UTC ISO-8601)')
    parser.add_argument('--seeds', default='1-40')
    parser.add_argument('--labels', default='', help='comma-separated names for the files')
    parser.add_argument('--json', type=pathlib.Path, default=None, help='also write the rows')
    options = parser.parse_args(argv)
    from carruthers_ros.model.cost import ScienceCost
    from carruthers_ros.model.scenario import load_scenario
    from carruthers_ros.model.schedule import Schedule
    from carruthers_ros.model.validator import validate_readings
    seeds = parse_seeds(options.seeds)
    if len(seeds) < 2:
        print('paired_j: need at least two seeds for an interval', file=sys.stderr)
        return 2
    labels = [x for x in options.labels.split(',') if x]
    if (options.start is None) != (options.end is None):
        print('paired_j: --start and --end go together', file=sys.stderr)
        return 2
    if options.start:
        scenario = load_scenario(None, start_utc=options.start, end_utc=options.end)
    else:
        scenario = load_scenario(options.horizon)
    costs = [ScienceCost(scenario.instrument, scenario.stars, seed=s) for s in seeds]
    rows = []
    for n, path in enumerate(options.schedules):
        try:
            method, images, stars, pct = schedule_images(scenario, path)
        except (OSError, ValueError, KeyError, TypeError) as exc:
            print(f'paired_j: {path}: not a schedule message JSON ({exc})', file=sys.stderr)
            return 2
        report = validate_readings(Schedule(images, list(scenario.blackouts.windows)),
                                   scenario.rules)
        J = [c.J(c.observations_from_images(images)) for c in costs]
        rows.append({'label': labels[n] if n < len(labels) else f'{method} ({path.parent.name})',
                     'J': J, 'stars': stars, 'pct_time_on_stars': pct,
                     'passes': list(report.passed)})
    print(f'{scenario.name}, noise seeds {options.seeds} ({len(seeds)})')
    print('| schedule | mean J | # stars | % time on stars | passes readings | '
          'J - first | 95 % interval |')
    print('|---|---|---|---|---|---|---|')
    base = np.asarray(rows[0]['J'])
    for r in rows:
        d = np.asarray(r['J']) - base
        r['diff'], r['interval'] = float(d.mean()), interval(d) if r is not rows[0] else 0.0
        print(f'| {r["label"]} | {np.mean(r["J"]):.3f} | {r["stars"]} | '
              f'{r["pct_time_on_stars"]:.1f} | {", ".join(r["passes"]) or "none"} | '
              + ('- | - |' if r is rows[0] else f'{r["diff"]:+.3f} | ±{r["interval"]:.3f} |'))
    if options.json:
        options.json.write_text(json.dumps({'horizon': options.horizon, 'scenario': scenario.name,
                                            'start_utc': options.start,
                                            'end_utc': options.end, 'seeds': seeds,
                                            'rows': rows}, indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
