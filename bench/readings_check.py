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
r"""Every planner's schedules of a horizon, judged in both of the validator's readings.

    .venv/bin/python bench/readings_check.py --horizon one_month --out out/readings/one_month \
        [--cpsat-s 120] [--policy policies/one_month/model.zip --episodes 50]

Plans the horizon with the three heuristics (their best of 3 variants), CP-SAT (one solve of
--cpsat-s seconds; 0 skips it) and, given --policy, every episode of a DRL rollout. Each
schedule is validated in the mission reading and in the paper's (docs/validator.md); the table
gives the violations of each, SCI-1's dark-free stretches under the wall-clock reading, and J on
seed 0. The schedules are written as Schedule messages under --out, for bench/paired_j.py.
Exit status 1 if any schedule fails either reading.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--horizon', default='one_month')
    parser.add_argument('--out', type=pathlib.Path, required=True)
    parser.add_argument('--cpsat-s', type=float, default=120.0)
    parser.add_argument('--policy', default='')
    parser.add_argument('--episodes', type=int, default=50)
    parser.add_argument('--no-heuristics', action='store_true',
                        help='skip the heuristics (two months: 6 minutes each on 2 cores)')
    options = parser.parse_args(argv)
    from carruthers_ros.interfaces.convert import schedule_message_dict
    from carruthers_ros.model.cost import ScienceCost
    from carruthers_ros.planners.cpsat import plan_cpsat
    from carruthers_ros.model.scenario import load_scenario
    from carruthers_ros.model.validator import MISSION, PAPER, validate
    from carruthers_ros.tools.plan_cli import run_heuristics
    scenario = load_scenario(options.horizon)
    options.out.mkdir(parents=True, exist_ok=True)
    schedules = []                                  # (label, placements, images, J seed 0)
    started = time.perf_counter()
    for r in ([] if options.no_heuristics else run_heuristics(scenario, variants=3)):
        schedules.append((r.method, r.placements, r.schedule, r.cost))
    if options.cpsat_s > 0:
        cost = ScienceCost(scenario.instrument, scenario.stars, seed=0)
        r = plan_cpsat(scenario, cost, time_limit_s=options.cpsat_s, workers=2)
        schedules.append((f'cpsat ({r.status}, {options.cpsat_s:.0f} s)', r.placements,
                          r.schedule, r.cost))
    if options.policy:
        from carruthers_ros.drl.rollout import rollout
        from carruthers_ros.model.schedule import schedule_of
        from carruthers_ros.drl.training import ProblemSpec
        meta = json.loads((pathlib.Path(options.policy).parent / 'training.json').read_text())
        ro = rollout(ProblemSpec(horizon=options.horizon), options.policy, options.episodes,
                     env_overrides=meta['env_overrides'], progress=False)
        for e in ro.episodes:
            schedules.append((f'drl episode {e.episode}', e.placements,
                              schedule_of(scenario, e.placements), e.cost))
    print(f'{options.horizon}: {len(schedules)} schedules planned in '
          f'{time.perf_counter() - started:.0f} s')
    print('| schedule | J, seed 0 | mission reading | paper reading | SCI-1 stretches |')
    print('|---|---|---|---|---|')
    failed = 0
    rows = []
    for label, placements, schedule, J in schedules:
        verdict = {}
        for readings in (MISSION, PAPER):
            report = validate(schedule, scenario.rules, readings=readings)
            verdict[readings] = {c: len(v) for c, v in report.by_constraint().items()}
        sci1 = verdict[MISSION].get('SCI-1', 0)
        failed += bool(verdict[MISSION] or verdict[PAPER])
        rows.append({'schedule': label, 'J': J, 'verdict': verdict})
        cell = {k: ', '.join(f'{c} x{n}' for c, n in v.items()) or 'passes'
                for k, v in verdict.items()}
        print(f'| {label} | {J:.3f} | {cell[MISSION]} | {cell[PAPER]} | {sci1} |')
        name = label.split(' (')[0].replace(' ', '_')
        (options.out / f'{name}.schedule_msg.json').write_text(json.dumps(
            schedule_message_dict(scenario, placements, label, J,
                                  not (verdict[MISSION] or verdict[PAPER])),
            indent=1))
    (options.out / 'readings.json').write_text(json.dumps(rows, indent=1))
    print(f'{len(schedules) - failed} of {len(schedules)} pass both readings')
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
