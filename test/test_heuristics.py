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
"""The paper's heuristic planners: feasible, reproducible, do-no-harm before the last SCI-4."""

import numpy as np
import pytest

from carruthers_ros.model.builder import MaskTables, _diff
from carruthers_ros.model.cost import ScienceCost
from carruthers_ros.planners.heuristics import RULES, HeuristicPlanner
from carruthers_ros.model.validator import PAPER, validate

pytestmark = pytest.mark.unit


@pytest.fixture(scope='module')
def setup(small_scenario):
    return (MaskTables(small_scenario),
            ScienceCost(small_scenario.instrument, small_scenario.stars, seed=0))


@pytest.mark.slow
@pytest.mark.parametrize('rule', RULES)
def test_each_heuristic_plans_a_validator_clean_schedule(small_scenario, setup, rule):
    tables, cost = setup
    planner = HeuristicPlanner(small_scenario, rule, cost=cost, tables=tables)
    result = planner.plan(variants=2)
    # SCI-4 is the mission's: Jupiter rises into reach later in November, so it is not due in
    # these four days, and every target that is has a slot.
    assert small_scenario.sci4_not_visible == ('cal:jupiter',) and not planner.unobservable()
    assert result.feasible and not result.report.violations, result.report.summary()
    # ... in both readings: the planner's report is validate_readings', and the paper's
    # reading alone (uncapped hold, POWER-5 on whole event spans) finds nothing either.
    paper = validate(result.schedule, small_scenario.rules, readings=PAPER)
    assert paper.constraints == (), paper.summary()
    assert np.isfinite(result.cost)
    kinds = [small_scenario.blocks[b].kind for b, _ in result.placements]
    assert kinds.count('star') > 5 and kinds.count('earth') >= 4


def test_same_seed_same_schedule(small_scenario, setup):
    tables, cost = setup
    a = HeuristicPlanner(small_scenario, 'baseline', cost=cost, tables=tables,
                         seed=3).plan_variant(1)
    b = HeuristicPlanner(small_scenario, 'baseline', cost=cost, tables=tables,
                         seed=3).plan_variant(1)
    assert a.placements == b.placements and a.cost == b.cost


@pytest.mark.slow
def test_only_do_no_harm_stars_before_the_final_required_observation(small_scenario, setup):
    tables, cost = setup
    result = HeuristicPlanner(small_scenario, 'd_optimal', cost=cost,
                              tables=tables).plan_variant(0)
    sci4 = [s for b, s in result.placements
            if small_scenario.blocks[b].kind == 'calibration_target']
    last = max(sci4)
    for b, start in result.placements:
        if small_scenario.blocks[b].kind == 'star' and start < last:
            c = start // tables.step
            s, e = c + tables.first[b], c + tables.end[b] + tables.tail
            row = np.array([tables.target_index[b]])
            assert _diff(tables.cum[1], row, np.array([s]), np.array([e]))[0] == e - s


