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
"""The DRL scheduler from the command line: train, roll out, or both (plan).

    python -m carruthers_ros.tools.drl_cli train --profile small --horizon one_month --out runs/m1
    python -m carruthers_ros.tools.drl_cli rollout --model runs/m1/model.zip --out runs/m1/plan
    python -m carruthers_ros.tools.drl_cli plan --profile small --horizon two_month --out runs/m2
    python -m carruthers_ros.tools.drl_cli sweep config/sweeps/smoke.yaml [--address HOST:PORT]

``train`` writes the model, checkpoints and logs (see carruthers_ros.drl.training);
``--resume`` continues from the newest checkpoint. ``rollout`` runs the Monte Carlo
rollout and writes, like the heuristics' planner: the best feasible schedule as
JSON, its validator report, the table row (J, # stars, % of the horizon on stars,
# activity blocks, # images) in table.md/table.json, plus rollout.json with every
episode. ``plan`` does both. Exit status: 0 when a feasible schedule was found.
``--ray-address`` spreads a rollout's episodes over a Ray cluster (one that does not
answer: the rollout runs here, and says so on stderr).

``sweep`` runs a sweep YAML (carruthers_ros.drl.sweep): every training a Ray task, on this
machine's cores or, with ``--address``/``RAY_ADDRESS``, on a cluster; one line per run as
it starts and ends, then the summary table (also in <storage>/summary.md). Runs done in an
earlier sweep are skipped. Exit status: 0 when every run is done, 1 when one failed, 2 for
a sweep that cannot start (a bad YAML, an address that does not answer).
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import time
from pathlib import Path
from typing import Any, Dict, List, Optional

import yaml

from carruthers_ros.drl.cluster import ClusterUnreachable
from carruthers_ros.drl.env import EnvConfigError, env_config, load_training_config
from carruthers_ros.drl.imitation import imitate
from carruthers_ros.drl.rollout import rollout
from carruthers_ros.drl.sweep import load_sweep, main_table, run_sweep
from carruthers_ros.drl.training import ProblemSpec, train
from carruthers_ros.planners.star_budget import StarBudget
from carruthers_ros.tools.plan_cli import write_results


def _spec(options, fallback: Optional[Dict[str, Any]] = None) -> ProblemSpec:
    if options.horizon or options.start or options.end or fallback is None:
        return ProblemSpec(options.horizon, options.start, options.end, options.max_stars)
    return ProblemSpec(**fallback)


def _add_problem(p: argparse.ArgumentParser) -> None:
    p.add_argument('--horizon', default=None, help='one_month (default) or two_month')
    p.add_argument('--start', default=None, help='custom horizon start (UTC ISO-8601)')
    p.add_argument('--end', default=None, help='custom horizon end (UTC ISO-8601)')
    p.add_argument('--max-stars', type=int, default=None, help='cap the candidate stars')
    p.add_argument('--no-mask', action='store_true',
                   help='ablation: plain PPO on the unmasked environment')
    p.add_argument('--no-progress', action='store_true', help='no progress bars')


def _add_train(p: argparse.ArgumentParser) -> None:
    p.add_argument('--profile', default='small', help='training profile (paper, small, smoke)')
    p.add_argument('--timesteps', type=int, default=None, help="override the profile's total")
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--resume', action='store_true', help='continue from the newest checkpoint')
    p.add_argument('--n-envs', type=int, default=None)
    p.add_argument('--workers', default=None, help="env worker processes (auto, 0, N)")
    p.add_argument('--checkpoint-every', type=int, default=None, metavar='STEPS',
                   help="override the profile's checkpoint interval")
    p.add_argument('--cost-seeds', type=_seed_list, default=None, metavar='SEEDS',
                   help="J' on a noise seed drawn per episode from these (e.g. 10-17 or "
                        "10,12,14; config env.cost_seeds)")
    p.add_argument('--env-config', default=None, metavar='YAML',
                   help='overrides of config/training.yaml env section from a YAML file '
                        '(e.g. config/drl_levers/oed_objective.yaml); --cost-seeds wins')
    p.add_argument('--init-model', default=None, metavar='ZIP',
                   help='start from this policy (e.g. the behaviour clone of `drl imitate`); '
                        '--timesteps more steps are trained')
    p.add_argument('--critic-warmup', type=int, default=0, metavar='UPDATES',
                   help='the first UPDATES updates train only the value head (warm starts)')


def _seed_list(text: str) -> List[int]:
    """'10-17' or '10,12,14' (or a mix) as a list of non-negative integers."""
    seeds: List[int] = []
    try:
        for part in filter(None, (x.strip() for x in text.split(','))):
            lo, dash, hi = part.partition('-')
            a, b = int(lo), int(hi if dash else lo)
            if a < 0 or b < a:
                raise ValueError(part)
            seeds += range(a, b + 1)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r}: expected seeds like 10-17 or 10,12,14')
    if not seeds:
        raise argparse.ArgumentTypeError('no seeds given')
    return seeds


def _positive(text: str) -> int:
    """Parse a whole number >= 1 (a count of episodes)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r}: expected a whole number >= 1') from None
    if value < 1:
        raise argparse.ArgumentTypeError(f'{value}: expected a whole number >= 1')
    return value


