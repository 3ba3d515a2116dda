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
"""Training sweeps on Ray: training seeds x env/reward variants x budgets (docs/scale.md).

A sweep is a YAML file (config/sweeps/): a grid whose every point is a *run*, one
training of `train` with that seed, env overrides and total timesteps, then a Monte
Carlo rollout of the trained policy and its held-out score (the episode with the
lowest mean J on the selection noise seeds among the feasible ones, scored on the
disjoint reporting seeds, as bench/star_tradeoff.py does). Each run's training is one
Ray task and its scoring another that waits for it, placed wherever the cluster has
the CPUs the config asks for. Every run writes under ``<storage>/<run key>/``:

* what `train` writes (model.zip, checkpoints/, logs, training.json);
* ``status.json``: the run's state, node, process and attempt (written as it changes);
* ``result.json``: the run's result, written last: a run with one is done, and a sweep
  started again skips it.

A worker that dies mid-task (killed, out of memory, its node lost) is retried by Ray
(``max_retries``); the retried training resumes from the run's newest checkpoint. An
``OSError`` inside a task (a storage hiccup) is retried the same way; any other
exception fails that run, and the rest of the sweep goes on.

`run_trainings` runs a plain list of trainings (`TrainJob`: `train`'s arguments and the
run folder, e.g. bench/results.py's page trainings) the same way: one Ray task each, the
same retries and status.json, a line per job as it starts and ends.
"""

from __future__ import annotations

import copy
import json
import os
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import yaml

from carruthers_ros.drl.cluster import Connection, connect, disconnect
from carruthers_ros.drl.env import EnvConfigError, env_config, shared_cost
from carruthers_ros.drl.rollout import rollout
from carruthers_ros.drl.training import ProblemSpec, profile_config, resolve_workers, train
from carruthers_ros.model.schedule import schedule_of

RESULT = 'result.json'
STATUS = 'status.json'
TOP_KEYS = {'name', 'storage', 'problem', 'profile', 'profile_overrides', 'seeds', 'budgets',
            'variants', 'jprime', 'rollout', 'scoring', 'resources', 'max_retries'}
PROBLEM_KEYS = {'horizon', 'start_utc', 'end_utc', 'max_stars'}


class SweepConfigError(ValueError):
    """A sweep YAML that cannot be run, with the reason."""


# --------------------------------------------------------------------------- config

@dataclass(frozen=True)
class Variant:
    """A named set of overrides of config/training.yaml's ``env`` section (rewards too)."""

    name: str
    env_overrides: Dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class SweepRun:
    """One point of the grid: a training seed, a variant and a budget."""

    key: str
    seed: int
    variant: str
    budget: int
    env_overrides: Dict[str, Any]

    def folder(self, storage: Union[str, Path]) -> Path:
        return Path(storage) / self.key


@dataclass(frozen=True)
class SweepConfig:
    """A sweep: the grid, the training profile, and how each trained policy is scored.

    :param name: the sweep's name (runs' keys do not depend on it).
    :param storage: the folder every run writes to; on a cluster, a path every node reaches.
    :param problem: the scenario every run trains and is scored on.
    :param profile: a profile of config/training.yaml.
    :param seeds: training seeds.
    :param budgets: total training timesteps.
    :param variants: env/reward overrides, one set per variant.
    :param profile_overrides: overrides of the profile (n_envs, checkpoint_every, ...).
    :param jprime: the paper's J' rewards during training (False: none, for fast tests).
    :param episodes: rollout episodes per trained policy.
    :param rollout_seed: episode k of every rollout uses rollout_seed + k.
    :param select_seeds: noise seeds that choose the rollout's episode.
    :param report_seeds: noise seeds of the held-out score (disjoint from select_seeds).
    :param num_cpus: Ray CPUs a training task asks for (its env worker processes + 1).
    :param max_retries: how often Ray retries a task whose worker died.
    :param source: the YAML file it was read from.
    """

    name: str
    storage: str
    problem: ProblemSpec
    profile: str
    seeds: Tuple[int, ...]
    budgets: Tuple[int, ...]
    variants: Tuple[Variant, ...]
    profile_overrides: Dict[str, Any] = field(default_factory=dict)
    jprime: bool = True
    episodes: int = 10
    rollout_seed: int = 1000
    select_seeds: Tuple[int, ...] = tuple(range(100, 110))
    report_seeds: Tuple[int, ...] = tuple(range(1, 41))
    num_cpus: float = 1.0
    max_retries: int = 3
    source: str = ''

    def runs(self) -> List[SweepRun]:
        """Every run of the grid, in a fixed order (variant, budget, seed)."""
        return [SweepRun(f'{v.name}_b{b}_s{s}', s, v.name, b, copy.deepcopy(v.env_overrides))
                for v in self.variants for b in self.budgets for s in self.seeds]

    def identity(self, run: SweepRun) -> Dict[str, Any]:
        """Return what makes a run's result valid.

        A stored result with another identity is stale.
        """
        return {'key': run.key, 'seed': run.seed, 'budget': run.budget,
                'env_overrides': run.env_overrides, 'profile': self.profile,
                'profile_overrides': self.profile_overrides, 'jprime': self.jprime,
                'problem': self.problem.as_dict(), 'episodes': self.episodes,
                'rollout_seed': self.rollout_seed, 'select_seeds': list(self.select_seeds),
                'report_seeds': list(self.report_seeds)}

    def with_storage(self, storage: Union[str, Path]) -> 'SweepConfig':
        fields_ = asdict_shallow(self)
        fields_['storage'] = str(Path(storage).expanduser().resolve())
        return SweepConfig(**fields_)


