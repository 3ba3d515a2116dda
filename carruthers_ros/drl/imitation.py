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
"""A warm start by imitation: behaviour cloning of a heuristic's episodes.

Expert episodes: a heuristic's plan (its placements, block and start) is replayed through
`ScheduleEnv`. At each decision the expert action is the planned block that starts at the
env's clock, else do-nothing. Where the env and the plan part (the guard masks a planned
block, or the clock has passed a planned start), the plan's block is counted as missed and
the expert takes the env's own choice: do-nothing if allowed, else the guard's only choice
(a due required sequence). `ExpertEpisode` records (observation, mask, action) of every
decision, and how many of the plan's placements the replay rebuilt at the same start.

Behaviour cloning: a MaskablePPO built exactly as `training.train` builds it (the profile's
``ppo`` settings, so ``train(init_model=...)`` continues from it) is fitted by cross-entropy
on the masked logits (the masked categorical's log-probability of the expert action). Only
the policy is fitted; the value head stays as initialised. Saved as a MaskablePPO zip with
a ``training.json`` beside it, as `train` writes one, so rollout and the benches load it.

The environment knows nothing of this module: masks come from ``env.action_masks()``.
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import torch

from carruthers_ros.drl.env import ScheduleEnv, deep_merge, env_config, shared_cost
from carruthers_ros.drl.process import use_policy_settings
from carruthers_ros.drl.training import (ProblemSpec, _git_commit, _sha256_of, env_id, make_env,
                                         profile_config)
from carruthers_ros.planners.heuristics import HeuristicPlanner
from carruthers_ros.planners.star_budget import StarBudget


Placement = Tuple[int, int]


@dataclass
class ExpertEpisode:
    """One replayed plan: every decision's observation, mask and expert action."""

    observations: np.ndarray            # (n, obs_dim) float32
    masks: np.ndarray                   # (n, n_actions) bool
    actions: np.ndarray                 # (n,) int64
    planned: List[Placement]            # the heuristic's placements
    built: List[Placement]              # the env's placements after the replay
    fallbacks: int = 0                  # decisions the plan did not cover (env's own choice)
    label: str = ''

    @property
    def matched(self) -> int:
        """Planned placements the replay rebuilt with the same block at the same start."""
        return len(set(self.planned) & set(self.built))

    @property
    def match_rate(self) -> float:
        return self.matched / max(1, len(self.planned))

    @property
    def decisions(self) -> int:
        return int(len(self.actions))


def replay(env: ScheduleEnv, placements: Sequence[Placement], seed: int = 0,
           label: str = '') -> ExpertEpisode:
    """Replay a plan's placements through ``env`` and record the expert's decisions."""
    plan = sorted((int(b), int(s)) for b, s in placements)
    plan.sort(key=lambda p: p[1])
    obs, _ = env.reset(seed=seed)
    noop = env.action_space.n - 1
    rows_o: List[np.ndarray] = []
    rows_m: List[np.ndarray] = []
    rows_a: List[int] = []
    i, fallbacks = 0, 0
    while True:
        now = env.builder.time
        mask = np.asarray(env.action_masks(), dtype=bool)
        while i < len(plan) and plan[i][1] < now:
            i += 1                                       # passed over: a miss
        action: Optional[int] = None
        if i < len(plan) and plan[i][1] == now:
            if mask[plan[i][0]]:
                action = plan[i][0]
            else:
                fallbacks += 1                           # masked at its start: a miss
            i += 1
        if action is None:
            if mask[noop]:
                action = noop                            # wait for the plan's next start
            else:
                action = int(np.flatnonzero(mask)[0])   # the guard's only choice
                fallbacks += 1
        rows_o.append(obs)
        rows_m.append(mask)
        rows_a.append(action)
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    return ExpertEpisode(np.asarray(rows_o, dtype=np.float32), np.asarray(rows_m, dtype=bool),
                         np.asarray(rows_a, dtype=np.int64), plan, env.placements(),
                         fallbacks, label)


