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

import pickle
import time
from dataclasses import replace

import pytest
from conftest import wait_for

from carruthers_ros.cycle.planning_cycle import run_planning_cycle
from carruthers_ros.cycle.request import CycleRequest, PlannerSettings
from carruthers_ros.cycle.worker import PlanningWorker
from carruthers_ros.model.scenario import load_config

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
    msg = result['schedule']
    assert msg['planning_cycle_id'] == 3 and msg['blackout_revision'] == 1
    assert len(msg['blocks']) > 3
    # Two days cannot meet every SCI-4 target: the cycle says so instead of calling it feasible.
    assert not result['feasible'] and result['n_violations'] > 0
    assert msg['feasibility'] == 2                       # FEASIBILITY_INFEASIBLE


def wait_for_message(worker, kind, timeout=120):
    """Everything the worker sent until (and with) its first message of this kind."""
    seen = []

    def arrived():
        seen.extend(worker.poll())
        return any(m[0] == kind for m in seen)
    try:
        wait_for(arrived, timeout, f'a {kind!r} message from the planning worker')
    except TimeoutError as exc:
        raise AssertionError(f'{exc}; it sent {seen}') from None
    return seen


@pytest.mark.slow
def test_worker_reports_a_bad_request_as_an_error():
    worker = PlanningWorker()
    worker.start(request(planner='nonsense'))
    messages = wait_for_message(worker, 'error')
    assert any('unknown planner' in m[1] for m in messages if m[0] == 'error')
    assert not worker.busy


@pytest.mark.slow
def test_worker_cancels_a_cycle_in_flight():
    worker = PlanningWorker()
    worker.start(request(end_utc='2025-12-10T00:00:00Z', variants=5))
    wait_for_message(worker, 'progress')
    assert worker.busy
    assert worker.cancel() is True
    assert not worker.busy and worker.poll() == []


def test_plan_stability_prefers_the_candidate_that_keeps_the_approved_plan(small_scenario):
    from dataclasses import dataclass, field
    from carruthers_ros.cycle.planning_cycle import kept_blocks, prefer_stable
    scenario = small_scenario
    star = [k for k, b in enumerate(scenario.blocks) if b.kind == 'star'][:6]

    @dataclass
    class Episode:
        episode: int
        cost: float
        placements: list
        feasible: bool = True

    @dataclass
    class Plan:
        episodes: list
        cost: float
        placements: list
        feasible: bool = True
        chosen_candidate: int = 0
        best: object = None
        schedule: object = None
        notes: list = field(default_factory=list)

    old = [(star[0], 3600), (star[1], 7200), (star[2], 14400)]
    previous = [(scenario.blocks[b].block_id, s) for b, s in old]
    a = Episode(0, 10.00, [(star[3], 3600), (star[4], 7200)])        # best J, all moved
    b = Episode(1, 10.04, old[:2] + [(star[5], 20000)])              # 0.4 % worse, keeps 2
    c = Episode(2, 10.30, old)                                       # keeps all, 3 % worse
    assert [kept_blocks(scenario, e.placements, previous) for e in (a, b, c)] == [0, 2, 3]

    def plan():
        return Plan([a, b, c], a.cost, a.placements, best=a)
    chosen = prefer_stable(scenario, plan(), previous, 0.005)
    assert chosen.chosen_candidate == 1 and chosen.cost == b.cost
    assert chosen.placements == b.placements and 'kept 2 of 3' in chosen.notes[-1]
    assert len(chosen.schedule.images) > 0
    strict = prefer_stable(scenario, plan(), previous, 0.001)
    assert strict.chosen_candidate == 0 and strict.cost == a.cost   # best J, still reported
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
                         end_utc='2025-11-14T00:00:00Z'))
    deadline = time.monotonic() + 120
    seen, family = [], []
    while time.monotonic() < deadline:
        seen += worker.poll()
        family = _descendants(worker._process.pid)
        if any(m[0] == 'progress' and 'warm start:' in m[3] for m in seen) and len(family) >= 2:
            break
        assert not any(m[0] == 'error' for m in seen), seen
        time.sleep(0.2)
    assert len(family) >= 2, f'expected training workers under the cycle, saw {family}'
    assert worker.cancel() is True

    def alive():
        return [p for p in family if os.path.exists(f'/proc/{p}')
                and open(f'/proc/{p}/stat').read().rsplit(')', 1)[1].split()[0] != 'Z']
    wait_for(lambda: not alive(), 10, f'the cycle\'s processes to end (left: {alive()})')
