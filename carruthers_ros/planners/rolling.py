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
"""A rolling chain of horizons: month k planned from the state month k-1 leaves.

Each month's scenario replays the last days of the one before as frozen history
(model/mission.py), its planner optimises the mission's J (the earlier star data is the
cost's prior), and every month is validated with that history in both readings. The
stitched timeline, every executed block from the chain's start on one clock, is validated
once more as a whole (`stitched_timeline`): the check that nothing broke at a boundary.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from datetime import datetime, timedelta
from typing import Callable, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from carruthers_ros.model import sky
from carruthers_ros.model.blocks import STAR
from carruthers_ros.model.builder import MaskTables
from carruthers_ros.model.cost import ScienceCost, observations_from_images
from carruthers_ros.model.mission import (MissionState, advance, horizon_scenario, load_dates,
                                          mission_cost)
from carruthers_ros.model.regimes import PowerRegimeTable
from carruthers_ros.model.rules import MissionRules
from carruthers_ros.model.scenario import Scenario, load_config
from carruthers_ros.model.schedule import EARTH, Blackout, Image, Schedule
from carruthers_ros.model.validator import ValidationReport, validate_readings
from carruthers_ros.model.paths import find_data_file
from carruthers_ros.planners.heuristics import RULES, HeuristicPlanner
from carruthers_ros.planners.result import PlanResult

CPSAT = 'cpsat'
# The heuristics a CP-SAT month falls back to (the best feasible one), named in the result.
CPSAT_FALLBACKS = ('a_optimal', 'd_optimal', 'baseline')


@dataclass(frozen=True)
class MonthPlan:
    """One horizon of a rolling chain: its scenario, plan and the state it leaves."""

    index: int
    scenario: Scenario                 # planned through end + the lookahead
    result: PlanResult
    state_before: MissionState
    state_after: MissionState          # at end: what the month executed

    @property
    def start(self) -> datetime:
        return self.scenario.plan_start

    @property
    def end(self) -> datetime:
        return self.state_after.at

    @property
    def end_s(self) -> int:
        return int((self.end - self.scenario.t0).total_seconds())

    @property
    def new_placements(self) -> List[Tuple[int, int]]:
        """The blocks this month planned and executed (not the history, not the lookahead)."""
        return [(b, s) for b, s in self.result.placements
                if self.scenario.plan_start_s <= s < self.end_s]

    @property
    def lookahead_placements(self) -> List[Tuple[int, int]]:
        """The blocks planned past the month's end (the next month plans that time again)."""
        return [(b, s) for b, s in self.result.placements if s >= self.end_s]

    def stars_visible(self) -> int:
        """Candidate stars whose block fits a visible stretch of the planned horizon."""
        sc = self.scenario
        first, last = sc.plan_start_s // sc.step, self.end_s // sc.step
        rows = [sc.regimes.index[s.target] for s in sc.stars]
        if not rows:
            return 0
        table = PowerRegimeTable([s.target for s in sc.stars],
                                 sc.regimes.regime[rows, first:last], sc.step)
        longest = sky.longest_visible_run(table)
        need = {b.target: b.duration for b in sc.blocks if b.kind == STAR}
        return int(sum(1 for s, run in zip(sc.stars, longest) if run >= need[s.target]))

    def stars_observed(self) -> int:
        blocks = self.scenario.blocks
        return len({blocks[b].target for b, _ in self.new_placements if blocks[b].kind == STAR})

    def star_time_fraction(self) -> float:
        blocks = self.scenario.blocks
        span = self.end_s - self.scenario.plan_start_s
        used = sum(blocks[b].duration - blocks[b].first_image_offset
                   for b, _ in self.new_placements if blocks[b].kind == STAR)
        return used / span if span else 0.0


@dataclass(frozen=True)
class RollingChain:
    """Every month of a chain, in order, for one planning method."""

    method: str
    months: Tuple[MonthPlan, ...]

    @property
    def start(self) -> datetime:
        return self.months[0].start

    @property
    def end(self) -> datetime:
        return self.months[-1].end

    @property
    def planned_end(self) -> datetime:
        """The last month's end plus its lookahead."""
        return self.months[-1].scenario.t_end

    @property
    def feasible(self) -> bool:
        return all(m.result.feasible for m in self.months)


