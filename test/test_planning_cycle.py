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
"""A planning cycle in its child process: result, failure report, cancellation."""

import os
import pickle
from dataclasses import replace

import pytest
from support.wait import wait_for

from carruthers_ros.cycle.planning_cycle import run_planning_cycle
from carruthers_ros.cycle.request import CycleRequest, PlannerSettings
from carruthers_ros.cycle.worker import CycleFailed, CycleProgress, PlanningWorker
from carruthers_ros.model.scenario import load_config

pytestmark = pytest.mark.integration

# Quiet replans in a row: one of each kind in the suite, 20 in the soak (bench/soak.py).
QUIET_REPLANS = int(os.environ.get('CARRUTHERS_QUIET_REPLANS', '3'))

REQUEST = CycleRequest(config=None, start_utc='2025-11-10T00:00:00Z',
                       end_utc='2025-11-12T00:00:00Z',
                       blackouts=((36000, 3600, 'maneuver', 'm1'),), revision=1, cycle=3,
                       settings=PlannerSettings(planner='heuristic', heuristic='baseline',
                                                variants=1))


def request(end_utc=REQUEST.end_utc, **settings):
    return replace(REQUEST, config=load_config(), end_utc=end_utc,
                   settings=replace(REQUEST.settings, **settings))


def test_a_request_crosses_into_the_child_process_intact():
    r = replace(request(planner='drl', policy_path='p.zip'), previous_blocks=(('EARTH-1', 60),))
    assert pickle.loads(pickle.dumps(r)) == r


def test_cycle_returns_a_checked_schedule_message():
    seen = []
    result = run_planning_cycle(request(), lambda *a: seen.append(a))
    assert [p for p, *_ in seen][:1] == ['training'] and seen[-1][0] == 'validating'
    msg = result.schedule
    assert msg['planning_cycle_id'] == 3 and msg['blackout_revision'] == 1
    assert len(msg['blocks']) > 3
    # Every SCI-4 target due in two days has a slot (Jupiter, out of reach, is not due): the
    # validator finds nothing, and the message says feasible.
    assert result.feasible and result.n_violations == 0
    assert msg['feasibility'] == 1                       # FEASIBILITY_FEASIBLE


def wait_for_message(worker, kind, timeout=120):
    """Everything the worker sent until (and with) its first message of this type."""
    seen = []

    def arrived():
        seen.extend(worker.poll())
        return any(isinstance(m, kind) for m in seen)
    try:
        wait_for(arrived, timeout, f'a {kind.__name__} message from the planning worker')
    except TimeoutError as exc:
        raise AssertionError(f'{exc}; it sent {seen}') from None
    return seen


@pytest.mark.slow
def test_worker_reports_a_bad_request_as_an_error():
    worker = PlanningWorker()
    worker.start(request(planner='nonsense'))
    messages = wait_for_message(worker, CycleFailed)
    assert any('unknown planner' in m.why for m in messages if isinstance(m, CycleFailed))
    assert not worker.busy


@pytest.mark.slow
def test_worker_cancels_a_cycle_in_flight():
    worker = PlanningWorker()
    worker.start(request(end_utc='2025-12-10T00:00:00Z', variants=5))
    wait_for_message(worker, CycleProgress)
    assert worker.busy
    assert worker.cancel() is True
    assert not worker.busy and worker.poll() == []


def test_plan_stability_prefers_the_candidate_that_keeps_the_approved_plan(small_scenario):
    from dataclasses import dataclass, field
    from carruthers_ros.cycle.outcome import CyclePlan
    from carruthers_ros.cycle.planning_cycle import kept_blocks, prefer_stable
    from carruthers_ros.model.schedule import schedule_of
    from carruthers_ros.model.validator import ValidationReport
    scenario = small_scenario
    star = [k for k, b in enumerate(scenario.blocks) if b.kind == 'star'][:6]

    @dataclass
    class Episode:
        episode: int
        cost: float
        placements: list
        feasible: bool = True
        dropped: list = field(default_factory=list)

    old = [(star[0], 3600), (star[1], 7200), (star[2], 14400)]
    previous = [(scenario.blocks[b].block_id, s) for b, s in old]
    a = Episode(0, 10.00, [(star[3], 3600), (star[4], 7200)])        # best J, all moved
    b = Episode(1, 10.04, old[:2] + [(star[5], 20000)])              # 0.4 % worse, keeps 2
    c = Episode(2, 10.30, old)                                       # keeps all, 3 % worse
    assert [kept_blocks(scenario, e.placements, previous) for e in (a, b, c)] == [0, 2, 3]

    def plan():
        return CyclePlan('DRL', schedule_of(scenario, a.placements), a.placements,
                         ValidationReport(), a.cost, 0.0, episodes=[a, b, c], best=a)
    chosen = prefer_stable(scenario, plan(), previous, 0.005)
    assert chosen.variant == 1 and chosen.cost == b.cost and chosen.best is b
    assert chosen.placements == b.placements and 'kept 2 of 3' in chosen.notes[-1]
    assert len(chosen.schedule.images) > 0
    strict = prefer_stable(scenario, plan(), previous, 0.001)
    assert strict.variant == 0 and strict.cost == a.cost   # best J, still reported
    assert 'keeps 0' in strict.notes[-1]


