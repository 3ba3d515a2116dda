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

With a Ray address (the scheduler node's ``ray_address`` parameter, or ``--ray-address``)
the episodes are spread over that cluster's workers instead, in as many tasks as it has
CPUs, the policy sent to them through Ray's object store; a cluster that does not answer
leaves the rollout here, on local workers, and says so (``RolloutResult.notes``).
"""

from __future__ import annotations

import io
import math
import multiprocessing as mp
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, List, Mapping, Optional, Tuple

import numpy as np
import torch

from carruthers_ros.drl.cluster import ClusterUnreachable, connect, disconnect
from carruthers_ros.drl.env import observations_of, shared_cost
from carruthers_ros.drl.process import use_policy_settings
from carruthers_ros.drl.training import ProblemSpec, default_start_method, make_env
from carruthers_ros.model.builder import DroppedBlock, KeptPlan
from carruthers_ros.model.schedule import schedule_of
from carruthers_ros.model.validator import validate_readings
from carruthers_ros.planners.result import PlanResult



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
    # A replan: the kept blocks the episode could not keep, each with its reason.
    dropped: List[DroppedBlock] = field(default_factory=list)


@dataclass
class RolloutResult:
    """All episodes of a rollout and the best feasible one."""

    episodes: List[EpisodeResult]
    best: Optional[EpisodeResult]
    wall_s: float
    workers: int
    where: str = 'this machine'
    notes: List[str] = field(default_factory=list)

    @property
    def feasible_rate(self) -> float:
        return sum(e.feasible for e in self.episodes) / max(1, len(self.episodes))

    def chosen(self) -> EpisodeResult:
        """Return the plan: the best feasible episode, else the least bad.

        Least bad: fewest violations, then J.
        """
        return self.best or min(self.episodes, key=lambda e: (e.violations, e.cost))

    def plan_result(self, scenario, method: str = 'DRL') -> PlanResult:
        """Return the chosen episode as the result type every planner returns.

        It is validated again.
        """
        chosen = self.chosen()
        schedule = schedule_of(scenario, chosen.placements)
        return PlanResult(method=method, schedule=schedule, placements=chosen.placements,
                          report=validate_readings(schedule, scenario.rules), cost=chosen.cost,
                          wall_s=self.wall_s, variant=chosen.episode,
                          notes=[f'best of {len(self.episodes)} rollouts, episode '
                                 f'{chosen.episode} (seed {chosen.seed})'])

    def summary(self) -> str:
        costs = [e.cost for e in self.episodes if e.feasible]
        failed: Dict[str, int] = {}
        for e in self.episodes:
            for c in e.constraints:
                failed[c] = failed.get(c, 0) + 1
        line = (f'{len(self.episodes)} episodes on {self.workers} worker(s) '
                f'({self.where}) in '
                f'{self.wall_s:.1f} s: {sum(e.feasible for e in self.episodes)} feasible '
                f'({100 * self.feasible_rate:.0f} %)')
        if costs:
            line += (f'; J best {min(costs):.3f}, median {float(np.median(costs)):.3f}, '
                     f'worst {max(costs):.3f}')
        if failed:
            line += '; infeasible by: ' + ', '.join(f'{k} x{v}' for k, v in sorted(failed.items()))
        return line


# ------------------------------------------------------------------- episode runner

def star_choice_reweighted(probs: torch.Tensor, star_actions: np.ndarray, gains: np.ndarray,
                           beta: float) -> torch.Tensor:
    """Re-weight the star choice of the policy's action probabilities by ``gains``.

    The probability of observing some star now stays the policy's; it is shared among the
    star actions as p_k * gains_k ** beta (normalised). Masked actions (p = 0) stay masked,
    the other actions are untouched. Returns a float64 copy.
    """
    out = probs.detach().double().clone()
    stars = torch.as_tensor(np.asarray(star_actions), dtype=torch.long)
    p_star = out[stars]
    total = float(p_star.sum())
    if total <= 0.0 or beta == 0.0:
        return out
    gain = torch.as_tensor(np.maximum(np.asarray(gains, dtype=np.float64), 1e-300))
    # In log space: the drops span many decades and beta may be large.
    logw = torch.log(p_star.clamp_min(1e-300)) + float(beta) * torch.log(gain)
    logw[p_star <= 0.0] = -math.inf
    out[stars] = total * torch.softmax(logw, dim=0)
    return out


def _checked_gain_prior(beta) -> float:
    """``beta`` as a float, or ValueError unless it is finite and >= 0."""
    value = float(beta)
    if not (math.isfinite(value) and value >= 0.0):
        raise ValueError(f'gain_prior={beta!r} (a finite number >= 0)')
    return value


class EpisodeRunner:
    """A loaded policy and one environment: runs, validates and scores episodes.

    :param spec: the scenario.
    :param model_path: a MaskablePPO (or, with ``masking=False``, PPO) zip, or its bytes.
    :param env_overrides: the ``env`` config the policy was trained with.
    :param cost: the ScienceCost scoring J (None: the mission's, seeded ``cost_seed``).
    :param gain_prior: 0 (the paper's rollout): sample the policy as it is. beta > 0: the
        policy's probability of observing some star now is kept, and shared among the star
        blocks as p_k * g_k ** beta, g_k each block's drop in the A-criterion now (the
        greedy A-optimal ranking, `SchedulingEnv.star_gains`): the policy decides when,
        the prior re-weights which star.
    """

    def __init__(self, spec: ProblemSpec, model_path: str,
                 env_overrides: Optional[Mapping[str, Any]] = None, cost: Any = None,
                 cost_seed: int = 0, masking: bool = True, gain_prior: float = 0.0):
        from sb3_contrib import MaskablePPO
        from stable_baselines3 import PPO
        use_policy_settings()
        self.spec = spec
        self.scenario, _ = spec.problem()
        self.cost = cost if cost is not None else shared_cost(self.scenario, cost_seed)
        over = dict(env_overrides or {})
        over['masking'] = bool(masking)
        self.env = make_env(spec, over, self.cost, cost_seed)
        self.masking = masking
        source = io.BytesIO(model_path) if isinstance(model_path, bytes) else model_path
        self.model = (MaskablePPO if masking else PPO).load(source, device='cpu')
        self.gain_prior = _checked_gain_prior(gain_prior)
        if self.gain_prior and not masking:
            raise ValueError('gain_prior needs the masked policy (MaskablePPO)')
        if self.gain_prior and (over.get('slots') is not None):
            raise ValueError('gain_prior applies to a policy acting on a block library: the '
                             'slot env ranks its candidates by the A-criterion drop itself')
        if self.gain_prior:
            self.env.unwrapped.enable_star_gains()

    def _act(self, obs, deterministic: bool) -> int:
        """Return the policy's action, its star choice re-weighted by the A-criterion drops."""
        env = self.env.unwrapped
        mask = env.action_masks()
        policy = self.model.policy
        with torch.no_grad():
            obs_t, _ = policy.obs_to_tensor(obs)
            probs = policy.get_distribution(obs_t, action_masks=mask).distribution.probs[0]
        probs = star_choice_reweighted(probs, env.star_blocks, env.star_gains(),
                                       self.gain_prior)
        if deterministic:
            return int(torch.argmax(probs))
        return int(torch.multinomial(probs / probs.sum(), 1))

    def run(self, episode: int, seed: int, deterministic: bool = False,
            kept: Optional[KeptPlan] = None) -> EpisodeResult:
        """One episode (from ``kept``'s approved blocks when it is a replan)."""
        started = time.perf_counter()
        env, model = self.env, self.model
        torch.manual_seed(seed)
        obs, info = env.reset(seed=seed, options={'kept_plan': kept} if kept else None)
        # A replan whose kept blocks leave nothing to decide ends at reset: it is a finished
        # episode (its schedule is the kept blocks), never stepped.
        done = bool(info.get('terminated'))
        total = float(info.get('episode_return', 0.0)) if done else 0.0
        while not done:
            if self.gain_prior:
                action = self._act(obs, deterministic)
            elif self.masking:
                # predict() masks only when handed the masks (sb3-contrib pitfall).
                action, _ = model.predict(obs, action_masks=env.action_masks(),
                                          deterministic=deterministic)
            else:
                action, _ = model.predict(obs, deterministic=deterministic)
            obs, reward, terminated, truncated, info = env.step(int(action))
            total += reward
            done = terminated or truncated
        schedule = env.schedule()
        report = validate_readings(schedule, self.scenario.rules)
        cost = float(self.cost.J(observations_of(self.cost, schedule.images,
                                                 self.scenario.instrument)))
        summary = dict(info.get('episode_summary', {}))
        return EpisodeResult(episode, seed, report.ok, cost, report.constraints,
                             len(report.violations), env.placements(), total,
                             int(summary.get('decisions', 0)), time.perf_counter() - started,
                             summary, report.passed, list(env.unwrapped.builder.dropped))


_RUNNER: Optional[EpisodeRunner] = None


def _init_worker(args) -> None:
    global _RUNNER
    torch.set_num_threads(1)
    _RUNNER = EpisodeRunner(*args)


def _run_one(job: Tuple[int, int, bool, Optional[KeptPlan]]) -> EpisodeResult:
    return _RUNNER.run(*job)


def run_episodes(args, jobs) -> List[EpisodeResult]:
    """Run a share of a rollout's episodes in one process (a Ray task on a cluster's worker)."""
    torch.set_num_threads(1)
    runner = EpisodeRunner(*args)
    return [runner.run(*job) for job in jobs]


def _on_ray(args, jobs, connection, done: Callable[[EpisodeResult], None]) -> int:
    """Run the episodes as Ray tasks, one per cluster CPU at most; ``done`` as each share ends."""
    import ray
    n_tasks = max(1, min(len(jobs), int(connection.cpus) or 1))
    shares = [jobs[i::n_tasks] for i in range(n_tasks)]     # seeds interleaved over tasks
    spec, model_path = args[0], args[1]
    # The policy travels in the object store: a worker node need not see this file system.
    shipped = ray.put((spec, Path(model_path).read_bytes()) + tuple(args[2:]))
    task = ray.remote(run_episodes)
    pending = [task.options(name=f'rollout:{k}', num_cpus=1, max_retries=3).remote(shipped,
                                                                                   share)
               for k, share in enumerate(shares)]
    while pending:
        ready, pending = ray.wait(pending, num_returns=1)
        for result in ray.get(ready[0]):
            done(result)
    return n_tasks


def _try_cluster(address: str, args, jobs, results: List[EpisodeResult], bar,
                 note: Callable[[str], None]):
    """(tasks, where) after running the episodes on the cluster, or False (then run them here)."""
    try:
        connection = connect(address)
    except ClusterUnreachable as exc:
        note(f'{exc}; rolling out locally instead')
        return False
    import ray
    try:
        def done(result: EpisodeResult) -> None:
            results.append(result)
            bar(result)
        return _on_ray(args, jobs, connection, done), connection.where
    except ray.exceptions.RayError as exc:       # the cluster failed under us: start again here
        note(f'Ray cluster {address} failed during the rollout ({type(exc).__name__}: '
             f'{str(exc).strip().splitlines()[0] if str(exc).strip() else ""}); '
             'rolling out locally instead')
        results.clear()
        return False
    finally:
        disconnect(connection)


def rollout(spec: ProblemSpec, model_path: str, episodes: int = 50, workers: Any = 'auto',
            seed: int = 1000, deterministic: bool = False,
            env_overrides: Optional[Mapping[str, Any]] = None, cost: Any = None,
            cost_seed: int = 0, masking: bool = True, progress: bool = True,
            start_method: Optional[str] = None,
            on_episode: Optional[Callable[[EpisodeResult, int, int], None]] = None,
            kept: Optional[KeptPlan] = None, ray_address: str = '',
            on_note: Optional[Callable[[str], None]] = None,
            gain_prior: float = 0.0) -> RolloutResult:
    """Run ``episodes`` episodes of the policy and keep the best feasible schedule.

    :param workers: processes ('auto': one per core; 1: in this process).
    :param seed: episode k uses ``seed + k``.
    :param deterministic: take the policy's most likely action (the paper samples).
    :param progress: a tqdm bar over the episodes.
    :param start_method: multiprocessing start method (default 'fork' where available: the
        workers share the scenario tables built here).
    :param on_episode: called as each episode finishes: (result, done so far, total).
    :param kept: a replan: every episode starts from these approved blocks (the policy fills
        only the time they leave free).
    :param ray_address: a Ray cluster ('host:port'): the episodes run there ('': here).
        One that does not answer: the rollout runs here and ``on_note`` is told why.
    :param on_note: where a note on where the rollout ran goes (default: stderr).
    :param gain_prior: beta of `EpisodeRunner`'s A-criterion prior on the star choice (0:
        none, the paper's rollout).
    :return: every episode and the best feasible one (None if none is feasible).
    """
    started = time.perf_counter()
    n = int(episodes)
    # Here, not only in the runner: a worker's initializer that raises hangs its pool.
    _checked_gain_prior(gain_prior)
    if workers in (None, 'auto'):
        workers = os.cpu_count() or 1
    workers = max(1, min(int(workers), n))
    scenario, _ = spec.problem()                    # built before forking: shared pages
    if cost is None:
        shared_cost(scenario, cost_seed)
    jobs = [(k, seed + k, deterministic, kept) for k in range(n)]
    args = (spec, str(model_path), env_overrides, cost, cost_seed, masking, gain_prior)
    tick = _progress(n, progress)

    def bar(result: Optional[EpisodeResult]) -> None:
        tick(result)
        if result is not None and on_episode is not None:
            on_episode(result, len(results), n)

    results: List[EpisodeResult] = []
    notes: List[str] = []
    where = 'this machine'

    def note(text: str) -> None:
        notes.append(text)
        if on_note is not None:
            on_note(text)
        else:
            print(f'rollout: {text}', file=sys.stderr, flush=True)

    on_cluster = False
    if ray_address:
        on_cluster = _try_cluster(ray_address, args, jobs, results, bar, note)
        if on_cluster:
            workers, where = on_cluster
    if not on_cluster and start_method is None and workers > 1:
        if default_start_method() != 'fork':
            # A process that already runs other threads cannot fork safely, and a fresh
            # interpreter per worker costs more than these episodes: run them here.
            workers = 1
    if on_cluster:
        pass
    elif workers == 1:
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
    return RolloutResult(results, best, time.perf_counter() - started, workers, where, notes)


def _progress(total: int, enabled: bool):
    """Return a callback advancing a tqdm bar (feasible count and best J in its postfix)."""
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


__all__ = ['EpisodeResult', 'EpisodeRunner', 'RolloutResult', 'rollout', 'star_choice_reweighted']
