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
"""MaskablePPO training of the scheduling policy (paper, DRL-Based Scheduling Architecture).

Profiles live in config/training.yaml: ``paper`` (24 environments, 6,144 steps per
update, policy 128-128, value 256-256-128, 10^7 steps) and ``small`` (sized for a
2-core machine). Training writes, under ``out``:

* ``model.zip`` (the final policy) and ``training.json`` (what was trained, how fast);
* ``checkpoints/model_<steps>_steps.zip`` every ``checkpoint_every`` steps (resume picks
  the newest);
* ``logs/progress.csv`` (and TensorBoard events when tensorboard is installed),
  ``monitor.csv`` (one row per episode).

Speed notes (sb3-contrib's issue tracker): the masked categorical's argument
validation is a large share of step time, so it is switched off here; small MLPs
run fastest with one torch thread; environments run several to a worker process
(`GroupedSubprocVecEnv`, carruthers_ros/drl/vec_env.py), which also answers ``action_masks``
from the masks its workers sent with the step instead of one more round trip per environment.
The callbacks (episode summaries in the log, torch threads, the critic's warm-up) are in
carruthers_ros/drl/callbacks.py.
"""

from __future__ import annotations

import json
import os
import re
import sys
import zipfile
import time
from dataclasses import asdict, dataclass, field
from functools import partial
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Union

import torch
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, CheckpointCallback
from stable_baselines3.common.logger import configure
from stable_baselines3.common.utils import set_random_seed
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecMonitor, VecNormalize

# Re-exported: the callbacks were defined here.
from carruthers_ros.drl.callbacks import (CriticWarmupCallback,  # noqa: F401
                                          EpisodeSummaryCallback, ThreadsCallback)
from carruthers_ros.drl.env import (ENV_ID, ScheduleEnv, deep_merge, env_config,
                                    load_training_config, prepared_problem, register_problem,
                                    shared_cost, shared_problem)
from carruthers_ros.drl.process import use_policy_settings
from carruthers_ros.drl.slots import (SLOT_ENV_ID, MissionDraws, SlotScheduleEnv, draws_of,
                                      prepare_draws, without_draws)
# Re-exported: the vec env and its start method were defined here.
from carruthers_ros.drl.vec_env import (MASK_METHOD, GroupedSubprocVecEnv,  # noqa: F401
                                        default_start_method)
from carruthers_ros.model.digests import sha256_file
from carruthers_ros.model.paths import find_data_file


# --------------------------------------------------------------------- problem spec

@dataclass(frozen=True)
class ProblemSpec:
    """Which scenario to plan: a named horizon or explicit UTC bounds."""

    horizon: Optional[str] = None
    start_utc: Optional[str] = None
    end_utc: Optional[str] = None
    max_stars: Optional[int] = None
    prepared: Optional[str] = None     # a register_problem() key: a scenario built elsewhere
    # The prepared scenario itself, so that a spawned or forkserver worker (which has
    # no registry entry) can register it too; not part of the spec's identity.
    scenario: Any = field(default=None, compare=False, hash=False, repr=False)

    def problem(self):
        """(scenario, tables), shared within the process."""
        if self.prepared:
            try:
                return prepared_problem(self.prepared)
            except ValueError:
                if self.scenario is None:
                    raise
                register_problem(self.scenario)
                return prepared_problem(self.prepared)
        return shared_problem(self.horizon, self.start_utc, self.end_utc, self.max_stars)

    @classmethod
    def of(cls, scenario, tables=None) -> 'ProblemSpec':
        """Return a spec for an already built scenario (registered in this process)."""
        return cls(prepared=register_problem(scenario, tables), scenario=scenario)

    def as_dict(self) -> Dict[str, Any]:
        """Return the spec's identity (what training.json records)."""
        return {'horizon': self.horizon, 'start_utc': self.start_utc, 'end_utc': self.end_utc,
                'max_stars': self.max_stars, 'prepared': self.prepared}