def asdict_shallow(config: SweepConfig) -> Dict[str, Any]:
    return {k: getattr(config, k) for k in config.__dataclass_fields__}


def _seeds(value: Any, what: str) -> Tuple[int, ...]:
    """[0, 1, 2], 3 or '0-2,5' as a tuple of non-negative integers."""
    if isinstance(value, int) and not isinstance(value, bool):
        value = [value]
    if isinstance(value, str):
        out: List[int] = []
        for part in filter(None, (p.strip() for p in value.split(','))):
            lo, dash, hi = part.partition('-')
            try:
                a, b = int(lo), int(hi if dash else lo)
            except ValueError:
                raise SweepConfigError(f'{what}: {part!r} is not a seed or a range a-b') from None
            if b < a:
                raise SweepConfigError(f'{what}: range {part!r} is empty')
            out += range(a, b + 1)
        value = out
    if not isinstance(value, list) or not value:
        raise SweepConfigError(f'{what}: expected a non-empty list of seeds (or "0-3")')
    if any(isinstance(v, bool) or not isinstance(v, int) or v < 0 for v in value):
        raise SweepConfigError(f'{what}: seeds must be non-negative integers, got {value}')
    if len(set(value)) != len(value):
        raise SweepConfigError(f'{what}: a seed is listed twice: {value}')
    return tuple(value)


def _variants(value: Any, where: Path) -> Tuple[Variant, ...]:
    if value is None:
        return (Variant('default'),)
    if not isinstance(value, dict) or not value:
        raise SweepConfigError('variants: expected a mapping of name -> env overrides '
                               '(or {file: path})')
    base = env_config()
    out = []
    for name, over in value.items():
        if not isinstance(name, str) or not name.replace('_', '').replace('-', '').isalnum():
            raise SweepConfigError(f'variants: name {name!r} must be letters, digits, _ or -')
        over = {} if over is None else over
        if not isinstance(over, dict):
            raise SweepConfigError(f'variants.{name}: expected a mapping of env overrides')
        if set(over) == {'file'}:
            path = Path(over['file'])
            if not path.is_absolute():
                path = (where.parent / path) if (where.parent / path).exists() else path
            try:
                over = yaml.safe_load(path.read_text(encoding='utf-8')) or {}
            except OSError as exc:
                raise SweepConfigError(f'variants.{name}: cannot read {path}: '
                                       f'{exc.strerror or exc}') from None
            if not isinstance(over, dict):
                raise SweepConfigError(f'variants.{name}: {path} is not a mapping')
        try:
            base.replace(over)               # every key a setting, every value in range
        except EnvConfigError as exc:
            raise SweepConfigError(f'variants.{name}: {exc}') from None
        out.append(Variant(name, over))
    return tuple(out)


