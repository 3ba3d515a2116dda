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
"""Plan a horizon with the heuristic planners (or CP-SAT) and write what an operator reviews.

    ros2 run carruthers_ros plan --method a_optimal --horizon two_month --out plans/
    ros2 run carruthers_ros plan --method cpsat --time-limit 120 --out plans/

Writes, per method: the schedule as JSON (model form and, where the message
package is built, the carruthers_interfaces/Schedule form), its validation
report, and a row of the paper's table (J, stars, % of the horizon on stars,
activity blocks, images); plus table.md and a timeline picture of the best one.

A replan repairs an approved plan (a `<method>.schedule.json` this tool wrote) under the
scenario's blackouts as they are now (``--config``: a scenario config with the changed
windows), with the freeze at mission time + the uplink lead (docs/replanning.md):

    plan --method cpsat --method d_optimal --approved plans/cpsat.schedule.json \
        --now 2025-11-15T00:00:00Z --config changed_scenario.yaml --out replan/

Each method repairs it (the heuristics fill the freed time, CP-SAT fixes the kept blocks
as intervals at their seconds); where CP-SAT's repair is not validator-clean, the heuristic
repair that judged its kept blocks is the result, and the notes say so. What changed
(kept, moved, removed, added: frozen, near a changed window, elsewhere) is printed and
written to `<method>.changes.json`. Inside the frozen window a replan only removes what the
blackouts rule out, unless ``--change-frozen`` gives the operator's consent to replace a
removed required sequence there; every frozen block removed or moved is printed with its
reason, and so is CP-SAT's fallback to the heuristic repair. An approved plan naming a block
the scenario does not know, or a start off the horizon or its grid, is refused (exit 2):
nothing is replanned. CP-SAT runs here, offline: the scheduler node plans with the
heuristics or the DRL policy.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable, Dict, List, Optional, Sequence, Tuple

from carruthers_ros.audit.plots import schedule_timeline
from carruthers_ros.model.blackouts import parse_utc
from carruthers_ros.model.blocks import STAR
from carruthers_ros.model.builder import KeptPlan, MaskTables
from carruthers_ros.model.cost import ScienceCost
from carruthers_ros.model.mission import MissionStateError, load_dates
from carruthers_ros.model.plan_changes import (PlanChanges, changed_windows, compare_plans,
                                               frozen_changes, kept_plan_of)
from carruthers_ros.model.scenario import Scenario, ScenarioError, load_scenario
from carruthers_ros.model.schedule import Blackout
from carruthers_ros.planners.heuristics import METHOD_NAMES, RULES, HeuristicPlanner
from carruthers_ros.planners.result import PlanResult

CPSAT = 'cpsat'
METHODS = RULES + (CPSAT,)


@dataclass(frozen=True)
class ApprovedPlan:
    """An approved plan read back from a `<method>.schedule.json` of this tool.

    :param blocks: (block id, start s from the horizon start) of each block.
    :param blackouts: the windows it was planned under (empty when the file predates them).
    """

    path: Path
    method: str
    cost: float
    blocks: Tuple[Tuple[str, int], ...]
    blackouts: Tuple[Blackout, ...]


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
            + (f'      SCI-4: {len(scenario.sci4_not_visible)} calibration targets not visible '
               f'in this horizon, not due here: {", ".join(scenario.sci4_not_visible)}\n'
               if scenario.sci4_not_visible else '') +
            f'      blackout revision {scenario.blackouts.revision}: '
            f'{len(scenario.blackouts.windows)} windows '
            f'({", ".join(f"{v} {k}" for k, v in reasons.items())})')


def table_row(scenario: Scenario, result: PlanResult) -> Dict[str, object]:
    """Return the paper's columns for one schedule."""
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
    """Return the best instance of each heuristic, each validated and scored with the full J."""
    cost = ScienceCost(scenario.instrument, scenario.stars, seed=seed)
    tables = MaskTables(scenario)
    results = []
    for rule in methods:
        planner = HeuristicPlanner(scenario, rule, cost=cost, tables=tables, seed=seed,
                                   progress=progress)
        results.append(planner.plan(variants))
    return results


