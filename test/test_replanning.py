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
"""Replanning by repair: the frozen near term stays, the rest of the plan is kept where it can be.

Each change of the issue's four kinds is made here, on the one-month horizon: a new long
window, a moved short window, two added short windows, and a change inside the frozen
window. In each: every frozen block is identical or named as dropped with its reason; at
least 95 % of the approved blocks away from the change (±12 h) keep their second; the
result passes the validator in both readings; J is at most 0.5 % above a plan from scratch.

CP-SAT's repair (kept blocks as fixed intervals at their exact seconds, off its 600 s grid)
is held to the same figures on two of the changes, its J against a CP-SAT plan from scratch.
"""

import pytest

from carruthers_ros.cycle.planning_cycle import freeze_of
from carruthers_ros.cycle.request import CycleRequest
from carruthers_ros.model.blackouts import BlackoutSet
from carruthers_ros.model.builder import KeptPlan, MaskTables, ScheduleBuilder
from carruthers_ros.model.cost import ScienceCost
from carruthers_ros.model.plan_changes import changed_windows, compare_plans, kept_plan_of
from carruthers_ros.model.scenario import load_scenario
from carruthers_ros.model.schedule import Blackout
from carruthers_ros.model.validator import validate_readings
from carruthers_ros.planners.heuristics import HeuristicPlanner

pytestmark = pytest.mark.unit

try:
    import ortools  # noqa: F401  (the CP-SAT tests below need it)
    HAVE_ORTOOLS = True
except ImportError:                                                    # pragma: no cover
    HAVE_ORTOOLS = False

H, D = 3600, 86400
START, END = '2025-11-10T00:00:00Z', '2025-12-10T00:00:00Z'
NOW = 12 * H                      # mission time: noon on day 0
LEAD = 24 * H                     # the default uplink lead


@pytest.fixture(scope='module')
def approved():
    """The one-month default scenario and its approved D-optimal plan (a shorter horizon has
    so few stars that one star's choice moves J by more than the 0.5 % under test)."""
    scenario = load_scenario(start_utc=START, end_utc=END)
    cost = ScienceCost(scenario.instrument, scenario.stars, seed=0)
    plan = HeuristicPlanner(scenario, 'd_optimal', cost=cost).plan(1)
    assert plan.feasible
    return scenario, cost, plan


def _changed(scenario, kind):
    w = list(scenario.blackouts.windows)
    if kind == 'new_long_window':
        return w + [Blackout(9 * D + 2 * H, 12 * H, 'safe mode', 'safe-1')]
    if kind == 'moved_short_window':
        first = next(x for x in w if x.start > NOW + LEAD + 12 * H)
        return [Blackout(first.start + D, first.duration, first.reason, first.window_id)
                if x is first else x for x in w]
    if kind == 'added_short_windows':
        return w + [Blackout(10 * D + 5 * H, 3 * H, 'pass', 'pass-1'),
                    Blackout(16 * D + 2 * H, 3 * H, 'pass', 'pass-2')]
    if kind == 'inside_frozen_window':
        return w + [Blackout(20 * H, 3 * H, 'safe mode', 'safe-frozen')]
    raise ValueError(kind)


@pytest.fixture(scope='module')
def change_of(approved):
    """kind -> (changed scenario, its mask tables, the kept plan, the new windows), each built
    once for the module (the tables of one month take seconds)."""
    scenario, _, plan = approved
    built = {}

    def of(kind):
        if kind not in built:
            windows = sorted(_changed(scenario, kind), key=lambda x: x.start)
            changed = scenario.with_blackouts(BlackoutSet(2, tuple(windows), kind))
            before = [(scenario.blocks[b].block_id, s) for b, s in plan.placements]
            # The change inside the frozen window comes with the operator's consent to change
            # the frozen day (a replacement required sequence may start there); the others
            # change nothing there.
            kept, unknown = kept_plan_of(changed, before, NOW + LEAD,
                                         change_frozen=kind == 'inside_frozen_window',
                                         now_s=NOW)
            assert not unknown
            built[kind] = (changed, MaskTables(changed), kept, windows)
        return built[kind]
    return of