def _add_rollout(p: argparse.ArgumentParser) -> None:
    p.add_argument('--episodes', type=_positive, default=None, help='default: config (50)')
    p.add_argument('--rollout-workers', default=None, help="processes (auto, N)")
    p.add_argument('--rollout-seed', type=int, default=None)
    p.add_argument('--deterministic', action='store_true', help='greedy actions (paper: sampled)')
    p.add_argument('--ray-address', default='', metavar='HOST:PORT',
                   help='spread the episodes over this Ray cluster (unreachable: run here)')
    p.add_argument('--gain-prior', type=float, default=0.0, metavar='BETA',
                   help="weight the policy's star choice by each star block's drop in the "
                        "A-criterion to the power BETA (0: the paper's rollout)")


def _env_file(path: Optional[str]) -> Dict[str, Any]:
    """Return the env overrides of a --env-config YAML file (none without one)."""
    if not path:
        return {}
    with open(path, encoding='utf-8') as f:
        loaded = yaml.safe_load(f) or {}
    if not isinstance(loaded, dict):
        raise ValueError(f'{path}: expected a mapping of env overrides')
    try:
        env_config(loaded)              # a bad key fails now, not after the scenario is built
    except EnvConfigError as exc:
        raise ValueError(f'{path}: {exc}') from None
    return loaded


def _do_train(options, spec: ProblemSpec):
    over: Dict[str, Any] = {}
    if options.n_envs is not None:
        over['n_envs'] = options.n_envs
    if options.workers is not None:
        over['n_workers'] = options.workers if options.workers == 'auto' else int(options.workers)
    if options.checkpoint_every is not None:
        over['checkpoint_every'] = options.checkpoint_every
    env_over: Dict[str, Any] = dict(_env_file(options.env_config))
    if options.cost_seeds:
        env_over['cost_seeds'] = options.cost_seeds
    result = train(spec, profile=options.profile, out=options.out,
                   total_timesteps=options.timesteps, seed=options.seed, resume=options.resume,
                   masking=not options.no_mask, profile_overrides=over,
                   env_overrides=env_over or None, init_model=options.init_model,
                   critic_warmup=options.critic_warmup,
                   progress_bar=not options.no_progress)
    print(f'trained {result.new_timesteps} steps ({result.timesteps} in all) in '
          f'{result.wall_s:.0f} s: {result.steps_per_s:.0f} steps/s; model {result.model_path}',
          flush=True)
    return result


