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
"""CP-SAT against the heuristics on the paper's horizons, at several time limits.

For each horizon: the three heuristics (one unperturbed variant each), the A-optimal
heuristic on the CP-SAT slot grid (the warm start), CP-SAT warm-started from it at each
time limit, and optionally CP-SAT from a cold start. Every schedule is validated and scored
with the full J. Prints the paper's table per horizon plus the solver's columns, and writes
JSON (with each run's incumbent trajectory) for docs/cpsat.md.

    .venv/bin/python bench/bench_cpsat.py [--horizon one_month two_month] [--limits 30 120]
        [--cold 120] [--workers 2] [--out out/bench_cpsat.json]
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

from carruthers_ros.model.builder import MaskTables  # noqa: E402
from carruthers_ros.model.cost import ScienceCost  # noqa: E402
from carruthers_ros.planners.cpsat import CpsatConfig, CpsatPlanner  # noqa: E402
from carruthers_ros.planners.heuristics import RULES, HeuristicPlanner  # noqa: E402
from carruthers_ros.model.scenario import load_scenario  # noqa: E402
from carruthers_ros.tools.plan_cli import format_table, table_row  # noqa: E402


def log(message: str) -> None:
    print(f'[{time.strftime("%H:%M:%S")}] {message}', flush=True)


def run_horizon(name: str, limits, cold, workers: int, seed: int):
    t0 = time.perf_counter()
    scenario = load_scenario(name)
    tables = MaskTables(scenario)
    cost = ScienceCost(scenario.instrument, scenario.stars, seed=seed)
    log(f'{name}: scenario + tables {time.perf_counter() - t0:.1f} s, {len(scenario.stars)} stars')
    rows, runs = [], []
    for rule in RULES:
        result = HeuristicPlanner(scenario, rule, cost=cost, tables=tables, seed=seed).plan(1)
        rows.append(table_row(scenario, result))
        log(f'{name}: {result.method} J = {result.cost:.3f} ({result.wall_s:.1f} s)')
    planner = CpsatPlanner(scenario, cost, tables=tables, config=CpsatConfig(seed=seed),
                           hint='grid', progress=log)
    grid = planner.grid_result
    rows.append(table_row(scenario, grid))
    log(f'{name}: model built in {planner.build_s:.1f} s (grid hint included), '
        f'{planner.n_cand} candidates')
    for limit in limits:
        result = planner.solve(limit, workers=workers)
        result.method = f'cpsat {limit:.0f} s (grid hint)'
        row = table_row(scenario, result)
        row.update(_solver_columns(result))
        rows.append(row)
        runs.append(_run_json(result))
        log(f'{name}: {result.method}: J = {result.cost:.3f}, proxy {result.proxy:.6g}, bound '
            f'{result.bound:.6g}, gap {result.gap:.1%}, {result.report.constraints or "clean"}')
    info = {'candidates': planner.n_cand, 'slots': planner.n_slots,
            'stars': len(scenario.stars), 'grid_hint_s': grid.wall_s,
            'build_s': planner.build_s}
    if cold:
        planner = CpsatPlanner(scenario, cost, tables=tables, config=CpsatConfig(seed=seed),
                               hint=None, progress=log)
        result = planner.solve(cold, workers=workers)
        result.method = f'cpsat {cold:.0f} s (cold)'
        row = table_row(scenario, result)
        row.update(_solver_columns(result))
        rows.append(row)
        runs.append(_run_json(result))
        log(f'{name}: {result.method}: {result.status}, J = {result.cost:.3f}')
    log(f'{name}: total {time.perf_counter() - t0:.0f} s')
    return scenario, rows, runs, info


def _solver_columns(result):
    first = result.incumbents[0].wall_s if result.incumbents else float('nan')
    return {'status': result.status, 'proxy': result.proxy, 'bound': result.bound,
            'gap': result.gap, 'build_s': result.build_s, 'solve_s': result.solve_s,
            'first_incumbent_s': first, 'time_limit_s': result.time_limit_s,
            'violations': list(result.report.constraints)}


def _run_json(result):
    return {'method': result.method, 'status': result.status, 'J': result.cost,
            'incumbents': [vars(i) for i in result.incumbents], 'notes': result.notes}


def solver_table(rows) -> str:
    lines = ['| run | status | proxy | bound | gap | first incumbent (s) | build (s) | '
             'solve (s) |', '|---|---|---|---|---|---|---|---|']
    for r in rows:
        if 'status' not in r:
            continue
        lines.append(f'| {r["method"]} | {r["status"]} | {r["proxy"]:.5g} | {r["bound"]:.5g} | '
                     f'{100 * r["gap"]:.1f} % | {r["first_incumbent_s"]:.1f} | '
                     f'{r["build_s"]:.1f} | {r["solve_s"]:.1f} |')
    return '\n'.join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--horizon', nargs='+', default=['one_month', 'two_month'])
    parser.add_argument('--limits', nargs='+', type=float, default=[30.0, 120.0])
    parser.add_argument('--cold', type=float, default=0.0,
                        help='also run CP-SAT without a hint for this many seconds')
    parser.add_argument('--workers', type=int, default=2)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--out', default='out/bench_cpsat.json')
    options = parser.parse_args(argv)
    out = {}
    for name in options.horizon:
        scenario, rows, runs, info = run_horizon(name, options.limits, options.cold,
                                                 options.workers, options.seed)
        print()
        print(format_table(scenario, rows))
        print()
        print(solver_table(rows))
        print(flush=True)
        out[name] = {'rows': rows, 'runs': runs, 'info': info}
    path = pathlib.Path(options.out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=1, default=float))
    log(f'written {path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
