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
"""The CP-SAT planner's search: hint, solve, hold cuts, the result; and the repair.

`carruthers_ros.planners.cpsat.CpsatPlanner` is made of this mixin and those of
`cpsat_grid` and `cpsat_model`; the reasoning is in docs/cpsat.md. The result type
(`CpsatResult`, with the incumbents the callback saw) lives here with the search that fills
it.
"""

from __future__ import annotations

import math
import time
from collections import defaultdict
from dataclasses import dataclass, field
from typing import Any, Dict, List, Sequence, Tuple

from carruthers_ros.model.builder import DroppedBlock, KeptPlan
from carruthers_ros.model.cost import observations_from_images
from carruthers_ros.model.validator import MISSION, PAPER, validate_readings
from carruthers_ros.planners.result import PlanResult

METHOD = 'cpsat'
Placements = Sequence[Tuple[int, int]]


@dataclass
class Incumbent:
    """One improving solution as the callback saw it."""

    wall_s: float                      # since the solve started
    proxy: float                       # proxy objective (A-gain units)
    bound: float                       # solver's bound on the proxy at that time
    J: float = float('nan')            # full J (only every j_every_s)


@dataclass
class CpsatResult(PlanResult):
    """A PlanResult plus what the solver says about it."""

    status: str = ''
    proxy: float = float('nan')        # proxy objective of the returned schedule
    bound: float = float('nan')        # solver's bound on the proxy (over the candidate model)
    incumbents: List[Incumbent] = field(default_factory=list)
    build_s: float = 0.0
    solve_s: float = 0.0
    n_candidates: int = 0
    unobservable: List[str] = field(default_factory=list)
    time_limit_s: float = 0.0

    @property
    def gap(self) -> float:
        """(bound - proxy) / bound: how far the proxy could still improve on this model."""
        if not (math.isfinite(self.bound) and math.isfinite(self.proxy)) or self.bound <= 0:
            return float('nan')
        return max(0.0, (self.bound - self.proxy) / self.bound)


@dataclass
class _Outcome:
    """The solve's current answer while hold cuts and fall-backs replace it."""

    placements: List[Tuple[int, int]]
    proxy: float
    bound: float
    name: str                          # the solver's status, and what replaced its solution
    callback: Any                      # the incumbents of the solve the answer comes from
    schedule: Any = None
    report: Any = None