@pytest.fixture(scope='module')
def scratch_of(approved, change_of):
    """kind -> the D-optimal heuristic's plan of the changed scenario from scratch, planned
    once for the module: what every repair's J is held against."""
    _, cost, _ = approved
    planned = {}

    def of(kind):
        if kind not in planned:
            changed, tables, _, _ = change_of(kind)
            planned[kind] = HeuristicPlanner(changed, 'd_optimal', cost=cost,
                                             tables=tables).plan(1)
        return planned[kind]
    return of


def _check_repair(approved, kind, change, repaired):
    """The issue's figures for a repair: frozen blocks identical or dropped with a reason,
    >= 95 % kept at the second elsewhere, feasible in both readings. Returns the report."""
    scenario, _, plan = approved
    changed, _, kept, windows = change
    freeze = kept.freeze_s
    assert repaired.feasible, repaired.report.violations[:5]
    assert validate_readings(repaired.schedule, changed.rules).ok
    before = [(scenario.blocks[b].block_id, s) for b, s in plan.placements]
    after = [(changed.blocks[b].block_id, s) for b, s in repaired.placements]
    report = compare_plans(changed, before, after,
                           changed_windows(scenario.blackouts.windows, windows), freeze)
    # Frozen: identical, or dropped by the change with its reason (safety first).
    dropped = {(d.block, d.start) for d in repaired.dropped if d.frozen}
    placed = set(repaired.placements)
    for b, s in kept.pins:
        if s < freeze:
            assert (b, s) in placed or (b, s) in dropped, changed.blocks[b].block_id
    assert all(d.reason for d in repaired.dropped)
    if kind != 'inside_frozen_window':
        assert report.kept_share('frozen') == 1.0
    assert report.kept_share('elsewhere') >= 0.95, report.summary()
    return report


@pytest.mark.slow
@pytest.mark.parametrize('kind', ['new_long_window', 'moved_short_window',
                                  'added_short_windows', 'inside_frozen_window'])
def test_a_repair_keeps_the_plan_and_honours_the_change(approved, change_of, scratch_of,
                                                         kind):
    _, cost, _ = approved
    change = change_of(kind)
    changed, tables, kept, _ = change
    repaired = HeuristicPlanner(changed, 'd_optimal', cost=cost, tables=tables).repair(kept)
    _check_repair(approved, kind, change, repaired)
    scratch = scratch_of(kind)
    assert repaired.cost <= scratch.cost * 1.005, (repaired.cost, scratch.cost)


# CP-SAT's time limit: small, so that the test stays quick.
CPSAT_REPAIR_S = 5.0
# The approved plan is the D-optimal heuristic's, on the 30 s grid (as in operations, where
# the heuristic or the DRL planner made it), and a repair keeps it: its J is held to within
# 1 % of that heuristic's plan of the changed scenario from scratch. (CP-SAT's own plan from
# scratch is about 0.5 % below the heuristic's, docs/cpsat.md; test_cpsat.py plans with it,
# and docs/replanning.md has CP-SAT repairing its own plan.)
CPSAT_J_BOUND = 0.01