def expert_plans(spec: ProblemSpec, rule: str = 'a_optimal', variants: Sequence[int] = (0,),
                 star_budget: Optional[StarBudget] = None, cost_seed: int = 0
                 ) -> List[Tuple[str, List[Placement], float, bool]]:
    """(label, placements, J on ``cost_seed``, feasible) of each heuristic variant's plan."""
    scenario, tables = spec.problem()
    planner = HeuristicPlanner(scenario, rule, cost=shared_cost(scenario, cost_seed),
                               tables=tables, star_budget=star_budget)
    out = []
    for v in variants:
        r = planner.plan_variant(int(v))
        out.append((f'{rule} variant {v}', list(r.placements), float(r.cost), bool(r.feasible)))
    return out


@dataclass
class CloneResult:
    """What behaviour cloning produced."""

    model_path: str
    samples: int
    epochs: int
    wall_s: float
    loss_first: float
    loss_last: float
    accuracy: float                     # greedy masked action == expert action, on the data
    episodes: List[Dict[str, Any]] = field(default_factory=list)


def build_model(spec: ProblemSpec, profile: str = 'small', seed: int = 0,
                env_overrides: Optional[Mapping[str, Any]] = None,
                config_path: Union[str, Path, None] = None, cost: Any = None):
    """Build a fresh MaskablePPO as `train` builds it (profile ``ppo`` settings), on one env.

    ``cost``: the env's ScienceCost, None for the mission's.
    """
    # lazy: sb3 imports are heavy and a replay needs none of them
    from sb3_contrib import MaskablePPO
    from stable_baselines3.common.vec_env import DummyVecEnv
    use_policy_settings()
    cfg = profile_config(profile, config_path)
    env_over = deep_merge(deep_merge(cfg.get('env') or {}, env_overrides), {'masking': True})
    vec = DummyVecEnv([lambda: make_env(spec, env_over, cost)])
    return MaskablePPO('MlpPolicy', vec, seed=seed, device='cpu', verbose=0,
                       **dict(cfg.get('ppo') or {})), env_over, cfg


def clone(model, episodes: Sequence[ExpertEpisode], epochs: int = 30, batch_size: int = 256,
          learning_rate: float = 1e-3, seed: int = 0) -> Tuple[List[float], float]:
    """Fit ``model``'s policy to the expert actions: cross-entropy on the masked logits.

    :return: the mean loss of each epoch, and the greedy accuracy on the data afterwards.
    """
    policy = model.policy
    obs = torch.as_tensor(np.concatenate([e.observations for e in episodes]))
    masks = np.concatenate([e.masks for e in episodes])
    acts = torch.as_tensor(np.concatenate([e.actions for e in episodes]))
    n = len(acts)
    # The policy's own parameters (shared extractor, policy MLP, action head), not the value's.
    params = (list(policy.features_extractor.parameters())
              + list(policy.mlp_extractor.policy_net.parameters())
              + list(policy.action_net.parameters()))
    opt = torch.optim.Adam(params, lr=learning_rate)
    rng = np.random.default_rng(seed)
    losses: List[float] = []
    policy.set_training_mode(True)
    for _ in range(int(epochs)):
        order = rng.permutation(n)
        total = 0.0
        for k in range(0, n, batch_size):
            idx = order[k:k + batch_size]
            dist = policy.get_distribution(obs[idx], action_masks=masks[idx])
            loss = -dist.log_prob(acts[idx]).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += loss.item() * len(idx)
        losses.append(total / n)
    policy.set_training_mode(False)
    with torch.no_grad():
        hits = 0
        for k in range(0, n, 4096):
            dist = policy.get_distribution(obs[k:k + 4096], action_masks=masks[k:k + 4096])
            hits += int((dist.get_actions(deterministic=True) == acts[k:k + 4096]).sum())
    return losses, hits / max(1, n)