def run_cpsat(scenario: Scenario, time_limit_s: float, seed: int = 0,
              progress: Optional[Callable[[str], None]] = None,
              kept: Optional[KeptPlan] = None) -> PlanResult:
    """CP-SAT's plan from scratch, or with ``kept`` its repair.

    A repair that is not validator-clean falls back to the heuristic repair that judged its kept
    blocks.
    """
    # lazy: CP-SAT needs OR-Tools, which planning with the heuristics does not
    from carruthers_ros.planners.cpsat import CpsatConfig, CpsatPlanner, plan_cpsat
    cost = ScienceCost(scenario.instrument, scenario.stars, seed=seed)
    if kept is None:
        return plan_cpsat(scenario, cost, time_limit_s, progress=progress,
                          config=CpsatConfig(seed=seed))
    planner = CpsatPlanner(scenario, cost, config=CpsatConfig(seed=seed), progress=progress,
                           kept=kept)
    result = planner.repair(kept, time_limit_s)
    if result.feasible or planner.judged is None or not planner.judged.feasible:
        return result
    fallback = planner.judged
    fallback.fallback = (f'CP-SAT to the {fallback.method} repair: the CP-SAT repair is not '
                         'validator-clean')
    fallback.notes = list(result.notes) + [
        f'CP-SAT fell back: the {fallback.method} repair that judged the kept blocks is the '
        f'result (J = {fallback.cost:.4f})'] + list(fallback.notes)
    fallback.wall_s = result.wall_s
    return fallback


def read_approved(path: Path, scenario: Scenario) -> ApprovedPlan:
    """Read an approved plan this tool wrote, checked against the scenario's horizon.

    ValueError with the reason when the file is not such a plan or is for another horizon.
    """
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise ValueError(f'cannot read the approved plan {path}: {exc}') from None
    if not isinstance(data, dict) or not isinstance(data.get('blocks'), list):
        raise ValueError(f'{path}: not a schedule this tool wrote (no "blocks" list)')
    start = data.get('horizon_start_utc')
    if start != scenario.t0.isoformat() or data.get('horizon_s') != scenario.horizon:
        raise ValueError(f'{path}: planned for the horizon from {start} '
                         f'({data.get("horizon_s")} s), the scenario runs from '
                         f'{scenario.t0.isoformat()} ({scenario.horizon} s)')
    try:
        blocks = tuple((str(b['block_id']), int(b['start_s'])) for b in data['blocks'])
        windows = tuple(Blackout(int(w['start_s']), int(w['duration_s']), str(w['reason']),
                                 str(w.get('window_id', '')))
                        for w in data.get('blackouts', ()))
    except (KeyError, TypeError, ValueError, OverflowError) as exc:
        raise ValueError(f'{path}: a block or blackout without its fields ({exc})') from None
    # A block the replan cannot keep as approved is an error in the plan, not a block to drop:
    # refused before anything is replanned, so nothing of the plan is removed by it.
    known = {b.block_id for b in scenario.blocks}
    bad = [f'{block_id!r} (not a block of scenario {scenario.name})'
           for block_id, _ in blocks if block_id not in known]
    bad += [f'{block_id} at start_s {start} (outside the horizon, 0 to {scenario.horizon} s)'
            for block_id, start in blocks if not 0 <= start < scenario.horizon]
    bad += [f'{block_id} at start_s {start} (not on the {scenario.step} s grid)'
            for block_id, start in blocks
            if 0 <= start < scenario.horizon and start % scenario.step]
    if bad:
        more = f' and {len(bad) - 5} more' if len(bad) > 5 else ''
        raise ValueError(f'{path}: {len(bad)} approved block(s) cannot be replanned: '
                         + '; '.join(bad[:5]) + more + ' (nothing was replanned)')
    return ApprovedPlan(Path(path), str(data.get('method', '')),
                        float(data.get('cost', float('nan'))), blocks, windows)