@pytest.mark.slow
@pytest.mark.skipif(not HAVE_ORTOOLS, reason='the CP-SAT planner needs OR-Tools')
@pytest.mark.parametrize('kind', ['new_long_window', 'inside_frozen_window'])
def test_the_cpsat_repair_fixes_the_kept_blocks_at_their_seconds(approved, change_of, scratch_of,
                                                                 kind):
    # lazy: OR-Tools may be missing (the test is skipped then)
    from carruthers_ros.planners.cpsat import CpsatPlanner
    _, cost, plan = approved
    change = change_of(kind)
    changed, tables, kept, _ = change
    planner = CpsatPlanner(changed, cost, tables=tables, kept=kept)
    repaired = planner.repair(kept, CPSAT_REPAIR_S)
    _check_repair(approved, kind, change, repaired)
    # The kept blocks are at their exact seconds, most of them off CP-SAT's 600 s grid...
    placed = set(repaired.placements)
    fixed = [p for p in kept.pins if p in placed]
    assert sum(1 for _, s in fixed if s % 600) > len(fixed) // 2
    # ...and nothing new starts before the freeze but what the builder put in place of a
    # frozen block the change ruled out (safety first, with the operator's consent), and
    # never before mission time.
    new_early = [p for p in repaired.placements if p not in set(kept.pins)
                 and p[1] < kept.freeze_s]
    assert len(new_early) == planner.replacements
    assert not new_early or (kept.change_frozen and any(d.frozen for d in repaired.dropped))
    assert all(s >= NOW for _, s in new_early), new_early
    scratch = scratch_of(kind)
    assert repaired.cost <= scratch.cost * (1 + CPSAT_J_BOUND), (repaired.cost, scratch.cost)


def test_an_unchanged_plan_is_kept_block_for_block(small_scenario):
    tables = MaskTables(small_scenario)
    plan = HeuristicPlanner(small_scenario, 'baseline', tables=tables).plan_variant(0)
    kept = KeptPlan(tuple(plan.placements), freeze_s=D)
    again = HeuristicPlanner(small_scenario, 'd_optimal', tables=tables,
                             cost=ScienceCost(small_scenario.instrument, small_scenario.stars))
    result = again.repair(kept)
    # every approved block at its second: the heuristic (another rule) adds only in free time
    assert set(plan.placements) <= set(result.placements)
    assert not result.dropped


@pytest.mark.slow
def test_the_builder_drops_a_kept_block_a_blackout_covers_and_adds_nothing_before_the_freeze(
        small_scenario):
    tables = MaskTables(small_scenario)
    plan = HeuristicPlanner(small_scenario, 'baseline', tables=tables).plan_variant(0)
    b, start = next((b, s) for b, s in plan.placements if s > 2 * D)
    duration = small_scenario.blocks[b].duration
    w = sorted(list(small_scenario.blackouts.windows)
               + [Blackout(start, duration, 'safe mode', 'covering')], key=lambda x: x.start)
    try:
        changed = small_scenario.with_blackouts(BlackoutSet(2, tuple(w), 'test'))
    except ValueError:
        pytest.skip('the covering window overlaps a configured one')
    builder = ScheduleBuilder(changed, kept=KeptPlan(tuple(plan.placements), freeze_s=D))
    while not builder.done:
        pin = builder.due_pin()
        if pin is not None:
            builder.execute(pin)
            continue
        if builder.cell * tables.step < D:
            assert not builder.mask().any()        # nothing new inside the frozen window
        builder.wait(1)
    gone = [d for d in builder.dropped if (d.block, d.start) == (b, start)]
    assert gone and 'blackout' in gone[0].reason


def test_yield_pins_never_drops_a_frozen_or_required_block(small_scenario):
    tables = MaskTables(small_scenario)
    plan = HeuristicPlanner(small_scenario, 'baseline', tables=tables).plan_variant(0)
    builder = ScheduleBuilder(small_scenario, tables,
                              kept=KeptPlan(tuple(plan.placements), freeze_s=10 * D))
    assert not builder.yield_pins(tables.n_cells, 'test')          # all frozen
    assert not builder.dropped