class SearchAndRepair:
    """Mixin: `solve` (the search and what the result is) and `repair` (a replan)."""

    def solve(self, time_limit_s: float = 60.0, workers: int = 2, log: bool = False
              ) -> CpsatResult:
        """Solve in ``time_limit_s``: hint, search, hold cuts; the result judged and scored."""
        started = time.perf_counter()
        hint_kind = self._prepare_hint()
        solver = self.cp.CpSolver()
        p = solver.parameters
        p.max_time_in_seconds = max(1.0, float(time_limit_s) - (time.perf_counter() - started))
        p.num_workers = int(workers)
        p.random_seed = int(self.config.seed)
        p.log_search_progress = bool(log)
        for key, value in self.config.parameters.items():
            setattr(p, key, value)
        if hint_kind.startswith('placements'):
            p.repair_hint = True
        callback = _Callback(self)
        # Every solve gets its own copy of the model (0.2 s for one month): see
        # _hold_cut_rounds for the OR-Tools abort that re-solving one model object risks.
        status = solver.Solve(self.model.clone(), callback)
        notes = list(self.notes)
        placements, proxy, bound, name = self._first_outcome(
            solver, status, solver.StatusName(status), hint_kind, time_limit_s, notes)
        out = _Outcome(placements, proxy, bound, name, callback)
        self._judge_outcome(out)
        full_bound = bound                          # the bound of the model without cuts
        rounds = self._hold_cut_rounds(out, p, started, time_limit_s, notes)
        self._grid_if_the_paper_reading_breaks(out, full_bound, notes)
        solve_s = time.perf_counter() - started
        if rounds:
            notes.append(f'CP-SAT: {rounds} round(s) of hold cuts for the paper reading; '
                         f'passes {" and ".join(out.report.passed) or "neither reading"}')
        cost = (self.cost.J(observations_from_images(out.schedule.images))
                if self.cost is not None else float('nan'))
        if out.report.ok is False and out.placements:
            notes.append('validator disagrees with the model: '
                         + ', '.join(out.report.constraints))
        hint = self._better_hint(out.placements, out.report, cost)
        if hint is not None:
            notes.append(f'CP-SAT\'s schedule (J = {cost:.4f}, '
                         f'{"feasible" if out.report.ok else "infeasible"}) is no better than '
                         f'the completed hint ({self.hint_source}, J = {hint[3]:.4f}): the hint '
                         'is the result')
            out.placements, out.schedule, out.report, cost = hint
            out.proxy = self.proxy_of(out.placements)
            out.name = f'{out.name}, hint returned'
        if out.report.ok is False:
            # The solver's FEASIBLE is the model's word; where the schedule still breaks a
            # validator reading (two months, at most 3 visits a star: the paper's),
            # the status says so, not only the report.
            out.name = f'{out.name}, {_breaks(out.report)}'
        notes.append(f'CP-SAT {out.name}: {self.n_cand} candidates, hint {self.hint_source} '
                     f'({hint_kind}), build {self.build_s:.1f} s, solve {solve_s:.1f} s')
        dropped: List[DroppedBlock] = []
        if self.kept is not None:
            dropped = list(self.dropped)
            notes.append(self._repair_note(dropped))
        return CpsatResult(METHOD, out.schedule, out.placements, out.report, cost,
                           self.build_s + solve_s, 0, 0, notes, dropped=dropped,
                           status=out.name, proxy=out.proxy, bound=out.bound,
                           incumbents=out.callback.incumbents, build_s=self.build_s,
                           solve_s=solve_s, n_candidates=self.n_cand,
                           unobservable=list(self.unobservable), time_limit_s=time_limit_s)

    def _judge_outcome(self, out: '_Outcome') -> None:
        """Build the outcome's schedule and the validator's report on it (both readings)."""
        out.schedule = self.schedule(out.placements)
        out.report = validate_readings(out.schedule, self.scenario.rules)

    def _hold_cut_rounds(self, out: '_Outcome', settings, started: float,
                         time_limit_s: float, notes: List[str]) -> int:
        """Cut the holds that break the paper's reading and solve again; return the rounds.

        Each round forbids (as assumptions) the candidates whose idle hold breaks POWER-3/4/5
        in the paper's reading and re-solves from the solution before, until it passes or
        ``paper_rounds`` is reached. ``out`` is updated in place.
        """
        cp = self.cp
        rounds = 0
        self.left_out.clear()
        while (out.placements and any(v.only_in == PAPER for v in out.report.violations)
               and rounds < self.config.paper_rounds):
            # A repair's time limit covers its rounds too: it is a replan operators wait for.
            left = (float(time_limit_s) - (time.perf_counter() - started)
                    if self.kept is not None else float('inf'))
            if left < 1.0:
                notes.append('CP-SAT: no time left for hold cuts of the paper reading')
                break
            cuts = self._hold_cuts(out.placements, out.report)
            if not cuts:
                break
            rounds += 1
            self.progress(f'cpsat: the paper reading breaks {", ".join(out.report.constraints)}; '
                          f'{cuts} hold cut(s), round {rounds}')
            # Each round solves a copy of the model, with the cuts as its assumptions and the
            # solution before as its hint: the model as built stays as it was for a later
            # solve. Neither the same model object nor repair_hint again: OR-Tools 9.15 aborts
            # the process (CHECK heuristics.fixed_search != nullptr, in a search worker's
            # set-up) when a model that was solved with a hint is solved again with
            # repair_hint; a fresh CpSolver does not prevent it (our CI, twice in a row; also
            # google/or-tools#5025, fixed after 9.15). Without repair_hint the hint still
            # steers the search, from the solution before.
            model = self.model.clone()
            model.AddAssumptions([self.x[i].Not() for i in sorted(self.left_out)])
            model.ClearHints()
            chosen = self._chosen(out.placements)
            for i, v in enumerate(self.x):
                model.AddHint(v, i in chosen and i not in self.left_out)
            solver = cp.CpSolver()
            p = solver.parameters
            p.copy_from(settings)
            p.max_time_in_seconds = min(float(self.config.paper_round_s), float(time_limit_s),
                                        left)
            p.repair_hint = False
            # The incumbents reported are those of the solve whose solution is the result.
            round_callback = _Callback(self)
            status = solver.Solve(model, round_callback)
            if status not in (cp.OPTIMAL, cp.FEASIBLE):
                notes.append(f'CP-SAT found no solution with the hold cuts '
                             f'({solver.StatusName(status)}); the solution before them stays')
                break
            out.name = solver.StatusName(status)
            out.callback = round_callback
            out.placements = self._placements(solver.BooleanValue)
            out.proxy = solver.ObjectiveValue() / self.scale
            out.bound = solver.BestObjectiveBound() / self.scale
            self._judge_outcome(out)
        return rounds

    def _grid_if_the_paper_reading_breaks(self, out: '_Outcome', full_bound: float,
                                          notes: List[str]) -> None:
        """Return the grid hint instead where the solution still breaks the paper's reading.

        Only where the grid hint passes it, has no more violations of our reading, and keeps
        every fixed block of a repair. ``out`` is updated in place.
        """
        grid = self.grid_result
        own = [v for v in out.report.violations if v.only_in != PAPER]
        if (out.placements and len(own) < len(out.report.violations) and grid is not None
                and not any(v.only_in == PAPER for v in grid.report.violations)
                and len(grid.report.violations) <= len(own)
                and set(self.fixed) <= set(grid.placements)):
            notes.append('CP-SAT: the solution breaks the paper reading after the hold cuts; '
                         'the grid hint, which does not, is the result')
            out.placements = list(grid.placements)
            out.schedule, out.report = grid.schedule, grid.report
            out.proxy, out.bound = self.proxy_of(out.placements), full_bound
            out.name = f'{out.name}, grid hint returned'

    def _prepare_hint(self) -> str:
        """Hint the model (`_set_hint`), from the grid heuristic where a given hint fails.

        Returns the hint's kind: 'complete', 'placements only (...)' or 'none'.
        """
        self.model.ClearHints()
        hint_kind = self._set_hint()
        if (hint_kind.startswith('placements') and self.config.hint_fallback
                and self.hint_source in ('given', 'heuristic repair')):
            self.progress(f'cpsat hint: {len(self.hint_slots)} placements, {hint_kind}; '
                          'falling back to the grid heuristic')
            self._rebuild_with_grid_hint()
            self.model.ClearHints()
            hint_kind = self._set_hint()
        if hint_kind != 'none':
            self.progress(f'cpsat hint ({self.hint_source}): {len(self.hint_slots)} '
                          f'placements, {hint_kind}')
        self.hint_kind = hint_kind
        return hint_kind

    def _first_outcome(self, solver, status, name: str, hint_kind: str, time_limit_s: float,
                       notes: List[str]) -> Tuple[List[Tuple[int, int]], float, float, str]:
        """Return the first solve's (placements, proxy, bound, status name).

        Its solution, else the completed hint (a solution of the model too), else nothing;
        the notes say which.
        """
        cp = self.cp
        placements: List[Tuple[int, int]] = []
        if status in (cp.OPTIMAL, cp.FEASIBLE):
            placements = self._placements(solver.BooleanValue)
            proxy = solver.ObjectiveValue() / self.scale
            bound = solver.BestObjectiveBound() / self.scale
        elif hint_kind == 'complete' and self.completed_hint is not None:
            # The hint's completion is a solution of the model: the search found no better
            # one in time (on a large repair, presolve alone can take the time limit).
            placements = list(self.completed_hint)
            proxy, bound = self.proxy_of(placements), float('nan')
            notes.append(f'CP-SAT\'s search found no solution ({name}) in {time_limit_s:.0f} s: '
                         'the completed hint is the result')
            name = 'FEASIBLE, completed hint'
        else:
            proxy = bound = float('nan')
            notes.append(f'CP-SAT found no solution ({name}) in {time_limit_s:.0f} s')
        return placements, proxy, bound, name

    def _repair_note(self, dropped: List[DroppedBlock]) -> str:
        """Return a repair's note: the approved blocks fixed, frozen, replaced and dropped."""
        history = set(self.scenario.history)
        fixed = [p for p in self.fixed if p not in history]
        frozen = sum(1 for _, start in fixed if start < self.kept.freeze_s)
        return (f'repair: {len(fixed) - self.replacements} of '
                f'{len(self.kept.pins)} approved blocks fixed at their seconds '
                f'({frozen - self.replacements} frozen'
                + (f'; {self.replacements} replacements in the frozen window, fixed '
                   'as the builder placed them' if self.replacements else '')
                + f'), {len(dropped)} dropped'
                + (f', {len(self.fixed) - len(fixed)} history blocks fixed' if history else '')
                + (f' ({_reasons(dropped)})' if dropped else '')
                + f'; the heuristic repair that judged them: J = '
                f'{self.judged.cost:.4f}; new blocks may start in '
                f'{self.free_s / 3600:.1f} h, on a {self.config.slot_s} s grid')

    def _better_hint(self, placements: Placements, report, cost: float):
        """Return a repair's completed hint (placements, schedule, report, J), or None.

        The hint where it passes the validator and the solution does not, or has a higher J; else
        None.

        The proxy is linear around the hint, so a solution it prefers can score a worse J
        (docs/cpsat.md); a repair is never worse than the heuristic repair it started from.
        """
        hint = self.completed_hint
        if self.kept is None or hint is None or sorted(hint) == sorted(placements):
            return None
        schedule = self.schedule(hint)
        verdict = validate_readings(schedule, self.scenario.rules)
        if not verdict.ok:
            return None
        j = (self.cost.J(observations_from_images(schedule.images))
             if self.cost is not None else float('nan'))
        if report.ok and not j < cost:
            return None
        return list(hint), schedule, verdict, j

    def repair(self, kept: KeptPlan, time_limit_s: float = 30.0, workers: int = 2,
               log: bool = False) -> CpsatResult:
        """Replan around the approved blocks in ``kept``: the heuristic repair's contract.

        The kept blocks that survive the change (`_judge`: the builder's judgement) are
        fixed intervals at their exact seconds, frozen ones included; the model's
        candidates lie only in the time they leave free, on the slot grid and after the
        freeze. The solver starts from the heuristic's repair on the grid and has
        ``time_limit_s`` (hint completion and search). When it finds no schedule that
        passes the validator, the result says so (not ``feasible``, the status and the
        notes): the caller falls back, as the planning cycle does to a plan after the
        freeze. A planner built with another (or no) kept plan builds the model anew.
        """
        if self.kept != self._around_history(kept):
            started = time.perf_counter()
            self.left_out.clear()
            self._setup(kept, 'grid' if self.hint_source != 'none' else None)
            self.build_s = time.perf_counter() - started
        result = self.solve(time_limit_s, workers=workers, log=log)
        result.wall_s = self.build_s + result.solve_s
        if not result.feasible:
            result.notes.append(
                f'CP-SAT repair: no validator-clean schedule in {time_limit_s:g} s '
                f'({result.status}); fall back to the heuristic repair or a plan after the '
                'freeze')
        return result


