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
"""Plan a horizon with the heuristic planners and write what an operator reviews.

    ros2 run carruthers_ros plan --method a_optimal --horizon two_month --out plans/

Writes, per method: the schedule as JSON (model form and, where the message
package is built, the carruthers_interfaces/Schedule form), its validation
report, and a row of the paper's table (J, stars, % of the horizon on stars,
activity blocks, images); plus table.md and a timeline picture of the best one.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Callable, Dict, List, Optional, Sequence

from carruthers_ros.audit.plots import schedule_timeline
from carruthers_ros.model.blocks import STAR
from carruthers_ros.model.builder import MaskTables
from carruthers_ros.model.cost import ScienceCost
from carruthers_ros.model.scenario import Scenario, load_scenario
from carruthers_ros.planners.heuristics import METHOD_NAMES, RULES, HeuristicPlanner
from carruthers_ros.planners.result import PlanResult


def scenario_summary(scenario: Scenario) -> str:
    kinds: Dict[str, int] = {}
    for b in scenario.blocks:
        kinds[b.kind] = kinds.get(b.kind, 0) + 1
    reasons: Dict[str, int] = {}
    for w in scenario.blackouts.windows:
        reasons[w.reason] = reasons.get(w.reason, 0) + 1
    return (f'      scenario {scenario.name}: {scenario.t0:%Y-%m-%d} to '
            f'{scenario.t_end:%Y-%m-%d} UTC, '
            f'{scenario.horizon // scenario.step} steps of {scenario.step} s\n'
            f'      {len(scenario.stars)} calibration stars visible, {len(scenario.blocks)} '
            f'activity blocks ({", ".join(f"{v} {k}" for k, v in kinds.items())})\n'
            f'      blackout revision {scenario.blackouts.revision}: '
            f'{len(scenario.blackouts.windows)} windows '
            f'({", ".join(f"{v} {k}" for k, v in reasons.items())})')


def table_row(scenario: Scenario, result: PlanResult) -> Dict[str, object]:
    """The paper's columns for one schedule."""
    stars = set()
    star_time = 0
    for b, start in result.placements:
        block = scenario.blocks[b]
        if block.kind == STAR:
            stars.add(block.target)
            star_time += block.duration - block.first_image_offset
    return {'method': result.method, 'cost': result.cost, 'stars': len(stars),
            'pct_time_on_stars': 100.0 * star_time / scenario.horizon,
            'blocks': len(result.placements), 'images': len(result.schedule.images),
            'feasible': result.feasible, 'readings': list(result.report.passed),
            'wall_s': result.wall_s}


def feasible_cell(row: Dict[str, object]) -> str:
    """'yes' when a schedule passes both of the validator's readings; else which it passes."""
    if row['feasible']:
        return 'yes'
    passed = row.get('readings')
    if passed is None:
        return 'NO'
    return f'NO ({" and ".join(passed)} reading only)' if passed else 'NO (neither reading)'


def format_table(scenario: Scenario, rows: Sequence[Dict[str, object]]) -> str:
    lines = [f'| {scenario.name} | Cost J | # Stars | % Time on Stars | # Activity Blocks | '
             '# Images | Feasible | Wall time (s) |',
             '|---|---|---|---|---|---|---|---|']
    for r in rows:
        lines.append(f'| {r["method"]} | {r["cost"]:.2f} | {r["stars"]} | '
                     f'{r["pct_time_on_stars"]:.1f} | {r["blocks"]} | {r["images"]} | '
                     f'{feasible_cell(r)} | {r["wall_s"]:.1f} |')
    return '\n'.join(lines)


def run_heuristics(scenario: Scenario, methods: Sequence[str] = RULES, variants: int = 3,
                   seed: int = 0, progress: Optional[Callable[[str], None]] = None
                   ) -> List[PlanResult]:
    """The best instance of each heuristic, each validated and scored with the full J."""
    cost = ScienceCost(scenario.instrument, scenario.stars, seed=seed)
    tables = MaskTables(scenario)
    results = []
    for rule in methods:
        planner = HeuristicPlanner(scenario, rule, cost=cost, tables=tables, seed=seed,
                                   progress=progress)
        results.append(planner.plan(variants))
    return results


