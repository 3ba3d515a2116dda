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
"""A CP-SAT planner over the activity-block library: the strongest classical baseline.

The model (docs/cpsat.md gives the reasoning and the measured results):

* **Grid.** Blocks start on a 600 s slot grid (the 600 s lead-in every block has, so every
  first image lies on a slot boundary too). A *candidate* is (block, start slot) where the
  mask's ``static_ok`` holds (POWER-1, INST-2, INST-8, POWER-6, SCI-3 day containment); each
  has a presence literal and an optional fixed interval. Earth, SCI-5 and SCI-4 candidates
  are every feasible slot; star candidates are a budget (default 6 per slot, spread evenly
  over each star's feasible slots), plus every placement of a hint.
* **No overlap.** Blocks own both channels, so one resource: an at-most-one per slot over
  the candidates whose footprint covers it (time-indexed, exact on the slot grid), and a
  NoOverlap over the intervals (redundant, for propagation).
* **POWER-3/4.** Linear: each candidate's regime-2 (regime-3) seconds of its pointing span
  [start + first, start + end + 600 s) inside each fixed day (28-day block) have to fit the
  budget. The span is the mask's reading, a superset of each channel's held pointing.
* **POWER-5.** Recovery stretches: optional intervals of >= 8 h with free start and length,
  in a NoOverlap with the non-Regime-1 hull of every candidate's pointing span; the first
  starts by 16 h, each next one at most 8 h after the previous ends, the last ends after
  t_f - 16 h. Exact for the validator's reading, up to the hull (30 s cells).
* **POWER-2.** A candidate is positive if each of its images has Regime-1 time (``all_r1``);
  otherwise it is treated as negative throughout. An open-chain flag and the chain's start
  slot are carried slot by slot; positive first images and blackouts close the chain, and a
  negative block's end must lie within 8 h of its chain's start. Sufficient.
* **SCI-3/4.** Exactly one Earth block per full UTC day (at most one in a partial first or
  last day); each SCI-4 target exactly once where it has a slot at all (the rest are reported).
* **SCI-5.** Exact on the grid: with every first image on a slot boundary, the Earth imaging
  the validator counts (an Earth image's held span up to the next event on the channel) is
  a per-slot Earth-hold flag h[j], set by an Earth block's first image and cleared by any
  other event (a blackout starting inside a slot counts its exact seconds). An accumulator
  of h's seconds is reset by each calibration, which needs 21 h to 24 h accrued; nothing
  may accrue more than 24 h (which also bounds the last gap, to t_f).
* **Objective.** A separable concave proxy of the A-optimal criterion, linearised around the
  hint's visits (or every star once): the gain of a star's r-th visit is the drop in the
  weighted posterior variance (the A-rule's critical-wavelength weights) from r - 1 to r
  visits, every other star at the reference (Sherman-Morrison, exact). Gains are made
  non-increasing and scaled to integers.

The solver is anytime: a time limit, a hint (by default the A-optimal heuristic run on the
slot grid; or a PlanResult / placements, snapped to the grid, with a fall-back to the grid
heuristic when the model cannot complete them), an incumbent callback that reports the
proxy objective, the solver's bound (so a gap) and, throttled, the full J of the incumbent.
Every schedule is judged by the independent validator and scored with the full J.

A repair (a replan, `CpsatPlanner(kept=KeptPlan)` and `repair`): the kept blocks the
heuristic repair keeps (the schedule builder's judgement) are fixed intervals at their exact
seconds, off the slot grid, with their effects on every constraint above (marks inside a
slot for POWER-2 and SCI-5); candidates lie only in the time they leave free after the
freeze, on a grid as fine as that freed time allows, hinted with that heuristic repair,
which the result is never worse than.

A scenario with the mission's history (model/mission.py: ``Scenario.history``, the clocks of
``MissionRules.start``) is always planned as such a repair: the history blocks, executed by the
schedule builder in the heuristic repair that judges the kept blocks, are fixed blocks before
a freeze at the planned horizon's start (``plan_start_s``), and the result's notes say so. The
start clocks enter the model: POWER-3's UTC days and POWER-4's 4-week blocks start where
they do with what was used before t0 in the first, SCI-3's first day may already hold its
sequence, and SCI-5's accumulator starts at the Earth imaging carried into t0.
"""