def plan_month(state: MissionState, end: datetime, method: str, seed: int = 0,
               variants: int = 1, time_limit_s: float = 60.0,
               config: Optional[Mapping] = None,
               progress: Optional[Callable[[str], None]] = None) -> Tuple[Scenario, PlanResult]:
    """Plan [state.at, end) from ``state`` with a heuristic or CP-SAT."""
    scenario = horizon_scenario(state, end, config=config)
    cost = mission_cost(scenario, state, seed=seed)
    if method == CPSAT:
        # lazy: CP-SAT needs OR-Tools, which the heuristics do not
        from carruthers_ros.planners.cpsat import CpsatConfig, CpsatPlanner
        planner = CpsatPlanner(scenario, cost, config=CpsatConfig(seed=seed), progress=progress)
        result = planner.solve(time_limit_s)
        result.wall_s = planner.build_s + result.solve_s
        judged = planner.judged
        if not result.feasible and judged is not None and judged.feasible:
            # After a history CP-SAT solves the repair model; where it finds nothing valid in
            # its time, the heuristic repair that judged the history is the month's plan,
            # named as the fallback (as a replan's CP-SAT does).
            judged.fallback = (f'CP-SAT to the {judged.method} repair: CP-SAT found no '
                               f'validator-clean plan in {time_limit_s:g} s')
            judged.notes = list(result.notes) + list(judged.notes)
            judged.wall_s = result.wall_s
            result = judged
        elif not result.feasible:
            # The repair that judged the history found none either: the heuristics plan the
            # month around the history, as their own chains do; the best feasible one is it.
            tried = [HeuristicPlanner(scenario, rule, cost=cost, seed=seed,
                                      progress=progress).plan(variants)
                     for rule in CPSAT_FALLBACKS]
            feasible = [r for r in tried if r.feasible]
            fallback = min(feasible, key=lambda r: r.cost) if feasible else tried[0]
            fallback.fallback = (f'CP-SAT to {fallback.method}: CP-SAT found no '
                                 f'validator-clean plan in {time_limit_s:g} s'
                                 + (' nor did its repair heuristic' if judged else '')
                                 + (f'; {len(feasible)} of {len(tried)} heuristics feasible'))
            fallback.notes = list(result.notes) + list(fallback.notes)
            fallback.wall_s = result.wall_s + sum(r.wall_s for r in tried)
            result = fallback
    elif method in RULES:
        result = HeuristicPlanner(scenario, method, cost=cost, tables=MaskTables(scenario),
                                  seed=seed, progress=progress).plan(variants)
    else:
        raise ValueError(f'unknown method {method!r} (known: {", ".join(RULES + (CPSAT,))})')
    return scenario, result


def rolling_chain(start: datetime, months: int, method: str, seed: int = 0, variants: int = 1,
                  time_limit_s: float = 60.0, config: Optional[Mapping] = None,
                  state: Optional[MissionState] = None,
                  progress: Optional[Callable[[str], None]] = None) -> RollingChain:
    """Plan ``months`` consecutive horizons of the mission's month length from ``start``.

    ``state``: the history to start from (default: a fresh spacecraft at ``start``). Each
    month is planned ``lookahead_days`` (config mission) past its end and validated over all
    of it, so a 24 h window that starts in the month is judged inside one plan; only the
    month is executed, and the next month plans the lookahead again.
    """
    cfg = dict(config) if config is not None else load_config()
    dates = load_dates(cfg)
    state = state or MissionState.mission_start(start)
    if state.at != start:
        raise ValueError(f'the state holds at {state.at}, not at the chain start {start}')
    plans: List[MonthPlan] = []
    for k in range(months):
        end = state.at + timedelta(days=dates.month_days)
        started = time.perf_counter()
        scenario, result = plan_month(state, end + timedelta(days=dates.lookahead_days), method,
                                      seed, variants, time_limit_s, cfg, progress)
        after = advance(state, scenario, result.placements, end, cfg)
        plans.append(MonthPlan(k, scenario, result, state, after))
        if progress:
            progress(f'month {k + 1}/{months} {state.at:%Y-%m-%d}: {result.method} '
                     f'{"feasible" if result.feasible else "INFEASIBLE"}, mission J '
                     f'{result.cost:.3f}, {time.perf_counter() - started:.1f} s')
        state = after
    return RollingChain(method, tuple(plans))


# --------------------------------------------------------------------------------------------
# The stitched timeline