def _breaks(report) -> str:
    """Say which validator readings fail: 'breaks the paper reading (POWER-3, ...)'."""
    readings = [r for r in (MISSION, PAPER) if r not in report.passed]
    which = 'both readings' if len(readings) != 1 else f'the {readings[0]} reading'
    return f'breaks {which} ({", ".join(report.constraints)})'


def _reasons(dropped: Sequence[DroppedBlock]) -> str:
    """'n: reason' per distinct reason, most frequent first."""
    count: Dict[str, int] = defaultdict(int)
    for d in dropped:
        count[d.reason] += 1
    return '; '.join(f'{n}: {r}' for r, n in sorted(count.items(), key=lambda x: -x[1]))


class _Callback:
    """Incumbent reporting; wraps CpSolverSolutionCallback (imported lazily)."""

    def __new__(cls, planner: SearchAndRepair):
        base = planner.cp.CpSolverSolutionCallback

        class Callback(base):
            def __init__(self):
                base.__init__(self)
                self.incumbents: List[Incumbent] = []
                self.started = time.perf_counter()
                self.last_j = -1e9

            def on_solution_callback(self):
                now = time.perf_counter() - self.started
                proxy = self.ObjectiveValue() / planner.scale
                bound = self.BestObjectiveBound() / planner.scale
                inc = Incumbent(now, proxy, bound)
                every = planner.config.j_every_s
                if planner.cost is not None and every > 0 and now - self.last_j >= every:
                    stars = planner._placements(self.BooleanValue, only_stars=True)
                    images = [im for b, s in stars for im in planner.scenario.blocks[b].place(s)]
                    inc.J = planner.cost.J(observations_from_images(images))
                    self.last_j = now
                self.incumbents.append(inc)
                gap = (bound - proxy) / bound if bound > 0 else float('nan')
                planner.progress(f'cpsat incumbent {len(self.incumbents)}: {now:.1f} s, proxy '
                                 f'{proxy:.6g}, bound {bound:.6g} (gap {gap:.1%})'
                                 + (f', J = {inc.J:.3f}' if math.isfinite(inc.J) else ''))

        return Callback()


__all__ = ['CpsatResult', 'Incumbent', 'METHOD', 'SearchAndRepair']
