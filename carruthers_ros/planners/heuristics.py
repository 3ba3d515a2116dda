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
"""The paper's heuristic planners (Science-Quality section), in code.

Each heuristic walks the clock with the ScheduleBuilder (so the dynamic mask keeps
POWER-1..6, INST-8 and SCI-4's single execution), placing the required observations
as soon as they are available (SCI-5 once 21 h of Earth imaging have accrued, the
daily SCI-3 Earth sequence, the SCI-4 calibration targets), and filling the gaps
with stellar blocks: before the final required observation (the last SCI-4
sequence) only do-no-harm stars, whose whole pointing span is Regime 1; after it,
every star the mask allows. Three selection rules choose among the candidates:
uniform random (baseline), A-optimal and D-optimal.

Where the first pass misses a required observation the planner repairs itself
(the paper did this by hand): the validator's SCI-3/4/5 findings become
reservations (that block at its earliest feasible time in the missed window),
which the next pass keeps free of other blocks. Perturbed variants shift the
placement of the required observations at random; the best feasible instance of
each heuristic is kept.

Time on stars is a second objective (issue #17): with a `StarBudget` (config/planners.yaml)
a star block is a candidate only while it keeps the star time within the budget.
"""

from __future__ import annotations

import time
from typing import Callable, Dict, List, Optional, Sequence, Tuple, Type

import numpy as np

from carruthers_ros.model.blocks import CALIBRATION_TARGET, STAR
from carruthers_ros.model.builder import MaskTables, ScheduleBuilder, _diff
from carruthers_ros.model.cost import observations_from_images
from carruthers_ros.model.rules import DAY, HOUR
from carruthers_ros.model.scenario import Scenario
from carruthers_ros.model.validator import ValidationReport, validate_readings
from carruthers_ros.planners.result import PlanResult
from carruthers_ros.planners.star_budget import StarBudget, star_seconds

RULES = ('baseline', 'a_optimal', 'd_optimal')
METHOD_NAMES = {'baseline': 'heuristic-baseline', 'a_optimal': 'heuristic-a-optimal',
                'd_optimal': 'heuristic-d-optimal'}


class StarSelector:
    """Chooses one star block among candidates; keeps whatever state its rule needs."""

    def __init__(self, rule: str, scenario: Scenario, cost=None,
                 rng: Optional[np.random.Generator] = None):
        if rule not in RULES:
            raise ValueError(f'unknown heuristic rule {rule!r} (known: {", ".join(RULES)})')
        if rule != 'baseline' and cost is None:
            raise ValueError(f'the {rule} heuristic needs a ScienceCost for Fisher information')
        self.rule = rule
        self.scenario = scenario
        self.cost = cost
        self.rng = rng or np.random.default_rng(0)
        self.state = cost.oed_state() if cost is not None and rule != 'baseline' else None
        self.oed_rule = {'a_optimal': 'A', 'd_optimal': 'D'}.get(rule)
        self._integration: Dict[int, Dict[Tuple[str, str], int]] = {}

    def _candidate(self, block: int) -> Tuple[str, Dict[Tuple[str, str], int]]:
        if block not in self._integration:
            self._integration[block] = self.scenario.blocks[block].integration()
        return self.scenario.blocks[block].target, self._integration[block]

    def choose(self, candidates: Sequence[int], per_s: Optional[np.ndarray] = None) -> int:
        """The rule's choice; with ``per_s`` (star seconds per candidate) score per second."""
        if self.state is None:
            return int(candidates[int(self.rng.integers(len(candidates)))])
        scores = self.cost.score_candidates(
            self.state, [self._candidate(int(b)) for b in candidates], self.oed_rule)
        if per_s is not None:
            scores = scores / np.maximum(per_s, 1)
        return int(candidates[int(np.argmax(scores))])

    def observed(self, block: int) -> None:
        if self.state is not None:
            target, integration = self._candidate(block)
            for (channel, filter_name), seconds in integration.items():
                self.state.add(target, channel, filter_name, seconds)


