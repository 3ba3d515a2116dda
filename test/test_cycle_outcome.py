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
"""A planning cycle's typed results: the CycleResult, its candidates, the worker's messages."""

import ast
import dataclasses
import json
import pathlib
import pickle
from dataclasses import replace

import pytest

from carruthers_ros.cycle.outcome import Candidate, CyclePlan, CycleResult
from carruthers_ros.cycle.planning_cycle import run_planning_cycle
from carruthers_ros.cycle.request import CycleRequest, PlannerSettings
from carruthers_ros.cycle.worker import CycleDone, CycleFailed, CycleProgress
from carruthers_ros.model.plan_changes import PlanChanges
from carruthers_ros.model.scenario import load_config
from carruthers_ros.planners.result import PlanResult
from support.wait import wait_for

ROOT = pathlib.Path(__file__).resolve().parents[1]
H = 3600

REQUEST = CycleRequest(config=None, start_utc='2025-11-10T00:00:00Z',
                       end_utc='2025-11-12T00:00:00Z',
                       # A maneuver over most of the second day: its Earth sequence (SCI-3)
                       # cannot run, so the plan has violations to carry.
                       blackouts=((87000, 85200, 'maneuver', 'm1'),), revision=1, cycle=3,
                       settings=PlannerSettings(planner='heuristic', heuristic='baseline',
                                                variants=2))


@pytest.fixture(scope='module')
def planned():
    request = replace(REQUEST, config=load_config())
    return request, run_planning_cycle(request, lambda *a: None)


@pytest.mark.unit
def test_the_cycle_layer_reads_no_attribute_by_name():
    """Typed fields, not getattr/hasattr juggling, anywhere in carruthers_ros/cycle/."""
    found = []
    for path in sorted((ROOT / 'carruthers_ros' / 'cycle').glob('*.py')):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Name) and node.id in ('getattr', 'hasattr', 'setattr'):
                found.append(f'{path.name}:{node.lineno} {node.id}')
    assert found == []


@pytest.mark.unit
def test_a_cycle_returns_a_frozen_typed_result(planned):
    request, result = planned
    assert isinstance(result, CycleResult)
    with pytest.raises(dataclasses.FrozenInstanceError):
        result.feasible = True
    assert result.method == 'heuristic-baseline' and result.cost > 0
    assert result.n_violations >= len(result.violations) > 0 and not result.feasible
    assert result.schedule['planning_cycle_id'] == request.cycle
    # Not a replan: no changes, nothing frozen, no fallback; no DRL plan, so no policy.
    assert result.changes is None and result.changes_record() is None
    assert result.changes_summary == '' and result.frozen_changes == ()
    assert result.fallback == '' and result.policy_path == '' and result.training_config_yaml == ''
    # Every variant is a candidate, and the chosen one is among them.
    assert [c.index for c in result.candidates] == [0, 1]
    assert all(isinstance(c, Candidate) for c in result.candidates)
    chosen = result.candidates[result.chosen_candidate]
    assert chosen.cost == result.cost and chosen.method == result.method
    assert result.approved_blocks() == tuple(
        (b['id'], b['start']['sec'] - result.schedule['horizon_start']['sec'])
        for b in result.schedule['blocks'])


@pytest.mark.unit
def test_the_result_crosses_the_process_boundary_intact(planned):
    _, result = planned
    for message in (CycleDone(result), CycleProgress('rollout', 0.5, 'variant 1/2', 3.2),
                    CycleFailed('ValueError: no', 'Traceback ...')):
        assert pickle.loads(pickle.dumps(message)) == message
    assert CycleFailed('died').trace == ''


@pytest.mark.unit
def test_a_candidate_has_the_fields_of_the_candidate_result_message():
    text = (ROOT / 'msg_defs' / 'msg' / 'CandidateResult.msg').read_text()
    fields = [line.split()[1] for line in text.splitlines()
              if line.strip() and not line.lstrip().startswith('#')]
    assert [f.name for f in dataclasses.fields(Candidate)] == fields


@pytest.mark.unit
def test_the_drl_plan_is_a_plan_result():
    from carruthers_ros.model.validator import ValidationReport, Violation
    assert issubclass(CyclePlan, PlanResult)
    bad = ValidationReport(violations=[Violation('SCI-4', 'short')])
    plan = CyclePlan('DRL', None, [], bad, 1.0, 0.0, variant=3, policy_path='p.zip')
    assert not plan.feasible and plan.variant == 3 and plan.episodes == [] and plan.best is None


@pytest.mark.unit
@pytest.mark.slow
def test_a_replan_result_carries_its_changes_and_the_frozen_window(planned):
    request, first = planned
    # A new window at mission time + 2 h: inside the frozen day, no consent to change it.
    replan = replace(request, revision=2, cycle=4, now_s=0,
                     blackouts=request.blackouts + ((2 * H, 2 * H, 'safe mode', 'safe-1'),),
                     previous_blocks=first.approved_blocks(),
                     previous_blackouts=request.blackouts, previous_cost=first.cost)
    result = run_planning_cycle(replan, lambda *a: None)
    assert isinstance(result.changes, PlanChanges)
    record = result.changes_record()
    assert record['counts'] == result.changes.counts
    assert [f['line'] for f in record['frozen']] == list(result.frozen_changes)
    assert result.frozen_changes == tuple(c.line for c in result.frozen)
    assert result.frozen, 'the new window removes no frozen block: the test checks nothing'
    assert all(c.kind == 'removed' for c in result.frozen)          # no consent: only removed
    assert result.changes_summary == result.changes.summary()
    assert json.loads(json.dumps(record))['counts'] == result.changes.counts   # the record's JSON
    assert not result.change_frozen


@pytest.mark.integration
@pytest.mark.slow
def test_the_worker_sends_progress_then_one_done_with_the_result(planned):
    from carruthers_ros.cycle.worker import PlanningWorker
    request, direct = planned
    worker = PlanningWorker()
    worker.start(request)
    seen = []

    def finished():
        seen.extend(worker.poll())
        return any(isinstance(m, (CycleDone, CycleFailed)) for m in seen)
    wait_for(finished, 120, 'the planning worker to finish')
    assert all(isinstance(m, CycleProgress) for m in seen[:-1]) and len(seen) > 1, seen[-1]
    assert isinstance(seen[-1], CycleDone), seen[-1]
    result = seen[-1].result
    # The same plan as in this process (wall times aside).
    assert (result.schedule, result.cost, result.chosen_candidate) == (
        direct.schedule, direct.cost, direct.chosen_candidate)
    assert [replace(c, wall_s=0.0) for c in result.candidates] == [
        replace(c, wall_s=0.0) for c in direct.candidates]
    assert not worker.busy and worker.poll() == []