def _do_rollout(options, spec: ProblemSpec, model: Path, out: Path,
                env_overrides: Optional[Dict[str, Any]]) -> int:
    cfg = load_training_config()['rollout']
    episodes = options.episodes or int(cfg['episodes'])
    workers = options.rollout_workers or cfg['workers']
    seed = options.rollout_seed if options.rollout_seed is not None else int(cfg['seed'])
    result = rollout(spec, str(model), episodes, workers, seed, options.deterministic,
                     env_overrides=env_overrides, masking=not options.no_mask,
                     progress=not options.no_progress, ray_address=options.ray_address,
                     gain_prior=options.gain_prior)
    print(result.summary(), flush=True)
    scenario, _ = spec.problem()
    out.mkdir(parents=True, exist_ok=True)
    (out / 'rollout.json').write_text(json.dumps({
        'model': str(model), 'scenario': scenario.name, 'fingerprint': scenario.fingerprint(),
        'episodes': episodes, 'seed': seed, 'workers': result.workers,
        'gain_prior': options.gain_prior,
        'wall_s': result.wall_s, 'feasible_rate': result.feasible_rate,
        'best_episode': result.best.episode if result.best else None,
        'rows': [{'episode': e.episode, 'seed': e.seed, 'feasible': e.feasible, 'cost': e.cost,
                  'constraints': list(e.constraints), 'violations': e.violations,
                  'blocks': len(e.placements), 'return': e.episode_return,
                  'decisions': e.decisions, 'wall_s': e.wall_s} for e in result.episodes],
    }, indent=1))
    plan = result.plan_result(scenario, 'DRL' if not options.no_mask else 'PPO (no mask)')
    print(write_results(scenario, [plan], out))
    print(f'written to {out}/', flush=True)
    return 0 if result.best is not None else 1