class HeuristicPlanner:
    """One heuristic (a selection rule) with its repair loop and perturbed variants.

    :param builder_cls: the ScheduleBuilder (sub)class each pass walks the clock with; CP-SAT's
        grid hint passes one that decides only on slot boundaries.
    :param star_budget: the most time on stars (None: config/planners.yaml's).
    :param earth_ends_hold: where the budget leaves idle after a star, run an Earth sequence
        (Regime 1) first, so the paper's reading does not hold the star's pointing (and its
        regime-2/3 time) through the idle. CP-SAT's hint turns it off: its model has one
        Earth sequence a day.
    """

    def __init__(self, scenario: Scenario, rule: str = 'baseline', cost=None,
                 tables: Optional[MaskTables] = None, seed: int = 0,
                 max_repairs: int = 4, progress: Optional[Callable[[str], None]] = None,
                 builder_cls: Type[ScheduleBuilder] = ScheduleBuilder,
                 star_budget: Optional[StarBudget] = None, earth_ends_hold: bool = True):
        self.scenario = scenario
        self.earth_ends_hold = earth_ends_hold
        self.star_budget = star_budget if star_budget is not None else StarBudget.from_config()
        self.star_s = np.array([star_seconds(b) for b in scenario.blocks], dtype=np.int64)
        self._star_used = 0
        self.builder_cls = builder_cls
        self.rule = rule
        self.cost = cost
        self.tables = tables or MaskTables(scenario)
        self.seed = seed
        self.max_repairs = max_repairs
        self.progress = progress or (lambda message: None)
        blocks = scenario.blocks
        self.star_blocks = np.array([n for n, b in enumerate(blocks) if b.kind == STAR])
        self.sci4_blocks = [n for n, b in enumerate(blocks) if b.kind == CALIBRATION_TARGET]
        self.earth = self.tables.earth_block
        self.cal = self.tables.cal_block
        self._reserved_blocks: set = set()

    # ------------------------------------------------------------ one pass
    def _pass(self, variant: int, reservations: Dict[int, int]) -> ScheduleBuilder:
        """Build one schedule; reservations: cell -> block that must start there."""
        rng = np.random.default_rng([self.seed, variant])
        t = self.tables
        builder = self.builder_cls(self.scenario, t)
        selector = StarSelector(self.rule, self.scenario, self.cost, rng)
        # Perturbation: each day's Earth sequence waits until a random offset into the
        # day, and the SCI-4 targets are tried in a random order (variant 0: none).
        earth_delay = (rng.integers(0, 8 * HOUR // t.step, size=t.n_cells // t.day + 2)
                       if variant else np.zeros(t.n_cells // t.day + 2, dtype=np.int64))
        sci4_order = list(rng.permutation(self.sci4_blocks)) if variant else list(self.sci4_blocks)
        cal_trigger = self.scenario.rules.limits.earth_cal_min
        reserved = sorted(reservations)
        self._reserved_blocks = set(reservations.values())
        self._star_used = 0
        while True:
            builder.skip_to_opportunity()
            if builder.done:
                break
            c = builder.cell
            mask = builder.mask()
            next_res = next((r for r in reserved if r >= c), None)
            if next_res == c:
                b = reservations[c]
                if mask[b]:
                    self._execute(builder, selector, b)
                    continue
            # Nothing may run into a reservation, so a repaired observation keeps its slot.
            if next_res is not None:
                mask = mask & (c + t.end <= next_res)
            b = self._choose(builder, selector, mask, earth_delay, sci4_order, cal_trigger)
            if b is None:
                builder.wait()
            else:
                self._execute(builder, selector, b)
        return builder

    def _execute(self, builder: ScheduleBuilder, selector: StarSelector, b: int) -> None:
        builder.execute(b)
        if self.scenario.blocks[b].kind == STAR:
            selector.observed(b)
            self._star_used += int(self.star_s[b])

    def _choose(self, builder: ScheduleBuilder, selector: StarSelector, mask: np.ndarray,
                earth_delay: np.ndarray, sci4_order: List[int], cal_trigger: int
                ) -> Optional[int]:
        t = self.tables
        c = builder.cell
        # SCI-5: as soon as every channel has 21 h of Earth imaging since the last one.
        if mask[self.cal] and min(builder.earth_imaging().values()) >= cal_trigger:
            return self.cal
        # SCI-3: the day's Earth sequence as soon as it is available (after the variant's delay).
        day = c // t.day
        if (mask[self.earth] and day not in builder.earth_days
                and c - day * t.day >= earth_delay[day]):
            return self.earth
        # SCI-4: each calibration target once, as soon as it can be done (a repaired one
        # waits for its reservation).
        for b in sci4_order:
            if mask[b] and builder.executed[b] == 0 and b not in self._reserved_blocks:
                return b
        stars = self.star_blocks[mask[self.star_blocks]]
        if len(stars) and self.star_budget.active:
            # Time on stars: only the blocks that keep it within the (paced) budget.
            ends = (c + t.end[stars]) * t.step
            allowed = self.star_budget.allowed_s(ends, self.scenario.horizon)
            stars = stars[self._star_used + self.star_s[stars] <= allowed]
            if (len(stars) == 0 and self.earth_ends_hold and mask[self.earth]
                    and builder.placements
                    and self.star_s[builder.placements[-1].block] > 0):
                # Idle after a star holds its pointing in the paper's reading (and so its
                # regime-2/3 time): an Earth sequence (Regime 1) ends the hold instead.
                return self.earth
        if len(stars) == 0:
            return None
        if any(builder.executed[b] == 0 for b in self.sci4_blocks):
            # Before the final required observation: do-no-harm stars only (Regime 1 throughout).
            rows = t.target_index[stars]
            s = c + t.first[stars]
            e = c + t.end[stars] + t.tail
            stars = stars[_diff(t.cum[1], rows, s, e) == e - s]
            if len(stars) == 0:
                return None
        if self.star_budget.active and self.star_budget.rank == 'gain_per_s':
            return selector.choose(stars, self.star_s[stars])
        return selector.choose(stars)

    # ------------------------------------------------------------- repair
    def _reservations(self, report: ValidationReport, builder: ScheduleBuilder,
                      reservations: Dict[int, int]) -> int:
        """Turn SCI-3/4/5 findings into reservations for the next pass; returns how many."""
        t = self.tables
        added = 0
        missing_sci4 = [b for b in self.sci4_blocks if builder.executed[b] == 0]
        for b in missing_sci4:
            cells = np.flatnonzero(t.static_ok[:, b])
            free = [int(x) for x in cells if x not in reservations
                    and not _overlaps(x, b, reservations, t)]
            if free:
                reservations[free[0]] = b
                added += 1
        for v in report.violations:
            if v.constraint == 'SCI-3':
                day = v.time // DAY
                cells = np.flatnonzero(t.static_ok[day * t.day:(day + 1) * t.day, self.earth])
                for x in cells + day * t.day:
                    if not _overlaps(int(x), self.earth, reservations, t):
                        reservations[int(x)] = self.earth
                        added += 1
                        break
            elif v.constraint == 'SCI-5':
                # Calibrate earlier: a reservation at the first feasible cell after the gap start.
                start = v.time // t.step + 1
                cells = np.flatnonzero(t.static_ok[start:, self.cal]) + start
                for x in cells:
                    if not _overlaps(int(x), self.cal, reservations, t):
                        reservations[int(x)] = self.cal
                        added += 1
                        break
        return added

    # ---------------------------------------------------------------- plan
    def plan(self, variants: int = 4) -> PlanResult:
        """Run the unperturbed placement and `variants - 1` perturbed ones; keep the best."""
        best: Optional[PlanResult] = None
        started = time.perf_counter()
        for variant in range(max(1, variants)):
            result = self.plan_variant(variant)
            self.progress(f'{METHOD_NAMES[self.rule]} variant {variant}: '
                          f'{"feasible" if result.feasible else "infeasible"}, '
                          f'J = {result.cost:.2f}')
            if best is None or _better(result, best):
                best = result
        # The method's cost is every variant it tried, not just the kept one.
        best.wall_s = time.perf_counter() - started
        return best

    def unobservable(self) -> List[str]:
        """SCI-4 targets with no feasible slot at all in this horizon (no planner can help)."""
        t = self.tables
        return [self.scenario.blocks[b].block_id for b in self.sci4_blocks
                if not t.static_ok[:, b].any()]

    def plan_variant(self, variant: int) -> PlanResult:
        started = time.perf_counter()
        reservations: Dict[int, int] = {}
        repairs = 0
        notes: List[str] = []
        missing = self.unobservable()
        if missing:
            notes.append('SCI-4 cannot be met in this horizon: no feasible slot for '
                         + ', '.join(missing))
        while True:
            builder = self._pass(variant, reservations)
            schedule = builder.schedule()
            report = validate_readings(schedule, self.scenario.rules)
            if report.ok or repairs >= self.max_repairs:
                break
            added = self._reservations(report, builder, reservations)
            if not added:
                notes.append('repair found no feasible slot for: ' + ', '.join(
                    sorted({v.constraint for v in report.violations})))
                break
            notes.append(f'repair {repairs + 1}: {added} reservation(s) for '
                         + ', '.join(sorted({v.constraint for v in report.violations})))
            repairs += 1
        cost = (self.cost.J(observations_from_images(schedule.images))
                if self.cost is not None else float('nan'))
        return PlanResult(METHOD_NAMES[self.rule], schedule,
                          [(p.block, p.start) for p in builder.placements], report, cost,
                          time.perf_counter() - started, variant, repairs, notes)


def _overlaps(cell: int, block: int, reservations: Dict[int, int], t: MaskTables) -> bool:
    return any(cell < r + t.end[b] and r < cell + t.end[block] for r, b in reservations.items())


def _better(a: PlanResult, b: PlanResult) -> bool:
    """Feasible beats infeasible; then lower J; then fewer violations."""
    if a.feasible != b.feasible:
        return a.feasible
    if a.feasible:
        return a.cost < b.cost
    return len(a.report.violations) < len(b.report.violations)