from __future__ import annotations

import time
from collections import defaultdict
from dataclasses import dataclass, field, replace
from typing import Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from carruthers_ros.model.blocks import STAR
from carruthers_ros.model.builder import TAIL, DroppedBlock, KeptPlan, MaskTables, ScheduleBuilder
from carruthers_ros.model.scenario import Scenario
from carruthers_ros.model.schedule import Schedule, schedule_of
# _spread and _star_budget: importable from here as before (test_cpsat.py).
from carruthers_ros.planners.cpsat_grid import CandidateGrid, _spread, _star_budget  # noqa: F401
from carruthers_ros.planners.cpsat_search import (METHOD, CpsatResult, Incumbent,  # noqa: F401
                                                  SearchAndRepair)
from carruthers_ros.planners.cpsat_model import (HintAndCuts, PowerConstraints,
                                                SchedulingConstraints, Sci5Constraints)
from carruthers_ros.planners.heuristics import HeuristicPlanner
from carruthers_ros.planners.result import PlanResult
from carruthers_ros.planners.star_budget import StarBudget

Placements = Sequence[Tuple[int, int]]


@dataclass
class CpsatConfig:
    """Model size and discretisation knobs (docs/cpsat.md)."""

    slot_s: int = 600                  # start grid; must divide every block's lead-in and the day
    star_per_slot: float = 6.0         # star candidates per slot (budget), spread per star
    star_candidates: Optional[int] = None  # explicit star budget (overrides star_per_slot)
    sci4_max: int = 400                # candidate starts per SCI-4 target (evenly spread)
    earth_stride: int = 1              # Earth candidates every n-th feasible slot
    cal_stride: int = 1                # SCI-5 candidates every n-th feasible slot
    max_visits: int = 4                # visits per star the objective rewards (more earn 0)
    linearize: str = 'hint'            # proxy gains around the hint's visits ('all_once': not)
    no_overlap: bool = True            # add the redundant NoOverlap over the intervals
    objective_scale: float = 1e6       # the largest first-visit gain, as an integer
    j_every_s: float = 5.0             # full J of an incumbent at most this often (0: never)
    hint_fallback: bool = True         # a hint the model cannot complete: use the grid heuristic
    # The paper's reading holds a target until the next event (docs/validator.md): a solution
    # that breaks it only there gets lazy cuts (an offending block must be followed at once)
    # and is solved again from itself, at most this many rounds of this many seconds.
    paper_rounds: int = 4
    paper_round_s: float = 30.0
    seed: int = 0
    # A repair (CpsatPlanner(kept=...)): the heuristic whose repair judges which kept blocks
    # survive (the builder's judgement) and is the repair's hint.
    repair_heuristic: str = 'a_optimal'
    # A repair's start grid (it replaces slot_s): the finest of these whose slots in the
    # freed time number at most repair_max_slots. The 600 s grid loses up to 10 min after
    # each block; where little time is freed a finer one costs little (docs/cpsat.md).
    repair_slots: Tuple[int, ...] = (30, 60, 120, 300, 600)
    repair_max_slots: int = 400
    # Most of the horizon on stars; None: config/planners.yaml's star_budget
    # (its pacing applies to the grid hint only), 1: no constraint.
    star_budget: Optional[float] = None
    # The most star blocks of one star; None: config/planners.yaml's, 0: no cap.
    star_visits: Optional[int] = None
    # CP-SAT parameters (docs/cpsat.md: probing and symmetry detection cost more than they
    # give on these models within a few minutes).
    parameters: Dict[str, object] = field(default_factory=lambda: {
        'cp_model_probing_level': 0, 'symmetry_level': 0})


# --------------------------------------------------------------------------------------------
# The proxy objective