def _do_imitate(options, spec: ProblemSpec) -> int:
    fraction, _, pacing = options.star_budget.partition(':')
    budget = StarBudget(float(fraction), pacing or 'none', StarBudget.from_config().slack)
    result = imitate(spec, out=options.out, rule=options.rule,
                     variants=_seed_list(options.variants), star_budget=budget,
                     profile=options.profile, seed=options.seed,
                     env_overrides=_env_file(options.env_config) or None,
                     epochs=options.epochs, learning_rate=options.lr)
    print(f'behaviour clone of {result.samples} decisions in {result.wall_s:.0f} s '
          f'(greedy accuracy {result.accuracy:.3f}); model {result.model_path}', flush=True)
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='drl', description=__doc__.split('\n')[0])
    sub = parser.add_subparsers(dest='command', required=True)
    p_train = sub.add_parser('train', help='train (or resume) a policy')
    _add_problem(p_train)
    _add_train(p_train)
    p_train.add_argument('--out', default='runs/drl', help='run folder')
    p_roll = sub.add_parser('rollout', help='Monte Carlo rollout of a trained policy')
    _add_problem(p_roll)
    _add_rollout(p_roll)
    p_roll.add_argument('--model', required=True, help='model.zip (training.json beside it '
                        'gives the scenario and env settings unless overridden)')
    p_roll.add_argument('--out', default=None, help='default: <model folder>/plan')
    p_im = sub.add_parser('imitate', help="behaviour clone of a heuristic's episodes "
                          '(a warm start for train --init-model)')
    _add_problem(p_im)
    p_im.add_argument('--rule', default='a_optimal', help='the expert heuristic')
    p_im.add_argument('--variants', default='0-7', help="the heuristic's variants (e.g. 0-7)")
    p_im.add_argument('--star-budget', default='1', metavar='FRACTION[:PACING]',
                      help="the expert's star budget (1: none; e.g. 0.7:linear)")
    p_im.add_argument('--profile', default='small', help='the network and PPO settings')
    p_im.add_argument('--seed', type=int, default=0)
    p_im.add_argument('--epochs', type=int, default=30)
    p_im.add_argument('--lr', type=float, default=1e-3)
    p_im.add_argument('--env-config', default=None, metavar='YAML',
                      help='env overrides the clone records for rollout and fine-tuning')
    p_im.add_argument('--out', default='runs/drl_bc', help='run folder (model.zip)')
    p_plan = sub.add_parser('plan', help='train, then roll out')
    _add_problem(p_plan)
    _add_train(p_plan)
    _add_rollout(p_plan)
    p_plan.add_argument('--out', default='runs/drl', help='run folder (plan in <out>/plan)')
    p_sweep = sub.add_parser('sweep', help='a training sweep (YAML grid) on Ray')
    p_sweep.add_argument('config', help='sweep YAML (e.g. config/sweeps/smoke.yaml)')
    p_sweep.add_argument('--address', default=None, metavar='HOST:PORT',
                         help='Ray cluster to run on (default: RAY_ADDRESS, else Ray on this '
                              "machine's cores)")
    p_sweep.add_argument('--storage', default=None,
                         help="override the YAML's storage folder (every node must reach it)")
    p_sweep.add_argument('--num-cpus', type=int, default=None,
                         help='CPUs of a local Ray instance (default: all cores)')
    p_sweep.add_argument('--sequential', action='store_true',
                         help='no Ray: the runs one after the other in this process')
    options = parser.parse_args(argv)

    if options.command == 'sweep':
        return _do_sweep(options)
    started = time.perf_counter()
    if options.command in ('train', 'plan'):
        # A training stopped by SIGTERM (a scheduler, `kill`, or a job started in the
        # background, where SIGINT is ignored) saves as on Ctrl-C: the model, its stats and
        # training.json, so --resume goes on from that step, not from the last checkpoint.
        signal.signal(signal.SIGTERM, _interrupted_by_sigterm)
    try:
        if options.command == 'train':
            _do_train(options, _spec(options))
            return 0
        if options.command == 'imitate':
            return _do_imitate(options, _spec(options))
        if options.command == 'rollout':
            model = Path(options.model)
            meta_path = model.parent / 'training.json'
            meta = json.loads(meta_path.read_text()) if meta_path.exists() else {}
            spec = _spec(options, meta.get('spec'))
            env_over = dict(meta.get('env_overrides') or {})
            if meta and not options.no_mask and meta.get('masking') is False:
                options.no_mask = True
            out = Path(options.out) if options.out else model.parent / 'plan'
            return _do_rollout(options, spec, model, out, env_over)
        spec = _spec(options)
        result = _do_train(options, spec)
        meta = json.loads((Path(options.out) / 'training.json').read_text())
        rc = _do_rollout(options, spec, Path(result.model_path), Path(options.out) / 'plan',
                         dict(meta.get('env_overrides') or {}))
        print(f'plan: {time.perf_counter() - started:.0f} s in all', flush=True)
        return rc
    except (ValueError, OSError) as exc:
        print(f'drl: {exc}', file=sys.stderr)
        return 2
    except _Stopped as stop:
        saved = Path(options.out) / 'training.json'
        steps = (json.loads(saved.read_text())['result']['timesteps'] if saved.exists()
                 else None)
        print(f'drl: stopped by {stop}; '
              + (f'saved at {steps} steps in {options.out} (--resume goes on)'
                 if steps is not None else 'nothing saved yet'), file=sys.stderr)
        return 128 + signal.SIGTERM
    except KeyboardInterrupt:
        print(f'drl: interrupted; whatever was saved is in {options.out} (--resume goes on)',
              file=sys.stderr)
        return 130


class _Stopped(KeyboardInterrupt):
    """SIGTERM, raised where the process is so that training saves as on an interrupt."""


def _interrupted_by_sigterm(signum, frame) -> None:
    signal.signal(signal.SIGTERM, signal.SIG_DFL)          # a second SIGTERM ends it at once
    raise _Stopped('SIGTERM')


def _do_sweep(options) -> int:
    try:
        config = load_sweep(options.config)
        if options.storage:
            config = config.with_storage(options.storage)
        report = run_sweep(config, options.address, sequential=options.sequential,
                           num_cpus=options.num_cpus)
    except ClusterUnreachable as exc:
        print(f'drl sweep: {exc}', file=sys.stderr)
        return 2
    except (ValueError, OSError) as exc:
        print(f'drl sweep: {exc}', file=sys.stderr)
        return 2
    main_table(report)
    return 1 if report.failed else 0


if __name__ == '__main__':
    sys.exit(main())

__all__ = ['main']