def test_a_reservation_is_kept(small_scenario, setup):
    tables, cost = setup
    planner = HeuristicPlanner(small_scenario, 'baseline', cost=cost, tables=tables)
    sci4 = planner.sci4_blocks[3]
    cells = np.flatnonzero(tables.static_ok[:, sci4])
    slot = int(cells[len(cells) // 2])
    builder = planner._pass(0, {slot: sci4})
    assert (sci4, slot * tables.step) in [(p.block, p.start) for p in builder.placements]


@pytest.mark.slow
def test_oed_heuristics_beat_the_random_baseline(small_scenario, setup):
    tables, cost = setup
    j = {rule: HeuristicPlanner(small_scenario, rule, cost=cost, tables=tables).plan(2).cost
         for rule in RULES}
    assert min(j['a_optimal'], j['d_optimal']) < j['baseline']


@pytest.mark.slow
def test_one_month_heuristic_schedules_pass_both_readings():
    """The default one-month scenario, every heuristic: SCI-1 on the wall-clock span and the
    paper's reading both hold (they did not before the block library counted wheel gaps)."""
    from carruthers_ros.model.scenario import load_scenario
    from carruthers_ros.tools.plan_cli import run_heuristics
    scenario = load_scenario('one_month')
    for result in run_heuristics(scenario, variants=1):
        assert result.report.passed == ('mission', 'paper'), (result.method,
                                                              result.report.summary())
        assert validate(result.schedule, scenario.rules, readings=PAPER).ok


def _star_time(scenario, placements):
    from carruthers_ros.planners.star_budget import star_seconds
    return sum(star_seconds(scenario.blocks[b]) for b, _ in placements)


@pytest.mark.slow
def test_star_budget_one_and_a_budget_that_never_binds_keep_todays_schedule(small_scenario,
                                                                            setup):
    """Issue #17: budget 1.0 (config/planners.yaml) and a loose active one change nothing."""
    from carruthers_ros.planners.star_budget import StarBudget
    tables, cost = setup
    today = HeuristicPlanner(small_scenario, 'a_optimal', cost=cost, tables=tables,
                             star_budget=StarBudget(1.0)).plan_variant(0)
    default = HeuristicPlanner(small_scenario, 'a_optimal', cost=cost,
                               tables=tables).plan_variant(0)
    assert default.placements == today.placements
    share = _star_time(small_scenario, today.placements) / small_scenario.horizon
    assert 0.3 < share < 0.95
    loose = HeuristicPlanner(small_scenario, 'a_optimal', cost=cost, tables=tables,
                             star_budget=StarBudget(0.999, 'none')).plan_variant(0)
    assert loose.placements == today.placements


@pytest.mark.slow
@pytest.mark.parametrize('pacing', ['none', 'linear'])
def test_star_budget_is_respected_and_the_schedule_stays_feasible(small_scenario, setup,
                                                                  pacing):
    from carruthers_ros.planners.star_budget import StarBudget
    tables, cost = setup
    full = HeuristicPlanner(small_scenario, 'a_optimal', cost=cost, tables=tables,
                            star_budget=StarBudget(1.0)).plan_variant(0)
    budget = StarBudget(0.3, pacing, 0.02)
    r = HeuristicPlanner(small_scenario, 'a_optimal', cost=cost, tables=tables,
                         star_budget=budget).plan_variant(0)
    H = small_scenario.horizon
    assert _star_time(small_scenario, r.placements) <= 0.3 * H
    assert _star_time(small_scenario, r.placements) < _star_time(small_scenario, full.placements)
    if pacing == 'linear':
        used = 0
        for b, start in sorted(r.placements, key=lambda p: p[1]):
            used += _star_time(small_scenario, [(b, start)])
            assert used <= budget.allowed_s(start + small_scenario.blocks[b].duration, H) + 1e-6
    # The idle the budget leaves does not hold a star's pointing into a power break: the
    # same constraints fail as without a budget (the SCI-4 targets four days cannot hold).
    assert set(r.report.constraints) <= set(full.report.constraints), r.report.summary()


def test_star_budget_config_is_read_and_checked(tmp_path):
    from carruthers_ros.planners.star_budget import StarBudget
    assert StarBudget.from_config() == StarBudget(1.0, 'linear', 0.05, 'gain')
    p = tmp_path / 'planners.yaml'
    p.write_text('star_budget: {fraction: 0.6, pacing: none}\n')
    assert StarBudget.from_config(p) == StarBudget(0.6, 'none', 0.05)
    with pytest.raises(ValueError, match='pacing'):
        StarBudget(0.6, 'weekly')
    with pytest.raises(ValueError, match='unknown keys'):
        StarBudget.from_mapping({'fractoin': 0.6})


@pytest.mark.slow
def test_gain_per_second_ranking_changes_the_choice_only_under_a_budget(small_scenario, setup):
    from carruthers_ros.planners.star_budget import StarBudget
    tables, cost = setup
    plans = {(f, rank): HeuristicPlanner(small_scenario, 'a_optimal', cost=cost, tables=tables,
                                         star_budget=StarBudget(f, 'linear', 0.02, rank)
                                         ).plan_variant(0).placements
             for f in (1.0, 0.3) for rank in ('gain', 'gain_per_s')}
    assert plans[(1.0, 'gain')] == plans[(1.0, 'gain_per_s')]
    assert plans[(0.3, 'gain')] != plans[(0.3, 'gain_per_s')]
    with pytest.raises(ValueError, match='rank'):
        StarBudget(0.5, 'linear', 0.05, 'value')


@pytest.mark.slow
def test_star_visits_cap_observes_each_star_at_most_that_often_and_stays_feasible(
        small_scenario, setup):
    """Issue #17: star_budget.visits; the idle it leaves ends in an Earth sequence, not a hold."""
    from collections import Counter
    from carruthers_ros.planners.star_budget import StarBudget
    tables, cost = setup
    full = HeuristicPlanner(small_scenario, 'a_optimal', cost=cost, tables=tables,
                            star_budget=StarBudget(1.0)).plan_variant(0)
    visits = Counter(small_scenario.blocks[b].target for b, _ in full.placements
                     if small_scenario.blocks[b].kind == 'star')
    assert max(visits.values()) > 1, 'the uncapped plan repeats stars (else nothing to test)'
    capped = HeuristicPlanner(small_scenario, 'a_optimal', cost=cost, tables=tables,
                              star_budget=StarBudget(1.0, visits=1)).plan_variant(0)
    once = Counter(small_scenario.blocks[b].target for b, _ in capped.placements
                   if small_scenario.blocks[b].kind == 'star')
    assert max(once.values()) == 1
    assert len(once) >= len(visits) - 2        # about the same stars, each once
    assert _star_time(small_scenario, capped.placements) < _star_time(small_scenario,
                                                                      full.placements)
    assert set(capped.report.constraints) <= set(full.report.constraints), \
        capped.report.summary()


def test_star_visits_config_is_read_and_checked(tmp_path):
    from carruthers_ros.planners.star_budget import StarBudget
    assert StarBudget.from_config().visits == 0 and not StarBudget().capped
    p = tmp_path / 'planners.yaml'
    p.write_text('star_budget: {fraction: 1.0, visits: 2}\n')
    assert StarBudget.from_config(p) == StarBudget(1.0, 'none', 0.05, 'gain', 2)
    for bad in (-1, 1.5, True, '1'):
        with pytest.raises(ValueError, match='visits'):
            StarBudget.from_mapping({'visits': bad})


@pytest.mark.slow
def test_save_regimes_defers_only_stars_with_a_cheaper_start_later(small_scenario, setup):
    """Issue #17: star_budget.save_regimes, checked against the regimes read cell by cell."""
    from carruthers_ros.planners.star_budget import StarBudget
    tables, cost = setup
    planner = HeuristicPlanner(small_scenario, 'a_optimal', cost=cost, tables=tables,
                               star_budget=StarBudget(1.0, save_regimes=True))
    regime = small_scenario.regimes.regime
    stars = planner.star_blocks

    n = tables.n_cells
    worst, best_later = {}, {}
    for b in stars:
        # The worst regime of each start's span (first image to end), by a sliding window.
        row = regime[tables.target_index[b]]
        width = int(tables.end[b] - tables.first[b])
        spans = np.lib.stride_tricks.sliding_window_view(row, width).max(axis=1)
        w = np.full(n, 9)
        w[:n - tables.end[b] + 1] = spans[tables.first[b]:tables.first[b] + n - tables.end[b] + 1]
        w[~tables.static_ok[:, b]] = 9
        worst[b] = w
        # The best regime among the starts strictly after each cell.
        after = np.minimum.accumulate(w[::-1])[::-1]
        best_later[b] = np.append(after[1:], 9)

    deferred = kept = 0
    for c in range(0, n, 7):
        possible = stars[tables.static_ok[c, stars]]
        savers = set(planner._regime_savers(c, possible).tolist())
        for b in possible:
            now = worst[b][c]
            cheaper = now > 1 and best_later[b][c] < now
            assert (b not in savers) == cheaper, (c, b, now, best_later[b][c])
            deferred += cheaper
            kept += not cheaper
    assert deferred and kept
    result = planner.plan_variant(0)
    assert set(result.report.constraints) <= {'SCI-4'}, result.report.summary()
    assert StarBudget.from_mapping({'save_regimes': True}).save_regimes
    with pytest.raises(ValueError, match='save_regimes'):
        StarBudget.from_mapping({'save_regimes': 'yes'})


@pytest.mark.slow
def test_new_first_repeats_a_star_only_where_no_new_star_was_a_candidate(small_scenario, setup):
    """Issue #17: star_budget.new_first; fewer repeats, no new violations."""
    from collections import Counter
    from carruthers_ros.planners.star_budget import StarBudget
    tables, cost = setup
    twice = HeuristicPlanner(small_scenario, 'a_optimal', cost=cost, tables=tables,
                             star_budget=StarBudget(1.0, visits=2)).plan_variant(0)
    first = HeuristicPlanner(small_scenario, 'a_optimal', cost=cost, tables=tables,
                             star_budget=StarBudget(1.0, visits=2, new_first=True)
                             ).plan_variant(0)

    def visits(result):
        return Counter(small_scenario.blocks[b].target for b, _ in result.placements
                       if small_scenario.blocks[b].kind == 'star')
    assert max(visits(first).values()) <= 2
    assert sum(visits(first).values()) - len(visits(first)) < \
        sum(visits(twice).values()) - len(visits(twice)), 'fewer repeats'
    assert set(first.report.constraints) <= set(twice.report.constraints), \
        first.report.summary()
    with pytest.raises(ValueError, match='new_first'):
        StarBudget.from_mapping({'new_first': 1})