def proxy_gains(cost, scenario: Scenario, star_blocks: Sequence[int], max_visits: int,
                reference: Optional[Sequence[int]] = None) -> np.ndarray:
    """(n_stars, max_visits) A-optimal gain of each star's r-th visit, around a reference.

    The reference is a number of visits per star (default: every star once). Its state S
    holds the prior plus every star's Fisher information at its reference visits. For star k
    with v reference visits, the gain of visit r is the drop in the A-criterion (sum over
    combinations of the critical-wavelength weighted posterior variance, the A-rule's
    weights) from r - 1 to r visits of k, everything else at the reference: visits r <= v by
    removing k's visits from S one by one, r > v by adding them. A visit adds a rank-one
    increment u u^T (F(r t) - F((r - 1) t), the star's seconds sum), so each step is a
    Sherman-Morrison update: gain = |S u|_W^2 / (1 + u^T S u) to add, / (1 - u^T S u) to
    remove. Rows are made non-increasing, so the objective is a concave separable proxy.
    """
    blocks = [scenario.blocks[b] for b in star_blocks]
    integ = [b.integration() for b in blocks]
    R = max(1, max_visits)
    gains = np.zeros((len(blocks), R))
    if not blocks:
        return gains
    ref = np.ones(len(blocks), dtype=np.int64) if reference is None else np.asarray(
        reference, dtype=np.int64)
    observations: Dict[Tuple[str, str], List[Tuple[str, int]]] = {}
    for b, ig, v in zip(blocks, integ, ref):
        if v > 0:
            for key, sec in ig.items():
                observations.setdefault(key, []).append((b.target, sec * int(v)))
    state = cost.oed_state(observations)
    for key in cost.combinations:
        key = tuple(key)
        cov0 = state.covariance(*key)
        w = cost.critical_weights(*key)
        for n, (b, ig) in enumerate(zip(blocks, integ)):
            sec = ig.get(key, 0)
            if sec <= 0:
                continue
            v = int(ref[n])
            top = max(v, R)
            fisher = [np.zeros_like(cov0)] + [
                cost.fisher_information(b.target, key[0], key[1], r * sec)
                for r in range(1, top + 1)]
            u = [None] + [_rank_one(fisher[r] - fisher[r - 1]) for r in range(1, top + 1)]
            cov = cov0
            for r in range(v, 0, -1):                         # remove visits v, v-1, ...
                su = cov @ u[r]
                q = float(u[r] @ su)
                gain = float(w @ su ** 2) / max(1.0 - q, 1e-12)
                if r <= R:
                    gains[n, r - 1] += gain
                cov = cov + np.outer(su, su) / max(1.0 - q, 1e-12)
            cov = cov0
            for r in range(v + 1, R + 1):                     # add visits v+1, v+2, ...
                su = cov @ u[r]
                q = float(u[r] @ su)
                gains[n, r - 1] += float(w @ su ** 2) / (1.0 + q)
                cov = cov - np.outer(su, su) / (1.0 + q)
    gains = np.maximum(gains, 0.0)
    return np.minimum.accumulate(gains, axis=1)


def _rank_one(f: np.ndarray) -> np.ndarray:
    """Return u with u u^T = f for a rank-one PSD matrix."""
    k = int(np.argmax(np.diag(f)))
    d = f[k, k]
    return f[:, k] / np.sqrt(d) if d > 0 else np.zeros(f.shape[0])


# --------------------------------------------------------------------------------------------
# The planner


