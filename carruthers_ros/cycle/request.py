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
"""What the scheduler node asks of one planning cycle, as typed data.

The node builds a `CycleRequest` from its parameters and the latest inputs
(`SchedulerNode.cycle_request`); the cycle runs in a spawned child process, so both
classes hold plain, picklable values only.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Dict, Optional, Tuple

from carruthers_ros.drl.cluster import split_address
from carruthers_ros.planners.heuristics import RULES as HEURISTICS

# A blackout window relative to the horizon start: (start s, duration s, reason, window id).
Window = Tuple[int, int, str, str]
# A block of the approved plan: (block id, start s from the horizon start).
PlacedBlock = Tuple[str, int]
PLANNERS = ('heuristic', 'drl')


@dataclass(frozen=True)
class PlannerSettings:
    """How a cycle plans: the scheduler node's planner parameters (config/nodes.yaml).

    :param planner: 'heuristic' or 'drl'.
    :param heuristic: the heuristic rule (baseline, a_optimal, d_optimal), also the drl
        planner's fallback.
    :param variants: heuristic placements per cycle (1 unperturbed, the rest perturbed).
    :param seed: seed of every random draw of the cycle.
    :param policy_path: drl: the operator's policy; empty: the previous cycle's, else the
        shipped one.
    :param rollouts: drl: Monte Carlo rollout episodes (0: the default, 50).
    :param warm_start_steps: drl: training steps on this scenario when the policy was trained
        on another one (0: use it as is).
    :param last_policy: drl: the previous cycle's policy, already adapted to an earlier
        blackout revision (set by the node, not a parameter).
    :param run_dir: drl: where a warm-started policy is written (empty: a temporary folder).
    :param fallback_heuristic: drl: plan with the heuristic, and say so, when no policy fits.
    :param stability_tolerance: plan stability: relative J within which the candidate that
        keeps most of the approved plan wins (0: off; 0.005 is below one schedule's spread
        of J between noise seeds, 1.8 %).
    :param stability_window_s: plan stability: a block is kept when it starts within this
        many seconds of its approved start.
    :param scratch_steps: drl: with no policy at all, train one from scratch for this many
        steps in the cycle (0: no policy is an error). Not a node parameter, because a few
        thousand steps from nothing plan worse than the heuristic the node falls back to;
        offline callers and the tests use it.
    :param training_profile: the config/training.yaml profile of training in a cycle.
    :param repair: replanning with an approved plan keeps its blocks that are still
        feasible and fills only the freed time (False: plan from scratch, then plan
        stability's choice among the candidates).
    :param uplink_lead_s: approved blocks starting before mission time + this are frozen:
        already uplinked, never moved.
    :param reoptimise_gain: also plan everything after the freeze from scratch, and take that
        plan instead of the repair when its J is lower by more than this share (0: never).
    :param ray_address: drl: spread the Monte Carlo rollout over this Ray cluster
        ('host:port'; empty: local worker processes). One that does not answer: the rollout
        runs locally and the status says so (docs/scale.md).
    :param rollout_gain_prior: drl: beta of the rollout's prior on the policy's star choice,
        each star block weighted by its drop in the A-criterion to this power (0: the
        paper's rollout; 30: the best held-out J on both horizons;
        `carruthers_ros.drl.rollout.EpisodeRunner`, docs/drl/rollout.md).

    These defaults are the scheduler node's: it declares one parameter per field of
    `NODE_PARAMETERS`, with the field's default and that description.
    """

    planner: str = 'heuristic'
    heuristic: str = 'd_optimal'
    variants: int = 2
    seed: int = 0
    policy_path: str = ''
    rollouts: int = 50
    repair_rollouts: int = 50
    warm_start_steps: int = 0
    last_policy: str = ''
    run_dir: str = ''
    fallback_heuristic: bool = True
    stability_tolerance: float = 0.005
    stability_window_s: int = 3600
    scratch_steps: int = 0
    training_profile: str = 'small'
    repair: bool = True
    uplink_lead_s: int = 86400
    reoptimise_gain: float = 0.0
    ray_address: str = ''
    rollout_gain_prior: float = 30.0
    general_policy: bool = True

    def check(self) -> 'PlannerSettings':
        """Return these settings, or raise ValueError.

        The ValueError names every value a planning cycle cannot use.
        """
        bad = []
        values = asdict(self)
        if self.planner not in PLANNERS:
            bad.append(f'planner {self.planner!r} is not one of {", ".join(PLANNERS)}')
        if self.heuristic not in HEURISTICS:
            bad.append(f'heuristic {self.heuristic!r} is not one of {", ".join(HEURISTICS)}')
        for name, low in (('variants', 1), ('rollouts', 1), ('repair_rollouts', 1), ('seed', 0),
                          ('warm_start_steps', 0), ('stability_window_s', 0),
                          ('uplink_lead_s', 0), ('scratch_steps', 0)):
            if int(values[name]) < low:
                bad.append(f'{name} must be >= {low}, got {values[name]}')
        for name in ('stability_tolerance', 'reoptimise_gain'):
            value = float(values[name])
            if not 0.0 <= value < 1.0:
                bad.append(f'{name} must be a share in [0, 1), got {value}')
        beta = float(self.rollout_gain_prior)
        if not (math.isfinite(beta) and beta >= 0.0):
            bad.append(f'rollout_gain_prior must be a finite number >= 0, got {beta}')
        if self.ray_address:
            try:
                split_address(self.ray_address)
            except ValueError as exc:
                bad.append(str(exc))
        if self.policy_path and not Path(self.policy_path).expanduser().is_file():
            bad.append(f'policy_path {self.policy_path!r} is not a file')
        if bad:
            raise ValueError('; '.join(bad))
        return self


# The scheduler node's planner parameters: one per field named here, declared with the
# field's default and this description (the fields not named are set by the node or by
# offline callers only).
NODE_PARAMETERS: Dict[str, str] = {
    'planner': "'drl' (MaskablePPO policy + Monte Carlo rollout) or 'heuristic'",
    'heuristic': 'heuristic rule: baseline, a_optimal or d_optimal',
    'variants': 'heuristic placements per cycle (1 unperturbed + perturbed)',
    'seed': 'seed of every random draw of a cycle',
    'policy_path': 'trained policy for the drl planner; empty: the shipped one',
    'rollouts': 'Monte Carlo rollout episodes of the drl planner',
    'repair_rollouts': ('rollout episodes of a drl repair (a replan that keeps the approved '
                        'plan): it decides only the time the change freed'),
    'warm_start_steps': ('drl: timesteps of warm-start training when the blackouts differ from '
                         'those the policy was trained on (0: use the policy as is)'),
    'fallback_heuristic': ('drl: plan with the heuristic (and say so) when no policy fits the '
                           'scenario, rather than fail the cycle'),
    'stability_tolerance': ('plan stability: among candidates within this relative J of the '
                            'best, prefer the one keeping most blocks of the approved plan '
                            '(0: off)'),
    'stability_window_s': ('plan stability: an approved block counts as kept when the same '
                           'block starts within this many seconds of its approved start '
                           '(0: exactly)'),
    'repair': ('a replan keeps every approved block still feasible and fills only the freed '
               'time (false: plan from scratch, then plan stability)'),
    'uplink_lead_s': ('approved blocks starting before now (the ROS clock: wall time, or /clock '
                      'with use_sim_time) + this many seconds are frozen: uplinked, never moved'),
    'reoptimise_gain': ('also plan everything after the freeze anew and take it when its J is '
                        "lower than the repair's by more than this share (0: never, the plan is "
                        'kept)'),
    'ray_address': ('drl: spread the Monte Carlo rollout over this Ray cluster (host:port; '
                    'empty: local workers); unreachable: local rollout, said on the status topic'),
    'general_policy': ('drl: where no specialist policy (policies/<horizon>/) fits the horizon, '
                       'plan with the shipped general policy (policies/general/, any horizon) '
                       'zero-shot; false: train (scratch_steps) or fall back to the heuristic'),
    'rollout_gain_prior': ("drl: weight the policy's star choice in the rollout by each star "
                           "block's drop in the A-criterion to this power (30: the best "
                           "held-out J on both horizons; 0: the paper's rollout)"),
}


@dataclass(frozen=True)
class CycleRequest:
    """One planning cycle: the scenario to build, the blackout revision, how to plan.

    :param config: the constraint set's scenario config (parsed YAML).
    :param start_utc: horizon start, ISO-8601 UTC.
    :param end_utc: horizon end, ISO-8601 UTC.
    :param blackouts: the revision's windows, relative to the horizon start.
    :param revision: the blackout revision planned against.
    :param cycle: the node's planning cycle id (stamped on the Schedule message).
    :param scenario_name: the constraint set's scenario name (None: the config's).
    :param reason: the blackout revision's reason.
    :param previous_blocks: the approved plan, which a replan repairs.
    :param settings: the planner settings.
    :param now_s: mission time, seconds from the horizon start (the scheduler's ROS clock);
        None: unknown, nothing frozen.
    :param previous_blackouts: the windows the approved plan was planned against (for the
        change report: which blocks lie near a changed window).
    :param previous_cost: J of the approved plan (None: unknown).
    :param mission_state: the mission state at the span's start (``MissionState.to_json``),
        from the constraint set: the executed history replayed before the span (None: a
        fresh spacecraft, nothing before the span).
    :param change_frozen: the operator's consent, in the update that made this revision, to
        move or add blocks inside the frozen window (False: a replan only removes there what
        the new blackouts rule out).
    """

    config: Optional[Dict[str, Any]]
    start_utc: str
    end_utc: str
    blackouts: Tuple[Window, ...]
    revision: int
    cycle: int = 0
    scenario_name: Optional[str] = None
    reason: str = ''
    previous_blocks: Tuple[PlacedBlock, ...] = ()
    settings: PlannerSettings = field(default_factory=PlannerSettings)
    now_s: Optional[int] = None
    previous_blackouts: Tuple[Window, ...] = ()
    previous_cost: Optional[float] = None
    change_frozen: bool = False
    mission_state: Optional[Dict[str, Any]] = None


__all__ = ['CycleRequest', 'HEURISTICS', 'PLANNERS', 'PlacedBlock', 'PlannerSettings', 'Window']