def mission_seconds(scenario: Scenario, now_utc: str) -> int:
    """Mission time as seconds from the horizon start; ValueError past the horizon's end."""
    try:
        now = datetime.fromisoformat(now_utc.replace('Z', '+00:00'))
    except ValueError:
        raise ValueError(f'--now {now_utc!r} is not an ISO-8601 time') from None
    if now.tzinfo is None:
        now = now.replace(tzinfo=timezone.utc)
    seconds = int((now - scenario.t0).total_seconds())
    if seconds >= scenario.horizon:
        raise ValueError(f'mission time {now_utc} is after the horizon end '
                         f'({scenario.t_end.isoformat()}): nothing is left to replan')
    return seconds


def replan(scenario: Scenario, approved: ApprovedPlan, now_s: int, methods: Sequence[str],
           uplink_lead_s: int = 86400, variants: int = 1, seed: int = 0,
           time_limit_s: float = 30.0, progress: Optional[Callable[[str], None]] = None,
           change_frozen: bool = False) -> List[Tuple[PlanResult, PlanChanges]]:
    """Each method's repair of ``approved``, and what it changed.

    ``change_frozen``: the operator's consent to change the frozen window (`KeptPlan`).
    Each result's ``frozen_changes`` names every frozen block removed or moved, with its
    reason (`model.plan_changes.frozen_changes`).
    """
    freeze = max(0, now_s + int(uplink_lead_s))
    kept, unknown = kept_plan_of(scenario, approved.blocks, freeze, change_frozen, now_s)
    if unknown and progress:
        progress(f'{len(unknown)} approved blocks are not in this scenario\'s library: '
                 + ', '.join(unknown[:5]))
    changed = changed_windows(approved.blackouts, scenario.blackouts.windows)
    out = []
    tables = None
    for method in methods:
        if method == CPSAT:
            result = run_cpsat(scenario, time_limit_s, seed, progress, kept=kept)
        else:
            tables = tables or MaskTables(scenario)
            cost = ScienceCost(scenario.instrument, scenario.stars, seed=seed)
            result = HeuristicPlanner(scenario, method, cost=cost, tables=tables, seed=seed,
                                      progress=progress).repair(kept, variants=variants)
        after = [(scenario.blocks[b].block_id, s) for b, s in result.placements]
        changes = compare_plans(scenario, approved.blocks, after, changed, freeze,
                                cost_before=approved.cost, cost_after=result.cost)
        found = frozen_changes(scenario, changes, result.dropped, change_frozen)
        result.frozen_changes = [c.line for c in found]
        result.notes.append('what changed: ' + changes.summary())
        result.notes += [f'frozen window: {line}' for line in result.frozen_changes]
        out.append((result, changes))
    return out


def schedule_json(scenario: Scenario, result: PlanResult) -> Dict[str, object]:
    """Return the model form: blocks with their UTC start, then every image."""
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
        # The windows it was planned under: a later replan names the ones that changed.
        'blackouts': [{'start_s': w.start, 'duration_s': w.duration, 'reason': w.reason,
                       'window_id': w.window_id} for w in scenario.blackouts.windows],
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


def check_dates(start_utc: str, end_utc: str, config: Optional[str] = None) -> None:
    """Refuse a --start/--end the mission cannot plan, with the reason.

    A horizon inside the mission's dates, from 00:00 UTC, at least a day long
    (MissionDates.check_horizon); MissionStateError or ValueError (not a time) otherwise.
    """
    start, end = parse_utc(start_utc), parse_utc(end_utc)
    if end <= start:
        raise MissionStateError(f'--end {end_utc} is not after --start {start_utc}')
    load_dates(config).check_horizon(start, end)


