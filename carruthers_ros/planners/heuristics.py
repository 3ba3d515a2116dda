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
every star the mask allows. SCI-4 is over the mission: while a target is due in a later
horizon (``Scenario.sci4_not_visible``), the final required observation is still to come. Three
selection rules choose among the candidates:
uniform random (baseline), A-optimal and D-optimal.

Where the first pass misses a required observation the planner repairs itself
(the paper did this by hand): the validator's SCI-3/4/5 findings become
reservations (that block at its earliest feasible time in the missed window),
which the next pass keeps free of other blocks. Perturbed variants shift the
placement of the required observations at random; the best feasible instance of
each heuristic is kept.

Replanning (`HeuristicPlanner.repair`): the approved blocks to keep are pinned in the
builder (model.builder.KeptPlan) and the heuristic fills only the time they leave free,
from the state they leave behind. A day whose Earth sequence is kept gets no second one,
a kept calibration is not anticipated while it still comes within SCI-5's 24 h, and a
kept SCI-4 target is not done early. Where the result still breaks a constraint, the
kept blocks (after the freeze) within a few hours of each violation are given up and
the time around them planned again.

A scenario with the mission's history (model/mission.py) is planned around it: the builder
executes the history first and the clock starts at the planned horizon's start, so every
pass, reservation and repair round plans only after it, and no repair round gives a history
block up (a replan's copies of them are no approved blocks).

Time on stars is a second objective: with a `StarBudget` (config/planners.yaml)
a star block is a candidate only while it keeps the star time within the budget.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Callable, Dict, List, Optional, Sequence, Tuple, Type

import numpy as np

from carruthers_ros.model.blocks import CALIBRATION_TARGET, STAR
from carruthers_ros.model.builder import (DroppedBlock, KeptPlan, MaskTables, ScheduleBuilder,
                                         _diff)
from carruthers_ros.model.cost import observations_from_images
from carruthers_ros.model.rules import HOUR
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
        self._pending: Dict[Tuple[str, str], List[Tuple[str, int]]] = {}

    def _candidate(self, block: int) -> Tuple[str, Dict[Tuple[str, str], int]]:
        if block not in self._integration:
            self._integration[block] = self.scenario.blocks[block].integration()
        return self.scenario.blocks[block].target, self._integration[block]

    def choose(self, candidates: Sequence[int], per_s: Optional[np.ndarray] = None) -> int:
        """Return the rule's choice.

        With ``per_s`` (star seconds per candidate) score per second.
        """
        if self.state is None:
            return int(candidates[int(self.rng.integers(len(candidates)))])
        self._flush()
        scores = self.cost.score_candidates(
            self.state, [self._candidate(int(b)) for b in candidates], self.oed_rule)
        if per_s is not None:
            scores = scores / np.maximum(per_s, 1)
        return int(candidates[int(np.argmax(scores))])

    def observed(self, block: int) -> None:
        if self.state is not None:
            # Folded into the state at the next choice: a repair executes hundreds of kept
            # stars between two choices, and one update per (channel, filter) for all of
            # them costs what one star's does (the information of seconds adds up).
            target, integration = self._candidate(block)
            for key, seconds in integration.items():
                self._pending.setdefault(key, []).append((target, seconds))

    def _flush(self) -> None:
        if self._pending:
            self.state.add_observations(self._pending)
            self._pending = {}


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
        self.kept: Optional[KeptPlan] = None       # set by repair(): blocks a pass keeps
        if self.star_budget.save_regimes:
            # Per star block, its last static start with a Regime-1 span, and with one at
            # most Regime 2 (-1: none).
            last = np.full((2, len(blocks)), -1, dtype=np.int64)
            for b in self.star_blocks:
                for k, possible in enumerate(self.tables.span_regime_starts(b)[:2]):
                    where = np.flatnonzero(possible)
                    if len(where):
                        last[k, b] = where[-1]
            self.last_cheaper_start = last
        self.rationed = (self.tables.regime3_rationed(60 * self.star_budget.ration_slack_min)
                         if self.star_budget.ration_regime3 else None)

    # ------------------------------------------------------------ one pass
    def _pass(self, variant: int, reservations: Dict[int, int]) -> ScheduleBuilder:
        """Build one schedule; reservations: cell -> block that must start there."""
        rng = np.random.default_rng([self.seed, variant])
        t = self.tables
        builder = self.builder_cls(self.scenario, t, kept=self.kept)
        selector = StarSelector(self.rule, self.scenario, self.cost, rng)
        # Perturbation: each day's Earth sequence waits until a random offset into the
        # day, and the SCI-4 targets are tried in a random order (variant 0: none).
        earth_delay = (rng.integers(0, 8 * HOUR // t.step, size=t.n_day_slots)
                       if variant else np.zeros(t.n_day_slots, dtype=np.int64))
        sci4_order = list(rng.permutation(self.sci4_blocks)) if variant else list(self.sci4_blocks)
        cal_trigger = self.scenario.rules.limits.earth_cal_min
        reserved = sorted(reservations)
        self._reserved_blocks = set(reservations.values())
        self._star_used = 0
        while True:
            builder.skip_to_opportunity()
            if builder.done:
                break
            pin = builder.due_pin()
            c = builder.cell
            next_res = next((r for r in reserved if r >= c), None)
            if pin is not None:
                b = (None if t.is_required[pin] else self._make_room(
                    builder, next_res, earth_delay, sci4_order, cal_trigger))
                self._execute(builder, selector, pin if b is None else b)
                continue
            mask = builder.mask()
            if next_res == c:
                b = reservations[c]
                if mask[b] and self._may_take(builder, b):
                    self._execute(builder, selector, b)
                    continue
            # Nothing may run into a reservation, so a repaired observation keeps its slot.
            if next_res is not None:
                mask = mask & (c + t.end <= next_res)
            due = self._required(builder, mask, earth_delay, sci4_order, cal_trigger)
            b = due[0] if due else None
            if b is None and builder.kept is not None:
                b = self._make_room(builder, next_res, earth_delay, sci4_order, cal_trigger)
            if b is None:
                b = self._star(builder, selector, mask)
            if b is None:
                builder.wait()
            else:
                self._execute(builder, selector, b)
        return builder

    def _may_take(self, builder: ScheduleBuilder, b: int) -> bool:
        """Whether a reservation's block may run now.

        After a history (or with carried clocks), a reserved calibration runs only once the
        builder counts 21 h of Earth imaging (the carry included): a finding against the first
        gap may come from a judgement that does not count the carry.
        """
        sc = self.scenario
        if b != self.cal or (not sc.history and sc.rules.start.is_mission_start):
            return True
        at = builder.time + sc.blocks[b].first_image_offset
        return min(builder.earth_imaging(at).values()) >= sc.rules.limits.earth_cal_min

    def _execute(self, builder: ScheduleBuilder, selector: StarSelector, b: int) -> None:
        builder.execute(b)
        if self.scenario.blocks[b].kind == STAR:
            selector.observed(b)
            self._star_used += int(self.star_s[b])

    def _make_room(self, builder: ScheduleBuilder, next_res: Optional[int],
                   earth_delay: np.ndarray, sci4_order: List[int], cal_trigger: int
                   ) -> Optional[int]:
        """Return a required sequence due now that only kept stars are in the way of (they go)."""
        return builder.make_room(self._required(builder, builder.paper_mask(), earth_delay,
                                                sci4_order, cal_trigger), next_res)

    def _required(self, builder: ScheduleBuilder, mask: np.ndarray, earth_delay: np.ndarray,
                  sci4_order: List[int], cal_trigger: int) -> List[int]:
        """Return the required sequences (SCI-5, SCI-3, SCI-4) due now, the most urgent first."""
        t = self.tables
        c = builder.cell
        ahead_cells = builder.pin_cells[builder.next_pin:]
        ahead_blocks = builder.pin_blocks[builder.next_pin:]
        due: List[int] = []
        # SCI-5: as soon as every channel has 21 h of Earth imaging since the last one
        # (unless a kept calibration still comes before the 24 h are up).
        if mask[self.cal]:
            imaging = builder.earth_imaging()
            if min(imaging.values()) >= cal_trigger:
                slack = (self.scenario.rules.limits.earth_cal_max - max(imaging.values())
                         - self.scenario.blocks[self.cal].first_image_offset) // t.step
                if not np.any((ahead_blocks == self.cal) & (ahead_cells <= c + slack)):
                    due.append(self.cal)
        # SCI-3: the day's Earth sequence as soon as it is available (after the variant's delay),
        # unless the day keeps its approved one.
        day = t.day_of(c)
        if (mask[self.earth] and day not in builder.earth_days
                and c - t.day_start(day) >= earth_delay[day]
                and not np.any((ahead_blocks == self.earth)
                               & (t.day_of(ahead_cells + t.first[self.earth]) == day))):
            due.append(self.earth)
        elif mask[self.earth] and builder.campaign_slot_open(
                c, ahead_cells[ahead_blocks == self.earth]):
            due.append(self.earth)                   # a storm campaign's slot without one
        # SCI-4: each calibration target once, as soon as it can be done (a repaired one
        # waits for its reservation, a kept one for its approved start).
        for b in sci4_order:
            if (mask[b] and builder.executed[b] == 0 and b not in self._reserved_blocks
                    and not np.any(ahead_blocks == b)):
                due.append(b)
        return due

    def _star(self, builder: ScheduleBuilder, selector: StarSelector, mask: np.ndarray
              ) -> Optional[int]:
        """Return the star block to fill the time with, if the mask allows one."""
        t = self.tables
        c = builder.cell
        stars = self.star_blocks[mask[self.star_blocks]]
        offered = len(stars)
        if len(stars) and self.star_budget.capped:
            # A star observed `visits` times already is not offered again.
            stars = stars[builder.executed[stars] < self.star_budget.visits]
        if len(stars) and self.star_budget.save_regimes:
            stars = self._regime_savers(c, stars)
        if len(stars) and self.rationed is not None:
            stars = stars[self.rationed[c, stars]]
        if self.star_budget.new_first and (builder.executed[stars] == 0).any():
            stars = stars[builder.executed[stars] == 0]      # a repeat only without a new star
        if len(stars) and self.star_budget.active:
            # Time on stars: only the blocks that keep it within the (paced) budget.
            ends = (c + t.end[stars]) * t.step
            allowed = self.star_budget.allowed_s(ends, self.scenario.horizon)
            stars = stars[self._star_used + self.star_s[stars] <= allowed]
        if (offered and len(stars) == 0 and self.earth_ends_hold and mask[self.earth]
                and builder.placements and self.star_s[builder.placements[-1].block] > 0):
            # The budget or the cap refused every star. Idle after a star holds its pointing
            # in the paper's reading (and so its regime-2/3 time): an Earth sequence
            # (Regime 1) ends the hold instead.
            return self.earth
        if len(stars) == 0:
            return None
        if (any(builder.executed[b] == 0 for b in self.sci4_blocks)
                or self.scenario.sci4_not_visible):
            # Before the final required observation: do-no-harm stars only (Regime 1 throughout).
            # SCI-4 is over the mission: a target due in a later horizon (not visible in this
            # one) is still to come, and the Regime-2/3 budgets its horizon may share with this
            # one (POWER-4's 4-week block) must be left to it.
            rows = t.target_index[stars]
            s = c + t.first[stars]
            e = c + t.end[stars] + t.tail
            stars = stars[_diff(t.cum[1], rows, s, e) == e - s]
            if len(stars) == 0:
                return None
        if self.star_budget.active and self.star_budget.rank == 'gain_per_s':
            return selector.choose(stars, self.star_s[stars])
        return selector.choose(stars)

    def _regime_savers(self, c: int, stars: np.ndarray) -> np.ndarray:
        """Return the stars whose block now costs no regime budget they could save.

        A span touching Regime 2 is deferred while the star has a later Regime-1 start, one
        touching Regime 3 while it has a later start at most in Regime 2.
        """
        t = self.tables
        rows = t.target_index[stars]
        s, e = c + t.first[stars], c + t.end[stars]
        in2 = _diff(t.cum[2], rows, s, e) > 0
        in3 = _diff(t.cum[3], rows, s, e) > 0
        later1 = self.last_cheaper_start[0, stars] > c
        later2 = self.last_cheaper_start[1, stars] > c
        return stars[~((in2 | in3) & later1) & ~(in3 & later2)]

    # ------------------------------------------------------------- repair
    def _reservations(self, report: ValidationReport, builder: ScheduleBuilder,
                      reservations: Dict[int, int]) -> int:
        """Turn SCI-3/4/5 findings into reservations for the next pass; returns how many."""
        t = self.tables
        added = 0
        lo = t.plan_cell                    # the history before it is the past
        missing_sci4 = [b for b in self.sci4_blocks if builder.executed[b] == 0]
        for b in missing_sci4:
            cells = np.flatnonzero(t.static_ok[lo:, b]) + lo
            free = [int(x) for x in cells if x not in reservations
                    and not _overlaps(x, b, reservations, t)]
            if free:
                reservations[free[0]] = b
                added += 1
        for v in report.violations:
            if v.constraint == 'SCI-3':
                day = int(t.day_of(v.time // t.step))
                a = max(lo, t.day_start(day))
                cells = np.flatnonzero(t.static_ok[a:max(a, t.day_start(day + 1)), self.earth])
                for x in cells + a:
                    if not _overlaps(int(x), self.earth, reservations, t):
                        reservations[int(x)] = self.earth
                        added += 1
                        break
            elif v.constraint == 'SCI-5':
                # Calibrate earlier: a reservation at the first feasible cell after the gap start.
                start = max(lo, v.time // t.step + 1)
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

    def _unsafe_blocks(self, result: PlanResult) -> Dict[Tuple[int, int], str]:
        """(block, start) of the placed blocks a POWER or INST violation names, and why.

        Safety first, so a repair gives them up even when frozen. The reason names the first
        finding that names the block (its constraint, time and message).
        """
        images = result.schedule.images
        named = [(images[i].block_id, images[i].start, v) for v in result.report.violations
                 if v.constraint.startswith(('POWER', 'INST')) for i in v.images]
        out: Dict[Tuple[int, int], str] = {}
        for b, start in result.placements:
            v = next((v for nb, ns, v in named
                      if nb == b and start <= ns < start + self.scenario.blocks[b].duration),
                     None)
            if v is not None:
                out[(b, start)] = (f'the validator\'s {v.constraint} finding at {v.time} s '
                                   f'names it ({v.message})')
        return out

    def _release_spans(self, result: PlanResult, freeze_s: int, near_s: int
                       ) -> List[Tuple[int, int]]:
        """Where a failed repair gives up kept blocks.

        Around each violation, and for a missing SCI-4 target the span of its first possible start
        after the freeze.
        """
        t = self.tables
        spans = [(v.time - near_s, v.time + near_s) for v in result.report.violations
                 if v.constraint != 'SCI-4']
        done = {b for b, _ in result.placements}
        first = -(-freeze_s // t.step)
        for b in self.sci4_blocks:
            if b in done:
                continue
            cells = np.flatnonzero(t.static_ok[first:, b])
            if len(cells):
                c = int(cells[0]) + first
                spans.append((c * t.step, (c + int(t.end[b]) + t.tail) * t.step))
        return spans

    def unobservable(self) -> List[str]:
        """SCI-4 targets with no feasible slot at all in this horizon (no planner can help)."""
        t = self.tables
        return [self.scenario.blocks[b].block_id for b in self.sci4_blocks
                if not t.static_ok[t.plan_cell:, b].any()]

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
                          time.perf_counter() - started, variant, repairs, notes,
                          list(builder.dropped))

    def repair(self, kept: KeptPlan, variants: int = 1, rounds: int = 4,
               near_s: int = 6 * HOUR) -> PlanResult:
        """Replan around the approved blocks in ``kept``: fill only the time they leave free.

        Each variant's pass keeps every block of ``kept`` the mask still allows at its start.
        Where the result breaks a constraint, the kept blocks after the freeze that start
        within ``near_s`` of a violation are given up and the pass runs again (at most
        ``rounds`` times); frozen blocks are never given up. The best variant is returned,
        its notes saying what was kept and dropped.
        """
        started = time.perf_counter()
        t = self.tables
        # The mission's history is no approved block: it is executed, never given up.
        history = set(self.scenario.history)
        kept = replace(kept, pins=tuple(p for p in kept.pins if tuple(p) not in history))
        best: Optional[PlanResult] = None
        self.repairs_tried: List[PlanResult] = []        # every variant's, for the audit trail
        for variant in range(max(1, variants)):
            pins = list(kept.pins)
            span_rounds = 0
            released: Dict[Tuple[int, int], str] = {}
            for _ in range(rounds + 16):
                # The pass makes room for a due required sequence itself (yield_pins), so the
                # reservations of a plan from scratch stay out of it: they would hold a
                # missed SCI-4 target to a slot that kept blocks occupy.
                self.kept, repairs = replace(kept, pins=tuple(pins)), self.max_repairs
                self.max_repairs = 0
                try:
                    result = self.plan_variant(variant)
                finally:
                    self.kept, self.max_repairs = None, repairs
                if result.feasible:
                    break
                self.progress('repair round: ' + '; '.join(
                    f'{v.constraint} at {v.time} s: {v.message}'
                    for v in result.report.violations[:6]))
                # Safety first: kept blocks a POWER or INST finding names go, frozen or not
                # (one at a time: in the paper's reading a dropped block's predecessor then
                # holds its target longer). Then, at most `rounds` times, the kept blocks
                # after the freeze around the other findings.
                findings = self._unsafe_blocks(result)
                unsafe = set(findings) & set(pins)
                if unsafe:
                    keep = [p for p in pins if p not in unsafe]
                    why = 'a POWER/INST finding of the validator names it'
                else:
                    findings = {}
                    span_rounds += 1
                    if span_rounds > rounds:
                        break
                    spans = self._release_spans(result, kept.freeze_s, near_s)
                    keep = [(b, s) for b, s in pins if s < kept.freeze_s or not any(
                        s < e and a < s + int(t.end[b]) * t.step for a, e in spans)]
                    why = 'given up to restore feasibility nearby'
                if len(keep) == len(pins):
                    break
                released.update({p: findings.get(p, why) for p in pins if p not in keep})
                pins = keep
            final = set(result.placements)
            gone = [DroppedBlock(b, s, s < kept.freeze_s, why)
                    for (b, s), why in released.items() if (b, s) not in final]
            result.dropped = [d for d in result.dropped if (d.block, d.start) not in final] + gone
            result.notes.append(
                f'repair: {len(kept.pins) - len(result.dropped)} of {len(kept.pins)} approved '
                f'blocks kept; {len(gone)} given up to restore feasibility, '
                f'{len(result.dropped) - len(gone)} no longer possible')
            self.progress(f'{METHOD_NAMES[self.rule]} repair variant {variant}: '
                          f'{"feasible" if result.feasible else "infeasible"}, '
                          f'J = {result.cost:.2f}')
            self.repairs_tried.append(result)
            if best is None or _better(result, best):
                best = result
        best.wall_s = time.perf_counter() - started
        return best


def _overlaps(cell: int, block: int, reservations: Dict[int, int], t: MaskTables) -> bool:
    return any(cell < r + t.end[b] and r < cell + t.end[block] for r, b in reservations.items())


def _better(a: PlanResult, b: PlanResult) -> bool:
    """Feasible beats infeasible; then lower J; then fewer violations."""
    if a.feasible != b.feasible:
        return a.feasible
    if a.feasible:
        return a.cost < b.cost
    return len(a.report.violations) < len(b.report.violations)