@dataclass(frozen=True)
class StitchedTimeline:
    """Every executed block of a chain on one clock (seconds from the chain's start)."""

    t0: datetime
    schedule: Schedule
    rules: MissionRules
    month_starts: Tuple[int, ...]     # seconds from t0 of each month's planned start

    def validate(self) -> ValidationReport:
        return validate_readings(self.schedule, self.rules)

    def boundary_violations(self, report: ValidationReport, within_s: int = 86400
                            ) -> List[str]:
        """Violations within ``within_s`` of a month boundary, in words."""
        out = []
        for v in report.violations:
            if any(abs(v.time - b) <= within_s for b in self.month_starts[1:]):
                out.append(f'{v.constraint} at {v.time} s: {v.message}')
        return out


def stitched_timeline(chain: RollingChain, cache_dir='default') -> StitchedTimeline:
    """Return the chain's executed timeline with rules over its whole span (only the used targets).

    It ends with the last month's lookahead, as planned (no block is cut at the chain's end).
    """
    first = chain.months[0].scenario
    t0 = chain.start
    span = int((chain.planned_end - t0).total_seconds())
    images: List[Image] = []
    blackouts: Dict[Tuple[int, str], Blackout] = {}
    sequences = {}
    required: Dict[Tuple[str, str, str], int] = {}
    for m in chain.months:
        sc = m.scenario
        shift = int((sc.t0 - t0).total_seconds())
        last = m is chain.months[-1]
        for b, s in m.new_placements + (m.lookahead_placements if last else []):
            images += [Image(i.start + shift, i.duration, i.channel, i.filter, i.target, -1)
                       for i in sc.blocks[b].place(s)]
        for w in sc.blackouts.windows:
            if w.start >= sc.plan_start_s and (last or w.start < m.end_s):
                blackouts[(w.start + shift, w.window_id)] = Blackout(
                    w.start + shift, w.duration, w.reason, w.window_id)
        for seq in sc.rules.calibration_sequences + sc.rules.calibration_done_sequences:
            sequences.setdefault(seq.name, seq)
        required.update(sc.rules.star_required)
    targets = sorted({i.target for i in images} | {s.target for s in sequences.values()})
    specs = dict(sky.earth_target())
    stars = sky.load_star_targets(find_data_file('data/stars.csv'))
    cals = sky.load_calibration_targets()
    for t in targets:
        if t in stars:
            specs[t] = stars[t]
        elif t in cals:
            specs[t] = cals[t]
    iso = '%Y-%m-%dT%H:%M:%S'
    table = sky.build_regime_table(t0.strftime(iso), chain.planned_end.strftime(iso), specs,
                                   step=first.step,
                                   cache_dir=sky.default_cache_dir() if cache_dir == 'default'
                                   else cache_dir)
    rows = np.array([table.index[t] for t in [EARTH] + [t for t in targets if t != EARTH]])
    regimes = PowerRegimeTable([table.targets[r] for r in rows], table.regime[rows], first.step)
    used_stars = {i.target for i in images if i.target.startswith('star:')}
    rules = dataclasses.replace(
        first.rules, horizon=span, regimes=regimes,
        calibration_sequences=tuple(sequences[n] for n in sorted(sequences)),
        calibration_done_sequences=(),
        star_required={k: v for k, v in required.items() if k[0] in used_stars},
        start=type(first.rules.start)())
    schedule = Schedule(sorted(images, key=lambda i: (i.start, i.channel)),
                        [blackouts[k] for k in sorted(blackouts)])
    starts = tuple(int((m.start - t0).total_seconds()) for m in chain.months)
    return StitchedTimeline(t0, schedule, rules, starts)


def mission_j(chain: RollingChain, seeds: Sequence[int]) -> np.ndarray:
    """Return the mission's J at the end of each month (rows) under each noise seed (columns).

    J over every star image executed from the chain's start to that month's end.
    """
    scenario = chain.months[0].scenario
    stars = {}
    for m in chain.months:
        for s in m.scenario.stars:
            stars.setdefault(s.target, s)
    out = np.zeros((len(chain.months), len(seeds)))
    images: List[Image] = []
    per_month = []
    for m in chain.months:
        blocks = m.scenario.blocks
        for b, s in m.new_placements:
            images += [i for i in blocks[b].place(s) if blocks[b].kind == STAR]
        per_month.append(observations_from_images(images, scenario.instrument))
    for j, seed in enumerate(seeds):
        cost = ScienceCost(scenario.instrument, list(stars.values()), seed=int(seed))
        for k, obs in enumerate(per_month):
            out[k, j] = cost.J(obs)
    return out


__all__ = ['CPSAT', 'MonthPlan', 'RollingChain', 'StitchedTimeline', 'mission_j', 'plan_month',
           'rolling_chain', 'stitched_timeline']