def make_env(spec: ProblemSpec, env_overrides: Optional[Mapping[str, Any]] = None,
             cost: Any = None, cost_seed: int = 0) -> ScheduleEnv:
    """One ScheduleEnv on the process's shared scenario, tables and cost.

    Env settings with a ``slots`` mapping give the candidate-independent
    `carruthers_ros.drl.slots.SlotScheduleEnv` (one policy for any horizon) instead.
    """
    scenario, tables = spec.problem()
    if (env_overrides or {}).get('slots') is not None:
        return SlotScheduleEnv(scenario=scenario, tables=tables, cost=cost,
                               config=env_overrides, cost_seed=cost_seed)
    return ScheduleEnv(scenario=scenario, tables=tables, cost=cost, config=env_overrides,
                       cost_seed=cost_seed)


def env_id(env_overrides: Optional[Mapping[str, Any]] = None) -> str:
    """Return the registered id of the env `make_env` builds for these env settings."""
    return SLOT_ENV_ID if (env_overrides or {}).get('slots') is not None else ENV_ID


def profile_config(profile: str, path: Union[str, Path, None] = None,
                   overrides: Optional[Mapping[str, Any]] = None) -> Dict[str, Any]:
    """One training profile of config/training.yaml, with ``overrides`` merged in."""
    profiles = load_training_config(path)['profiles']
    if profile not in profiles:
        raise ValueError(f'unknown training profile {profile!r} (known: {", ".join(profiles)})')
    return deep_merge(profiles[profile], overrides)


def resolve_workers(value: Any, n_envs: int) -> int:
    """'auto' -> one worker process per core (at most n_envs); 0 -> in-process envs."""
    if value in (None, 'auto'):
        return max(1, min(n_envs, os.cpu_count() or 1))
    n = int(value)
    if n < 0:
        raise ValueError(f'n_workers must be >= 0 or auto, got {value!r}')
    return min(n, n_envs)


def make_vec_env(spec: ProblemSpec, n_envs: int, n_workers: Any = 'auto', seed: int = 0,
                 env_overrides: Optional[Mapping[str, Any]] = None, cost: Any = None,
                 cost_seed: int = 0) -> VecEnv:
    """``n_envs`` ScheduleEnvs, in-process (n_workers 0) or grouped in worker processes."""
    spec.problem()                                  # build before forking: shared pages
    if cost is None:
        for s in [cost_seed] + list(env_config(env_overrides).cost_seeds):
            shared_cost(spec.problem()[0], s)
    fns = [partial(make_env, spec, env_overrides, cost, cost_seed) for _ in range(n_envs)]
    workers = resolve_workers(n_workers, n_envs)
    draws = draws_of(env_overrides)
    if draws and workers > 0 and default_start_method() == 'fork':
        # The slot env's drawn horizons too: forked workers share them.
        prepare_draws(MissionDraws.from_mapping(draws), [cost_seed] if cost is None else [])
    vec: VecEnv = DummyVecEnv(fns) if workers == 0 else GroupedSubprocVecEnv(fns, workers)
    vec.seed(seed)
    return vec


# --------------------------------------------------------------------------- training

@dataclass
class TrainResult:
    """What a training run produced."""

    model_path: str
    timesteps: int
    new_timesteps: int
    wall_s: float
    steps_per_s: float
    profile: str
    resumed_from: Optional[str]


def _intact_zip(path: Path) -> bool:
    """Check for a checkpoint written to the end.

    A kill while SB3 writes one leaves a torn zip.
    """
    try:
        with zipfile.ZipFile(path) as z:
            return z.testzip() is None
    except (OSError, zipfile.BadZipFile, EOFError, ValueError):
        return False


