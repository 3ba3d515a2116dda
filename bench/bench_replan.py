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
"""Time a replan of the one-month scenario, as the scheduler node runs it (target: <= 60 s).

One planning cycle plans the default scenario from scratch; then each change (the readiness
test's maneuver moved by 3 days, a new 12 h safe-mode window, a moved communications pass,
two added 3 h passes, a 3 h window inside the frozen day) is replanned by the same
`run_planning_cycle` the node's worker runs, with mission time 5 days into the horizon and
the default 24 h uplink lead. Prints, per change: wall time, feasibility, J before and
after, and the kept share per region; writes runs/bench/replan/<planner>.json.

    .venv/bin/python bench/bench_replan.py [--planner heuristic|drl] [--variants 1]
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time
from dataclasses import replace

# Judge the working tree, not an installed copy of the package.
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

from carruthers_ros.cycle.planning_cycle import run_planning_cycle  # noqa: E402
from carruthers_ros.cycle.request import CycleRequest, PlannerSettings  # noqa: E402
from carruthers_ros.model.scenario import load_scenario  # noqa: E402

H, D = 3600, 86400
START, END = '2025-11-10T00:00:00Z', '2025-12-10T00:00:00Z'
NOW = 5 * D


def changes(windows):
    """name -> the changed window list (start s, duration s, reason, id)."""
    w = [(x.start, x.duration, x.reason, x.window_id) for x in windows]
    maneuver = next(x for x in w if x[2] == 'maneuver')
    later = next(x for x in w if x[0] > NOW + D + 12 * H and x[2] == 'communications')
    return {
        'maneuver +3 days': [(s + 3 * D, d, r, i) if i == maneuver[3] else (s, d, r, i)
                             for s, d, r, i in w],
        'new 12 h window': w + [(9 * D + 2 * H, 12 * H, 'safe mode', 'safe-1')],
        'moved short window': [(s + D, d, r, i) if i == later[3] else (s, d, r, i)
                               for s, d, r, i in w],
        'two added 3 h passes': w + [(10 * D + 5 * H, 3 * H, 'pass', 'pass-1'),
                                     (16 * D + 2 * H, 3 * H, 'pass', 'pass-2')],
        'inside the frozen window': w + [(NOW + 14 * H, 3 * H, 'safe mode', 'safe-frozen')],
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--planner', choices=('heuristic', 'drl'), default='heuristic')
    parser.add_argument('--variants', type=int, default=1)
    parser.add_argument('--rollouts', type=int, default=50)
    parser.add_argument('--out', default='runs/bench/replan')
    options = parser.parse_args(argv)
    scenario = load_scenario(start_utc=START, end_utc=END)
    settings = PlannerSettings(planner=options.planner, heuristic='d_optimal',
                               variants=options.variants, rollouts=options.rollouts)
    windows = tuple((w.start, w.duration, w.reason, w.window_id)
                    for w in scenario.blackouts.windows)
    base = CycleRequest(config=None, start_utc=START, end_utc=END, blackouts=windows,
                        revision=1, settings=settings)
    started = time.perf_counter()
    first = run_planning_cycle(base, lambda *a: None)
    first_s = time.perf_counter() - started
    print(f'first plan ({options.planner}): {first["method"]}, J {first["cost"]:.4f}, '
          f'{"feasible" if first["feasible"] else "INFEASIBLE"}, {first_s:.1f} s', flush=True)
    approved = tuple((b['id'], b['start']['sec'] - first['schedule']['horizon_start']['sec'])
                     for b in first['schedule']['blocks'])
    rows = []
    for name, changed in changes(scenario.blackouts.windows).items():
        changed = tuple(sorted(changed))
        request = replace(base, blackouts=changed, revision=2, previous_blocks=approved,
                          now_s=NOW, previous_blackouts=windows,
                          previous_cost=first['cost'])
        started = time.perf_counter()
        try:
            result = run_planning_cycle(request, lambda *a: None)
        except ValueError as exc:            # a change the configuration refuses
            print(f'{name}: refused: {exc}')
            continue
        wall = time.perf_counter() - started
        counts = result['changes']['counts']
        share = {r: (c['kept'] / max(1, c['kept'] + c['moved'] + c['removed']))
                 for r, c in counts.items()}
        rows.append({'change': name, 'wall_s': wall, 'feasible': result['feasible'],
                     'method': result['method'], 'cost_before': first['cost'],
                     'cost_after': result['cost'], 'kept_share': share, 'counts': counts})
        print(f'{name}: {wall:.1f} s, {result["method"]}, '
              f'{"feasible" if result["feasible"] else "INFEASIBLE"}, '
              f'J {first["cost"]:.4f} -> {result["cost"]:.4f}; kept: frozen '
              f'{100 * share["frozen"]:.0f} %, near the change {100 * share["near_change"]:.0f}'
              f' %, elsewhere {100 * share["elsewhere"]:.1f} %', flush=True)
    out = pathlib.Path(options.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / f'{options.planner}.json').write_text(json.dumps(
        {'planner': options.planner, 'first_plan_s': first_s, 'first_cost': first['cost'],
         'changes': rows}, indent=1))
    return 0 if rows and all(r['feasible'] and r['wall_s'] <= 60 for r in rows) else 1


if __name__ == '__main__':
    sys.exit(main())
