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
"""Monte Carlo rollout of a trained policy (paper, end of the DRL section).

N full episodes (default 50) of the stochastic policy, with the dynamic mask; each
schedule goes through the validator (all 19 checks) and is scored with the full J;
the feasible one with the lowest J is the plan. Episodes run in parallel worker
processes, each loading the model once; episode k is seeded with ``seed + k``
(environment and policy sampling), so a rollout is reproducible whatever the
number of workers.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import time
from pathlib import Path
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np
import torch

from carruthers_ros.model.schedule import Image, Schedule
from carruthers_ros.model.validator import validate_readings
from carruthers_ros.scheduling_env import observations_of, shared_cost
from carruthers_ros.training import ProblemSpec, make_env

torch.distributions.Distribution.set_default_validate_args(False)


@dataclass
class EpisodeResult:
    """One rollout episode: its schedule (as placements), verdict and score."""

    episode: int
    seed: int
    feasible: bool
    cost: float
    constraints: Tuple[str, ...]
    violations: int
    placements: List[Tuple[int, int]]
    episode_return: float
    decisions: int
    wall_s: float
    summary: Dict[str, Any] = field(default_factory=dict)
    # The validator's readings the schedule passes ('mission', 'paper'); feasible needs both.
    readings_passed: Tuple[str, ...] = ()


@dataclass
class RolloutResult:
    """All episodes of a rollout and the best feasible one."""

    episodes: List[EpisodeResult]
    best: Optional[EpisodeResult]
    wall_s: float
    workers: int

    @property
    def feasible_rate(self) -> float:
        return sum(e.feasible for e in self.episodes) / max(1, len(self.episodes))

    def summary(self) -> str:
        costs = [e.cost for e in self.episodes if e.feasible]
        failed: Dict[str, int] = {}
        for e in self.episodes:
            for c in e.constraints:
                failed[c] = failed.get(c, 0) + 1
        line = (f'{len(self.episodes)} episodes on {self.workers} worker(s) in '
                f'{self.wall_s:.1f} s: {sum(e.feasible for e in self.episodes)} feasible '
                f'({100 * self.feasible_rate:.0f} %)')
        if costs:
            line += (f'; J best {min(costs):.3f}, median {float(np.median(costs)):.3f}, '
                     f'worst {max(costs):.3f}')
        if failed:
            line += '; infeasible by: ' + ', '.join(f'{k} x{v}' for k, v in sorted(failed.items()))
        return line


def schedule_of(scenario, placements: Sequence[Tuple[int, int]]) -> Schedule:
    """The image-level schedule of (block, start) placements."""
    images: List[Image] = []
    for b, start in placements:
        images += [Image(i.start, i.duration, i.channel, i.filter, i.target, b)
                   for i in scenario.blocks[b].place(start)]
    return Schedule(images, list(scenario.blackouts.windows))


# ------------------------------------------------------------------- episode runner

class EpisodeRunner:
    """A loaded policy and one environment: runs, validates and scores episodes.

    :param spec: the scenario.
    :param model_path: a MaskablePPO (or, with ``masking=False``, PPO) zip.
    :param env_overrides: the ``env`` config the policy was trained with.
    :param cost: the ScienceCost scoring J (None: the mission's, seeded ``cost_seed``).
    """

    def __init__(self, spec: ProblemSpec, model_path: str,
                 env_overrides: Optional[Mapping[str, Any]] = None, cost: Any = None,
                 cost_seed: int = 0, masking: bool = True):
        from sb3_contrib import MaskablePPO
        from stable_baselines3 import PPO
        self.spec = spec
        self.scenario, _ = spec.problem()
        self.cost = cost if cost is not None else shared_cost(self.scenario, cost_seed)
        over = dict(env_overrides or {})
        over['masking'] = bool(masking)
        self.env = make_env(spec, over, self.cost, cost_seed)
        self.masking = masking
        self.model = (MaskablePPO if masking else PPO).load(model_path, device='cpu')

    def run(self, episode: int, seed: int, deterministic: bool = False) -> EpisodeResult:
        started = time.perf_counter()
        env, model = self.env, self.model
        torch.manual_seed(seed)
        obs, _ = env.reset(seed=seed)
        total, info = 0.0, {}
        while True:
            if self.masking:
                # predict() masks only when handed the masks (sb3-contrib pitfall).
                action, _ = model.predict(obs, action_masks=env.action_masks(),
                                          deterministic=deterministic)
            else:
                action, _ = model.predict(obs, deterministic=deterministic)
            obs, reward, terminated, truncated, info = env.step(int(action))
            total += reward
            if terminated or truncated:
                break
        schedule = env.schedule()
        report = validate_readings(schedule, self.scenario.rules)
        cost = float(self.cost.J(observations_of(self.cost, schedule.images,
                                                 self.scenario.instrument)))
        summary = dict(info.get('episode_summary', {}))
        return EpisodeResult(episode, seed, report.ok, cost, report.constraints,
                             len(report.violations), env.placements(), total,
                             int(summary.get('decisions', 0)), time.perf_counter() - started,
                             summary, report.passed)


_RUNNER: Optional[EpisodeRunner] = None


def _init_worker(args) -> None:
    global _RUNNER
    torch.set_num_threads(1)
    _RUNNER = EpisodeRunner(*args)


def _run_one(job: Tuple[int, int, bool]) -> EpisodeResult:
    return _RUNNER.run(*job)


def rollout(spec: ProblemSpec, model_path: str, episodes: int = 50, workers: Any = 'auto',
            seed: int = 1000, deterministic: bool = False,
            env_overrides: Optional[Mapping[str, Any]] = None, cost: Any = None,
            cost_seed: int = 0, masking: bool = True, progress: bool = True,
            start_method: Optional[str] = None,
            on_episode: Optional[Callable[[EpisodeResult, int, int], None]] = None
            ) -> RolloutResult:
    """Run ``episodes`` episodes of the policy and keep the best feasible schedule.

    :param workers: processes ('auto': one per core; 1: in this process).
    :param seed: episode k uses ``seed + k``.
    :param deterministic: take the policy's most likely action (the paper samples).
    :param progress: a tqdm bar over the episodes.
    :param start_method: multiprocessing start method (default 'fork' where available: the
        workers share the scenario tables built here).
    :param on_episode: called as each episode finishes: (result, done so far, total).
    :return: every episode and the best feasible one (None if none is feasible).
    """
    started = time.perf_counter()
    n = int(episodes)
    if workers in (None, 'auto'):
        workers = os.cpu_count() or 1
    workers = max(1, min(int(workers), n))
    scenario, _ = spec.problem()                    # built before forking: shared pages
    if cost is None:
        shared_cost(scenario, cost_seed)
    jobs = [(k, seed + k, deterministic) for k in range(n)]
    args = (spec, str(model_path), env_overrides, cost, cost_seed, masking)
    tick = _progress(n, progress)

    def bar(result: Optional[EpisodeResult]) -> None:
        tick(result)
        if result is not None and on_episode is not None:
            on_episode(result, len(results), n)

    results: List[EpisodeResult] = []
    if start_method is None and workers > 1:
        from carruthers_ros.training import default_start_method
        if default_start_method() != 'fork':
            # A process that already runs other threads cannot fork safely, and a fresh
            # interpreter per worker costs more than these episodes: run them here.
            workers = 1
    if workers == 1:
        # One small MLP forward per decision: a single torch thread is fastest, and does not
        # fight whatever else the machine runs (measured beside a training run: 2.0-2.3 s per
        # one-month episode with 2 torch threads, 0.45-0.6 s with one).
        threads = torch.get_num_threads()
        torch.set_num_threads(1)
        try:
            runner = EpisodeRunner(*args)
            for job in jobs:
                results.append(runner.run(*job))
                bar(results[-1])
        finally:
            torch.set_num_threads(threads)
    else:
        ctx = mp.get_context(start_method or 'fork')
        with ctx.Pool(workers, initializer=_init_worker, initargs=(args,)) as pool:
            for result in pool.imap_unordered(_run_one, jobs):
                results.append(result)
                bar(result)
    bar(None)
    results.sort(key=lambda e: e.episode)
    feasible = [e for e in results if e.feasible]
    best = min(feasible, key=lambda e: (e.cost, e.episode)) if feasible else None
    return RolloutResult(results, best, time.perf_counter() - started, workers)


def _progress(total: int, enabled: bool):
    """A callback advancing a tqdm bar (feasible count and best J in its postfix)."""
    if not enabled:
        return lambda result: None
    from tqdm import tqdm
    bar = tqdm(total=total, desc='rollout', unit='ep')
    state = {'feasible': 0, 'best': float('inf')}

    def update(result: Optional[EpisodeResult]) -> None:
        if result is None:
            bar.close()
            return
        if result.feasible:
            state['feasible'] += 1
            state['best'] = min(state['best'], result.cost)
        bar.set_postfix(feasible=state['feasible'], best_J=f"{state['best']:.3f}")
        bar.update(1)
    return update


# ------------------------------------------------------------- a planning cycle

@dataclass
class CyclePlan:
    """What a planning cycle of the scheduler node needs from the DRL planner."""

    method: str
    schedule: Schedule
    placements: List[Tuple[int, int]]
    cost: float
    feasible: bool
    episodes: List[EpisodeResult]
    best: Optional[EpisodeResult]
    chosen_candidate: int
    policy_path: str
    wall_s: float
    notes: List[str] = field(default_factory=list)


def plan_cycle(scenario, request: Mapping[str, Any],
               progress: Callable[[str, float, str], None]) -> CyclePlan:
    """One planning cycle on a prepared scenario (its blackout revision applied).

    The policy is the first of: ``policy_path`` (an operator's choice), ``last_policy``
    (the previous cycle's, already adapted to an earlier revision) and the policy shipped
    for this horizon (`shipped_policy`). When the policy was trained on another scenario
    (another blackout revision: the fingerprint in its training.json differs) and
    ``warm_start_steps`` > 0, it is first trained that many steps on this one: the paper's
    on-demand retraining, started warm. Without any policy, ``scratch_steps`` trains one
    from scratch (else ValueError: the node then falls back to its heuristic). Other keys: ``rollouts`` (default 50), ``seed``, ``profile`` ('small'),
    ``run_dir`` (where an adapted policy is written; default a temporary folder).
    progress(phase, fraction, message) gets 'training' and 'rollout' updates.
    """
    import tempfile
    from stable_baselines3.common.callbacks import BaseCallback
    from carruthers_ros.training import train
    started = time.perf_counter()
    spec = ProblemSpec.of(scenario)
    warm = int(request.get('warm_start_steps', 0) or 0)
    seed = int(request.get('seed', 0) or 0)
    notes: List[str] = []
    policy = str(request.get('policy_path') or '')
    if policy:
        _check_policy(policy, scenario)
    else:
        last = str(request.get('last_policy') or '')
        if last and Path(last).exists():
            try:
                _check_policy(last, scenario)
                policy = last
            except ValueError as exc:
                notes.append(f'previous policy not used: {exc}')
        if not policy:
            policy = shipped_policy(scenario) or ''
    if not policy:
        # From scratch only when asked for: a few thousand steps from nothing plan worse than
        # the heuristic the node falls back to.
        warm = int(request.get('scratch_steps', 0) or 0)
    if not policy and warm <= 0:
        raise ValueError(f'the drl planner has no policy for scenario {scenario.name!r} '
                         f'({len(scenario.blocks)} blocks): give policy_path (drl train ...) '
                         'or scratch_steps > 0 to train one in the cycle')
    fingerprint = scenario.fingerprint()
    trained_on = policy_fingerprint(policy) if policy else None
    if policy and trained_on == fingerprint:
        notes.append(f'policy {policy} was trained on this scenario ({fingerprint}): no retraining')
    elif warm > 0:
        out = Path(request.get('run_dir') or tempfile.mkdtemp(prefix='drl-cycle-'))

        class _Report(BaseCallback):
            def _on_step(self) -> bool:
                if self.n_calls % 64 == 0:
                    done = min(1.0, self.model.num_timesteps / warm)
                    progress('training', 0.05 + 0.45 * done,
                             f'warm start: {self.model.num_timesteps}/{warm} steps')
                return True

        progress('training', 0.05, f'training {warm} steps on this scenario'
                 + (f', starting from {policy}' if policy else ', from scratch'))
        result = train(spec, profile=str(request.get('profile', 'small')), out=out,
                       total_timesteps=warm, seed=seed, init_model=policy or None,
                       progress_bar=False, verbose=0, callback=_Report())
        notes.append(f'warm start: {result.new_timesteps} steps in {result.wall_s:.0f} s'
                     + (f' from {policy}' if policy else ' from scratch')
                     + f' on scenario {fingerprint}')
        policy = result.model_path
    else:
        notes.append(f'policy {policy} was trained on scenario {trained_on}, this is '
                     f'{fingerprint}; used as is (warm_start_steps = 0)')
    episodes = int(request.get('rollouts', 50) or 50)
    progress('rollout', 0.5, f'Monte Carlo rollout: {episodes} episodes')

    def tick(result: EpisodeResult, done: int, total: int) -> None:
        progress('rollout', 0.5 + 0.45 * done / total,
                 f'episode {done}/{total}: {"feasible" if result.feasible else "infeasible"}'
                 f', J = {result.cost:.3f}')

    ro = rollout(spec, policy, episodes, 'auto', 1000 + seed, progress=False,
                 env_overrides=_trained_env(policy), on_episode=tick)
    chosen = ro.best or min(ro.episodes, key=lambda e: (e.violations, e.cost))
    notes.append(ro.summary())
    return CyclePlan('DRL', schedule_of(scenario, chosen.placements), chosen.placements,
                     chosen.cost, chosen.feasible, ro.episodes, ro.best, chosen.episode,
                     policy, time.perf_counter() - started, notes)


def shipped_policy(scenario) -> Optional[str]:
    """The policy shipped with the package for this horizon (policies/<name>/model.zip), if
    there is one and its actions are this scenario's block library."""
    from carruthers_ros.model.paths import find_data_file
    try:
        path = find_data_file(f'policies/{scenario.name}/model.zip')
    except FileNotFoundError:
        return None
    try:
        _check_policy(str(path), scenario)
    except ValueError:
        return None
    return str(path)


def policy_fingerprint(policy: str) -> Optional[str]:
    """The scenario fingerprint a policy was trained on (its training.json), if known."""
    try:
        return json.loads((Path(policy).parent / 'training.json').read_text()).get('fingerprint')
    except (OSError, ValueError, AttributeError):
        return None


def _trained_env(policy: str) -> Dict[str, Any]:
    """The env settings a policy was trained with (training.json beside it), if known."""
    meta = Path(policy).parent / 'training.json'
    try:
        return dict(json.loads(meta.read_text()).get('env_overrides') or {})
    except (OSError, ValueError):
        return {}


def _check_policy(policy: str, scenario) -> None:
    """A policy fits a scenario only if its action space is the scenario's block library."""
    from stable_baselines3.common.save_util import load_from_zip_file
    if not Path(policy).exists():
        raise ValueError(f'policy {policy} does not exist')
    data, _, _ = load_from_zip_file(policy, device='cpu', load_data=True)
    n = getattr(data.get('action_space'), 'n', None)
    if n is not None and int(n) != len(scenario.blocks) + 1:
        raise ValueError(f'policy {policy} has {int(n) - 1} block actions, scenario '
                         f'{scenario.name} has {len(scenario.blocks)} blocks: retrain it '
                         '(warm_start_steps > 0 without policy_path) for this horizon')


__all__ = ['CyclePlan', 'EpisodeResult', 'EpisodeRunner', 'RolloutResult', 'plan_cycle',
           'policy_fingerprint', 'rollout', 'schedule_of', 'shipped_policy']