def latest_checkpoint(out: Union[str, Path], intact_only: bool = False) -> Optional[Path]:
    """Return the newest ``checkpoints/model_<n>_steps.zip`` under ``out``, or None.

    With ``intact_only`` a torn or damaged checkpoint is skipped (with a warning on
    stderr) in favour of the previous one.
    """
    folder = Path(out) / 'checkpoints'
    found = []
    for p in folder.glob('model_*_steps.zip'):
        m = re.fullmatch(r'model_(\d+)_steps\.zip', p.name)
        if m:
            found.append((int(m.group(1)), p))
    for _, p in sorted(found, reverse=True):
        if not intact_only or _intact_zip(p):
            return p
        print(f'training: checkpoint {p} is damaged (torn write?); resuming from an earlier one',
              file=sys.stderr, flush=True)
    return None


def _resume_source(out: Path):
    """Return (model, VecNormalize stats or None) to resume from.

    The newer of model.zip and the newest checkpoint (model.zip is written when a run ends or is
    interrupted).
    """
    ckpt = latest_checkpoint(out, intact_only=True)
    ckpt_steps = int(re.findall(r'\d+', ckpt.name)[0]) if ckpt else -1
    final, final_steps = out / 'model.zip', -1
    meta = out / 'training.json'
    if final.exists() and not _intact_zip(final):
        print(f'training: {final} is damaged; resuming from the newest intact checkpoint',
              file=sys.stderr, flush=True)
    elif final.exists():
        try:
            final_steps = int(json.loads(meta.read_text())['result']['timesteps'])
        except (OSError, ValueError, KeyError, TypeError):
            final_steps = 0 if ckpt is None else -1
    if final_steps > ckpt_steps or (ckpt is None and final_steps >= 0):
        norm = out / 'vecnormalize.pkl'
        return final, (norm if norm.exists() else None)
    if ckpt is None:
        damaged = sorted((out / 'checkpoints').glob('model_*_steps.zip'))
        if final.exists():
            damaged.append(final)
        if damaged:
            raise ValueError(f'cannot resume in {out}: every saved model is damaged '
                             f'({", ".join(p.name for p in damaged)}); move them away to '
                             'start afresh')
        return None, None
    norm = ckpt.with_name(f'model_vecnormalize_{ckpt_steps}_steps.pkl')
    return ckpt, (norm if norm.exists() else None)


def _sha256_of(relative: Union[str, Path]) -> str:
    """SHA-256 of a config file, absolute or found among the package's data files."""
    try:
        path = Path(relative) if Path(relative).is_absolute() else find_data_file(str(relative))
    except FileNotFoundError:
        return ''
    return sha256_file(path)


def _git_commit() -> str:
    """Return the source checkout's commit, if this runs from one (provenance of a policy)."""
    import subprocess
    try:
        out = subprocess.run(['git', 'rev-parse', 'HEAD'], capture_output=True, text=True,
                             cwd=Path(__file__).resolve().parents[2], timeout=5)
        return out.stdout.strip() if out.returncode == 0 else ''
    except (OSError, subprocess.SubprocessError):
        return ''


def _segment(out: Path) -> int:
    """How many training segments already wrote logs in ``out`` (resumes append, not overwrite)."""
    return sum(1 for p in out.glob('logs*') if p.is_dir())


def log_formats() -> List[str]:
    formats = ['stdout', 'csv']
    try:
        import tensorboard  # noqa: F401
        formats.append('tensorboard')
    except ImportError:
        pass
    return formats


def _segments_before(out: Path, source: Optional[Path]) -> List[Dict[str, Any]]:
    """Return the segments training.json in ``out`` recorded, when this run resumes it.

    A training.json from before segments were recorded gives its one (last) segment.
    """
    path = out / 'training.json'
    if source is None or not path.exists():
        return []
    try:
        old = json.loads(path.read_text())
    except (OSError, ValueError):
        return []
    if isinstance(old.get('segments'), list):
        return list(old['segments'])
    result = old.get('result') or {}
    done = int(result.get('timesteps') or 0)
    return [{'argv': list(old.get('argv') or []),
             'timesteps_from': done - int(result.get('new_timesteps') or 0),
             'timesteps_to': done, 'wall_s': result.get('wall_s'),
             'env_overrides': old.get('env_overrides'),
             'resumed_from': result.get('resumed_from'), 'commit': old.get('commit')}]