class CpsatPlanner(CandidateGrid, SchedulingConstraints, PowerConstraints, Sci5Constraints,
                   HintAndCuts, SearchAndRepair):
    """Builds the CP-SAT model once; solve() runs it with a time limit (and a hint).

    With ``kept`` (a replan, model.builder.KeptPlan) the model is a repair: the kept blocks
    that survive the change are fixed intervals at their exact seconds, and the solver fills
    only the time they leave free (`repair`, docs/replanning.md).

    The model's setup and objective are here; the slot grid and the candidates are the mixin
    of `cpsat_grid`, the model's groups of constraints, the hint's completion and the hold
    cuts those of `cpsat_model`, the search and the repair that of `cpsat_search`.
    """

    def __init__(self, scenario: Scenario, cost=None, tables: Optional[MaskTables] = None,
                 config: Optional[CpsatConfig] = None,
                 hint: Union[PlanResult, Placements, str, None] = 'grid',
                 progress: Optional[Callable[[str], None]] = None,
                 kept: Optional[KeptPlan] = None):
        try:
            from ortools.sat.python import cp_model
        except ImportError as exc:                                     # pragma: no cover
            raise ImportError('the CP-SAT planner needs OR-Tools: pip install ortools') from exc
        self.cp = cp_model
        self.scenario = scenario
        self.cost = cost
        self.config = config or CpsatConfig()
        self.base_slot_s = self.config.slot_s                # a repair: _repair_slot()
        budget = StarBudget.from_config()
        if self.config.star_budget is not None:
            budget = replace(budget, fraction=float(self.config.star_budget))
        if self.config.star_visits is not None:
            budget = replace(budget, visits=int(self.config.star_visits))
        self.star_budget = budget
        self.tables = tables or MaskTables(scenario)
        self.progress = progress or (lambda message: None)
        if isinstance(hint, str) and hint != 'grid':
            raise ValueError(f"hint must be a PlanResult, placements, 'grid' or None, "
                             f"got {hint!r}")
        started = time.perf_counter()
        self.left_out: set = set()                           # candidates the hold cuts forbid
        self._setup(kept, hint)
        self.build_s = time.perf_counter() - started

    def _setup(self, kept: Optional[KeptPlan],
               hint: Union[PlanResult, Placements, str, None]) -> None:
        """Judge the kept blocks (a repair), make the hint, the candidates and the model."""
        self.grid_result: Optional[PlanResult] = None       # set when the grid is the hint
        self.extra_slots: List[Tuple[int, int]] = []
        kept = self._around_history(kept)
        self._judge(kept)
        self._fixed_geometry()
        self.config = replace(self.config, slot_s=self._repair_slot() if kept is not None
                              else self.base_slot_s)
        self._geometry()
        self.hint_source = 'none' if hint is None else (hint if isinstance(hint, str)
                                                         else 'given')
        if isinstance(hint, str) and kept is not None:
            # A repair starts from the heuristic repair that judged the kept blocks: on the
            # 30 s grid its new blocks are candidates as they are (falling back, where the
            # model cannot complete it, to the heuristic's pass on the grid, `grid_hint`).
            hint, self.hint_source = self.judged, 'heuristic repair'
        elif isinstance(hint, str):
            hint = self.grid_hint()
        self.hint_placements = self._unfixed(_placements_of(hint))
        self._candidates()
        self._build()

    def _around_history(self, kept: Optional[KeptPlan]) -> Optional[KeptPlan]:
        """Return the kept plan of a scenario with history: the history frozen before it.

        Without a replan's KeptPlan, an empty one frozen at ``plan_start_s`` (the builder
        executes the history; the repair fixes what it placed before the freeze). A replan's
        copies of the history blocks are left to the history.
        """
        sc = self.scenario
        self.history_note = None
        if not sc.history and not sc.plan_start_s:
            return kept
        history = set(sc.history)
        start = int(sc.plan_start_s)
        kept = kept or KeptPlan((), start, False, start)
        self.history_note = (f'CP-SAT: the mission history ({len(history)} executed blocks '
                             f'before the planned horizon at {start} s) is planned around as '
                             'frozen kept blocks (the repair model)')
        return replace(kept, pins=tuple(p for p in kept.pins if tuple(p) not in history),
                       freeze_s=max(int(kept.freeze_s), start),
                       now_s=max(int(kept.now_s), start))

    def _unfixed(self, placements: Placements) -> List[Tuple[int, int]]:
        """Placements less the fixed blocks: those are constants, not hinted decisions."""
        fixed = set(self.fixed)
        return [p for p in placements if p not in fixed]

    def _judge(self, kept: Optional[KeptPlan]) -> None:
        """Find the kept blocks the repair model fixes, and those it drops, with the reasons.

        Which kept blocks survive a change is the schedule builder's judgement, and the
        heuristic repair is where it is made: a block the new blackouts rule out, one the
        power budget or SCI-5 no longer allows when the clock reaches it, a kept star that
        gives way to a required sequence (`ScheduleBuilder.make_room`), and the blocks the
        validator's findings name. So the heuristic repair runs first (its rule:
        ``CpsatConfig.repair_heuristic``), and the model fixes exactly the kept blocks its
        result keeps, at their exact seconds; the solver then re-plans all the rest.
        """
        self.kept = kept
        self.fixed: List[Tuple[int, int]] = []
        self.dropped: List[DroppedBlock] = []
        self.judged: Optional[PlanResult] = None
        self.freeze_cell = 0
        self.replacements = 0
        self.free_s = 0
        if kept is None:
            return
        t = self.tables
        started = time.perf_counter()
        rule = self.config.repair_heuristic if self.cost is not None else 'baseline'
        planner = HeuristicPlanner(self.scenario, rule, cost=self.cost, tables=t,
                                   seed=self.config.seed, star_budget=self.star_budget)
        judged = planner.repair(kept)
        placed = set(judged.placements)
        pins = set(kept.pins)
        # Before the freeze nothing new starts, except where a frozen block had to go (safety
        # first): the builder's replacement there is fixed too, the solver adds nothing.
        self.fixed = sorted((p for p in placed if p in pins or p[1] < kept.freeze_s),
                            key=lambda p: (p[1], p[0]))
        history = set(self.scenario.history)
        self.replacements = sum(1 for p in self.fixed if p not in pins and p not in history)
        self.dropped = [d for d in judged.dropped if (d.block, d.start) in pins]
        named = {(d.block, d.start) for d in self.dropped}
        self.dropped += [DroppedBlock(b, s, s < kept.freeze_s, 'not kept by the heuristic repair')
                         for b, s in sorted(pins - placed - named, key=lambda p: p[1])]
        self.freeze_cell = -(-int(kept.freeze_s) // t.step)
        self.judged = judged
        self.progress(f'cpsat repair: {len(self.fixed)} of {len(pins)} kept blocks fixed '
                      f'({judged.method} repair {"feasible" if judged.feasible else "infeasible"}'
                      f', J = {judged.cost:.4f}, {time.perf_counter() - started:.1f} s)')

    def _repair_slot(self) -> int:
        """Return the finest of ``repair_slots`` that keeps the freed time within a slot budget.

        The budget is ``repair_max_slots`` slots; the coarsest where none does.

        The freed time counts the 30 s cells after the freeze where some block may start and
        end before the next fixed block: the short idle between kept blocks is not freed.
        """
        t, cfg = self.tables, self.config
        n = t.n_cells
        after = np.full(n + 1, n, dtype=np.int64)           # next fixed start at or after c
        after[self.f_start] = self.f_start
        after = np.minimum.accumulate(after[::-1])[::-1][:n]
        room = after - np.arange(n)
        for a, e in zip(self.f_start.tolist(), self.f_end.tolist()):
            room[a:e] = 0                                     # inside a fixed block
        room[:self.freeze_cell] = 0
        start = np.zeros(n, dtype=bool)
        for b in range(t.n_blocks):
            start |= t.static_ok[:n, b] & (t.end[b] <= room)
        free_s = int(start.sum()) * t.step
        fits = [s for s in sorted(cfg.repair_slots) if free_s / s <= cfg.repair_max_slots]
        slot_s = fits[0] if fits else max(cfg.repair_slots)
        self.free_s = free_s                  # seconds where a new block may start
        return slot_s

    def grid_hint(self) -> PlanResult:
        """Run the A-optimal heuristic on the slot grid (baseline rule without a cost).

        In a repair, one pass of it around the fixed blocks (new blocks on the grid only).
        """
        started = time.perf_counter()
        rule = 'a_optimal' if self.cost is not None else 'baseline'
        result = grid_heuristic(self.scenario, self.cost, rule, tables=self.tables,
                                slot_s=self.config.slot_s, seed=self.config.seed,
                                star_budget=self.star_budget,
                                fixed=(replace(self.kept, pins=tuple(self.fixed))
                                       if self.kept is not None else None))
        verdict = ('validator clean' if result.feasible else
                   'breaks ' + ', '.join(result.report.constraints))
        self.progress(f'cpsat grid hint ({result.method}): {verdict}, J = {result.cost:.3f}, '
                      f'{time.perf_counter() - started:.1f} s')
        self.grid_result = result
        return result

    def _rebuild_with_grid_hint(self) -> None:
        """Handle a given hint the model cannot complete.

        Keep its slots as candidates, hint the grid.
        """
        started = time.perf_counter()
        self.extra_slots = list(self.hint_slots)
        self.hint_placements = self._unfixed(_placements_of(self.grid_hint()))
        self.hint_source = 'grid (fallback)'
        self._candidates()
        self._build()
        self.build_s += time.perf_counter() - started

    # ------------------------------------------------------------------- model
    def _build(self) -> None:
        """Build the model: a presence literal per candidate, the constraints, the objective."""
        m = self.cp.CpModel()
        self.model = m
        self.x = [m.NewBoolVar(f'x{i}') for i in range(self.n_cand)]
        by_kind = defaultdict(list)
        for i, kd in enumerate(self.c_kind):
            by_kind[kd].append(i)
        self.by_kind = by_kind
        by_block = defaultdict(list)
        for i in range(self.n_cand):
            by_block[int(self.cb[i])].append(i)
        self.by_block = by_block
        self.notes: List[str] = [self.history_note] if self.history_note else []
        self._no_overlap()
        self._sci3()
        self._sci4()
        self._star_caps()
        self._power_budgets()
        self._power5()
        self._power2()
        self._sci5()
        self._objective()

    def _objective(self) -> None:
        m, x, cfg = self.model, self.x, self.config
        # A repair's fixed stars count as visits already made (constants of the objective).
        fixed_visits: Dict[int, int] = defaultdict(int)
        for b, kind in zip(self.f_block.tolist(), self.f_kind):
            if kind == STAR:
                fixed_visits[int(b)] += 1
        stars = [b for b in self.star_blocks.tolist()
                 if self.by_block.get(b) or fixed_visits.get(b)]
        self.obj_stars = stars
        self.y: Dict[int, List[object]] = {}
        if self.cost is None or not stars:
            self.gain = np.zeros((0, cfg.max_visits))
            self.scale = 1.0
            return
        reference = None
        if cfg.linearize == 'hint' and (self.hint_placements or fixed_visits):
            visits = defaultdict(int, fixed_visits)
            for b, _ in self.hint_placements:
                visits[b] += 1
            reference = [visits[b] for b in stars]
        self.linearized_at = 'hint' if reference is not None else 'all once'
        gains = proxy_gains(self.cost, self.scenario, stars, cfg.max_visits, reference)
        self.gain = gains
        top = float(gains[:, 0].max()) if gains.size else 0.0
        self.scale = cfg.objective_scale / top if top > 0 else 1.0
        wint = np.maximum(np.round(gains * self.scale), 0).astype(np.int64)
        wint = np.where(gains > 0, np.maximum(wint, 1), 0)
        self.wint = wint
        obj = []
        for n, b in enumerate(stars):
            cands = [x[i] for i in self.by_block.get(b, ())]
            R = min(cfg.max_visits, len(cands) + fixed_visits.get(b, 0))
            ys = [m.NewBoolVar(f'y{b}_{r}') for r in range(R)]
            # visits beyond max_visits earn nothing
            m.Add(sum(ys) <= sum(cands) + fixed_visits.get(b, 0))
            for r in range(R - 1):
                m.AddImplication(ys[r + 1], ys[r])
            self.y[b] = ys
            obj += [(int(wint[n, r]), ys[r]) for r in range(R)]
        m.Maximize(sum(c * v for c, v in obj))

    # ------------------------------------------------------------------- solve
    def proxy_of(self, placements: Placements) -> float:
        """Return the proxy objective (A-gain units) of placements, as the model scores them."""
        if not len(self.gain):
            return 0.0
        row = {b: n for n, b in enumerate(self.obj_stars)}
        visits = defaultdict(int)
        for b, _ in placements:
            if b in row:
                visits[b] += 1
        total = 0
        for b, v in visits.items():
            total += int(self.wint[row[b], :min(v, self.wint.shape[1])].sum())
        return total / self.scale

    def _chosen(self, placements: Placements) -> set:
        """Return the candidates of placements (the fixed blocks are none)."""
        slot_s = self.config.slot_s
        return {self.index[(b, s // slot_s)] for b, s in placements
                if s % slot_s == 0 and (b, s // slot_s) in self.index}

    def _placements(self, value: Callable[[object], bool], only_stars: bool = False
                    ) -> List[Tuple[int, int]]:
        """Return the chosen candidates and the fixed blocks (a repair), in time order."""
        slot_s = self.config.slot_s
        idx = self.star_cand if only_stars else range(self.n_cand)
        out = [(int(self.cb[i]), int(self.ck[i]) * slot_s) for i in idx if value(self.x[i])]
        out += [(b, s) for b, s in self.fixed
                if not only_stars or self.tables.kind[b] == STAR]
        return sorted(out, key=lambda p: p[1])

    @property
    def star_cand(self) -> List[int]:
        return self._star_cand

    def schedule(self, placements: Placements) -> Schedule:
        return schedule_of(self.scenario, placements)


def _placements_of(hint) -> List[Tuple[int, int]]:
    if hint is None:
        return []
    if isinstance(hint, PlanResult):
        return [(int(b), int(s)) for b, s in hint.placements]
    return [(int(b), int(s)) for b, s in hint]


# --------------------------------------------------------------------------------------------
# A hint on the grid


class _GridBuilder(ScheduleBuilder):
    """The heuristics' schedule builder, deciding only on slot boundaries.

    In a repair the kept blocks run at their own seconds, off the grid: the clock never
    passes the next kept block's start, and there nothing new may start (the mask is empty
    off the grid), so new blocks start on slot boundaries only.
    """

    grid = 20
    forced = False        # a CP-SAT repair's hint: the kept blocks are fixed, never dropped

    def _pins_from(self, kept: Optional[KeptPlan]) -> None:
        super()._pins_from(kept)
        if self.forced and kept is not None:
            pins = self.kept_pins                           # the history is executed apart
            self.pin_cells = np.array([s // self.tables.step for _, s in pins], dtype=np.int64)
            self.pin_blocks = np.array([b for b, _ in pins], dtype=np.int64)
            self.dropped = []

    def due_pin(self) -> Optional[int]:
        if not self.forced:
            return super().due_pin()
        if self.next_pin < len(self.pin_cells) and self.pin_cells[self.next_pin] == self.cell:
            return int(self.pin_blocks[self.next_pin])
        return None

    def yield_pins(self, until_cell: int, reason: str) -> bool:
        return False if self.forced else super().yield_pins(until_cell, reason)

    def _base_mask(self) -> np.ndarray:
        ok = super()._base_mask()
        if (self.forced and self.next_pin < len(self.pin_cells)
                and self.pin_cells[self.next_pin] == self.cell):
            ok[int(self.pin_blocks[self.next_pin])] = True      # a fixed block runs regardless
        return ok

    def _capped(self, cell: int) -> int:
        """``cell``, but not past the next kept block's start (nor back before now)."""
        return max(self.cell, min(cell, self.tables.n_cells, self._next_pin_cell()))

    def _round(self) -> None:
        g = self.grid
        cell = self._capped(-(-self.cell // g) * g)
        if cell != self.cell:
            self.cell = cell
            self._process_blackouts()

    def skip_to_opportunity(self) -> int:
        before = self.cell
        while True:
            super().skip_to_opportunity()
            self._round()
            if (self.done or self.tables.any_static[self.cell]
                    or self.cell == self._next_pin_cell()):
                return self.cell - before
            self.cell += 1
            self._process_blackouts()

    def wait(self, cells: int = 1) -> None:
        self.cell = max(self.cell + 1, self._capped((self.cell // self.grid + 1) * self.grid))
        self.cell = min(self.cell, self.tables.n_cells)
        self._process_blackouts()

    def execute(self, b: int):
        placement = super().execute(b)
        self._round()
        return placement

    def mask(self) -> np.ndarray:
        if self.cell % self.grid:
            return np.zeros(self.tables.n_blocks, dtype=bool)
        return super().mask()


def grid_heuristic(scenario: Scenario, cost, rule: str = 'a_optimal',
                   tables: Optional[MaskTables] = None, slot_s: int = 600, variants: int = 1,
                   seed: int = 0, star_budget: Optional[StarBudget] = None,
                   fixed: Optional[KeptPlan] = None) -> PlanResult:
    """Plan a heuristic schedule whose blocks all start on the slot grid.

    A hint CP-SAT can keep.

    The heuristic planner runs unchanged, with its schedule builder swapped for one that
    only decides on slot boundaries (waiting to the next one), so the mask still keeps
    POWER-1..6 and INST-8 by construction.

    With ``fixed`` (a CP-SAT repair's fixed blocks, judged already), one pass of the
    heuristic around them: each runs at its own (off-grid) second, none is dropped or gives
    way, and new blocks start on the grid only, in the time they leave free.
    """
    # A block ends anywhere in a slot and the next starts on the next boundary at the
    # earliest, its first image a lead-in later: the paper's reading holds the target that
    # long, so the grid builder's mask counts a tail of up to a slot more than the 600 s.
    tail = TAIL + slot_s - scenario.step
    if fixed is not None and tables is not None:
        # A repair's fill places a few blocks in the freed time: the mask tables it is given
        # (their 600 s tail) serve, and building the longer-tailed ones would cost more than
        # the whole repair (about 10 s for one month here). The model judges the hint; on
        # the four changes of test_replanning it completed every time.
        tail = tables.tail * tables.step
    if tables is None or tables.tail * tables.step != tail:
        tables = MaskTables(scenario, tail=tail)
    builder = type('GridBuilder', (_GridBuilder,), {'grid': slot_s // tables.step,
                                                    'forced': fixed is not None})
    planner = HeuristicPlanner(scenario, rule, cost=cost, tables=tables, seed=seed,
                               builder_cls=builder, star_budget=star_budget,
                               earth_ends_hold=False)
    if fixed is None:
        result = planner.plan(variants)
    else:
        # One pass, no repair rounds: a round would give fixed blocks up.
        planner.kept, planner.max_repairs = fixed, 0
        try:
            result = planner.plan_variant(0)
        finally:
            planner.kept = None
    result.method = f'{result.method}-grid'
    return result


def plan_cpsat(scenario: Scenario, cost, time_limit_s: float = 60.0,
               hint: Union[PlanResult, Placements, str, None] = 'grid', workers: int = 2,
               progress: Optional[Callable[[str], None]] = None,
               tables: Optional[MaskTables] = None, config: Optional[CpsatConfig] = None,
               log: bool = False) -> CpsatResult:
    """Build the CP-SAT model and solve it once: the planner's one-call entry point."""
    planner = CpsatPlanner(scenario, cost, tables=tables, config=config, hint=hint,
                           progress=progress)
    result = planner.solve(time_limit_s, workers=workers, log=log)
    result.wall_s = planner.build_s + result.solve_s
    return result


__all__ = ['CpsatConfig', 'CpsatPlanner', 'CpsatResult', 'Incumbent', 'METHOD', 'grid_heuristic',
           'plan_cpsat', 'proxy_gains']