def schedule_json(scenario: Scenario, result: PlanResult) -> Dict[str, object]:
    """The model form: blocks with their UTC start, then every image."""
    from datetime import timedelta
    blocks = []
    for b, start in result.placements:
        block = scenario.blocks[b]
        blocks.append({'block_id': block.block_id, 'kind': block.kind, 'target': block.target,
                       'start_s': start,
                       'start_utc': (scenario.t0 + timedelta(seconds=start)).isoformat()})
    return {
        'scenario': scenario.name, 'horizon_start_utc': scenario.t0.isoformat(),
        'horizon_s': scenario.horizon, 'blackout_revision': scenario.blackouts.revision,
        'method': result.method, 'cost': result.cost, 'feasible': result.feasible,
        'blocks': blocks,
        'images': [{'start_s': i.start, 'duration_s': i.duration, 'channel': i.channel,
                    'filter': i.filter, 'target': i.target} for i in result.schedule.images],
    }


def write_results(scenario: Scenario, results: Sequence[PlanResult], out: Path) -> str:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for r in results:
        name = r.method
        (out / f'{name}.schedule.json').write_text(
            json.dumps(schedule_json(scenario, r), indent=1))
        (out / f'{name}.report.txt').write_text(r.report.summary(limit=200) + '\n')
        try:
            # lazy: needs the message package, which may not be built (ImportError below)
            from carruthers_ros.interfaces.convert import schedule_message_dict
            (out / f'{name}.schedule_msg.json').write_text(json.dumps(
                schedule_message_dict(scenario, r.placements, r.method, r.cost, r.feasible),
                indent=1))
        except ImportError:
            pass  # message package not built: the model form is still written
        rows.append(table_row(scenario, r))
    table = format_table(scenario, rows)
    (out / 'table.md').write_text(table + '\n')
    (out / 'table.json').write_text(json.dumps(rows, indent=1))
    feasible = [r for r in results if r.feasible]
    if feasible:
        best = min(feasible, key=lambda r: r.cost)
        schedule_timeline(scenario, best.placements, out / 'timeline.png',
                          f'{scenario.name}: {best.method}, J = {best.cost:.2f}, '
                          f'{len(best.placements)} activity blocks')
    return table


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description='Plan a horizon with the heuristic planners.')
    parser.add_argument('--method', action='append', choices=RULES,
                        help='heuristic (repeatable; default: all three)')
    parser.add_argument('--horizon', default=None, help='one_month (default) or two_month')
    parser.add_argument('--start', default=None, help='custom horizon start (UTC ISO-8601)')
    parser.add_argument('--end', default=None, help='custom horizon end (UTC ISO-8601)')
    parser.add_argument('--variants', type=int, default=3)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--out', default='out/plan')
    options = parser.parse_args(argv)
    try:
        scenario = load_scenario(options.horizon, start_utc=options.start, end_utc=options.end)
    except (ValueError, OSError) as exc:
        print(f'plan: {exc}', file=sys.stderr)
        return 2
    print(scenario_summary(scenario), flush=True)
    started = time.perf_counter()
    results = run_heuristics(scenario, options.method or RULES, options.variants, options.seed,
                             progress=lambda m: print(m, flush=True))
    print(write_results(scenario, results, Path(options.out)))
    print(f'{time.perf_counter() - started:.1f} s; written to {options.out}/')
    return 0 if all(r.feasible for r in results) else 1


if __name__ == '__main__':
    sys.exit(main())

__all__ = ['METHOD_NAMES', 'format_table', 'main', 'run_heuristics', 'scenario_summary',
           'table_row', 'write_results']