def train(spec: ProblemSpec = ProblemSpec(), *, profile: str = 'small',
          out: Union[str, Path] = 'runs/drl', total_timesteps: Optional[int] = None,
          seed: int = 0, resume: bool = False, masking: bool = True,
          env_overrides: Optional[Mapping[str, Any]] = None,
          profile_overrides: Optional[Mapping[str, Any]] = None,
          cost: Any = None, cost_seed: int = 0, progress_bar: bool = True,
          verbose: int = 1, config_path: Union[str, Path, None] = None,
          init_model: Union[str, Path, None] = None, critic_warmup: int = 0,
          callback: Optional[BaseCallback] = None) -> TrainResult:
    """Train (or resume) a MaskablePPO policy on ``spec`` with a profile of config/training.yaml.

    :param spec: the scenario to plan.
    :param profile: 'paper', 'small' or 'smoke' (or any profile of the config).
    :param out: run folder (model, checkpoints, logs).
    :param total_timesteps: overrides the profile's total (counted from 0 on resume too).
    :param seed: seeds torch, numpy, the policy and environment k (seed + k).
    :param resume: continue from the newest checkpoint (or model.zip) in ``out``.
    :param masking: False trains plain PPO on the unmasked environment (the ablation).
    :param env_overrides: overrides of the config's ``env`` section (on top of the
        profile's own ``env`` overrides, if it has any).
    :param profile_overrides: overrides of the profile (e.g. ``{'n_envs': 4}``).
    :param cost: a ScienceCost (None: the mission's; False: no J' rewards).
    :param progress_bar: SB3's tqdm/rich progress bar.
    :param init_model: start from this policy's weights (warm start: a replanning cycle
        after a blackout change); ``total_timesteps`` more steps are trained.
    :param critic_warmup: the first this many updates train the value head only (the
        policy frozen): for a warm start whose value head is untrained (imitation).
    :param callback: one more SB3 callback (e.g. progress reporting).
    :return: where the model is and how fast training went.
    """
    from sb3_contrib import MaskablePPO
    from stable_baselines3 import PPO

    cfg = profile_config(profile, config_path, profile_overrides)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    total = int(total_timesteps if total_timesteps is not None else cfg['total_timesteps'])
    n_envs = int(cfg['n_envs'])
    threads = int(cfg.get('torch_threads', 1))
    torch.set_num_threads(threads)
    use_policy_settings()
    set_random_seed(seed)
    env_over = deep_merge(deep_merge(cfg.get('env') or {}, env_overrides),
                          {'masking': bool(masking)})

    vec = make_vec_env(spec, n_envs, cfg.get('n_workers', 'auto'), seed, env_over, cost,
                       cost_seed)
    segment = _segment(out)                        # 0 for a fresh run, k for the k-th resume
    suffix = f'_{segment}' if segment else ''
    # SB3 names a monitor file '<name>.monitor.csv': a resumed segment writes its own.
    monitor = 'monitor.csv' if not segment else f'resume{segment}.monitor.csv'
    vec = VecMonitor(vec, filename=str(out / monitor))
    ppo_kwargs = dict(cfg.get('ppo') or {})
    algo = MaskablePPO if masking else PPO
    resumed_from = None
    norm_path = out / 'vecnormalize.pkl'
    source, source_norm = _resume_source(out) if resume else (None, None)
    if cfg.get('normalize_reward'):
        if source_norm is not None:
            vec = VecNormalize.load(str(source_norm), vec)
        else:
            vec = VecNormalize(vec, norm_obs=False, norm_reward=True,
                               gamma=float(ppo_kwargs.get('gamma', 0.99)))
    if source is None and init_model is not None:
        model = algo.load(str(init_model), env=vec, device='cpu')
        model.num_timesteps = 0                    # a fresh count: `total` more steps
        resumed_from = str(init_model)
    elif source is not None:
        try:
            model = algo.load(str(source), env=vec, device='cpu')
        except Exception as exc:        # an intact zip with unusable contents
            vec.close()
            raise ValueError(f'cannot resume from {source}: {exc}') from exc
        resumed_from = str(source)
    else:
        model = algo('MlpPolicy', vec, seed=seed, device='cpu', verbose=verbose, **ppo_kwargs)
    model.set_logger(configure(str(out / f'logs{suffix}'),
                               log_formats() if verbose else ['csv']))

    callbacks: List[BaseCallback] = [EpisodeSummaryCallback()]
    if critic_warmup > 0:
        callbacks.append(CriticWarmupCallback(critic_warmup))
    if callback is not None:
        callbacks.append(callback)
    update_threads = int(cfg.get('update_threads', threads))
    if update_threads != threads:
        callbacks.append(ThreadsCallback(threads, update_threads))
    every = int(cfg.get('checkpoint_every') or 0)
    if every > 0:
        callbacks.append(CheckpointCallback(max(1, every // n_envs), str(out / 'checkpoints'),
                                            name_prefix='model',
                                            save_vecnormalize=bool(cfg.get('normalize_reward'))))
    before = int(model.num_timesteps)
    remaining = max(0, total - before)
    started = time.perf_counter()
    try:
        if remaining:
            model.learn(remaining, callback=CallbackList(callbacks),
                        reset_num_timesteps=source is None, progress_bar=progress_bar)
    finally:
        # Also on an interrupt: model, stats and training.json let --resume go on from here.
        wall = time.perf_counter() - started
        model_path = out / 'model.zip'
        model.save(str(model_path))
        if isinstance(vec, VecNormalize):
            vec.save(str(norm_path))
        vec.close()
        new = int(model.num_timesteps) - before
        result = TrainResult(str(model_path), int(model.num_timesteps), new, wall,
                             new / wall if wall > 0 else 0.0, profile, resumed_from)
        scenario = spec.problem()[0]
        # Every segment of a run (a resume is one more), each with its own command and env
        # settings: a policy trained in phases, each with its own lever file, says so.
        this_segment = {'argv': list(sys.argv), 'timesteps_from': before,
                        'timesteps_to': int(model.num_timesteps), 'wall_s': wall,
                        'env_overrides': env_config(env_over).to_mapping(),
                        'resumed_from': resumed_from,
                        'commit': _git_commit()}
        meta = {'result': asdict(result), 'spec': spec.as_dict(), 'scenario': scenario.name,
                'segments': _segments_before(out, source) + [this_segment],
                'fingerprint': scenario.fingerprint(), 'seed': seed, 'masking': masking,
                # The whole effective env section, so a rollout rebuilds this exact env
                # even if config/training.yaml changes later.
                # A rollout or warm start plans its own horizon: not the training's draws.
                'profile_config': cfg,
                'env_overrides': without_draws(env_config(env_over).to_mapping()),
                'draws': draws_of(env_over),
                'env_id': env_id(env_over), 'algorithm': algo.__name__, 'argv': list(sys.argv),
                'training_config_sha256': _sha256_of(config_path or 'config/training.yaml'),
                'commit': _git_commit()}
        (out / 'training.json').write_text(json.dumps(meta, indent=1, default=str))
    return result


__all__ = ['CriticWarmupCallback', 'EpisodeSummaryCallback', 'GroupedSubprocVecEnv',
           'ProblemSpec', 'TrainResult', 'env_id', 'latest_checkpoint', 'make_env', 'make_vec_env',
           'profile_config', 'resolve_workers', 'train']