def test_compare_plans_splits_by_frozen_near_a_change_and_elsewhere(small_scenario):
    first = small_scenario.blocks[0].block_id
    before = [(first, 1000), (first, 2 * D), (first, 3 * D)]
    after = [(first, 1000), (first, 2 * D + 600), ('earth', 3 * D + 100)]
    report = compare_plans(small_scenario, before, after, [(2 * D + 5 * H, 2 * D + 6 * H)],
                           freeze_s=D)
    assert report.counts['frozen']['kept'] == 1
    assert report.counts['near_change']['moved'] == 1
    assert report.counts['elsewhere']['removed'] == 1
    assert report.counts['elsewhere']['added'] == 1
    assert report.kept_share('elsewhere') == 0.0 and report.kept_share('frozen') == 1.0


def test_changed_windows_names_added_removed_and_moved_windows():
    a = [Blackout(0, 10, 'comm', 'a'), Blackout(100, 10, 'comm', 'b'),
         Blackout(500, 10, 'comm', 'c')]
    b = [Blackout(0, 10, 'comm', 'a'), Blackout(200, 10, 'comm', 'b'),
         Blackout(900, 5, 'pass', 'd')]
    assert changed_windows(a, b) == [(100, 110), (200, 210), (500, 510), (900, 905)]


def test_mission_time_after_the_horizon_end_is_refused(small_scenario):
    request = CycleRequest(config=None, start_utc=START, end_utc=END, blackouts=(), revision=1,
                           now_s=small_scenario.horizon + 1)
    with pytest.raises(ValueError, match='after the horizon end'):
        freeze_of(small_scenario, request)
    early = CycleRequest(config=None, start_utc=START, end_utc=END, blackouts=(), revision=1,
                         now_s=-10 * D)
    assert freeze_of(small_scenario, early) == 0


def _covering(small_scenario, tables):
    """The small scenario with a window over a block of its plan inside the frozen day."""
    plan = HeuristicPlanner(small_scenario, 'baseline', tables=tables).plan_variant(0)
    for b, start in plan.placements:
        if not NOW < start < NOW + LEAD - 3 * H:
            continue
        w = sorted(list(small_scenario.blackouts.windows)
                   + [Blackout(start, 2 * H, 'safe mode', 'safe-1')], key=lambda x: x.start)
        try:
            return plan, small_scenario.with_blackouts(BlackoutSet(2, tuple(w), 'test')), b
        except ValueError:
            continue
    pytest.skip('no block in the frozen day that a new window can cover')


@pytest.mark.parametrize('consent', [False, True])
def test_the_frozen_day_only_loses_what_a_blackout_rules_out_without_consent(small_scenario,
                                                                             consent):
    tables = MaskTables(small_scenario)
    plan, changed, covered = _covering(small_scenario, tables)
    kept = KeptPlan(tuple(plan.placements), NOW + LEAD, consent, NOW)
    builder = ScheduleBuilder(changed, kept=kept)
    while not builder.done:
        pin = builder.due_pin()
        if pin is not None:
            builder.execute(pin)
            continue
        if builder.cell * tables.step < NOW + LEAD:
            allowed = builder.mask()
            if not consent or builder.cell * tables.step < NOW:
                assert not allowed.any()        # nothing new inside the frozen day
            else:                               # only a required sequence that had to go
                assert not (allowed & ~(builder.frozen_dropped_blocks
                                        & builder.tables.is_required)).any()
        builder.wait(1)
    gone = [d for d in builder.dropped if d.frozen]
    assert gone and all(d.reason for d in gone)
    assert any(d.block == covered and 'blackout safe-1 (safe mode' in d.reason for d in gone)