def test_kept_blocks_within_a_window_matches_each_block_once(small_scenario):
    from carruthers_ros.cycle.planning_cycle import kept_blocks
    scenario = small_scenario
    star = [k for k, b in enumerate(scenario.blocks) if b.kind == 'star'][:2]
    ids = [scenario.blocks[b].block_id for b in star]
    previous = [(ids[0], 3600), (ids[0], 90000), (ids[1], 7200)]
    moved = [(star[0], 3600 + 1800), (star[0], 3600 + 2400), (star[1], 7200 - 3600),
             (star[0], 90000 + 7200)]
    assert kept_blocks(scenario, moved, previous) == 0                 # nothing at the same second
    # Within an hour: star 0's first block (either candidate, counted once) and star 1's;
    # star 0's second moved by two hours.
    assert kept_blocks(scenario, moved, previous, 3600) == 2
    assert kept_blocks(scenario, moved, previous, 7200) == 3
    assert kept_blocks(scenario, [(star[1], 3600)], previous, 86400) == 1   # another block id


def _descendants(pid):
    """Every live process below pid (from /proc: no psutil here)."""
    import os
    children = {}
    for entry in os.listdir('/proc'):
        if entry.isdigit():
            try:
                with open(f'/proc/{entry}/stat') as f:
                    ppid = int(f.read().rsplit(')', 1)[1].split()[1])
            except (OSError, ValueError, IndexError):
                continue
            children.setdefault(ppid, []).append(int(entry))
    out, todo = [], [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            out.append(c)
            todo.append(c)
    return out


@pytest.mark.slow
def test_cancelling_a_drl_cycle_stops_its_training_workers_too(small_scenario):
    """A DRL cycle trains with worker processes; cancelling it leaves none behind."""
    import os
    worker = PlanningWorker()
    worker.start(request(planner='drl', scratch_steps=10 ** 6, training_profile='small',
                         end_utc='2025-11-14T00:00:00Z', general_policy=False))
    seen, family = [], []

    def training():
        seen.extend(worker.poll())
        family[:] = _descendants(worker._process.pid)
        assert not any(isinstance(m, CycleFailed) for m in seen), seen
        return any(isinstance(m, CycleProgress) and 'warm start:' in m.message
                   for m in seen) and len(family) >= 2
    try:
        wait_for(training, 120, 'training workers under the cycle', interval=0.2)
    except TimeoutError:
        raise AssertionError(f'expected training workers under the cycle, saw {family}') from None
    assert worker.cancel() is True

    def alive():
        return [p for p in family if os.path.exists(f'/proc/{p}')
                and open(f'/proc/{p}/stat').read().rsplit(')', 1)[1].split()[0] != 'Z']
    wait_for(lambda: not alive(), 10, f'the cycle\'s processes to end (left: {alive()})')


# ------------------------------------------------------------------ replans of one month

MONTH = ('2025-11-10T00:00:00Z', '2025-12-10T00:00:00Z')
H = 3600
NOW = 12 * H                                  # mission time: noon on day 0
FREEZE = NOW + 86400                          # + the default uplink lead


@pytest.fixture(scope='module')
def month():
    """The one-month scenario (the shipped policy's) and its first DRL plan, as a node has it."""
    from carruthers_ros.model.scenario import load_scenario
    scenario = load_scenario(start_utc=MONTH[0], end_utc=MONTH[1])
    windows = tuple((w.start, w.duration, w.reason, w.window_id)
                    for w in scenario.blackouts.windows)
    first = CycleRequest(config=load_config(), start_utc=MONTH[0], end_utc=MONTH[1],
                         blackouts=windows, revision=1, cycle=1,
                         settings=PlannerSettings(planner='drl', heuristic='baseline',
                                                  variants=1, rollouts=2, repair_rollouts=2,
                                                  rollout_gain_prior=30.0))
    result = run_planning_cycle(first, lambda *a: None)
    assert result.method == 'DRL' and result.feasible, result.notes
    # The audit record's policy and training configuration are those the rollout used.
    from carruthers_ros.model.paths import find_data_file
    assert result.policy_path.endswith('model.zip')
    assert result.training_config_yaml == find_data_file('config/training.yaml').read_text()
    assert [c.index for c in result.candidates] == [0, 1]          # the two rollout episodes
    return scenario, first, result


def _approved(result):
    """(block id, start s) of a cycle's schedule message: the plan the next replan repairs."""
    return result.approved_blocks()


def _checked(scenario, result):
    """The cycle's schedule, validated in both readings: the cycle's verdict must be theirs."""
    from carruthers_ros.model.schedule import schedule_of
    from carruthers_ros.model.validator import validate
    index = {b.block_id: n for n, b in enumerate(scenario.blocks)}
    placements = [(index[b], s) for b, s in _approved(result)]
    schedule = schedule_of(scenario, placements)
    both = [validate(schedule, scenario.rules, readings=r).ok for r in ('mission', 'paper')]
    assert result.feasible == all(both), (both, result.violations[:3])
    return placements


def _replan(first, previous, windows, new_windows, cycle, **kw):
    return replace(first, blackouts=tuple(sorted(new_windows)), revision=cycle, cycle=cycle,
                   previous_blocks=_approved(previous), now_s=NOW,
                   previous_blackouts=tuple(windows), previous_cost=previous.cost, **kw)


def _slack_shift(scenario, approved, windows):
    """A window after the freeze and a shift that leave every approved block possible.

    Judged on the shifted scenario's static tables (INST-8, POWER-6 guard windows): the
    shift lands in slack.
    """
    from carruthers_ros.model.blackouts import BlackoutSet
    from carruthers_ros.model.builder import MaskTables
    from carruthers_ros.model.schedule import Blackout
    index = {b.block_id: n for n, b in enumerate(scenario.blocks)}
    step = scenario.step
    tried = 0
    for k, (start, length, _, _) in enumerate(windows):
        if start < FREEZE + scenario.rules.limits.blackout_guard + 2 * H:
            continue
        for shift in (60, -60, 600, -600):
            new = [Blackout(*w) for w in windows]
            new[k] = Blackout(start + shift, length, new[k].reason, new[k].window_id)
            try:
                shifted = scenario.with_blackouts(BlackoutSet(2, tuple(new), 'slack'))
            except ValueError:
                continue
            ok = MaskTables(shifted).static_ok
            tried += 1
            if all(ok[s // step, index[b]] for b, s in approved):
                return k, shift
            if tried >= 12:
                return None
    return None


@pytest.mark.slow
@pytest.mark.parametrize('planner', ['drl', 'heuristic'])
def test_quiet_replans_in_a_row_all_succeed(month, planner):
    """Quiet replans in a row, each repairing the last one's plan: no block has to move.

    A 0 s shift, a shift into slack, the window moved back: one of each in the suite; the
    soak, bench/soak.py, runs 20 in a row with the DRL (CARRUTHERS_QUIET_REPLANS) and records
    them. The DRL repair of a plan that fills the horizon has nothing left to decide: its
    episodes end at reset, and must be finished episodes, not stepped (the crash
    test_replanning's test_an_episode_with_nothing_left_to_decide_ends_at_reset_and_is_not_stepped
    guards on its own).
    """
    scenario, first, previous = month
    first = replace(first, settings=replace(first.settings, planner=planner))
    windows = list(first.blackouts)
    found = _slack_shift(scenario, _approved(previous), windows)
    assert found is not None, 'no window with slack around it in this plan'
    k, slack = found
    kinds = ('0 s shift', 'slack shift', 'moved back')
    for run in range(QUIET_REPLANS):
        kind = kinds[run % 3]
        by = {'0 s shift': 0, 'slack shift': slack, 'moved back': -slack}[kind]
        start, length, reason, wid = windows[k]
        new = list(windows)
        new[k] = (start + by, length, reason, wid)
        request = _replan(first, previous, windows, new, run + 2)
        result = run_planning_cycle(request, lambda *a: None)
        what = f'run {run} ({kind}, {planner})'
        assert result.feasible, (what, result.violations[:3], result.notes)
        assert result.method == ('DRL' if planner == 'drl' else 'heuristic-baseline'), what
        assert result.fallback == '', (what, result.fallback)
        assert result.frozen_changes == (), (what, result.frozen_changes)
        counts = result.changes.counts
        # Quiet: every approved block kept at its second, frozen or not, nothing added.
        assert all(counts[r]['kept'] == counts[r]['kept'] + counts[r]['moved']
                   + counts[r]['removed'] for r in counts), (what, counts)
        assert sum(counts[r]['added'] for r in counts) == 0, (what, counts)
        _checked(scenario, result)
        previous, windows = result, new


def _frozen_blackout(first):
    """A 2 h blackout 6 h after mission time: inside the frozen 24 h."""
    return list(first.blackouts) + [(NOW + 6 * H, 2 * H, 'safe mode', 'safe-1')]


def _frozen_pins(previous):
    return {(b, s) for b, s in _approved(previous) if s < FREEZE}


@pytest.mark.slow
@pytest.mark.parametrize('planner', ['drl', 'heuristic'])
def test_without_consent_a_frozen_blackout_only_removes_what_it_rules_out(month, planner):
    scenario, first, previous = month
    first = replace(first, settings=replace(first.settings, planner=planner))
    request = _replan(first, previous, first.blackouts, _frozen_blackout(first), 2)
    assert not request.change_frozen
    result = run_planning_cycle(request, lambda *a: None)
    placed = _checked(scenario, result)
    frozen = _frozen_pins(previous)
    new_early = {(scenario.blocks[b].block_id, s) for b, s in placed if s < FREEZE}
    # Nothing moved into or added to the frozen window: what is there was approved there.
    assert new_early <= frozen, sorted(new_early - frozen)
    removed = frozen - new_early
    assert removed, 'the blackout rules out no frozen block: the test checks nothing'
    lines = result.frozen_changes
    assert len(lines) == len(removed), lines
    for block_id, start in removed:
        line = next(x for x in lines if f'frozen block {block_id} @ ' in x and f'({start} s)' in x)
        assert line.startswith('removed frozen block')
        assert 'safe-1' in line or "the validator's POWER" in line or \
            "the validator's INST" in line, line
    assert any('blackout safe-1 (safe mode' in x for x in lines), lines
    c = result.changes.counts['frozen']
    assert c['moved'] == 0 and c['added'] == 0 and c['removed'] == len(removed), c
    # Named in the notes (the cycle record), and in the structured record the review reads.
    assert all(f'frozen window: {x}' in result.notes for x in lines)
    assert {(f['block_id'], f['start_s']) for f in result.changes_record()['frozen']} == removed
    assert not result.change_frozen


@pytest.mark.slow
def test_with_consent_every_frozen_block_changed_is_listed_with_its_reason(month):
    scenario, first, previous = month
    first = replace(first, settings=replace(first.settings, planner='heuristic'))
    request = _replan(first, previous, first.blackouts, _frozen_blackout(first), 2,
                      change_frozen=True)
    result = run_planning_cycle(request, lambda *a: None)
    placed = _checked(scenario, result)
    frozen = _frozen_pins(previous)
    after = {(scenario.blocks[b].block_id, s) for b, s in placed}
    changed = {p for p in frozen if p not in after}
    changed |= {p for p in after if p[1] < FREEZE and p not in frozen}
    assert changed, 'nothing changed in the frozen window: the test checks nothing'
    lines = result.frozen_changes
    named = set()
    for f in result.frozen:
        named.add((f.block_id, f.start))
        if f.new_start is not None:
            named.add((f.block_id, f.new_start))
        assert f.reason and f.line in lines, f
    assert changed <= named, sorted(changed - named)
    assert result.change_frozen and 'consented' in result.notes[0]
    # A block moved or added inside the frozen window says it was with the consent.
    for x in lines:
        if x.startswith('added') or (x.startswith('moved') and 'out of the frozen' not in x):
            assert "with the operator's consent" in x, x
