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

CP-SAT is an offline planner (not one the scheduler node runs): `--planner cpsat` makes the
first plan with `plan_cpsat` (or, with `--approved heuristic`, takes the heuristic cycle's,
whose blocks lie off CP-SAT's grid) and repairs it with `CpsatPlanner.repair`, each step
timed from building the changed scenario, as the cycle does; where the repair is not
validator-clean, the heuristic repair that judged its kept blocks is the result (and the
row says so). Writes runs/bench/replan/cpsat[-heuristic].json.

    .venv/bin/python bench/bench_replan.py [--planner heuristic|drl|cpsat] [--variants 1]
        [--time-limit 30] [--repair-limit 10] [--approved own|heuristic] [--scratch]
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

from carruthers_ros.cycle.outcome import CycleResult  # noqa: E402
from carruthers_ros.cycle.planning_cycle import run_planning_cycle  # noqa: E402
from carruthers_ros.cycle.request import CycleRequest, PlannerSettings  # noqa: E402
from carruthers_ros.model.blackouts import BlackoutSet  # noqa: E402
from carruthers_ros.model.builder import MaskTables  # noqa: E402
from carruthers_ros.model.cost import ScienceCost  # noqa: E402
from carruthers_ros.model.plan_changes import (changed_windows, compare_plans,  # noqa: E402
                                               kept_plan_of)
from carruthers_ros.model.scenario import load_scenario  # noqa: E402
from carruthers_ros.model.schedule import Blackout  # noqa: E402

H, D = 3600, 86400
START, END = '2025-11-10T00:00:00Z', '2025-12-10T00:00:00Z'
NOW = 5 * D


def changes(windows):
    """Return the mapping name -> the changed window list (start s, duration s, reason, id)."""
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


def cycle_row(result: CycleResult) -> dict:
    """Return a planning cycle's result as this bench's rows have it (as CP-SAT's are)."""
    return {'method': result.method, 'cost': result.cost, 'feasible': result.feasible,
            'changes': result.changes_record()}


def cpsat_first_plan(time_limit_s: float) -> dict:
    """CP-SAT's plan from scratch of the default month, as a cycle's result would give it."""
    from carruthers_ros.planners.cpsat import plan_cpsat     # lazy: OR-Tools, cpsat rows only
    scenario = load_scenario(start_utc=START, end_utc=END)
    cost = ScienceCost(scenario.instrument, scenario.stars, seed=0)
    result = plan_cpsat(scenario, cost, time_limit_s)
    return {'method': f'{result.method} ({result.status})', 'cost': result.cost,
            'feasible': result.feasible,
            'blocks': [(scenario.blocks[b].block_id, s) for b, s in result.placements]}


def cpsat_replan(changed, approved, windows, cost_before: float, time_limit_s: float,
                 scratch_s: float = 0.0) -> dict:
    """One change repaired by CP-SAT, from building the changed scenario on (as a cycle).

    With ``scratch_s``, also CP-SAT's plan of the change from scratch, outside the timing.
    """
    # lazy: OR-Tools, needed by the cpsat rows only
    from carruthers_ros.planners.cpsat import CpsatPlanner, plan_cpsat
    scenario = load_scenario(start_utc=START, end_utc=END)
    new = tuple(Blackout(*w) for w in changed)
    scenario = scenario.with_blackouts(BlackoutSet(2, new, 'bench'))
    cost = ScienceCost(scenario.instrument, scenario.stars, seed=0)
    freeze = NOW + PlannerSettings().uplink_lead_s
    kept, _ = kept_plan_of(scenario, approved, freeze)
    planner = CpsatPlanner(scenario, cost, tables=MaskTables(scenario), kept=kept)
    result = planner.repair(kept, time_limit_s)
    method = f'{result.method} repair ({result.status})'
    if not result.feasible and planner.judged is not None and planner.judged.feasible:
        # The caller's fall-back: the heuristic repair that judged the kept blocks.
        result, method = planner.judged, f'{planner.judged.method} repair (CP-SAT fell back)'
    after = [(scenario.blocks[b].block_id, s) for b, s in result.placements]
    report = compare_plans(scenario, approved, after,
                           changed_windows(tuple(Blackout(*w) for w in windows), new), freeze,
                           cost_before=cost_before, cost_after=result.cost)
    row = {'method': method, 'cost': result.cost, 'feasible': result.feasible,
           'changes': report.as_dict(), 'build_s': planner.build_s,
           'solve_s': getattr(result, 'solve_s', float('nan')),
           'n_candidates': planner.n_cand, 'fixed': len(planner.fixed),
           'slot_s': planner.config.slot_s, 'free_s': planner.free_s,
           'judged_cost': planner.judged.cost if planner.judged is not None else float('nan')}
    if scratch_s > 0:
        started = time.perf_counter()
        scratch = plan_cpsat(scenario, cost, scratch_s, tables=planner.tables)
        row.update(scratch_cost=scratch.cost, scratch_feasible=scratch.feasible,
                   scratch_s=time.perf_counter() - started)
    return row


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--planner', choices=('heuristic', 'drl', 'cpsat'), default='heuristic')
    parser.add_argument('--variants', type=int, default=1)
    parser.add_argument('--rollouts', type=int, default=50)
    parser.add_argument('--time-limit', type=float, default=30.0,
                        help='cpsat: seconds of the solve of its first plan')
    parser.add_argument('--repair-limit', type=float, default=10.0,
                        help='cpsat: seconds of the solve of each repair')
    parser.add_argument('--scratch', action='store_true',
                        help='cpsat: also plan each change from scratch (--time-limit), '
                             'outside the timing, for its J')
    parser.add_argument('--approved', choices=('own', 'heuristic'), default='own',
                        help="cpsat: repair its own first plan, or the heuristic cycle's")
    parser.add_argument('--out', default='runs/bench/replan')
    options = parser.parse_args(argv)
    for flag in ('time_limit', 'repair_limit'):
        if getattr(options, flag) <= 0:
            parser.error(f'--{flag.replace("_", "-")} must be > 0, got {getattr(options, flag)}')
    cpsat = options.planner == 'cpsat'
    scenario = load_scenario(start_utc=START, end_utc=END)
    settings = PlannerSettings(planner='heuristic' if cpsat else options.planner,
                               heuristic='d_optimal', variants=options.variants,
                               rollouts=options.rollouts)
    windows = tuple((w.start, w.duration, w.reason, w.window_id)
                    for w in scenario.blackouts.windows)
    base = CycleRequest(config=None, start_utc=START, end_utc=END, blackouts=windows,
                        revision=1, settings=settings)
    started = time.perf_counter()
    if cpsat and options.approved == 'own':
        first = cpsat_first_plan(options.time_limit)
        approved = tuple(first['blocks'])
    else:
        planned = run_planning_cycle(base, lambda *a: None)
        approved = planned.approved_blocks()
        first = cycle_row(planned)
    first_s = time.perf_counter() - started
    label = options.planner + ('-heuristic' if cpsat and options.approved == 'heuristic'
                               else '')
    print(f'first plan ({label}): {first["method"]}, J {first["cost"]:.4f}, '
          f'{"feasible" if first["feasible"] else "INFEASIBLE"}, {first_s:.1f} s', flush=True)
    rows = []
    for name, changed in changes(scenario.blackouts.windows).items():
        changed = tuple(sorted(changed))
        request = replace(base, blackouts=changed, revision=2, previous_blocks=approved,
                          now_s=NOW, previous_blackouts=windows,
                          previous_cost=first['cost'])
        started = time.perf_counter()
        try:
            result = (cpsat_replan(changed, approved, windows, first['cost'],
                                   options.repair_limit,
                                   options.time_limit if options.scratch else 0.0) if cpsat
                      else cycle_row(run_planning_cycle(request, lambda *a: None)))
        except ValueError as exc:            # a change the configuration refuses
            print(f'{name}: refused: {exc}')
            continue
        wall = time.perf_counter() - started - result.get('scratch_s', 0.0)
        counts = result['changes']['counts']
        share = {r: (c['kept'] / max(1, c['kept'] + c['moved'] + c['removed']))
                 for r, c in counts.items()}
        rows.append({'change': name, 'wall_s': wall, 'feasible': result['feasible'],
                     'method': result['method'], 'cost_before': first['cost'],
                     'cost_after': result['cost'], 'kept_share': share, 'counts': counts,
                     **{k: result[k] for k in ('build_s', 'solve_s', 'n_candidates', 'fixed',
                                               'slot_s', 'free_s', 'judged_cost',
                                               'scratch_cost', 'scratch_feasible',
                                               'scratch_s')
                        if k in result}})
        print(f'{name}: {wall:.1f} s, {result["method"]}, '
              f'{"feasible" if result["feasible"] else "INFEASIBLE"}, '
              f'J {first["cost"]:.4f} -> {result["cost"]:.4f}; kept: frozen '
              f'{100 * share["frozen"]:.0f} %, near the change {100 * share["near_change"]:.0f}'
              f' %, elsewhere {100 * share["elsewhere"]:.1f} %'
              + (f'; the heuristic repair it started from: J {result["judged_cost"]:.4f}'
                 if 'judged_cost' in result else '')
              + (f'; CP-SAT from scratch: J {result["scratch_cost"]:.4f} '
                 f'({100 * (result["cost"] / result["scratch_cost"] - 1):+.2f} %)'
                 if 'scratch_cost' in result else ''), flush=True)
    out = pathlib.Path(options.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / f'{label}.json').write_text(json.dumps(
        {'planner': label, 'first_plan_s': first_s, 'first_cost': first['cost'],
         'first_method': first['method'], 'approved': [list(b) for b in approved],
         'time_limit_s': options.time_limit if cpsat else None,
         'repair_limit_s': options.repair_limit if cpsat else None, 'changes': rows}, indent=1))
    return 0 if rows and all(r['feasible'] and r['wall_s'] <= 60 for r in rows) else 1


if __name__ == '__main__':
    sys.exit(main())
