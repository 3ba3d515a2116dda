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
"""What a planning cycle hands back: the DRL's plan, every candidate, the cycle's result.

`CyclePlan` is the DRL planner's `PlanResult` (with its rollout episodes and policy), so the
cycle treats every planner's result the same way. `CycleResult` is what
`planning_cycle.run_planning_cycle` returns and the worker sends to the scheduler node: the
Schedule message (as a dict), the validator's verdict, and what the audit trail records of
the cycle. Both are plain dataclasses, picklable across the worker's process boundary, and
import neither ROS nor torch.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Dict, List, Optional, Tuple

from carruthers_ros.model.plan_changes import FrozenChange, PlanChanges
from carruthers_ros.planners.result import PlanResult

if TYPE_CHECKING:                      # drl.rollout imports torch
    from carruthers_ros.drl.rollout import EpisodeResult


@dataclass
class CyclePlan(PlanResult):
    """The DRL planner's plan: the chosen rollout episode as a `PlanResult`.

    ``variant`` is the chosen episode's number, ``report`` the validator's verdict on its
    schedule.

    :param episodes: every rollout episode (the cycle's candidates).
    :param best: the best feasible episode, None when none is.
    :param policy_path: the policy rolled out (a warm start's new one, if it trained).
    :param training_config_yaml: the text of the training configuration (config/training.yaml)
        the rollout's environment (and any warm start) was built from.
    """

    episodes: List['EpisodeResult'] = field(default_factory=list)
    best: Optional['EpisodeResult'] = None
    policy_path: str = ''
    training_config_yaml: str = ''


@dataclass(frozen=True)
class Candidate:
    """One candidate schedule a cycle considered, as the CandidateResult message has it.

    A heuristic variant (or repair) or a rollout episode; see CandidateResult.msg.
    """

    index: int
    seed: int
    method: str
    cost: float
    feasible: bool
    n_violations: int
    violated_constraints: Tuple[str, ...]
    n_blocks: int
    wall_s: float

    @classmethod
    def of_plan(cls, index: int, result: PlanResult, seed: int = -1) -> 'Candidate':
        """Return a heuristic's `PlanResult` (a variant or a repair) as a candidate."""
        violations = result.report.violations
        return cls(int(index), int(seed), str(result.method), float(result.cost),
                   bool(result.feasible), len(violations),
                   tuple(sorted({v.constraint for v in violations})), len(result.placements),
                   float(result.wall_s))

    @classmethod
    def of_episode(cls, episode: 'EpisodeResult') -> 'Candidate':
        """Return a rollout episode as a candidate (an episode names no method)."""
        return cls(int(episode.episode), int(episode.seed), '', float(episode.cost),
                   bool(episode.feasible), int(episode.violations),
                   tuple(sorted(set(episode.constraints))), len(episode.placements),
                   float(episode.wall_s))


@dataclass(frozen=True)
class CycleResult:
    """One planning cycle's result: the checked schedule and what the audit trail records.

    :param schedule: the Schedule message as a dict (`interfaces.convert.schedule_message_dict`).
    :param feasible: the scheduler's own check: the validator's verdict on that schedule.
    :param method: the planner that made it (e.g. 'DRL', 'heuristic-d-optimal').
    :param cost: its science cost J.
    :param violations: the first 20 violations, 'constraint: message' each.
    :param n_violations: how many violations there are in all.
    :param wall_s: the cycle's wall time, seconds.
    :param notes: what the planner and the cycle said of the plan, in order.
    :param scenario_fingerprint: the fingerprint of the scenario planned.
    :param candidates: every candidate considered.
    :param chosen_candidate: the index in ``candidates`` of the chosen one (-1: none).
    :param policy_path: the DRL's policy ('' when no DRL plan was made).
    :param training_config_yaml: the training configuration the DRL's rollout used ('' when
        no DRL plan was made).
    :param changes: a replan's changes to the approved plan (None: not a replan by repair).
    :param frozen: every change inside the frozen window, with its reason.
    :param fallback: every fallback, in words, '; ' apart ('': none).
    :param change_frozen: the operator's consent to change the frozen window.
    """

    schedule: Dict[str, Any]
    feasible: bool
    method: str
    cost: float
    violations: Tuple[str, ...] = ()
    n_violations: int = 0
    wall_s: float = 0.0
    notes: Tuple[str, ...] = ()
    scenario_fingerprint: str = ''
    candidates: Tuple[Candidate, ...] = ()
    chosen_candidate: int = -1
    policy_path: str = ''
    training_config_yaml: str = ''
    changes: Optional[PlanChanges] = None
    frozen: Tuple[FrozenChange, ...] = ()
    fallback: str = ''
    change_frozen: bool = False

    @property
    def frozen_changes(self) -> Tuple[str, ...]:
        """Every change inside the frozen window, one line each."""
        return tuple(c.line for c in self.frozen)

    @property
    def changes_summary(self) -> str:
        """What changed, by region, in one line ('' when not a replan by repair)."""
        return self.changes.summary() if self.changes is not None else ''

    def changes_record(self) -> Optional[Dict[str, Any]]:
        """Return the changes as the cycle record's JSON has them (frozen window too), or None."""
        if self.changes is None:
            return None
        return dict(self.changes.as_dict(), frozen=[c.as_dict() for c in self.frozen])

    def approved_blocks(self) -> Tuple[Tuple[str, int], ...]:
        """Return each block's (block id, start s from t0): what a replan repairs."""
        t0 = self.schedule['horizon_start']['sec']
        return tuple((b['id'], b['start']['sec'] - t0) for b in self.schedule['blocks'])


__all__ = ['Candidate', 'CyclePlan', 'CycleResult']
