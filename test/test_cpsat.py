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
"""The CP-SAT planner: validator-clean on a small horizon, hints, bound, proxy objective."""

import math

import numpy as np
import pytest

pytest.importorskip('ortools')

from carruthers_ros.model.builder import MaskTables  # noqa: E402
from carruthers_ros.model.cost import ScienceCost  # noqa: E402
from carruthers_ros.planners.cpsat import (CpsatConfig, CpsatPlanner, CpsatResult,  # noqa: E402
                                           _spread, _star_budget, proxy_gains)
from carruthers_ros.planners.heuristics import HeuristicPlanner  # noqa: E402
from carruthers_ros.tools.plan_cli import table_row  # noqa: E402

# The planner fixture alone builds the CP-SAT model for seconds: not in `make test-fast`.
pytestmark = [pytest.mark.slow, pytest.mark.unit]

# Each solve's time limit (2 workers): its claims are about the model, not the last 0.1 % of J.
# The module's shared solve is checked for its incumbents, which under a CPU load beside the
# suite take seconds to come (2 s found none there); the others only need a feasible model.
SHARED_SOLVE_S = 5.0
SOLVE_S = 3.0


@pytest.fixture(scope='module')
def planner(small_scenario):
    tables = MaskTables(small_scenario)
    cost = ScienceCost(small_scenario.instrument, small_scenario.stars, seed=0)
    # A smaller star budget keeps the test quick; the model is the same.
    return CpsatPlanner(small_scenario, cost, tables=tables,
                        config=CpsatConfig(star_per_slot=3.0, j_every_s=1.0))


@pytest.fixture(scope='module')
def solved(planner):
    return planner.solve(SHARED_SOLVE_S, workers=2)


def test_small_horizon_schedule_is_validator_clean(small_scenario, planner, solved):
    result = solved
    # The solution, or (where it breaks the paper's reading and the hold cuts do not mend it
    # in time) the grid hint, which passes both readings: the status says which.
    assert isinstance(result, CpsatResult)
    assert result.status.split(',')[0] in ('FEASIBLE', 'OPTIMAL'), result.status
    # Every SCI-4 target due in four days has a slot (Jupiter, out of reach until later in
    # November, is not due): the planner, like the heuristics, finds none it cannot place.
    assert not HeuristicPlanner(small_scenario, tables=planner.tables).unobservable()
    assert not result.unobservable and not any('cannot be met' in n for n in result.notes)
    # The solver's FEASIBLE is the model's word: the status would also say what the validator
    # finds broken in either reading; here it finds nothing.
    assert not result.report.violations and 'breaks' not in result.status, result.status
    kinds = [small_scenario.blocks[b].kind for b, _ in result.placements]
    assert kinds.count('earth') == 4 and kinds.count('star') > 10
    assert kinds.count('calibration_target') == 18 - len(small_scenario.sci4_not_visible)
    assert all(start % planner.config.slot_s == 0 for _, start in result.placements)
    assert math.isfinite(result.cost) and result.cost < 20.0


def test_incumbents_bound_and_gap(planner, solved):
    result = solved
    proxies = [i.proxy for i in result.incumbents]
    assert proxies and proxies == sorted(proxies)
    assert math.isfinite(result.incumbents[0].J)            # the first incumbent is scored
    if 'grid hint returned' in result.status:
        # CP-SAT's solution broke the paper's reading and the hold cuts did not mend it in
        # time: the result is the grid hint, scored by the same proxy.
        assert sorted(result.placements) == sorted(planner.grid_result.placements)
    else:
        assert result.proxy == pytest.approx(proxies[-1])
    assert result.proxy == pytest.approx(planner.proxy_of(result.placements), rel=1e-9)
    assert result.bound >= result.proxy - 1e-12 and 0.0 <= result.gap < 1.0
    # The CP-SAT schedule is at least as good, by the proxy, as the hint it started from.
    assert result.proxy >= planner.proxy_of(planner.grid_result.placements) - 1e-12
    row = table_row(planner.scenario, result)
    assert row['method'] == 'cpsat' and row['blocks'] == len(result.placements)


def test_mask_built_grid_schedule_completes_as_a_hint(planner):
    # A schedule the heuristics' mask builds on the slot grid is feasible in the model: the
    # model's conservative readings are not stricter than the mask's on it.
    assert planner.hint_source == 'grid'
    assert planner._set_hint() == 'complete'
    planner.model.ClearHints()