def _int(value: Any, what: str, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise SweepConfigError(f'{what}: expected an integer >= {low}, got {value!r}')
    return value


def load_sweep(path: Union[str, Path]) -> SweepConfig:
    """Read and check a sweep YAML (config/sweeps/*.yaml); SweepConfigError says what is wrong."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text(encoding='utf-8'))
    except OSError as exc:
        raise SweepConfigError(f'{path}: {exc.strerror or exc}') from None
    except yaml.YAMLError as exc:
        raise SweepConfigError(f'{path}: not valid YAML ({exc})') from None
    try:
        return parse_sweep(data, path)
    except SweepConfigError as exc:
        raise SweepConfigError(f'{path}: {exc}') from None


def parse_sweep(data: Any, where: Union[str, Path] = 'sweep.yaml') -> SweepConfig:
    """Build a sweep from its parsed YAML (the ``sweep:`` mapping, or the mapping itself)."""
    where = Path(where)
    if isinstance(data, dict) and set(data) == {'sweep'}:
        data = data['sweep']
    if not isinstance(data, dict):
        raise SweepConfigError('expected a mapping (the sweep) at the top level')
    unknown = sorted(set(data) - TOP_KEYS)
    if unknown:
        raise SweepConfigError(f'unknown key(s) {", ".join(unknown)} (known: '
                               f'{", ".join(sorted(TOP_KEYS))})')
    for key in ('storage', 'seeds', 'budgets'):
        if key not in data:
            raise SweepConfigError(f'{key} is missing')
    problem = data.get('problem') or {'horizon': 'one_month'}
    if not isinstance(problem, dict) or set(problem) - PROBLEM_KEYS:
        raise SweepConfigError(f'problem: expected a mapping of {", ".join(sorted(PROBLEM_KEYS))}')
    profile = str(data.get('profile', 'small'))
    profile_over = data.get('profile_overrides') or {}
    if not isinstance(profile_over, dict):
        raise SweepConfigError('profile_overrides: expected a mapping')
    try:
        cfg = profile_config(profile, overrides=profile_over)
    except ValueError as exc:
        raise SweepConfigError(f'profile: {exc}') from None
    budgets = data['budgets']
    budgets = [budgets] if isinstance(budgets, int) and not isinstance(budgets, bool) else budgets
    if not isinstance(budgets, list) or not budgets:
        raise SweepConfigError('budgets: expected a non-empty list of total timesteps')
    budgets = tuple(_int(b, 'budgets', 1) for b in budgets)
    if len(set(budgets)) != len(budgets):
        raise SweepConfigError(f'budgets: a budget is listed twice: {list(budgets)}')
    roll = data.get('rollout') or {}
    score = data.get('scoring') or {}
    res = data.get('resources') or {}
    for what, section, keys in (('rollout', roll, {'episodes', 'seed'}),
                                ('scoring', score, {'select_seeds', 'report_seeds'}),
                                ('resources', res, {'num_cpus'})):
        if not isinstance(section, dict) or set(section) - keys:
            raise SweepConfigError(f'{what}: expected a mapping of {", ".join(sorted(keys))}')
    select = _seeds(score.get('select_seeds', '100-109'), 'scoring.select_seeds')
    report = _seeds(score.get('report_seeds', '1-40'), 'scoring.report_seeds')
    overlap = sorted(set(select) & set(report))
    if overlap:
        raise SweepConfigError(f'scoring: selection and reporting seeds overlap: {overlap}')
    workers = resolve_workers(cfg.get('n_workers', 'auto'), int(cfg['n_envs']))
    num_cpus = res.get('num_cpus', max(1, workers))
    if isinstance(num_cpus, bool) or not isinstance(num_cpus, (int, float)) or num_cpus <= 0:
        raise SweepConfigError(f'resources.num_cpus: expected a number > 0, got {num_cpus!r}')
    storage = data['storage']
    if not isinstance(storage, str) or not storage.strip():
        raise SweepConfigError('storage: expected a folder path')
    return SweepConfig(
        name=str(data.get('name') or where.stem), storage=storage,
        problem=ProblemSpec(**{k: problem.get(k) for k in PROBLEM_KEYS}),
        profile=profile, seeds=_seeds(data['seeds'], 'seeds'), budgets=budgets,
        variants=_variants(data.get('variants'), where), profile_overrides=profile_over,
        jprime=bool(data.get('jprime', True)),
        episodes=_int(roll.get('episodes', 10), 'rollout.episodes', 1),
        rollout_seed=_int(roll.get('seed', 1000), 'rollout.seed', 0),
        select_seeds=select, report_seeds=report, num_cpus=float(num_cpus),
        max_retries=_int(data.get('max_retries', 3), 'max_retries', 0), source=str(where))


# ----------------------------------------------------------------------- one run

@dataclass
class RunResult:
    """What one run of a sweep produced (result.json), or why it failed."""

    key: str
    seed: int
    variant: str
    budget: int
    state: str                       # done | failed
    timesteps: int = 0
    train_wall_s: float = 0.0
    steps_per_s: float = 0.0
    resumed_from: Optional[str] = None
    episodes: int = 0
    feasible_episodes: int = 0
    chosen_episode: Optional[int] = None
    select_J: Optional[float] = None
    held_out_J: Optional[float] = None
    held_out_J_all: List[float] = field(default_factory=list)
    stars: int = 0
    episode_J: List[float] = field(default_factory=list)     # J (noise seed 0) per episode
    episode_feasible: List[bool] = field(default_factory=list)
    rollout_wall_s: float = 0.0
    train_node: str = ''
    score_node: str = ''
    attempts: int = 0
    error: str = ''
    identity: Dict[str, Any] = field(default_factory=dict)


def _here() -> Tuple[str, int]:
    """(Ray node id or 'local', process id) of the code running now."""
    try:
        import ray
        if ray.is_initialized():
            return ray.get_runtime_context().get_node_id(), os.getpid()
    except ImportError:
        pass
    return 'local', os.getpid()


def _write_json(path: Path, data: Mapping[str, Any]) -> None:
    """Written whole or not at all (a kill mid-write leaves the previous version)."""
    tmp = path.with_name(f'.{path.name}.{os.getpid()}.tmp')
    tmp.write_text(json.dumps(data, indent=1, default=str))
    os.replace(tmp, path)


def read_status(folder: Path) -> Dict[str, Any]:
    try:
        return json.loads((folder / STATUS).read_text())
    except (OSError, ValueError):
        return {}


def _mark(folder: Path, state: str, phase: str, count_attempt: bool = False) -> Dict[str, Any]:
    status = read_status(folder)
    node, pid = _here()
    status.update({'state': state, 'phase': phase, 'node': node, 'pid': pid,
                   'time': time.time()})
    if count_attempt:
        status['attempts'] = int(status.get('attempts', 0)) + 1
    folder.mkdir(parents=True, exist_ok=True)
    _write_json(folder / STATUS, status)
    return status


def train_run(config: SweepConfig, run: SweepRun) -> Dict[str, Any]:
    """Train a run (a Ray task, or called directly): resumes from what ``out`` holds."""
    folder = run.folder(config.storage)
    status = _mark(folder, 'running', 'training', count_attempt=True)
    result = train(config.problem, profile=config.profile, out=folder,
                   total_timesteps=run.budget, seed=run.seed, resume=True,
                   env_overrides=run.env_overrides or None,
                   profile_overrides=config.profile_overrides or None,
                   cost=None if config.jprime else False, progress_bar=False, verbose=0)
    out = asdict(result)
    out.update(node=status['node'], attempts=status['attempts'])
    return out


def held_out(scenario, episodes, select_seeds: Sequence[int],
             report_seeds: Sequence[int]) -> Tuple[Optional[int], Optional[float], List[float]]:
    """(chosen episode index, its selection J, its J on each reporting seed).

    The chosen episode is the feasible one with the lowest mean J over ``select_seeds``;
    none when no episode is feasible.
    """
    best, best_j = None, float('inf')
    for k, e in enumerate(episodes):
        if not e.feasible:
            continue
        images = schedule_of(scenario, e.placements).images
        j = float(np.mean([c.J(c.observations_from_images(images))
                           for c in (shared_cost(scenario, s) for s in select_seeds)]))
        if j < best_j:
            best, best_j = k, j
    if best is None:
        return None, None, []
    images = schedule_of(scenario, episodes[best].placements).images
    report = [float(c.J(c.observations_from_images(images)))
              for c in (shared_cost(scenario, s) for s in report_seeds)]
    return best, best_j, report


def score_run(config: SweepConfig, run: SweepRun, trained: Mapping[str, Any]) -> Dict[str, Any]:
    """Score a run: its rollout and held-out score; writes result.json.

    A Ray task after `train_run`.
    """
    folder = run.folder(config.storage)
    status = _mark(folder, 'running', 'scoring')
    meta = json.loads((folder / 'training.json').read_text())
    scenario, _ = config.problem.problem()
    ro = rollout(config.problem, str(folder / 'model.zip'), config.episodes, workers=1,
                 seed=config.rollout_seed, env_overrides=dict(meta.get('env_overrides') or {}),
                 progress=False)
    k, select_j, report = held_out(scenario, ro.episodes, config.select_seeds,
                                   config.report_seeds)
    stars = 0
    if k is not None:
        stars = len({scenario.blocks[b].target for b, _ in ro.episodes[k].placements
                     if scenario.blocks[b].kind == 'star'})
    result = RunResult(
        run.key, run.seed, run.variant, run.budget, 'done',
        timesteps=int(trained['timesteps']), train_wall_s=float(trained['wall_s']),
        steps_per_s=float(trained['steps_per_s']), resumed_from=trained.get('resumed_from'),
        episodes=len(ro.episodes), feasible_episodes=sum(e.feasible for e in ro.episodes),
        chosen_episode=None if k is None else ro.episodes[k].episode, select_J=select_j,
        held_out_J=float(np.mean(report)) if report else None, held_out_J_all=report,
        stars=stars, episode_J=[float(e.cost) for e in ro.episodes],
        episode_feasible=[bool(e.feasible) for e in ro.episodes], rollout_wall_s=ro.wall_s,
        train_node=str(trained.get('node', '')),
        score_node=status['node'], attempts=int(trained.get('attempts', 1)),
        identity=config.identity(run))
    _write_json(folder / RESULT, asdict(result))
    _mark(folder, 'done', 'done')
    return asdict(result)


def stored_result(config: SweepConfig, run: SweepRun) -> Optional[RunResult]:
    """Return the run's result.json if it is there and belongs to this run.

    ValueError if stale.
    """
    path = run.folder(config.storage) / RESULT
    try:
        data = json.loads(path.read_text())
    except OSError:
        return None
    except ValueError:
        return None                                  # torn: written again
    if data.get('identity') != json.loads(json.dumps(config.identity(run), default=str)):
        raise SweepConfigError(f'{path} holds run {run.key} of another sweep definition '
                               '(its seed, overrides, profile or scoring differ): use another '
                               'storage, or move that folder away')
    return RunResult(**data)


# ---------------------------------------------------------------------- the sweep

@dataclass
class SweepReport:
    """Every run's result (done, skipped as done before, or failed) and where it ran."""

    config: SweepConfig
    results: List[RunResult]
    wall_s: float
    where: str
    skipped: List[str] = field(default_factory=list)

    @property
    def failed(self) -> List[RunResult]:
        return [r for r in self.results if r.state != 'done']

    def table(self) -> str:
        """Return the markdown summary table, one row per run."""
        lines = ['| run | seed | variant | budget | state | steps | train s | feasible | '
                 'held-out J | stars | attempts | node |',
                 '|---|---|---|---|---|---|---|---|---|---|---|---|']
        for r in self.results:
            j = '-' if r.held_out_J is None else f'{r.held_out_J:.3f}'
            state = r.state + (' (earlier)' if r.key in self.skipped else '')
            if r.state != 'done':
                state += f': {r.error.splitlines()[-1][:60] if r.error else "?"}'
            lines.append(f'| {r.key} | {r.seed} | {r.variant} | {r.budget} | {state} | '
                         f'{r.timesteps} | {r.train_wall_s:.1f} | '
                         f'{r.feasible_episodes}/{r.episodes} | {j} | {r.stars} | '
                         f'{r.attempts} | {r.train_node[:8]} |')
        return '\n'.join(lines)


def _line(i: int, n: int, state: str, key: str, detail: str = '', tag: str = 'sweep') -> str:
    return f'[{tag}] {i}/{n} {state:<8} {key}' + (f': {detail}' if detail else '')


def _done_detail(r: RunResult) -> str:
    j = 'no feasible episode' if r.held_out_J is None else f'held-out J {r.held_out_J:.3f}'
    return (f'{j} ({r.feasible_episodes}/{r.episodes} feasible), {r.timesteps} steps in '
            f'{r.train_wall_s:.1f} s, node {r.train_node[:8]}, attempt {r.attempts}')


def _error_text(exc: BaseException) -> str:
    cause = getattr(exc, 'cause', None)
    if cause is not None and not isinstance(cause, type(exc)):
        return f'{type(cause).__name__}: {cause}'
    return f'{type(exc).__name__}: {str(exc).strip().splitlines()[-1] if str(exc) else ""}'


def run_sweep(config: SweepConfig, address: Optional[str] = None, *,
              sequential: bool = False, num_cpus: Optional[int] = None,
              temp_dir: Optional[str] = None,
              out: Callable[[str], None] = lambda line: print(line, flush=True),
              poll_s: float = 1.0) -> SweepReport:
    """Run every run of ``config`` not done yet; a line per run as it starts and ends.

    :param address: a Ray cluster (else ``RAY_ADDRESS``, else Ray starts on this machine).
    :param sequential: no Ray: the runs one after the other in this process (the baseline
        the Ray run is compared with).
    :param num_cpus: CPUs of a local Ray instance (default: the machine's cores).
    :param temp_dir: Ray's session folder for a local instance.
    :raises ClusterUnreachable: ``address`` does not answer.
    :raises SweepConfigError: storage holds another sweep's run under a key of this one.
    """
    started = time.perf_counter()
    config = config.with_storage(config.storage)
    Path(config.storage).mkdir(parents=True, exist_ok=True)
    runs = config.runs()
    n = len(runs)
    results: Dict[str, RunResult] = {}
    skipped: List[str] = []
    todo: List[SweepRun] = []
    for run in runs:
        done = stored_result(config, run)
        if done is not None:
            results[run.key] = done
            skipped.append(run.key)
            out(_line(len(results), n, 'done', run.key, 'finished earlier, skipped'))
        else:
            todo.append(run)
    where = 'this process, one run after another' if todo else 'nothing left to run'
    if sequential:
        for run in todo:
            out(_line(len(results), n, 'running', run.key))
            try:
                results[run.key] = RunResult(**score_run(config, run, train_run(config, run)))
                out(_line(len(results), n, 'done', run.key, _done_detail(results[run.key])))
            except Exception as exc:     # a failed run is reported; the others go on
                results[run.key] = _failed(config, run, f'{type(exc).__name__}: {exc}')
                out(_line(len(results), n, 'failed', run.key, results[run.key].error))
    elif todo:
        connection = connect(address, num_cpus=num_cpus, temp_dir=temp_dir)
        where = connection.where
        out(f'[sweep] {len(todo)} of {n} runs on {where}; storage {config.storage}')
        try:
            _ray_runs(config, todo, results, n, out, poll_s, connection)
        finally:
            disconnect(connection)
    report = SweepReport(config, [results[r.key] for r in runs], time.perf_counter() - started,
                         where, skipped)
    summary = Path(config.storage) / 'summary.md'
    summary.write_text(f'# Sweep {config.name}\n\n{n} runs on {where}, '
                       f'{report.wall_s:.0f} s; {len(report.failed)} failed.\n\n'
                       f'{report.table()}\n')
    return report


def _failed(config: SweepConfig, run: SweepRun, error: str) -> RunResult:
    folder = run.folder(config.storage)
    status = read_status(folder)
    if folder.exists():
        try:
            _mark(folder, 'failed', status.get('phase', '?'))
        except OSError:
            pass
    return RunResult(run.key, run.seed, run.variant, run.budget, 'failed',
                     attempts=int(status.get('attempts', 0)), train_node=status.get('node', ''),
                     error=error, identity=config.identity(run))


def _ray_runs(config: SweepConfig, todo: List[SweepRun], results: Dict[str, RunResult],
              n: int, out: Callable[[str], None], poll_s: float,
              connection: Connection) -> None:
    """Submit a training task and a scoring task per run; report them as they go."""
    import ray
    # Retries: a dead worker (killed, OOM, node lost) always; an OSError (storage) too.
    retry = dict(max_retries=config.max_retries, retry_exceptions=[OSError])
    train_task, score_task = ray.remote(train_run), ray.remote(score_run)
    cfg_ref = ray.put(config)
    pending: Dict[Any, Tuple[str, Path]] = {}
    by_key = {run.key: run for run in todo}
    for run in todo:
        trained = train_task.options(name=f'train:{run.key}', num_cpus=config.num_cpus,
                                     **retry).remote(cfg_ref, run)
        scored = score_task.options(name=f'score:{run.key}', num_cpus=1,
                                    **retry).remote(cfg_ref, run, trained)
        pending[scored] = (run.key, run.folder(config.storage))

    def finish(ref: Any, key: str) -> Tuple[str, str]:
        run = by_key[key]
        try:
            results[key] = RunResult(**ray.get(ref))
            return 'done', _done_detail(results[key])
        except Exception as exc:           # RayTaskError, WorkerCrashedError: that run fails
            results[key] = _failed(config, run, _error_text(exc))
            return 'failed', results[key].error
    _follow(pending, n, lambda: len(results), out, poll_s, finish)


def _follow(pending: Dict[Any, Tuple[str, Path]], n: int, count: Callable[[], int],
            out: Callable[[str], None], poll_s: float,
            finish: Callable[[Any, str], Tuple[str, str]], tag: str = 'sweep') -> None:
    """Wait for every task of ``pending`` (ref -> (key, run folder)), a line per start and end.

    Starts and retries are read from each run folder's status.json; ``finish(ref, key)``
    takes a task that ended and says (state, detail) for its line; ``count()`` is how
    many of the ``n`` are over once it has.
    """
    import ray
    seen: Dict[str, Tuple[str, int]] = {}
    while pending:
        ready, _ = ray.wait(list(pending), num_returns=1, timeout=poll_s)
        for key, folder in pending.values():          # starts and retries, from status.json
            _report_start(key, folder, seen, count(), n, out, tag=tag)
        for ref in ready:
            key, folder = pending.pop(ref)
            if key not in seen:                       # started and ended between two looks
                _report_start(key, folder, seen, count(), n, out, ended=True, tag=tag)
            state, detail = finish(ref, key)
            out(_line(count(), n, state, key, detail, tag))


def _report_start(key: str, folder: Path, seen: Dict[str, Tuple[str, int]],
                  i: int, n: int, out: Callable[[str], None], ended: bool = False,
                  tag: str = 'sweep') -> None:
    """Report a 'running' line when status.json shows a new phase or attempt of ``key``."""
    status = read_status(folder)
    mark = (str(status.get('phase', '')), int(status.get('attempts', 0)))
    if not mark[1] or mark == seen.get(key):
        return
    if status.get('state') != 'running' and not ended:
        return
    seen[key] = mark
    retry_note = f', attempt {mark[1]}' if mark[1] > 1 else ''
    phase = 'training' if ended else mark[0]
    out(_line(i, n, 'running', key, f'{phase} on node {str(status.get("node"))[:8]} (pid '
                                    f'{status.get("pid")}{retry_note})', tag))


# ------------------------------------------------------------ plain training jobs

@dataclass(frozen=True)
class TrainJob:
    """One training of `train` to run as a Ray task (`run_trainings`): its arguments.

    :param key: the job's name (unique among the jobs of one call).
    :param spec: the scenario (a `ProblemSpec.of` one carries its scenario to the worker).
    :param out: the run folder, a path every node reaches.
    :param train_kwargs: `train`'s other keyword arguments (profile, total_timesteps, seed,
        resume, masking, env_overrides, ...); ``progress_bar`` and ``verbose`` are off.
    :param after: keys of jobs of the same call whose training must end first.
    :param copy_from: a finished run folder copied to ``out`` before training, when ``out``
        does not exist yet (a training that goes on from another one's checkpoints).
    :param num_cpus: the CPUs the task asks Ray for (the profile's env worker processes).
    """

    key: str
    spec: ProblemSpec
    out: str
    train_kwargs: Dict[str, Any] = field(default_factory=dict)
    after: Tuple[str, ...] = ()
    copy_from: Optional[str] = None
    num_cpus: float = 1.0


def train_job(job: TrainJob, *waited: Any) -> Dict[str, Any]:
    """Train one job (a Ray task, or called directly); ``waited``: ``job.after``'s results.

    Writes status.json in the run folder as `train_run` does (a retried task counts its
    attempt; with ``resume`` in its arguments it goes on from the newest checkpoint).
    """
    import shutil
    folder = Path(job.out)
    if job.copy_from and not folder.exists():
        source = Path(job.copy_from)
        if not (source / 'model.zip').exists():
            raise ValueError(f'{job.key}: {source} has no finished training to go on from')
        partial = folder.with_name(f'.{folder.name}.copy.{os.getpid()}')
        shutil.rmtree(partial, ignore_errors=True)
        shutil.copytree(source, partial, ignore=shutil.ignore_patterns(STATUS, RESULT))
        os.replace(partial, folder)                  # all of the copy, or none of it
    status = _mark(folder, 'running', 'training', count_attempt=True)
    result = train(job.spec, out=folder, progress_bar=False, verbose=0, **job.train_kwargs)
    _mark(folder, 'done', 'done')
    return dict(asdict(result), key=job.key, node=status['node'],
                attempts=status['attempts'])


def run_trainings(jobs: Sequence[TrainJob], address: Optional[str] = None, *,
                  num_cpus: Optional[int] = None, temp_dir: Optional[str] = None,
                  max_retries: int = 3,
                  out: Callable[[str], None] = lambda line: print(line, flush=True),
                  poll_s: float = 1.0, tag: str = 'train') -> Tuple[Dict[str, Dict[str, Any]],
                                                                    str]:
    """Every job as a Ray task, as a sweep's trainings run; a line per job as it starts and ends.

    A job waits for the jobs named in its ``after``; one whose worker dies (or that raises
    an ``OSError``) is retried up to ``max_retries`` times, any other exception fails that
    job alone (and the jobs after it). Ray is joined (``address``, else ``RAY_ADDRESS``) or
    started on this machine (``num_cpus``, ``temp_dir``) through `connect`, and left again.

    :return: (key -> `train`'s result with ``state`` 'done', node and attempts, or
        ``state`` 'failed' and ``error``; where they ran, in words).
    :raises ClusterUnreachable: ``address`` does not answer.
    """
    keys = [job.key for job in jobs]
    if len(set(keys)) != len(keys):
        raise ValueError(f'run_trainings: a job key is used twice: {keys}')
    results: Dict[str, Dict[str, Any]] = {}
    if not jobs:
        return results, 'nothing to run'
    connection = connect(address, num_cpus=num_cpus, temp_dir=temp_dir)
    try:
        import ray
        task = ray.remote(train_job)
        retry = dict(max_retries=max_retries, retry_exceptions=[OSError])
        refs: Dict[str, Any] = {}
        pending: Dict[Any, Tuple[str, Path]] = {}
        by_key = {job.key: job for job in jobs}
        for job in jobs:
            waits = [refs[k] for k in job.after if k in refs]
            refs[job.key] = task.options(name=f'{tag}:{job.key}', num_cpus=job.num_cpus,
                                         **retry).remote(job, *waits)
            pending[refs[job.key]] = (job.key, Path(job.out))
        out(f'[{tag}] {len(jobs)} training(s) on {connection.where}')

        def finish(ref: Any, key: str) -> Tuple[str, str]:
            try:
                results[key] = dict(ray.get(ref), state='done')
                r = results[key]
                return 'done', (f'{r["timesteps"]} steps ({r["new_timesteps"]} new) in '
                                f'{r["wall_s"]:.1f} s, node {str(r["node"])[:8]}, '
                                f'attempt {r["attempts"]}')
            except Exception as exc:       # RayTaskError, WorkerCrashedError: that job fails
                before = [k for k in by_key[key].after
                          if results.get(k, {}).get('state') == 'failed'
                          or (k in refs and _raises(refs[k]))]
                error = (f'not run: {", ".join(before)} failed first' if before
                         else _error_text(exc))
                status = read_status(Path(by_key[key].out))
                if status.get('state') == 'running':
                    try:
                        _mark(Path(by_key[key].out), 'failed', status.get('phase', '?'))
                    except OSError:
                        pass
                results[key] = {'state': 'failed', 'error': error,
                                'attempts': int(status.get('attempts', 0))}
                return 'failed', error
        _follow(pending, len(jobs), lambda: len(results), out, poll_s, finish, tag)
        return results, connection.where
    finally:
        disconnect(connection)


def _raises(ref: Any) -> bool:
    """Whether a finished task's result is an error (False while it runs)."""
    import ray
    ready, _ = ray.wait([ref], timeout=0)
    if not ready:
        return False
    try:
        ray.get(ref)
    except Exception:
        return True
    return False


def task_nodes(prefix: str = '') -> List[Dict[str, Any]]:
    """Ray's own list of this job's tasks: name, state, node, attempt (ray.util.state)."""
    from ray.util.state import list_tasks
    rows = []
    for t in list_tasks(limit=10000, raise_on_missing_output=False):
        if t.name.startswith(prefix):
            rows.append({'name': t.name, 'state': t.state, 'node_id': t.node_id,
                         'attempt': t.attempt_number, 'worker_pid': t.worker_pid})
    return sorted(rows, key=lambda r: (r['name'], r['attempt']))


def main_table(report: SweepReport, stream=None) -> None:
    """Print the sweep's last words: a line of totals and the summary table (stdout)."""
    stream = stream if stream is not None else sys.stdout
    print(f'\nsweep {report.config.name}: {len(report.results)} runs on {report.where} in '
          f'{report.wall_s:.0f} s, {len(report.failed)} failed, {len(report.skipped)} '
          f'done earlier', file=stream)
    print(report.table(), file=stream, flush=True)


__all__ = ['RunResult', 'SweepConfig', 'SweepConfigError', 'SweepReport', 'SweepRun', 'TrainJob',
           'Variant', 'held_out', 'load_sweep', 'parse_sweep', 'run_sweep', 'run_trainings',
           'score_run', 'stored_result', 'task_nodes', 'train_job', 'train_run']