def imitate(spec: ProblemSpec = ProblemSpec(), *, out: Union[str, Path] = 'runs/drl_bc',
            rule: str = 'a_optimal', variants: Sequence[int] = (0,),
            star_budget: Optional[StarBudget] = None, profile: str = 'small', seed: int = 0,
            env_overrides: Optional[Mapping[str, Any]] = None, epochs: int = 30,
            batch_size: int = 256, learning_rate: float = 1e-3,
            config_path: Union[str, Path, None] = None, log=None) -> CloneResult:
    """Replay a heuristic's variants, clone them, save ``out/model.zip`` and training.json."""
    log = log or (lambda message: print(message, flush=True))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    model, env_over, cfg = build_model(spec, profile, seed, env_overrides, config_path)
    env = model.get_env().envs[0]
    episodes: List[ExpertEpisode] = []
    rows: List[Dict[str, Any]] = []
    cost0 = shared_cost(spec.problem()[0], 0)
    for label, placements, j, feasible in expert_plans(spec, rule, variants, star_budget):
        ep = replay(env, placements, seed=seed, label=label)
        sched = env.schedule()
        j_replay = float(cost0.J(cost0.observations_from_images(sched.images)))
        row = {'label': label, 'heuristic_J_seed0': j, 'heuristic_feasible': feasible,
               'replay_J_seed0': j_replay, 'planned': len(ep.planned), 'built': len(ep.built),
               'matched': ep.matched, 'match_rate': ep.match_rate, 'decisions': ep.decisions,
               'fallbacks': ep.fallbacks,
               'noop_share': float(np.mean(ep.actions == env.action_space.n - 1)),
               'built_placements': ep.built}
        log(f'{label}: {ep.matched}/{len(ep.planned)} placements rebuilt '
            f'({100 * ep.match_rate:.1f} %), J seed 0 {j:.3f} -> replay {j_replay:.3f}, '
            f'{ep.decisions} decisions, {ep.fallbacks} fallbacks')
        rows.append(row)
        episodes.append(ep)
    replay_s = time.perf_counter() - started
    t0 = time.perf_counter()
    losses, acc = clone(model, episodes, epochs, batch_size, learning_rate, seed)
    clone_s = time.perf_counter() - t0
    log(f'cloned {sum(e.decisions for e in episodes)} decisions, {epochs} epochs in '
        f'{clone_s:.0f} s: loss {losses[0]:.3f} -> {losses[-1]:.3f}, accuracy {acc:.3f}')
    model_path = out / 'model.zip'
    model.save(str(model_path))
    scenario = spec.problem()[0]
    result = CloneResult(str(model_path), int(sum(e.decisions for e in episodes)), int(epochs),
                         time.perf_counter() - started, losses[0], losses[-1], acc, rows)
    meta = {'result': {'model_path': str(model_path), 'timesteps': 0, 'new_timesteps': 0,
                       'wall_s': result.wall_s, 'steps_per_s': None, 'profile': profile,
                       'resumed_from': None},
            'imitation': {**asdict(result), 'rule': rule, 'variants': list(variants),
                          'star_budget': asdict(star_budget) if star_budget else None,
                          'batch_size': batch_size, 'learning_rate': learning_rate,
                          'replay_s': replay_s, 'clone_s': clone_s, 'losses': losses},
            'spec': spec.as_dict(), 'scenario': scenario.name,
            'fingerprint': scenario.fingerprint(), 'seed': seed, 'masking': True,
            'profile_config': cfg, 'env_overrides': env_config(env_over).to_mapping(),
            'env_id': env_id(env_over), 'algorithm': 'MaskablePPO', 'argv': list(sys.argv),
            'training_config_sha256': _sha256_of(config_path or 'config/training.yaml'),
            'commit': _git_commit()}
    (out / 'training.json').write_text(json.dumps(meta, indent=1, default=str))
    return result


__all__ = ['CloneResult', 'ExpertEpisode', 'build_model', 'clone', 'expert_plans', 'imitate',
           'replay']