def test_snapping_keeps_order_and_drops_what_cannot_fit(planner):
    t = planner.tables
    grid_ok = t.static_ok[::planner.G]
    star = int(planner.star_blocks[np.flatnonzero(grid_ok[:, planner.star_blocks].sum(0)
                                                   > 100)[0]])
    slots = np.flatnonzero(grid_ok[:, star])
    k = int(slots[len(slots) // 2])
    # Two placements of one star 60 s apart: the first snaps, the second cannot fit.
    out = planner._snap_all([(star, k * 600 + 60), (star, k * 600 + 120)], grid_ok)
    assert len(out) == 1 and out[0][0] == star and abs(out[0][1] - k) <= 2
    # On-grid, non-overlapping placements come back unchanged.
    assert planner._snap_all([(star, k * 600)], grid_ok) == [(star, k)]


def test_proxy_gains_are_positive_and_concave(small_scenario, planner):
    stars = planner.obj_stars[:12]
    gains = proxy_gains(planner.cost, small_scenario, stars, 3)
    assert gains.shape == (12, 3) and (gains[:, 0] > 0).all()
    assert (np.diff(gains, axis=1) <= 0).all()
    # First visits are worth far more than repeats, as the A-rule scores them.
    assert np.median(gains[:, 1] / gains[:, 0]) < 0.7


def test_candidate_budget_helpers():
    counts = np.array([2, 10, 50])
    assert _star_budget(counts, 100).tolist() == [2, 10, 50]
    got = _star_budget(counts, 30)
    assert got.sum() <= 30 and got[0] == 2 and got[1] == 10
    cells = np.arange(100)
    assert len(_spread(cells, 10)) == 10 and _spread(cells, 10)[0] == 0
    assert _spread(cells, 10)[-1] == 99 and len(_spread(cells, 200)) == 100


def test_hold_cuts_leave_out_a_block_the_paper_reading_rejects(small_scenario):
    """A block followed by idle holds its target in the paper's reading: the cut leaves it
    out of the model, and a block followed at once (or an Earth block) gets no cut."""
    from carruthers_ros.model.validator import PAPER, ValidationReport, Violation
    tables = MaskTables(small_scenario)
    planner = CpsatPlanner(small_scenario, None, tables=tables, hint=None,
                           config=CpsatConfig(star_per_slot=1.0))
    stars = [i for i in planner.star_cand if planner.ck[i] + 40 < planner.n_slots]
    a = stars[0]
    # a second block starting right after a's footprint, and one far later (idle after a)
    after = [j for j in range(planner.n_cand) if planner.ck[j] == planner.c_last_slot[a] + 1]
    late = [j for j in range(planner.n_cand) if planner.ck[j] >= planner.c_last_slot[a] + 30]
    assert after and late
    slot_s = planner.config.slot_s
    place = [(int(planner.cb[i]), int(planner.ck[i]) * slot_s) for i in (a, late[0])]
    violation = Violation('POWER-3', 'held [paper reading only]', images=(0,), time=0,
                          amount=1, only_in=PAPER)
    assert planner._hold_cuts(place, ValidationReport([violation])) == 1
    assert planner.left_out == {a}
    followed = [(int(planner.cb[i]), int(planner.ck[i]) * slot_s) for i in (a, after[0])]
    planner.left_out.clear()
    assert planner._hold_cuts(followed, ValidationReport([violation])) == 0
    # the mission reading's own violations are no reason for a cut
    mission = Violation('POWER-3', 'over budget', images=(0,), time=0, amount=1)
    assert planner._hold_cuts(place, ValidationReport([mission])) == 0


def test_star_budget_is_a_constraint_on_time_on_stars(small_scenario, planner, solved):
    """Issue #17: CpsatConfig.star_budget bounds the stars' spans, hint included."""
    from carruthers_ros.planners.star_budget import star_seconds

    def star_time(placements):
        return sum(star_seconds(small_scenario.blocks[b]) for b, _ in placements)

    assert planner.star_budget.fraction == 1.0          # config/planners.yaml: none
    tight = CpsatPlanner(small_scenario, planner.cost, tables=planner.tables,
                         config=CpsatConfig(star_per_slot=3.0, j_every_s=0.0, star_budget=0.3))
    assert star_time(tight.hint_placements) <= 0.3 * small_scenario.horizon
    result = tight.solve(SOLVE_S, workers=2)
    assert result.status.split(',')[0] in ('FEASIBLE', 'OPTIMAL'), result.status
    assert star_time(result.placements) <= 0.3 * small_scenario.horizon
    assert star_time(result.placements) < star_time(solved.placements)


def test_a_repair_keeps_every_approved_block_at_its_second(small_scenario, planner):
    """The kept blocks of a repair are fixed intervals at their own seconds, off the slot
    grid; CP-SAT adds only in the time they leave free, and nothing before the freeze."""
    from carruthers_ros.model.builder import KeptPlan
    tables = planner.tables
    approved = HeuristicPlanner(small_scenario, 'baseline', tables=tables).plan_variant(0)
    assert sum(1 for _, s in approved.placements if s % 600) > len(approved.placements) // 2
    freeze = 86400
    kept = KeptPlan(tuple(approved.placements), freeze_s=freeze)
    repair = CpsatPlanner(small_scenario, planner.cost, tables=tables, kept=kept,
                          config=CpsatConfig(star_per_slot=3.0, j_every_s=0.0))
    assert sorted(repair.fixed) == sorted(approved.placements) and not repair.dropped
    result = repair.repair(kept, SOLVE_S)
    assert set(approved.placements) <= set(result.placements) and not result.dropped
    added = set(result.placements) - set(approved.placements)
    assert all(s >= freeze and s % repair.config.slot_s == 0 for _, s in added)
    # The approved plan meets every due SCI-4 target, and so does its repair: validator-clean
    # (a repair that is not says so, for its caller to fall back: plan_cli.run_cpsat).
    assert not result.report.violations and result.feasible, result.report.summary()
    # The same planner repairs another kept plan by building its model anew: each kept
    # block is in the result at its second, or dropped with the reason.
    fewer = KeptPlan(tuple(approved.placements[:len(approved.placements) // 2]), freeze)
    again = repair.repair(fewer, SOLVE_S)
    # More time freed: a coarser grid (the finest that keeps the model small).
    assert repair.config.slot_s > 60 and repair.free_s > 24 * 3600
    assert repair.kept == fewer and set(repair.fixed) <= set(again.placements)
    gone = {(d.block, d.start) for d in again.dropped if d.reason}
    assert set(fewer.pins) <= set(again.placements) | gone
    early = [p for p in set(again.placements) - set(fewer.pins) if p[1] < freeze]
    assert len(early) == repair.replacements       # only the builder's, for a dropped frozen


def test_star_visits_cap_holds_in_the_cpsat_model(small_scenario, planner):
    """Issue #17: CpsatConfig.star_visits caps each star's blocks in the model and the hint."""
    from collections import Counter
    # The module's mask tables and cost (read only): a planner of its own, with the cap.
    capped = CpsatPlanner(small_scenario, planner.cost, tables=planner.tables,
                          config=CpsatConfig(star_per_slot=3.0, j_every_s=1.0, star_visits=1))
    assert capped.star_budget.visits == 1
    r = capped.solve(SOLVE_S, workers=2)
    counts = Counter(small_scenario.blocks[b].target for b, _ in r.placements
                     if small_scenario.blocks[b].kind == 'star')
    assert counts and max(counts.values()) == 1, counts.most_common(3)


def test_status_names_the_reading_a_schedule_breaks():
    # Two months at most 3 visits a star (session 13): CP-SAT's schedule passed the mission
    # reading and broke the paper's, and the status said only FEASIBLE.
    from carruthers_ros.model.validator import BOTH, PAPER, Violation, ValidationReport
    from carruthers_ros.planners.cpsat_search import _breaks
    hold = [Violation('POWER-3', 'held too long', only_in=PAPER),
            Violation('POWER-6', 'held before a blackout', only_in=PAPER)]
    paper_only = ValidationReport(hold, readings=BOTH, passed=('mission',))
    assert _breaks(paper_only) == 'breaks the paper reading (POWER-3, POWER-6)'
    neither = ValidationReport([Violation('SCI-4', 'missing')], readings=BOTH, passed=())
    assert _breaks(neither) == 'breaks both readings (SCI-4)'
