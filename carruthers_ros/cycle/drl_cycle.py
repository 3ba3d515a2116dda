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
"""The DRL side of a planning cycle: pick a policy, warm-start it if the scenario moved, roll out.

The heuristic side and the cycle around both are in `planning_cycle`.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Callable, List, Optional

from stable_baselines3.common.callbacks import BaseCallback

from carruthers_ros.cycle.outcome import CyclePlan
from carruthers_ros.cycle.request import PlannerSettings
from carruthers_ros.drl.policies import (check_policy, policy_fingerprint, shipped_policy,
                                         trained_env)
from carruthers_ros.drl.rollout import EpisodeResult, rollout
from carruthers_ros.drl.training import ProblemSpec, train
from carruthers_ros.model.builder import KeptPlan
from carruthers_ros.model.paths import find_data_file
from carruthers_ros.model.schedule import schedule_of
from carruthers_ros.model.validator import validate_readings


def plan_cycle(scenario, settings: PlannerSettings,
               progress: Callable[[str, float, str], None],
               kept: Optional[KeptPlan] = None) -> CyclePlan:
    """One planning cycle on a prepared scenario (its blackout revision applied).

    The policy is the first of: ``settings.policy_path`` (an operator's choice),
    ``settings.last_policy`` (the previous cycle's, already adapted to an earlier revision)
    and the policy shipped for this horizon, else the general policy (`shipped_policy`;
    ``general_policy``). A general policy (slot env) plans any scenario as it is. When the
    policy was trained
    on another scenario (another blackout revision: the fingerprint in its training.json
    differs) and ``warm_start_steps`` > 0, it is first trained that many steps on this one:
    the paper's on-demand retraining, started warm. Without any policy, ``scratch_steps``
    trains one from scratch (else ValueError: the node then falls back to its heuristic).
    A replan (``kept``: the approved blocks to keep) rolls out from them with the policy as
    is: it fills only the time they leave free, which a warm start on the new blackouts
    would not change enough to pay for its minutes.
    progress(phase, fraction, message) gets 'training' and 'rollout' updates.
    """
    started = time.perf_counter()
    # The training configuration this cycle builds its environments from (the rollout's, a
    # warm start's): read once here, for the audit record.
    training_config_yaml = find_data_file('config/training.yaml').read_text()
    spec = ProblemSpec.of(scenario)
    warm = int(settings.warm_start_steps or 0)
    seed = int(settings.seed or 0)
    notes: List[str] = []
    policy = str(settings.policy_path or '')
    if policy:
        check_policy(policy, scenario)
    else:
        last = str(settings.last_policy or '')
        if last and Path(last).exists():
            try:
                check_policy(last, scenario)
                policy = last
            except ValueError as exc:
                notes.append(f'previous policy not used: {exc}')
        if not policy:
            policy = shipped_policy(scenario, general=bool(settings.general_policy)) or ''
    if not policy:
        # From scratch only when asked for: a few thousand steps from nothing plan worse than
        # the heuristic the node falls back to.
        warm = int(settings.scratch_steps or 0)
    if not policy and warm <= 0:
        raise ValueError(f'the drl planner has no policy for scenario {scenario.name!r} '
                         f'({len(scenario.blocks)} blocks): train one with `drl train` and '
                         "give it as the scheduler's policy_path parameter")
    fingerprint = scenario.fingerprint()
    trained_on = policy_fingerprint(policy) if policy else None
    if kept is not None and policy:
        notes.append(f'repair: rolling out policy {policy} from the {len(kept.pins)} approved '
                     'blocks, no warm start')
    elif policy and trained_on == fingerprint:
        notes.append(f'policy {policy} was trained on this scenario ({fingerprint}): '
                     'no retraining')
    elif policy and trained_env(policy).get('slots') is not None:
        # The slot env's observation and actions do not depend on the candidate set: the
        # policy was trained across the mission's months for horizons it never saw.
        notes.append(f'policy {policy} is a general policy (slot env, trained across the '
                     f'mission): planning scenario {fingerprint} zero-shot, no retraining')
    elif warm > 0:
        out = Path(settings.run_dir or tempfile.mkdtemp(prefix='drl-cycle-'))

        class _Report(BaseCallback):
            def _on_step(self) -> bool:
                if self.n_calls % 64 == 0:
                    done = min(1.0, self.model.num_timesteps / warm)
                    progress('training', 0.05 + 0.45 * done,
                             f'warm start: {self.model.num_timesteps}/{warm} steps')
                return True

        progress('training', 0.05, f'training {warm} steps on this scenario'
                 + (f', starting from {policy}' if policy else ', from scratch'))
        # A warm start goes on in the env the policy learned in (its mask and rewards, e.g.
        # the shipped policy's one visit a star), so its training.json carries them on.
        result = train(spec, profile=settings.training_profile, out=out,
                       total_timesteps=warm, seed=seed, init_model=policy or None,
                       env_overrides=trained_env(policy) if policy else None,
                       progress_bar=False, verbose=0, callback=_Report())
        notes.append(f'warm start: {result.new_timesteps} steps in {result.wall_s:.0f} s'
                     + (f' from {policy}' if policy else ' from scratch')
                     + f' on scenario {fingerprint}')
        policy = result.model_path
    else:
        notes.append(f'policy {policy} was trained on scenario {trained_on}, this is '
                     f'{fingerprint}; used as is (warm_start_steps = 0)')
    # A repair has its own count (it decides only the time the change freed; fewer episodes
    # are faster, but the one-month specialist's repairs are feasible in few of them).
    episodes = int((settings.repair_rollouts if kept is not None else settings.rollouts) or 50)
    beta = float(settings.rollout_gain_prior)
    if beta and trained_env(policy).get('slots') is not None:
        # The slot env ranks its candidates by that same drop and shows it to the policy:
        # a prior on top would count it twice (docs/drl/slots.md).
        notes.append(f'rollout: the paper\'s (no gain prior): general policy {policy} '
                     'chooses among candidates already ranked by their A-criterion drop')
        beta = 0.0
    progress('rollout', 0.5, f'Monte Carlo rollout: {episodes} episodes'
             + (f', the star choice weighted by A-drop^{beta:g}' if beta else ''))
    if beta:
        notes.append(f'rollout: the policy\'s star choice weighted by each star block\'s drop '
                     f'in the A-criterion to the power {beta:g} (rollout_gain_prior)')

    best = [float('nan')]

    def tick(result: EpisodeResult, done: int, total: int) -> None:
        if result.feasible and not result.cost >= best[0]:     # NaN compares false
            best[0] = float(result.cost)
        progress('rollout', 0.5 + 0.45 * done / total,
                 f'episode {done}/{total}: {"feasible" if result.feasible else "infeasible"}'
                 f', J = {result.cost:.3f}', best[0])

    def note(text: str) -> None:               # where the rollout runs (a cluster fallback)
        notes.append(text)
        progress('rollout', 0.5, text, best[0])

    ro = rollout(spec, policy, episodes, 'auto', 1000 + seed, progress=False,
                 env_overrides=trained_env(policy), on_episode=tick, kept=kept,
                 ray_address=str(settings.ray_address or ''), on_note=note,
                 gain_prior=beta)
    chosen = ro.chosen()
    notes.append(ro.summary())
    schedule = schedule_of(scenario, chosen.placements)
    return CyclePlan(method='DRL', schedule=schedule, placements=list(chosen.placements),
                     report=validate_readings(schedule, scenario.rules), cost=chosen.cost,
                     wall_s=time.perf_counter() - started, variant=chosen.episode,
                     notes=notes, dropped=list(chosen.dropped), episodes=ro.episodes,
                     best=ro.best, policy_path=policy,
                     training_config_yaml=training_config_yaml)


__all__ = ['CyclePlan', 'plan_cycle']