def main(argv=None) -> int:
    if '--rolling' in (sys.argv[1:] if argv is None else argv):
        # consecutive months from the mission state: its own options (tools/rolling_cli.py)
        from carruthers_ros.tools.rolling_cli import main as rolling_main
        return rolling_main(argv)
    parser = argparse.ArgumentParser(
        description='Plan a horizon with the heuristic planners or CP-SAT, or repair an '
                    'approved plan (docs/replanning.md).')
    parser.add_argument('--method', action='append', choices=METHODS,
                        help='heuristic, or cpsat (repeatable; default: the three heuristics)')
    parser.add_argument('--horizon', default=None, help='one_month (default) or two_month')
    parser.add_argument('--start', default=None, help='custom horizon start (UTC ISO-8601)')
    parser.add_argument('--end', default=None, help='custom horizon end (UTC ISO-8601)')
    parser.add_argument('--config', default=None,
                        help='scenario config (default: config/scenario.yaml)')
    parser.add_argument('--variants', type=int, default=3)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--time-limit', type=float, default=60.0,
                        help='cpsat: seconds of the solve (a repair: 30 s is plenty)')
    parser.add_argument('--approved', default=None,
                        help='replan: the approved plan to repair (a <method>.schedule.json)')
    parser.add_argument('--now', default=None,
                        help='replan: mission time (UTC ISO-8601); blocks before it + the '
                             'uplink lead are frozen')
    parser.add_argument('--uplink-lead', type=int, default=86400,
                        help='replan: seconds after mission time that are frozen')
    parser.add_argument('--change-frozen', action='store_true',
                        help='replan: the operator consents to changes of the frozen window '
                             '(a required sequence may replace one the blackouts rule out); '
                             'without it the frozen window only loses what they rule out')
    parser.add_argument('--out', default='out/plan')
    options = parser.parse_args(argv)
    methods = list(dict.fromkeys(options.method or RULES))
    bad = [f'--{name} must be > 0, got {value}' for name, value in
           (('variants', options.variants), ('time-limit', options.time_limit)) if value <= 0]
    if options.uplink_lead < 0:
        bad.append(f'--uplink-lead must be >= 0, got {options.uplink_lead}')
    if (options.approved is None) != (options.now is None):
        bad.append('a replan needs both --approved and --now')
    if (options.start is None) != (options.end is None):
        bad.append('a custom horizon needs both --start and --end')
    if bad:
        print('plan: ' + '; '.join(bad), file=sys.stderr)
        return 2
    try:
        if options.start is not None:
            check_dates(options.start, options.end, options.config)
        scenario = load_scenario(options.horizon, config=options.config,
                                 start_utc=options.start, end_utc=options.end)
        if options.approved is not None:
            approved = read_approved(Path(options.approved), scenario)
            now_s = mission_seconds(scenario, options.now)
    except (ValueError, OSError, ScenarioError, MissionStateError) as exc:
        print(f'plan: {exc}', file=sys.stderr)
        return 2
    print(scenario_summary(scenario), flush=True)
    started = time.perf_counter()
    progress = lambda m: print(m, flush=True)  # noqa: E731
    if options.approved is not None:
        repaired = replan(scenario, approved, now_s, methods, options.uplink_lead,
                          options.variants, options.seed, options.time_limit, progress,
                          options.change_frozen)
        results = [r for r, _ in repaired]
        out = Path(options.out)
        out.mkdir(parents=True, exist_ok=True)
        for result, changes in repaired:
            print(f'{result.method}: {changes.summary()}')
            frozen = list(result.frozen_changes)
            print(f'{result.method}: frozen window: '
                  + (f'{len(frozen)} change(s)' if frozen else
                     'every frozen block kept at its approved second, nothing added'))
            for line in frozen:
                print(f'  {line}')
            fallback = result.fallback
            if fallback:
                print(f'{result.method}: fallback: {fallback}')
            record = dict(changes.as_dict(), frozen_changes=frozen, fallback=fallback,
                          change_frozen=bool(options.change_frozen))
            (out / f'{result.method}.changes.json').write_text(json.dumps(record, indent=1))
    else:
        heuristics = [m for m in methods if m != CPSAT]
        results = run_heuristics(scenario, heuristics, options.variants, options.seed,
                                 progress=progress) if heuristics else []
        if CPSAT in methods:
            results.append(run_cpsat(scenario, options.time_limit, options.seed, progress))
    print(write_results(scenario, results, Path(options.out)))
    print(f'{time.perf_counter() - started:.1f} s; written to {options.out}/')
    return 0 if all(r.feasible for r in results) else 1


if __name__ == '__main__':
    sys.exit(main())

__all__ = ['ApprovedPlan', 'METHODS', 'METHOD_NAMES', 'format_table', 'main', 'mission_seconds',
           'read_approved', 'replan', 'run_cpsat', 'run_heuristics', 'scenario_summary',
           'table_row', 'write_results']
