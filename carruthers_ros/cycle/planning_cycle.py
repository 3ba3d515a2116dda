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
"""One planning cycle: build the scenario, plan, check the result with the validator.

`run_planning_cycle` runs in the child process a `worker.PlanningWorker` starts: it
builds the scenario of the request (the constraint set's config, the horizon, the
blackout windows of one revision), plans with the heuristic or the DRL planner, and
returns a `CycleResult`: the Schedule message (as a dict) and what the audit trail records
of the cycle. Every planner's plan is a `PlanResult` (the DRL's a `CyclePlan`).

A replan (the request carries the approved plan) repairs it: blocks that start before
mission time + the uplink lead are frozen, every approved block still feasible is kept,
and the planner fills only the freed time (`_replan`). What changed is reported by
region (frozen, near a changed window, elsewhere; `model.plan_changes`).

Inside the frozen window safety comes first: without the operator's consent
(`CycleRequest.change_frozen`, from the update that made the revision) a replan only removes
there what the new blackouts rule out; with it, a required sequence may replace a removed one.
Every frozen block removed or moved is named with its reason (``frozen_changes``), and so is
every fallback (``fallback``: the DRL planner to the heuristic, the repair to a plan of
everything after the freeze anew): the scheduler puts both on its status, its cycle record and
the Replan result.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Callable, List, Optional, Sequence, Tuple

from carruthers_ros.cycle.outcome import Candidate, CyclePlan, CycleResult
from carruthers_ros.cycle.request import CycleRequest, PlannerSettings
from carruthers_ros.interfaces.convert import schedule_message_dict
from carruthers_ros.model.blackouts import BlackoutSet, parse_utc
from carruthers_ros.model.builder import KeptPlan, MaskTables
from carruthers_ros.model.campaigns import campaign_coverage, campaign_room
from carruthers_ros.model.cost import ScienceCost
from carruthers_ros.model.plan_changes import (FrozenChange, PlanChanges, broken_spans,
                                               changed_windows, compare_plans, frozen_changes,
                                               kept_plan_of)
from carruthers_ros.model.mission import (MissionState, MissionStateError, horizon_scenario,
                                          with_planned_blackouts)
from carruthers_ros.model.scenario import Scenario, load_scenario
from carruthers_ros.model.schedule import Blackout, schedule_of
from carruthers_ros.model.validator import validate_readings
from carruthers_ros.planners.heuristics import HeuristicPlanner
from carruthers_ros.planners.result import PlanResult

# progress(phase, fraction 0..1, message[, best feasible J so far])
Progress = Callable[..., None]


def run_planning_cycle(request: CycleRequest, progress: Progress) -> CycleResult:
    """Plan one cycle, reporting to progress (see Progress). No ROS import but messages."""
    started = time.perf_counter()
    settings = request.settings
    progress('training', 0.02, 'building the scenario')
    scenario, request = scenario_of(request)
    planner = settings.planner
    if planner not in ('heuristic', 'drl'):
        raise ValueError(f'unknown planner {planner!r} (heuristic or drl)')
    candidates: List[Candidate] = []           # every candidate, for the audit trail
    variants: List[PlanResult] = []            # a heuristic plan's variants (plan stability)
    previous = request.previous_blocks
    changes: Optional[PlanChanges] = None
    chosen: Optional[int] = None
    fallbacks: List[str] = []                  # every fallback, in words
    frozen: List[FrozenChange] = []            # every change inside the frozen window
    if previous and settings.repair:
        result, changes, chosen, frozen = _replan(scenario, request, progress, candidates,
                                                  fallbacks)
    elif planner == 'heuristic':
        result, variants = _plan_heuristic(scenario, settings, progress, candidates)
    elif planner == 'drl':
        # Lazy: the DRL planner imports torch, which a heuristic cycle should not pay for.
        from carruthers_ros.cycle.drl_cycle import plan_cycle as drl_plan_cycle
        try:
            result = drl_plan_cycle(scenario, settings, progress)
        except Exception as exc:               # noqa: BLE001 (named below, never silent)
            if not settings.fallback_heuristic:
                raise
            # No usable policy: the operators still get a plan, and are told why it is
            # not the DRL's (the status message and the cycle record carry the note).
            why = _drl_failure(exc)
            progress('training', 0.05, f'{why}; planning with the {settings.heuristic} '
                     'heuristic instead')
            result, variants = _plan_heuristic(scenario, settings, progress, candidates)
            result.notes.insert(0, why)
            fallbacks.append(f'DRL to the {settings.heuristic} heuristic: {why}')
    tolerance = float(settings.stability_tolerance or 0.0)
    if previous and tolerance > 0 and changes is None:
        result = prefer_stable(scenario, result, previous, tolerance,
                               int(settings.stability_window_s or 0), variants)
    progress('validating', 0.97, 'checking the best schedule with the validator',
             result.cost if result.feasible else float('nan'))
    # The scheduler's own check: never call a schedule feasible that the validator rejects.
    report = validate_readings(result.schedule, scenario.rules)
    # Storm campaigns: the share of each covered outside the frozen near term.
    freeze = freeze_of(scenario, request) if request.previous_blocks else scenario.plan_start_s
    result.notes.extend(c.line() + ' outside the frozen near term'
                        for c in campaign_coverage(scenario, result.placements, freeze)
                        if c.slots)           # not one already over (or frozen) whole
    message = schedule_message_dict(scenario, result.placements, result.method, result.cost,
                                    report.ok, int(request.cycle))
    if not candidates:
        candidates = _candidates_of(result)
    drl = result if isinstance(result, CyclePlan) else None
    return CycleResult(
        schedule=message, feasible=report.ok, method=result.method, cost=result.cost,
        violations=tuple(f'{v.constraint}: {v.message}' for v in report.violations[:20]),
        n_violations=len(report.violations), wall_s=time.perf_counter() - started,
        notes=tuple(result.notes), scenario_fingerprint=scenario.fingerprint(),
        candidates=tuple(candidates),
        chosen_candidate=(chosen if chosen is not None else
                          _chosen_index(result, candidates)),
        policy_path=drl.policy_path if drl is not None else '',
        training_config_yaml=drl.training_config_yaml if drl is not None else '',
        changes=changes, frozen=tuple(frozen), fallback='; '.join(fallbacks),
        change_frozen=bool(request.change_frozen))


def scenario_of(request: CycleRequest) -> Tuple[Scenario, CycleRequest]:
    """Build the request's scenario; return it and the request in seconds from its t0.

    With a mission state the scenario replays the executed history before the planned span
    (``model.mission.horizon_scenario``): its t0 is the history's start, so the request's
    times (from the span's start) move by the planned start. ValueError (a MissionStateError)
    when the state does not fit the request.
    """
    windows = tuple(Blackout(*w) for w in request.blackouts)
    if request.mission_state is None:
        scenario = load_scenario(request.scenario_name, config=request.config,
                                 start_utc=request.start_utc, end_utc=request.end_utc)
        return scenario.with_blackouts(BlackoutSet(int(request.revision), windows,
                                                   request.reason)), request
    state = MissionState.from_json(request.mission_state)
    if parse_utc(request.start_utc) != state.at:
        raise MissionStateError(
            f'the span planned starts {request.start_utc}, but the mission state is at '
            f'{state.at:%Y-%m-%dT%H:%M:%SZ}: a week is planned from where the executed '
            'timeline ends (the weekly cycle began too late for the uplink lead?)')
    scenario = horizon_scenario(state, request.end_utc, config=request.config)
    scenario = with_planned_blackouts(scenario, windows, int(request.revision), request.reason)
    p = scenario.plan_start_s
    return scenario, replace(
        request,
        previous_blocks=tuple((b, s + p) for b, s in request.previous_blocks),
        previous_blackouts=tuple((a + p, d, why, i) for a, d, why, i in
                                 request.previous_blackouts),
        now_s=None if request.now_s is None else int(request.now_s) + p)


def _drl_failure(exc: BaseException) -> str:
    """Why the DRL planner gave no plan, in words: no usable policy, or how it failed."""
    if isinstance(exc, ValueError):
        return f'drl planner unavailable: {exc}'
    return f'the drl planner failed ({type(exc).__name__}: {exc})'


def freeze_of(scenario, request: CycleRequest) -> int:
    """Seconds from t0 before which approved blocks are frozen: mission time + uplink lead.

    ValueError when mission time is past the horizon's end: nothing is left to replan.
    """
    if request.now_s is None:
        return 0
    now = int(request.now_s)
    if now >= scenario.horizon:
        raise ValueError(
            f'mission time is {now - scenario.horizon} s after the horizon end '
            f'({request.end_utc}): nothing is left to replan (the scheduler takes now from '
            'its ROS clock; a demo or test sets use_sim_time and publishes /clock)')
    return max(0, now + int(request.settings.uplink_lead_s))


def _replan(scenario, request: CycleRequest, progress: Progress,
            candidates: List[Candidate], fallbacks: List[str]):
    """Repair the approved plan, else plan everything after the freeze anew.

    Anew when the repair is infeasible (or, with ``reoptimise_gain``, worse by more than that).
    Returns (result, changes, the index of the chosen one among the heuristic candidates, or
    None, the frozen window's changes, each with its reason: `FrozenChange`). Every fallback is
    appended to ``fallbacks``.
    """
    settings = request.settings
    chosen: List[int] = []
    freeze_s = freeze_of(scenario, request)
    consent = bool(request.change_frozen)
    # A storm campaign's slots without an Earth sequence: the approved star blocks there
    # are not kept, so that the repair can place the campaign's sequences.
    approved, freed = campaign_room(scenario, request.previous_blocks, freeze_s)
    kept, unknown = kept_plan_of(scenario, approved, freeze_s, consent,
                                 int(request.now_s or 0))
    frozen_only = replace(kept, pins=tuple(p for p in kept.pins if p[1] < freeze_s))
    progress('training', 0.05, f'repairing the approved plan: {len(kept.pins)} blocks, '
             f'{len(frozen_only.pins)} frozen (before {freeze_s} s)')
    result = _plan_kept(scenario, settings, progress, candidates, kept, chosen, fallbacks)
    notes = [f'repair of the approved plan: freeze at {freeze_s} s from t0 (mission time '
             f'{request.now_s} s + uplink lead {settings.uplink_lead_s} s), '
             f'{len(frozen_only.pins)} frozen blocks; '
             + ('the operator consented to changes of the frozen day' if consent else
                'no consent to change the frozen day: there it only loses what the new '
                'blackouts rule out')]
    if unknown:
        notes.append(f'{len(unknown)} approved blocks are not in this scenario\'s library: '
                     + ', '.join(unknown[:5]))
    if freed:
        notes.append(f'storm campaign: {len(freed)} approved star blocks in its slots not '
                     'kept, to make room for its Earth sequences')
    gain = float(settings.reoptimise_gain or 0.0)
    if not result.feasible or gain > 0:
        progress('rollout', 0.6, 'planning everything after the freeze anew'
                 + ('' if result.feasible else ': the repair is infeasible'))
        repaired = list(chosen)
        fresh_fallbacks: List[str] = []
        fresh = _plan_kept(scenario, settings, progress, candidates, frozen_only, chosen,
                           fresh_fallbacks)
        if not result.feasible and (fresh.feasible or _violations(scenario, fresh)
                                    < _violations(scenario, result)):
            why = (f'the repair was infeasible ({_violations(scenario, result)} '
                   'violations): planned everything after the freeze anew')
            notes.append(why)
            fallbacks.extend(fresh_fallbacks)
            fallbacks.append(f'repair to a full replan after the freeze: {why}')
            result = fresh
            repaired = list(chosen)
        elif result.feasible and fresh.feasible and fresh.cost < result.cost * (1 - gain):
            why = (f'reoptimised: J {fresh.cost:.4f} after the freeze anew beats the '
                   f'repair\'s {result.cost:.4f} by more than {100 * gain:g} %')
            notes.append(why)
            fallbacks.extend(fresh_fallbacks)
            fallbacks.append(f'repair to a full replan after the freeze: {why}')
            result = fresh
            repaired = list(chosen)
        chosen[:] = repaired
    if not result.feasible:
        notes.append(f'no feasible continuation after the freeze at {freeze_s} s: '
                     'the last approved plan stays in force')
    before = [(str(b), int(s)) for b, s in request.previous_blocks]
    after = [(scenario.blocks[b].block_id, int(s)) for b, s in result.placements
             if s >= scenario.plan_start_s]           # not the replayed history
    changed = changed_windows(tuple(Blackout(*w) for w in request.previous_blackouts),
                              scenario.blackouts.windows)
    # A constraint change has no window: it is where the approved plan breaks it.
    changed = sorted(changed + broken_spans(scenario, before, freeze_s))
    changes = compare_plans(scenario, before, after, changed, freeze_s,
                            cost_before=(float('nan') if request.previous_cost is None
                                         else float(request.previous_cost)),
                            cost_after=result.cost)
    found = frozen_changes(scenario, changes, result.dropped, consent)
    frozen = [c.line for c in found]
    if not frozen:
        notes.append('frozen window: every frozen block kept at its approved second, '
                     'nothing added')
    notes += [f'frozen window: {line}' for line in frozen]
    notes += [f'fallback: {line}' for line in fallbacks]
    result.notes[:0] = notes
    result.notes.append('what changed: ' + changes.summary())
    return result, changes, (chosen[-1] if chosen else None), found


def _violations(scenario, result: PlanResult) -> int:
    return len(validate_readings(result.schedule, scenario.rules).violations)


def _plan_kept(scenario, settings: PlannerSettings, progress: Progress,
               candidates: List[Candidate], kept: KeptPlan, chosen: List[int],
               fallbacks: List[str]) -> PlanResult:
    """One planner's plan from the kept blocks.

    DRL: rollouts, falling back to the heuristic repair when no policy fits, the rollout
    fails, or no rollout is feasible; the fallback is appended to ``fallbacks``.
    """
    if settings.planner == 'drl':
        # Lazy: the DRL planner imports torch, which a heuristic cycle should not pay for.
        from carruthers_ros.cycle.drl_cycle import plan_cycle as drl_plan_cycle
        try:
            result = drl_plan_cycle(scenario, settings, progress, kept=kept)
        except Exception as exc:               # noqa: BLE001 (named below, never silent)
            if not settings.fallback_heuristic:
                raise
            note = _drl_failure(exc)
        else:
            if result.feasible or not settings.fallback_heuristic:
                return result
            note = f'no feasible DRL rollout from the kept blocks ({result.notes[-1]})'
        progress('rollout', 0.5, f'{note}; repairing with the {settings.heuristic} heuristic')
        heuristic = _repair_heuristic(scenario, settings, progress, candidates, kept, chosen)
        heuristic.notes.insert(0, note)
        fallbacks.append(f'DRL to the {settings.heuristic} heuristic repair: {note}')
        return heuristic
    return _repair_heuristic(scenario, settings, progress, candidates, kept, chosen)


def _repair_heuristic(scenario, settings: PlannerSettings, progress: Progress,
                      candidates: List[Candidate], kept: KeptPlan,
                      chosen: List[int]) -> PlanResult:
    """Run the heuristic repair.

    Every variant it tried goes to ``candidates``, the index of the one it returns to ``chosen``.
    """
    tables = MaskTables(scenario)
    cost = ScienceCost(scenario.instrument, scenario.stars, seed=int(settings.seed))
    planner = HeuristicPlanner(scenario, settings.heuristic, cost=cost, tables=tables,
                               seed=int(settings.seed),
                               progress=lambda m: progress('rollout', 0.5, m))
    result = planner.repair(kept, variants=int(settings.variants))
    for tried in planner.repairs_tried:
        if tried is result:
            chosen.append(len(candidates))
        candidates.append(Candidate.of_plan(len(candidates), tried, int(settings.seed)))
    return result


def kept_blocks(scenario, placements, previous, window_s: int = 0) -> int:
    """How many of the previous plan's (block id, start s) blocks a candidate keeps.

    The same block starting within ``window_s`` of its previous start (0: exactly), each matched
    once.

    A block moved by minutes is still the block operators briefed (its target, its images);
    one moved by a day is not. Per block id the two start lists are sorted and matched
    greedily, which on a line with one window is a maximum matching.
    """
    window = max(0, int(window_s))
    mine: dict = {}
    for b, start in placements:
        mine.setdefault(scenario.blocks[b].block_id, []).append(int(start))
    before: dict = {}
    for block_id, start in previous:
        before.setdefault(str(block_id), []).append(int(start))
    kept = 0
    for block_id, old in before.items():
        new = sorted(mine.get(block_id, ()))
        old.sort()
        i = j = 0
        while i < len(old) and j < len(new):
            if abs(old[i] - new[j]) <= window:
                kept += 1
                i += 1
                j += 1
            elif new[j] < old[i]:
                j += 1
            else:
                i += 1
    return kept


def prefer_stable(scenario, result: PlanResult, previous, tolerance: float,
                  window_s: int = 0, variants: Sequence[PlanResult] = ()) -> PlanResult:
    """Plan stability: prefer the candidate keeping the most blocks of the previous approved plan.

    Among the feasible candidates whose J is within ``tolerance`` (relative) of the best.

    Operators re-brief a plan block by block, so a replan after a small blackout change should
    move what the change forces, not reshuffle the month for a J difference below the
    retrieval's own noise. The candidates are the planner's own: a DRL plan's rollout episodes
    (`CyclePlan.episodes`), else the heuristic ``variants`` the result is one of; the best-J
    candidate wins ties. A block counts as kept when it starts within ``window_s`` of its
    previous start (``kept_blocks``).
    """
    drl = result if isinstance(result, CyclePlan) else None
    pool = [c for c in (drl.episodes if drl is not None else variants)
            if c.feasible and c.placements]
    if not pool or not result.feasible:
        return result
    best_cost = min(c.cost for c in pool)
    near = [c for c in pool if c.cost <= best_cost * (1.0 + tolerance)]
    kept = {id(c): kept_blocks(scenario, c.placements, previous, window_s) for c in near}
    chosen = max(near, key=lambda c: (kept[id(c)], -c.cost))
    best = min(pool, key=lambda c: c.cost)
    best_kept = kept.get(id(best), kept_blocks(scenario, best.placements, previous, window_s))
    exact = kept_blocks(scenario, chosen.placements, previous, 0)
    within = f'within {window_s / 60:g} min of their previous start, ' if window_s else ''
    note = (f'plan stability: kept {kept[id(chosen)]} of {len(previous)} blocks of the previous '
            f'plan ({within}{exact} at the same second) with J {chosen.cost:.4f} (the best J, '
            f'{best.cost:.4f}, keeps {best_kept}; tolerance {100 * tolerance:.2g} %)')
    if chosen is best:
        result.notes.append(note)
        return result
    if drl is None:                                   # a heuristic variant is a whole result
        chosen.notes = list(result.notes) + [note]
        return chosen
    drl.schedule = schedule_of(scenario, chosen.placements)
    drl.report = validate_readings(drl.schedule, scenario.rules)
    drl.placements = list(chosen.placements)
    drl.cost = chosen.cost
    drl.variant = chosen.episode
    drl.dropped = list(chosen.dropped)
    drl.best = chosen
    drl.notes.append(note)
    return drl


def _candidates_of(result: PlanResult) -> List[Candidate]:
    """Candidates a planner reports itself: a DRL plan's rollout episodes (none otherwise)."""
    if isinstance(result, CyclePlan):
        return [Candidate.of_episode(e) for e in result.episodes]
    return []


def _chosen_index(result: PlanResult, candidates: Sequence[Candidate]) -> int:
    """Return the index in ``candidates`` of the result's own (variant or episode), else -1."""
    return next((k for k, c in enumerate(candidates) if c.index == int(result.variant)), -1)


def _plan_heuristic(scenario, settings: PlannerSettings, progress: Progress,
                    candidates: Optional[List[Candidate]] = None
                    ) -> Tuple[PlanResult, List[PlanResult]]:
    """Return the best of the heuristic's variants, and every variant (for plan stability)."""
    rule = settings.heuristic
    variants = int(settings.variants)
    seed = int(settings.seed)
    progress('training', 0.05, 'precomputing the action mask')
    tables = MaskTables(scenario)
    cost = ScienceCost(scenario.instrument, scenario.stars, seed=seed)
    planner = HeuristicPlanner(scenario, rule, cost=cost, tables=tables, seed=seed)
    best = None
    results = []
    for v in range(variants):
        result = planner.plan_variant(v)
        if candidates is not None:
            candidates.append(Candidate.of_plan(v, result, seed))
        if best is None or (result.feasible, -result.cost) > (best.feasible, -best.cost):
            best = result
        progress('rollout', 0.1 + 0.85 * (v + 1) / variants,
                 f'{result.method} variant {v + 1}/{variants}: J = {result.cost:.3f}, '
                 f'{"feasible" if result.feasible else "infeasible"}',
                 best.cost if best.feasible else float('nan'))
        results.append(result)
    return best, results