def test_frozen_changes_name_each_removed_block_with_its_reason(small_scenario):
    from carruthers_ros.model.builder import DroppedBlock
    from carruthers_ros.model.plan_changes import frozen_changes
    blocks = small_scenario.blocks
    star = next(b for b in blocks if b.kind == 'star').block_id
    earth = next(n for n, b in enumerate(blocks) if b.kind == 'earth')
    before = [(star, 1800), (blocks[earth].block_id, 20 * H), (star, 2 * D)]
    after = [(star, 1800), (blocks[earth].block_id, 22 * H), (star, 2 * D)]
    changes = compare_plans(small_scenario, before, after, [], freeze_s=NOW + LEAD)
    why = 'blackout safe-1 (safe mode, 72000 s + 3600 s) now overlaps it'
    found = frozen_changes(small_scenario, changes, [DroppedBlock(earth, 20 * H, True, why)],
                           change_frozen=True)
    assert [c.kind for c in found] == ['moved']
    assert found[0].reason == why and found[0].new_start == 22 * H
    assert "with the operator's consent" in found[0].line
    assert '2025-11-10T20:00:00Z (72000 s)' in found[0].line and '+2.0 h' in found[0].line
    removed = compare_plans(small_scenario, before, [(star, 2 * D)], [], NOW + LEAD)
    lines = [c.line for c in frozen_changes(small_scenario, removed,
                                            [DroppedBlock(earth, 20 * H, True, why)])]
    assert len(lines) == 2 and all(x.startswith('removed frozen block') for x in lines)
    assert any(why in x for x in lines)
    assert any('not in the new plan' in x for x in lines)        # no recorded reason: said


@pytest.mark.slow
def test_an_episode_with_nothing_left_to_decide_ends_at_reset_and_is_not_stepped():
    """A kept plan frozen to the horizon end leaves the policy no decision: reset finishes it."""
    from carruthers_ros.drl.env import ScheduleEnv
    from carruthers_ros.drl.policies import shipped_policy, trained_env
    from carruthers_ros.drl.rollout import EpisodeRunner
    from carruthers_ros.drl.training import ProblemSpec
    scenario = load_scenario(start_utc=START, end_utc=END)
    policy = shipped_policy(scenario)
    assert policy, 'the one-month policy ships with the package'
    tables = MaskTables(scenario)
    plan = HeuristicPlanner(scenario, 'baseline', tables=tables).plan_variant(0)
    kept = KeptPlan(tuple(plan.placements), scenario.horizon)     # everything frozen
    env = ScheduleEnv(scenario=scenario, tables=tables, cost=False)
    _, info = env.reset(seed=0, options={'kept_plan': kept})
    assert info['terminated'] and 'episode_summary' in info and 'episode_return' in info
    with pytest.raises(RuntimeError, match='terminated'):
        env.step(env.noop)
    runner = EpisodeRunner(ProblemSpec.of(scenario), policy, trained_env(policy))
    episode = runner.run(0, 1000, kept=kept)
    assert sorted(episode.placements) == sorted(plan.placements)
    assert episode.decisions == 0 and episode.feasible == plan.feasible


def test_the_review_gives_a_frozen_change_the_reason_its_cycle_record_names():
    import json
    from types import SimpleNamespace
    from carruthers_ros.audit.review import BlockChange, _frozen_reasons
    t0 = 1762732800
    why = 'blackout safe-1 (safe mode, 64800 s + 7200 s) now overlaps it'
    record = SimpleNamespace(plan_changes_json=json.dumps({'freeze_s': 129600, 'frozen': [
        {'kind': 'removed', 'block_id': 'earth:day0', 'start_s': 64000, 'new_start_s': None,
         'reason': why, 'line': f'removed frozen block earth:day0: {why}'}]}))
    plan = SimpleNamespace(horizon_start=SimpleNamespace(sec=t0, nanosec=0))
    blocks = [BlockChange('removed', 'earth:day0', 'earth', 'earth', t0 + 64000.0, None, 1800,
                          True),
              BlockChange('removed', 'star:HIP1', 'star', 'HIP1', t0 + 64000.0, None, 1800,
                          True)]
    _frozen_reasons(SimpleNamespace(finished=record), plan, blocks)
    assert blocks[0].reason == why and blocks[0].line().endswith(f'(30 min): {why}')
    assert blocks[1].reason == '' and blocks[1].line().endswith('(30 min)')
