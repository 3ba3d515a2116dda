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
"""The paper's evaluation on this machine, written to docs/RESULTS.md.

    .venv/bin/python bench/results.py --profile quick    # the whole page, reduced, < 15 min
    .venv/bin/python bench/results.py --profile full     # the reported figures (hours)

Every step writes its result under ``--runs`` (default runs/bench/<profile>) and is
skipped when that result exists, so a long full profile can be stopped and started again
(``--fresh`` redoes everything); the page is regenerated from whatever is there, and a
step not run yet is shown as such. Steps, in order:

1. heuristics and CP-SAT per horizon (the paper's Tables 1 and 2, plus wall time);
2. DRL per horizon: MaskablePPO training (training profile ``small``; ``fast`` in the
   quick profile), then the Monte Carlo
   rollout (the best feasible of N episodes is the DRL's row);
3. agility: the readiness test's maneuver blackout shifted by three days, replanned by
   (a) the trained policy as is, (b) a warm start from it, (c) a full retrain from scratch,
   (d) the D-optimal heuristic;
4. the masking ablation: plain PPO, same rewards and budget, no mask;
   then more training seeds (feasibility over seeds) and a training whose J' draws each
   episode's noise seed from a pool (``cost_pool``), against fitting one noise draw;
5. throughput: environment steps/s with masks, training and rollout figures, validator
   and J timings;
6. pictures: training curves and the best schedule's timeline.

``--ray [ADDRESS]`` first trains every DRL training that needs no other step's output
(the per-horizon runs, the extra seeds, the cost pool, the reward variants, the ablation,
the retrain on the shifted scenario, the long run once its base is trained) as Ray tasks:
on a local Ray on this machine's cores, or on the cluster at ADDRESS (or ``RAY_ADDRESS``);
the steps then run as always and find those trainings finished (docs/scale.md).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import pathlib
import platform
import statistics
import subprocess
import sys
import time
from typing import Any, Dict, List, Optional, Tuple

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.common import short_commit  # noqa: E402

# A profile may also set 'training_profile' (the profile of config/training.yaml every DRL
# training uses; default 'small') and 'problems' (horizon -> explicit ProblemSpec bounds,
# e.g. {'start_utc': ..., 'end_utc': ...}, instead of the named horizon): for tests.
PROFILES: Dict[str, Dict[str, Any]] = {
    # quick: every step of the page, reduced, in under 15 minutes on 2 cores. Measured from
    # scratch at becd46c with profile small and 40k-step trainings: 1,067 s, over the bound
    # (the held-pointing mask costs the env about a fifth of its speed), hence the training
    # profile fast (fewer, larger minibatches) and 30k steps.
    'quick': {
        'horizons': ['one_month', 'two_month'], 'heuristic_variants': 1,
        'cpsat_s': {'one_month': 15, 'two_month': 0}, 'training_profile': 'fast',
        'drl_steps': {'one_month': 30_000, 'two_month': 20_000}, 'episodes': 10,
        'extra_seeds': [1], 'warm_steps': 10_000, 'retrain_steps': 30_000,
        'ablation_steps': 30_000, 'cost_pool': [10, 11], 'long_steps': {'two_month': 30_000},
    },
    'full': {
        'horizons': ['one_month', 'two_month'], 'heuristic_variants': 3,
        'cpsat_s': {'one_month': 120, 'two_month': 120},
        'drl_steps': {'one_month': 1_500_000, 'two_month': 1_500_000}, 'episodes': 50,
        'extra_seeds': [1, 2], 'warm_steps': 50_000, 'retrain_steps': 1_500_000,
        'ablation_steps': 1_500_000, 'cost_pool': list(range(10, 18)),
        'long_steps': {'two_month': 3_000_000},
    },
}
# The paper's Tables 1 and 2 (its cost J and % time on stars per method), for the ordering
# only: its scenario, ground truths and J scale are the mission's, not ours.
PAPER = {
    'one_month': {'baseline': (289.56, 52.0), 'a_optimal': (268.03, 51.1),
                  'd_optimal': (283.31, 52.9), 'DRL': (256.98, 43.8)},
    'two_month': {'baseline': (270.48, 36.9), 'a_optimal': (260.41, 35.7),
                  'd_optimal': (252.64, 37.2), 'DRL': (189.94, 30.7)},
}


HELDOUT_SEEDS = (1, 2, 3, 4)       # ScienceCost noise seeds for the held-out J column

# One-month DRL trainings with one reward change each (seed 0, the default budget): the key's
# step name, the row's label, the env overrides and why.
REWARD_VARIANTS = {
    'drl_one_month_no_sci5_reward': (
        'DRL, no SCI-5 reward', {'reward': {'sci5_done': 0.0}},
        'our +2 per well-timed calibration (beyond the paper) with the guard already making '
        'SCI-5 hold: the seed-0 policy ran 8 calibrations and 83 Earth blocks (25 % of the '
        'month) where the heuristics run 3 and 30 (9 %)'),
}


def seed_runs(p: Dict[str, Any]) -> List[str]:
    """Return the one-month DRL runs of the default scenario and config, one per training seed."""
    return [f'drl_one_month_s{s}' for s in [0] + list(p['extra_seeds'])]


def robustness_runs(p: Dict[str, Any]) -> List[str]:
    """Return the one-month DRL runs whose rollouts are all scored on the held-out seeds too."""
    return (seed_runs(p) + (['drl_one_month_pool'] if p.get('cost_pool') else [])
            + list(REWARD_VARIANTS))


def log(message: str) -> None:
    print(f'[{time.strftime("%H:%M:%S")}] {message}', flush=True)


class Bench:
    """The steps, each cached as JSON under ``runs``."""

    def __init__(self, profile: str, runs: pathlib.Path, fresh: bool):
        self.name = profile
        self.p = PROFILES[profile]
        self.runs = runs
        self.fresh = fresh
        runs.mkdir(parents=True, exist_ok=True)
        self._scenarios: Dict[str, Any] = {}
        self.after_step = None
        self.pretrained: set = set()            # run folders `pretrain` trained this time

    # ------------------------------------------------------------ caching
    def cached(self, key: str, fn):
        path = self.runs / f'{key}.json'
        if path.exists() and not self.fresh:
            return json.loads(path.read_text())
        log(f'{key}: running')
        started = time.perf_counter()
        value = fn()
        value['step_wall_s'] = time.perf_counter() - started
        value['commit'] = short_commit()        # the page names the code each result came from
        path.write_text(json.dumps(value, indent=1, default=float))
        log(f'{key}: done in {value["step_wall_s"]:.0f} s')
        if self.after_step is not None:
            self.after_step()                  # the page shows each result as it comes
        return value

    def load(self, key: str) -> Optional[Dict[str, Any]]:
        path = self.runs / f'{key}.json'
        return json.loads(path.read_text()) if path.exists() else None

    @property
    def training_profile(self) -> str:
        return self.p.get('training_profile', 'small')

    def spec(self, horizon: str):
        """Return the horizon's ProblemSpec (the named one unless the profile's problems say)."""
        from carruthers_ros.drl.training import ProblemSpec
        return ProblemSpec(horizon=horizon, **self.p.get('problems', {}).get(horizon, {}))

    def problem(self, horizon: str):
        return self.spec(horizon).problem()

    def shifted(self, horizon: str):
        """Build the readiness test: the maneuver blackout moved by three days (as `make run`)."""
        from carruthers_ros.model.blackouts import BlackoutChange, apply_change
        from carruthers_ros.model.rules import DAY
        from carruthers_ros.drl.env import prepared_problem, register_problem
        key = f'shifted:{horizon}'
        if key not in self._scenarios:
            scenario, _ = self.problem(horizon)
            maneuver = next(w for w in scenario.blackouts.windows if w.reason == 'maneuver')
            by = 3 * DAY if maneuver.end + 3 * DAY <= scenario.horizon else -3 * DAY
            change = BlackoutChange(scenario.blackouts.revision, shift=((maneuver.window_id, by),),
                                    reason=f'maneuver moved by {by // DAY:+d} days')
            moved = scenario.with_blackouts(apply_change(scenario.blackouts, change,
                                                         scenario.blackout_rules))
            self._scenarios[key] = prepared_problem(register_problem(moved)), by, maneuver
        return self._scenarios[key]

    def heldout(self, scenario, placements) -> float:
        """Mean J of a schedule over noise seeds no planner saw.

        Every planner picks its best candidate by J on seed 0: the DRL among 50 rollouts, a
        heuristic among its variants, so part of a seed-0 lead can be that seed's noise; J spreads
        ~1.8 % between seeds.
        """
        from carruthers_ros.model.cost import ScienceCost
        from carruthers_ros.model.schedule import schedule_of
        key = ('costs', scenario.name)
        if key not in self._scenarios:
            self._scenarios[key] = [ScienceCost(scenario.instrument, scenario.stars, seed=s)
                                    for s in HELDOUT_SEEDS]
        images = schedule_of(scenario, [tuple(p) for p in placements]).images
        values = [c.J(c.observations_from_images(images)) for c in self._scenarios[key]]
        return float(sum(values) / len(values))

    # ------------------------------------------------------------ planners
    def heuristics(self, horizon: str) -> Dict[str, Any]:
        def run():
            from carruthers_ros.tools.plan_cli import run_heuristics, table_row
            scenario, _ = self.problem(horizon)
            results = run_heuristics(scenario, variants=self.p['heuristic_variants'])
            rows = []
            for r in results:
                row = table_row(scenario, r)
                row['J_heldout'] = self.heldout(scenario, r.placements)
                rows.append(row)
            return {'rows': rows, 'variants': self.p['heuristic_variants']}
        return self.cached(f'heuristics_{horizon}', run)

    def cpsat(self, horizon: str) -> Optional[Dict[str, Any]]:
        limit = self.p['cpsat_s'].get(horizon, 0)
        if not limit:
            return None

        def run():
            from carruthers_ros.model.cost import ScienceCost
            from carruthers_ros.planners.cpsat import plan_cpsat
            from carruthers_ros.tools.plan_cli import table_row
            scenario, tables = self.problem(horizon)
            cost = ScienceCost(scenario.instrument, scenario.stars, seed=0)
            result = plan_cpsat(scenario, cost, time_limit_s=limit, workers=2, tables=tables)
            row = table_row(scenario, result)
            row.update(status=result.status, gap=result.gap, time_limit_s=limit)
            if not result.placements:
                row['method'] = f'cpsat (no solution in {limit} s)'
            else:
                row['J_heldout'] = self.heldout(scenario, result.placements)
            return {'rows': [row]}
        return self.cached(f'cpsat_{horizon}', run)

    def drl(self, key: str, horizon: str, steps: int, seed: int = 0, masking: bool = True,
            shifted: bool = False, init_model: Optional[str] = None,
            env_overrides: Optional[Dict[str, Any]] = None) -> Dict[str, Any]:
        """Train (or reuse a finished run folder), then roll out; the result row."""
        def run():
            from carruthers_ros.planners.result import PlanResult
            from carruthers_ros.model.validator import validate_readings
            from carruthers_ros.tools.plan_cli import table_row
            from carruthers_ros.drl.rollout import rollout
            from carruthers_ros.model.schedule import schedule_of
            from carruthers_ros.drl.training import train
            spec = self.drl_spec(horizon, shifted)
            scenario, tables = spec.problem()
            out = self.runs / key
            meta = out / 'training.json'
            done = _trained_steps(out) >= steps
            if done and (not self.fresh or key in self.pretrained):
                trained = json.loads(meta.read_text())['result']
                log(f'{key}: reusing the finished training in {out}')
            else:
                t = train(spec, **self.train_kwargs(key, steps, seed, masking, init_model,
                                                    env_overrides),
                          progress_bar=sys.stderr.isatty(), verbose=0)
                trained = {'timesteps': t.timesteps, 'new_timesteps': t.new_timesteps,
                           'wall_s': t.wall_s, 'steps_per_s': t.steps_per_s}
            # A resumed run: its wall time is every segment's (SB3's time_elapsed per log).
            trained['wall_s'] = max(trained['wall_s'], _training_wall(out))
            trained['steps_per_s'] = trained['timesteps'] / max(trained['wall_s'], 1e-9) \
                if trained['wall_s'] > 0 else 0.0
            env_over = json.loads(meta.read_text()).get('env_overrides')
            ro = rollout(spec, str(out / 'model.zip'), self.p['episodes'], 'auto', 1000,
                         masking=masking, env_overrides=env_over,
                         progress=sys.stderr.isatty())
            chosen = ro.chosen()
            schedule = schedule_of(scenario, chosen.placements)
            plan = PlanResult(method='DRL' if masking else 'PPO (no mask)', schedule=schedule,
                              placements=chosen.placements,
                              report=validate_readings(schedule, scenario.rules), cost=chosen.cost,
                              wall_s=ro.wall_s)
            row = table_row(scenario, plan)
            row['J_heldout'] = self.heldout(scenario, chosen.placements)
            costs = sorted(e.cost for e in ro.episodes if e.feasible)
            failed: Dict[str, int] = {}
            for e in ro.episodes:
                for c in e.constraints:
                    failed[c] = failed.get(c, 0) + 1
            return {'row': row, 'training': trained, 'rollout_wall_s': ro.wall_s,
                    'rollout_workers': ro.workers, 'episodes': len(ro.episodes),
                    'feasible': sum(e.feasible for e in ro.episodes),
                    'best_J': costs[0] if costs else None,
                    'median_J': costs[len(costs) // 2] if costs else None,
                    'failed_by': failed, 'seed': seed, 'masking': masking, 'shifted': shifted,
                    'cost_seeds': list((env_over or {}).get('cost_seeds') or []),
                    'placements': [list(p) for p in chosen.placements],
                    'fingerprint': scenario.fingerprint(), 'run_dir': str(out)}
        return self.cached(key, run)

    def drl_spec(self, horizon: str, shifted: bool = False):
        """Return the ProblemSpec a DRL step trains and rolls out on.

        ``shifted``: the readiness test's scenario, carried in the spec itself, so a Ray
        worker can build it too.
        """
        from carruthers_ros.drl.training import ProblemSpec
        if shifted:
            (scenario, tables), _, _ = self.shifted(horizon)
            return ProblemSpec.of(scenario, tables)
        return self.spec(horizon)

    def train_kwargs(self, key: str, steps: int, seed: int = 0, masking: bool = True,
                     init_model: Optional[str] = None,
                     env_overrides: Optional[Dict[str, Any]] = None) -> Dict[str, Any]:
        """Return `train`'s arguments (but the spec and progress output) for DRL step ``key``.

        `drl` and `pretrain` both train with these.
        """
        return dict(profile=self.training_profile, out=self.runs / key, total_timesteps=steps,
                    seed=seed, masking=masking, init_model=init_model,
                    env_overrides=env_overrides, resume=init_model is None and not self.fresh)

    def agility(self, base: Dict[str, Any], retrain: bool) -> Dict[str, Any]:
        """Replan the readiness test: as is, warm start, heuristic; ``retrain``: from scratch."""
        horizon = 'one_month'
        base_model = str(pathlib.Path(base['run_dir']) / 'model.zip')

        def as_is():
            from carruthers_ros.drl.rollout import rollout
            from carruthers_ros.drl.training import ProblemSpec
            (scenario, tables), by, maneuver = self.shifted(horizon)
            spec = ProblemSpec.of(scenario, tables)
            ro = rollout(spec, base_model, self.p['episodes'], 'auto', 1000, progress=False)
            return {'feasible': sum(e.feasible for e in ro.episodes),
                    'episodes': len(ro.episodes),
                    'best_J': ro.best.cost if ro.best else None, 'rollout_wall_s': ro.wall_s,
                    'shift_days': by / 86400, 'maneuver': maneuver.window_id}
        results = {'as_is': self.cached('agility_as_is', as_is)}
        results['warm'] = self.drl('agility_warm', horizon, self.p['warm_steps'], seed=0,
                                   shifted=True, init_model=base_model)
        results['heuristic'] = self.cached('agility_heuristic', self._shifted_heuristic)
        if retrain:
            results['retrain'] = self.drl('agility_retrain', horizon, self.p['retrain_steps'],
                                          seed=1, shifted=True)
        return results

    def agility_repair(self, base: Dict[str, Any]) -> Dict[str, Any]:
        """Replan the readiness test as the scheduler node does now.

        A repair of the DRL plan (mission time day 5, 24 h uplink lead), by the heuristic and by
        the policy.
        """
        def run():
            from carruthers_ros.cycle.planning_cycle import run_planning_cycle
            from carruthers_ros.cycle.request import CycleRequest, PlannerSettings
            from carruthers_ros.model.rules import DAY
            (scenario, _), _, _ = self.shifted('one_month')
            original, _ = self.problem('one_month')
            model = pathlib.Path(base['run_dir']) / 'model.zip'
            policy = str(model) if model.exists() else ''

            def windows(sc):
                return tuple((w.start, w.duration, w.reason, w.window_id)
                             for w in sc.blackouts.windows)
            approved = tuple((original.blocks[b].block_id, int(start))
                             for b, start in base['placements'])
            start, end = (f'{t:%Y-%m-%dT%H:%M:%SZ}' for t in (original.t0, original.t_end))
            out: Dict[str, Any] = {'policy': policy or 'shipped', 'now_s': 5 * DAY,
                                   'approved_blocks': len(approved)}
            for planner in ('heuristic', 'drl'):
                settings = PlannerSettings(planner=planner, heuristic='d_optimal', variants=1,
                                           rollouts=self.p['episodes'], policy_path=policy)
                request = CycleRequest(
                    config=None, start_utc=start, end_utc=end, blackouts=windows(scenario),
                    revision=2, previous_blocks=approved, settings=settings, now_s=5 * DAY,
                    previous_blackouts=windows(original), previous_cost=base['best_J'])
                began = time.perf_counter()
                result = run_planning_cycle(request, lambda *args: None)
                out[planner] = {'wall_s': time.perf_counter() - began,
                                'feasible': result.feasible, 'cost': result.cost,
                                'method': result.method, 'counts': result.changes.counts}
            return out
        return self.cached('agility_repair', run)

    def _shifted_heuristic(self):
        from carruthers_ros.tools.plan_cli import run_heuristics, table_row
        (scenario, _), _, _ = self.shifted('one_month')
        started = time.perf_counter()
        r = run_heuristics(scenario, ['d_optimal'], variants=self.p['heuristic_variants'])[0]
        return {'row': table_row(scenario, r), 'wall_s': time.perf_counter() - started}

    def longer(self, horizon: str, steps: int) -> Optional[Dict[str, Any]]:
        """Train the horizon's DRL run on to ``steps``, a copy of its folder.

        Resumed from its last checkpoint: does a bigger budget close the gap to the heuristics?
        """
        import shutil
        key, base = f'drl_{horizon}_long', self.runs / f'drl_{horizon}_s0'
        if not (self.runs / f'{key}.json').exists() and not (self.runs / key).exists():
            if not (base / 'model.zip').exists():
                log(f'{key}: skipped, {base} has no finished training to go on from')
                return None
            shutil.copytree(base, self.runs / key)
        return self.drl(key, horizon, steps)

    def robustness(self, key: str, horizon: str = 'one_month') -> Optional[Dict[str, Any]]:
        """Roll out a finished DRL run again.

        Every feasible rollout is scored on seed 0 and on the held-out seeds: whether a held-out
        gap comes from the policy or from best-of-N on seed 0.
        """
        done = self.load(key)
        if not done:
            return None

        def run():
            from carruthers_ros.drl.rollout import rollout
            out = pathlib.Path(done['run_dir'])
            spec = self.spec(horizon)
            scenario, _ = spec.problem()
            env_over = json.loads((out / 'training.json').read_text()).get('env_overrides')
            # The same rollout seeds as the step itself: the same 50 schedules.
            ro = rollout(spec, str(out / 'model.zip'), done['episodes'], 'auto', 1000,
                         env_overrides=env_over, progress=False)
            pairs = [(e.cost, self.heldout(scenario, e.placements)) for e in ro.episodes
                     if e.feasible]
            seed0, held = [a for a, _ in pairs], [b for _, b in pairs]
            return {'run': key, 'episodes': len(ro.episodes), 'feasible': len(pairs),
                    'J_seed0': seed0, 'J_heldout': held,
                    'median_J_seed0': float(statistics.median(seed0)) if pairs else None,
                    'median_J_heldout': float(statistics.median(held)) if pairs else None,
                    'best_J_reproduced': bool(pairs) and done['best_J'] is not None
                    and abs(min(seed0) - done['best_J']) < 1e-9}
        return self.cached(f'robustness_{key}', run)

    def throughput(self) -> Dict[str, Any]:
        def run():
            import numpy as np
            from carruthers_ros.model.cost import ScienceCost
            from carruthers_ros.model.validator import validate
            from carruthers_ros.model.schedule import schedule_of
            from carruthers_ros.drl.env import ScheduleEnv, observations_of
            scenario, tables = self.problem('one_month')
            out: Dict[str, Any] = {}
            for label, cost in (('with_J_prime', None), ('without_J_prime', False)):
                env = ScheduleEnv(scenario=scenario, tables=tables, cost=cost)
                rng = np.random.default_rng(0)
                steps, started = 0, time.perf_counter()
                for ep in range(4):
                    env.reset(seed=ep)
                    done = False
                    while not done:
                        mask = env.action_masks()
                        _, _, done, _, _ = env.step(int(rng.choice(np.flatnonzero(mask))))
                        steps += 1
                out[f'env_steps_per_s_{label}'] = steps / (time.perf_counter() - started)
            base = self.load('drl_one_month_s0')
            if base:
                schedule = schedule_of(scenario, base['placements'])
                started = time.perf_counter()
                validate(schedule, scenario.rules)
                out['validator_s'] = time.perf_counter() - started
                cost = ScienceCost(scenario.instrument, scenario.stars, seed=0)
                obs = observations_of(cost, schedule.images, scenario.instrument)
                cost.J(obs)
                started = time.perf_counter()
                cost.J(obs)
                out['J_s'] = time.perf_counter() - started
                started = time.perf_counter()
                cost.J_partial(obs, 0)
                out['J_partial_s'] = time.perf_counter() - started
                out['images'] = len(schedule.images)
            return out
        return self.cached('throughput', run)

    # ------------------------------------------------------------ pictures
    def pictures(self, docs: pathlib.Path) -> List[str]:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
        made = []
        curves = [('drl_one_month_s0', 'DRL one month'), ('drl_two_month_s0', 'DRL two months'),
                  ('ablation_one_month', 'PPO, no mask (one month)'),
                  ('agility_retrain', 'retrain, shifted maneuver'),
                  ('drl_one_month_pool', 'DRL one month, cost-seed pool'),
                  ('drl_two_month_long', 'DRL two months, trained on')]
        curves += [(key, f'{label} (one month)') for key, (label, _, _) in REWARD_VARIANTS.items()]
        curves += [(f'drl_one_month_s{s}', f'DRL one month, seed {s}')
                   for s in self.p['extra_seeds']]
        series = []
        for key, label in curves:
            rows = _progress_rows(self.runs / key)
            if rows:
                series.append((label, rows))
        if series:
            fig, axes = plt.subplots(1, 3, figsize=(16, 4))
            for label, rows in series:
                steps = [r['time/total_timesteps'] for r in rows]
                for ax, column in zip(axes, ('rollout/ep_rew_mean', 'schedule/j_partial',
                                             'schedule/required_ok')):
                    pts = [(s, r[column]) for s, r in zip(steps, rows)
                           if r.get(column) is not None]
                    if pts:
                        # Each logged value is a few episodes (each with its own ground truth
                        # g): a running mean over 25 updates shows the trend.
                        xs, ys = zip(*pts)
                        k = min(25, len(ys))
                        smooth = [sum(ys[max(0, i - k + 1):i + 1])
                                  / len(ys[max(0, i - k + 1):i + 1])
                                  for i in range(len(ys))]
                        ax.plot(xs, smooth, label=label)
            for ax, title in zip(axes, ('episode reward (running mean)',
                                        "final J' of the episode (running mean)",
                                        'share of episodes with SCI-3/4/5 met (running mean)')):
                ax.set_title(title)
                ax.set_xlabel('environment steps')
                ax.grid(alpha=0.3)
            if axes[0].get_legend_handles_labels()[0]:
                axes[0].legend(fontsize=8)
            fig.tight_layout()
            path = docs / f'results-{self.name}-training.png'
            fig.savefig(path, dpi=90)
            plt.close(fig)
            made.append(path.name)
        base = self.load('drl_one_month_s0')
        if base:
            from carruthers_ros.audit.plots import schedule_timeline
            scenario, _ = self.problem('one_month')
            path = docs / f'results-{self.name}-timeline.png'
            schedule_timeline(scenario, [tuple(p) for p in base['placements']], path,
                              f'one month: DRL best of {base["episodes"]} rollouts, '
                              f'J = {base["row"]["cost"]:.3f}')
            made.append(path.name)
        return made


def _trained_steps(run: pathlib.Path) -> int:
    """Return the timesteps a run folder's training.json says it has trained (-1: none)."""
    meta = run / 'training.json'
    return int(json.loads(meta.read_text())['result']['timesteps']) if meta.exists() else -1


# ------------------------------------------------------- trainings on Ray (--ray)

def training_jobs(bench: Bench) -> Tuple[List[Any], List[str]]:
    """Return the page's DRL trainings that need no other step's output, in the page's order.

    Each is a `sweep.TrainJob` with the arguments `Bench.drl` gives `train` for that step
    (`Bench.train_kwargs`; on the shifted scenario too, carried in the spec). The long run
    waits for its base run's training and starts from a copy of its folder, as
    `Bench.longer` does. Left out: the agility warm start (it starts from the trained base
    model) and every training that is done already (the step's result is there, or the run
    folder has trained its steps); the second list says why, a line each.
    """
    from carruthers_ros.drl.sweep import TrainJob
    from carruthers_ros.drl.training import profile_config, resolve_workers
    p = bench.p
    cfg = profile_config(bench.training_profile)
    cpus = float(max(1, resolve_workers(cfg.get('n_workers', 'auto'), int(cfg['n_envs']))))
    # (key, horizon, steps, Bench.drl's other arguments): the trainings of main(), in order.
    steps: List[Tuple[str, str, int, Dict[str, Any]]] = []
    for horizon in p['horizons']:
        if horizon == 'one_month':
            steps.append(('drl_one_month_s0', horizon, p['drl_steps'][horizon], {}))
    steps += [(f'drl_{h}_s0', h, p['drl_steps'][h], {}) for h in p['horizons']
              if h != 'one_month']
    steps.append(('ablation_one_month', 'one_month', p['ablation_steps'], {'masking': False}))
    if 'one_month' in p['horizons']:
        steps.append(('agility_retrain', 'one_month', p['retrain_steps'],
                      {'seed': 1, 'shifted': True}))
    steps += [(f'drl_one_month_s{s}', 'one_month', p['drl_steps']['one_month'], {'seed': s})
              for s in p['extra_seeds']]
    if p.get('cost_pool'):
        steps.append(('drl_one_month_pool', 'one_month', p['drl_steps']['one_month'],
                      {'env_overrides': {'cost_seeds': list(p['cost_pool'])}}))
    steps += [(key, 'one_month', p['drl_steps']['one_month'], {'env_overrides': over})
              for key, (_, over, _) in REWARD_VARIANTS.items()]

    jobs: List[Any] = []
    left_out: List[str] = []

    def finished(key: str, wanted: int) -> bool:
        if bench.fresh:
            return False
        if (bench.runs / f'{key}.json').exists():
            left_out.append(f'{key}: the step is done already, nothing to train')
            return True
        trained = _trained_steps(bench.runs / key)
        if trained >= wanted:
            left_out.append(f'{key}: trained earlier ({trained:,} steps), nothing to train')
            return True
        return False

    def job(key: str, horizon: str, wanted: int, seed: int = 0, masking: bool = True,
            shifted: bool = False, env_overrides: Optional[Dict[str, Any]] = None,
            **extra: Any) -> Any:
        kwargs = bench.train_kwargs(key, wanted, seed, masking, None, env_overrides)
        out = str(kwargs.pop('out'))
        return TrainJob(key, bench.drl_spec(horizon, shifted), out, kwargs, num_cpus=cpus,
                        **extra)

    for key, horizon, wanted, over in steps:
        if not finished(key, wanted):
            jobs.append(job(key, horizon, wanted, **over))
    for horizon, wanted in p.get('long_steps', {}).items():
        key, base = f'drl_{horizon}_long', f'drl_{horizon}_s0'
        if finished(key, wanted):
            continue
        extra: Dict[str, Any] = {}
        if not (bench.runs / f'{key}.json').exists() and not (bench.runs / key).exists():
            # Bench.longer: a copy of the base run's folder, resumed from its checkpoint.
            before = tuple(j.key for j in jobs if j.key == base)
            if not before and not (bench.runs / base / 'model.zip').exists():
                left_out.append(f'{key}: {bench.runs / base} has no finished training to go '
                                'on from (and it is not trained here), left to its step')
                continue
            extra = {'after': before, 'copy_from': str(bench.runs / base)}
        jobs.append(job(key, horizon, wanted, **extra))
    return jobs, left_out


def pretrain(bench: Bench, address: Optional[str] = None, *, num_cpus: Optional[int] = None,
             temp_dir: Optional[str] = None) -> Dict[str, Any]:
    """`training_jobs` as Ray tasks (`sweep.run_trainings`), before the page's steps run.

    The steps then find these trainings finished and only roll them out. A training that
    failed on Ray is reported here, and its step trains it (resuming from what the task
    left) as it would without ``--ray``. Writes ``<runs>/pretrain.json`` when it trained.

    :raises ClusterUnreachable: ``address`` does not answer.
    """
    from carruthers_ros.drl.sweep import run_trainings
    jobs, left_out = training_jobs(bench)
    for line in left_out:
        log(f'[train] {line}')
    # A local Ray's workers import this checkout, whatever the working directory.
    paths = os.environ.get('PYTHONPATH', '').split(os.pathsep)
    if str(ROOT) not in paths:
        os.environ['PYTHONPATH'] = os.pathsep.join([str(ROOT)] + [x for x in paths if x])
    started = time.perf_counter()
    results, where = run_trainings(jobs, address, num_cpus=num_cpus, temp_dir=temp_dir,
                                   out=log)
    wall = time.perf_counter() - started
    done = sorted(k for k, r in results.items() if r['state'] == 'done')
    failed = [k for k, r in results.items() if r['state'] != 'done']
    bench.pretrained.update(done)
    for key in failed:
        log(f'[train] {key} failed on Ray ({results[key]["error"]}); its step trains it here')
    train_s = sum(results[k]['wall_s'] for k in done)
    summary = {'where': where, 'wall_s': wall, 'trainings_wall_s': train_s,
               'jobs': {j.key: dict(results.get(j.key, {}), out=j.out,
                                    train_kwargs=j.train_kwargs, after=list(j.after),
                                    copy_from=j.copy_from) for j in jobs},
               'left_out': left_out}
    if jobs:                   # the last pretrain that trained anything stays on file
        (bench.runs / 'pretrain.json').write_text(json.dumps(summary, indent=1, default=str))
        log(f'[train] {len(done)} of {len(jobs)} trainings done on {where} in {wall:.0f} s '
            f'(the trainings {train_s:.0f} s together), {len(failed)} failed')
    return summary


def _training_wall(run: pathlib.Path) -> float:
    """Training seconds over every segment of a run (the last time_elapsed of each log)."""
    total = 0.0
    for log_dir in sorted(run.glob('logs*')):
        last = None
        path = log_dir / 'progress.csv'
        if path.exists():
            with open(path) as f:
                for r in csv.DictReader(f):
                    if r.get('time/time_elapsed'):
                        last = float(r['time/time_elapsed'])
        total += last or 0.0
    return total


def _progress_rows(run: pathlib.Path) -> List[Dict[str, float]]:
    """SB3's progress.csv rows of every segment of a run, as floats."""
    rows: List[Dict[str, float]] = []
    for log_dir in sorted(run.glob('logs*')):
        path = log_dir / 'progress.csv'
        if not path.exists():
            continue
        with open(path) as f:
            for r in csv.DictReader(f):
                rows.append({k: float(v) for k, v in r.items() if v not in ('', None)})
    return [r for r in rows if 'time/total_timesteps' in r]


# ---------------------------------------------------------------- the page

def _steps(n: int) -> str:
    """'3.0 M steps' or '40,960 steps'."""
    return f'{n / 1e6:.1f} M steps' if n >= 1_000_000 else f'{n:,} steps'


def _fmt(x, spec='.3f', none='—'):
    return none if x is None else format(x, spec)


def _kept(bench: Bench, base: Optional[Dict[str, Any]], run: Dict[str, Any]) -> str:
    """'exact / within 1 h' blocks of the base plan that a replanned schedule keeps."""
    if not base or not run.get('placements'):
        return ''
    from carruthers_ros.cycle.planning_cycle import kept_blocks
    scenario, _ = bench.problem('one_month')
    previous = [(scenario.blocks[b].block_id, s) for b, s in base['placements']]
    return (f'{kept_blocks(scenario, run["placements"], previous)} / '
            f'{kept_blocks(scenario, run["placements"], previous, 3600)} of {len(previous)}')


def star_time_section(horizons: List[str]) -> List[str]:
    """Return the page's section on held-out J against time on stars.

    The points are bench/star_tradeoff.py's (runs/bench/tradeoff/*.json, each with its own
    command and commit), scored on noise seeds 1-40: not this page's profile.
    """
    from bench.paired_j import interval
    from bench.star_tradeoff import best_other, load_points
    lines = ['## Held-out J against time on stars', '',
             'From `bench/star_tradeoff.py` (its own runs and commands, listed in '
             '[bench/star_tradeoff.md](../bench/star_tradeoff.md) with the picture): every '
             'planner with star-time budgets and visit caps, the DRL levers, held-out J over '
             'noise seeds 1-40, the DRL\'s schedule chosen on selection seeds 100-109 '
             '(100-139 where a label ends in sel40; a heuristic\'s variants on them where its '
             'label says so). The target: J at most the best other planner\'s, at most 0.85x '
             'its time on stars. A DRL point counts only when every one of its rollouts '
             'passes all 19 checks in both readings (100 % of the rollouts). '
             'Every DRL point trains with the training profile `small`, what `--profile full` '
             'trains with; its steps are in the table (the full profile: 1.5 M, 50 '
             'rollouts).', '']
    for horizon in horizons:
        pts = load_points(horizon)
        best = best_other(pts)
        drl = [r for r in pts if r['planner'] == 'drl' and r['feasible']
               and r.get('feasible_episodes', 0) == r.get('episodes', -1)]
        if best is None or not drl:
            lines += [f'{horizon.replace("_", " ")}: not measured.', '']
            continue
        x0 = 0.85 * best['pct_time_on_stars']
        within = [r for r in drl if r['pct_time_on_stars'] <= x0]
        rows = [('best other planner', best),
                ('DRL, lowest J', min(drl, key=lambda r: r['J_mean']))]
        verdict = 'not met'
        if within:
            lowest = min(within, key=lambda r: r['J_mean'])
            rows.append((f'DRL, lowest J at <= {x0:.1f} % on stars', lowest))
        # Where we lose: the paper's rollout alone (no A-criterion prior on the star choice).
        plain = [r for r in (within or drl) if not r.get('gain_prior')]
        if plain:
            rows.append(('DRL, the paper\'s rollout (no gain prior), lowest J'
                         + (f' at <= {x0:.1f} % on stars' if within else ''),
                         min(plain, key=lambda r: r['J_mean'])))
            if lowest['J_mean'] <= best['J_mean']:
                # Met as the target words it; a paired interval that spans zero makes it a tie.
                d = [a - b for a, b in zip(lowest['J'], best['J'])]
                verdict = ('met' if -statistics.mean(d) > interval(d)
                           else 'met, but a tie in J within its 95 % interval')
        lines += [f'{horizon.replace("_", " ")}: target J <= {best["J_mean"]:.3f} at <= '
                  f'{x0:.2f} % on stars: **{verdict}**.', '',
                  '| point | schedule | held-out J | J - best other (95 %) | % time on stars '
                  '| # stars | training steps | rollouts feasible (both readings) |',
                  '|---|---|---|---|---|---|---|---|']
        for name, r in rows:
            d = [a - b for a, b in zip(r['J'], best['J'])]
            diff = '—' if r is best else f'{statistics.mean(d):+.3f} ± {interval(d):.3f}'
            ran = (f'{r["feasible_episodes"]}/{r["episodes"]}' if 'episodes' in r else '—')
            steps = r.get('training_timesteps')
            steps = f'{steps:,}' if isinstance(steps, int) else (steps or '—')
            lines.append(f'| {name} | {r["label"]} | {r["J_mean"]:.3f} | {diff} | '
                         f'{r["pct_time_on_stars"]:.1f} | {r["stars"]} | {steps} | {ran} |')
        lines.append('')
    return lines


def step_commits(runs: pathlib.Path) -> Dict[str, int]:
    """Return how many step results each commit made ('unrecorded': before commits were kept)."""
    counts: Dict[str, int] = {}
    for path in sorted(runs.glob('*.json')):
        try:
            value = json.loads(path.read_text())
        except (OSError, ValueError):
            continue                            # a broken step result is reported where it is read
        key = str(value.get('commit') or 'unrecorded') if isinstance(value, dict) else 'unrecorded'
        counts[key] = counts.get(key, 0) + 1
    return counts


def _step_commits_text(bench: Bench, head: str) -> str:
    """Name the commits the step results came from, where any is not the page's own."""
    counts = step_commits(bench.runs)
    if not counts or set(counts) == {head}:
        return ''
    made = ', '.join(f'`{c}` ({n})' if c != 'unrecorded' else f'unrecorded ({n})'
                     for c, n in sorted(counts.items(), key=lambda kv: -kv[1]))
    return (' The page was written at the commit above; its step results were made at '
            f'commits {made} (unrecorded: before steps kept their commit), so a number below '
            'is the code of its own commit, not necessarily of this one.')


def _header_section(bench: Bench) -> List[str]:
    """Return the page's title, how and where it was made, and how to read its tables."""
    p = bench.p
    commit = short_commit()
    # The page, its pictures and the step results are this command's own output: not a change
    # to the code.
    dirty = [line for line in subprocess.run(
        ['git', 'status', '--porcelain', '--untracked-files=no'], cwd=ROOT,
        capture_output=True, text=True).stdout.splitlines()
        if not line[3:].startswith(('docs/RESULTS', 'docs/results-', 'runs/bench/'))]
    return [
        '# Results: the paper\'s evaluation on this machine',
        '',
        f'Generated by `.venv/bin/python bench/results.py --profile {bench.name}` at commit '
        f'`{commit}`{" (with uncommitted changes)" if dirty else ""}, '
        f'{time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}, on {os.cpu_count()} cores '
        f'({platform.processor() or platform.machine()}), Python {platform.python_version()}. '
        f'Profile `{bench.name}`: DRL training profile `{bench.training_profile}`, steps '
        + ', '.join(f'{v:,} ({k})' for k, v in p['drl_steps'].items())
        + f', {p["episodes"]} rollout episodes; '
        f'heuristics best of {p["heuristic_variants"]} variant(s). Step results (JSON) are in '
        f'`{bench.runs.relative_to(ROOT) if bench.runs.is_relative_to(ROOT) else bench.runs}`; '
        'a step marked "not run" had not finished when the page was written.'
        + _step_commits_text(bench, commit),
        '',
        'The scenario is our public-physics model of the mission (docs/scenario.md), not the '
        "paper's proprietary one, so J is comparable between our planners, not with the "
        "paper's numbers; the paper's J is given for the ordering only.",
        '',
        'Feasible (yes) means the schedule passes the validator in both of its readings: the '
        "mission planner's and the paper's text wherever the two differ (docs/validator.md; "
        'SCI-1 is the wall-clock span in both). Where a schedule passes only one, the cell '
        'names it.',
        '',
    ]


def _drl_runs(bench: Bench, horizon: str) -> Tuple[List[Tuple[Dict[str, Any], str]],
                                                   List[Tuple[str, Any, str]]]:
    """Return a horizon's finished DRL runs with their row labels, and the reward variants run."""
    d = bench.load(f'drl_{horizon}_s0')
    drl_runs = [(d, 'DRL')] if d else []
    pooled = bench.load(f'drl_{horizon}_pool') if horizon == 'one_month' else None
    if pooled:
        drl_runs.append((pooled, 'DRL, cost-seed pool'))
    variants = []
    if horizon == 'one_month':
        for key, (label, over, why) in REWARD_VARIANTS.items():
            run = bench.load(key)
            if run:
                drl_runs.append((run, label))
                variants.append((label, over, why))
    longer = bench.load(f'drl_{horizon}_long')
    if longer:
        drl_runs.append((longer, f'DRL, {_steps(longer["training"]["timesteps"])}'))
    return drl_runs, variants


def _planner_rows(bench: Bench, horizon: str,
                  drl_runs: List[Tuple[Dict[str, Any], str]]) -> List[Dict[str, Any]]:
    """Return the horizon's rows: heuristics, CP-SAT, then each DRL run (wall time summed)."""
    rows = []
    h = bench.load(f'heuristics_{horizon}')
    rows += h['rows'] if h else []
    c = bench.load(f'cpsat_{horizon}')
    rows += c['rows'] if c else []
    for run, label in drl_runs:
        row = dict(run['row'])
        row['method'] = label
        row['wall_s'] = run['training']['wall_s'] + run['rollout_wall_s']
        rows.append(row)
    return rows


def _table_lines(horizon: str, rows: List[Dict[str, Any]]) -> List[str]:
    """Return the table's rows in markdown, each with the paper's J where it has the method."""
    from carruthers_ros.tools.plan_cli import feasible_cell
    lines = []
    for r in rows:
        key = next((k for k in PAPER[horizon] if r['method'] in (k, f'heuristic-{k}')
                    or r['method'].replace('-', '_').endswith(k)), None)
        paper = PAPER[horizon][key][0] if key else None
        lines.append(f'| {r["method"]} | {r["cost"]:.3f} | {_fmt(r.get("J_heldout"))} | '
                     f'{r["stars"]} | '
                     f'{r["pct_time_on_stars"]:.1f} | {r["blocks"]} | {r["images"]} | '
                     f'{feasible_cell(r)} | {r["wall_s"]:.1f} | '
                     f'{_fmt(paper, ".2f")} |')
    return lines


def _drl_notes(bench: Bench, horizon: str, variants: List[Tuple[str, Any, str]]) -> List[str]:
    """Return the notes under a table on how each DRL row was trained and timed."""
    d = bench.load(f'drl_{horizon}_s0')
    pooled = bench.load(f'drl_{horizon}_pool') if horizon == 'one_month' else None
    longer = bench.load(f'drl_{horizon}_long')
    lines = [f'DRL wall time = training ({d["training"]["timesteps"]:,} steps, '
             f'{d["training"]["wall_s"]:.0f} s at {d["training"]["steps_per_s"]:.0f} '
             f'steps/s) + rollout ({d["episodes"]} episodes, '
             f'{d["rollout_wall_s"]:.0f} s).']
    if pooled:
        lines.append(f'DRL, cost-seed pool: the same training, but J\' of each episode '
                     f'on a noise seed drawn from {pooled["cost_seeds"]} (none of them '
                     'the evaluation seed 0 or the held-out seeds 1-4); its rollouts '
                     'are scored, and the best chosen, on seed 0 like every planner.')
    for label, over, why in variants:
        lines.append(f'{label}: the DRL\'s training with env overrides '
                     f'`{json.dumps(over)}` ({why}).')
    if longer:
        lines.append(f'DRL, {_steps(longer["training"]["timesteps"])}: the '
                     f'DRL run above trained on from its last checkpoint (same seed and '
                     f'config) to {longer["training"]["timesteps"]:,} steps; wall time '
                     f'counts every segment ({longer["training"]["wall_s"]:.0f} s of '
                     f'training), then {longer["episodes"]} rollouts.')
    return lines


def _verdicts(horizon: str, rows: List[Dict[str, Any]],
              drl_runs: List[Tuple[Dict[str, Any], str]]) -> List[str]:
    """Return, per DRL run and J, whether it beats the best heuristic and the best planner."""
    verdicts = []
    others = [r for r in rows if not r['method'].startswith('DRL') and r['feasible']]
    heuristic_rows = [r for r in others if r['method'].startswith('heuristic')]
    for run, drl_label in drl_runs:
        for column, what in (('cost', 'J on seed 0 (what every planner optimised)'),
                             ('J_heldout', 'held-out J (seeds 1-4)')):
            mine = run['row'].get(column)
            parts = []
            for group, label in ((heuristic_rows, 'every heuristic (the paper\'s claim)'),
                                 (others, 'every planner we have')):
                ranked = [r for r in group if r.get(column) is not None]
                if not ranked or mine is None:
                    continue
                best = min(ranked, key=lambda r: r[column])
                word = 'beats' if mine < best[column] else '**does not beat**'
                parts.append(f'{word} {label} (best {best["method"]} {best[column]:.3f})')
            if parts:
                verdicts.append(f'{horizon}, {what}: the {drl_label} ({mine:.3f}) '
                                + '; '.join(parts) + '.')
    return verdicts


def _tables_section(bench: Bench) -> List[str]:
    """Return the paper's Tables 1 and 2 (one per horizon), then the verdict on the DRL."""
    lines = []
    verdicts = []
    for horizon in bench.p['horizons']:
        title = 'Table 1: one month' if horizon == 'one_month' else 'Table 2: two months'
        lines += [f'## {title}', '',
                  '| method | J | J, held-out seeds | # stars | % time on stars | '
                  '# activity blocks | # images | feasible | wall time (s) | paper J |',
                  '|---|---|---|---|---|---|---|---|---|---|']
        drl_runs, variants = _drl_runs(bench, horizon)
        rows = _planner_rows(bench, horizon, drl_runs)
        lines += _table_lines(horizon, rows)
        if not bench.load(f'heuristics_{horizon}'):
            lines.append('| heuristics | not run | | | | | | | | |')
        if not bench.load(f'drl_{horizon}_s0'):
            lines.append('| DRL | not run | | | | | | | | |')
        lines.append('')
        if bench.load(f'drl_{horizon}_s0'):
            lines += _drl_notes(bench, horizon, variants)
            verdicts += _verdicts(horizon, rows, drl_runs)
            lines.append('')
    if verdicts:
        lines += ['**Verdict.**', ''] + [f'- {v}' for v in verdicts] + ['']
    return lines


def _feasibility_section(bench: Bench) -> List[str]:
    """Return the share of each DRL run's rollouts that pass every check, and over the seeds."""
    p = bench.p
    lines = ['## Strict feasibility of the DRL rollouts', '',
             'Share of the rollout episodes whose schedule passes all 19 checks (every hard '
             'constraint and SCI-3/4/5). The required-sequence guard (docs/drl/env.md) is on.', '',
             '| run | horizon | blackouts | seed | training steps | feasible | best J | '
             'median J | failed checks |', '|---|---|---|---|---|---|---|---|---|']
    runs = [(f'drl_{h}_s0', h, 'default') for h in p['horizons']]
    runs += [(f'drl_one_month_s{s}', 'one_month', 'default') for s in p['extra_seeds']]
    if p.get('cost_pool'):
        runs.append(('drl_one_month_pool', 'one_month', 'default'))
    runs += [(key, 'one_month', 'default') for key in REWARD_VARIANTS]
    runs += [(f'drl_{h}_long', h, 'default') for h in p.get('long_steps', {})]
    runs += [('agility_warm', 'one_month', 'maneuver shifted'),
             ('agility_retrain', 'one_month', 'maneuver shifted')]
    for key, horizon, blackouts in runs:
        r = bench.load(key)
        if not r:
            lines.append(f'| {key} | {horizon} | {blackouts} | | | not run | | | |')
            continue
        failed = ', '.join(f'{k} x{v}' for k, v in sorted(r['failed_by'].items())) or 'none'
        lines.append(f'| {key} | {horizon} | {blackouts} | {r["seed"]} | '
                     f'{r["training"]["timesteps"]:,} | {r["feasible"]}/{r["episodes"]} | '
                     f'{_fmt(r["best_J"])} | {_fmt(r["median_J"])} | '
                     f'{failed} |')
    lines.append('')
    seeds = [r for r in map(bench.load, seed_runs(p)) if r]
    if len(seeds) > 1:
        js = [r['best_J'] for r in seeds if r['best_J'] is not None]
        held = [r['row'].get('J_heldout') for r in seeds if r['row'].get('J_heldout') is not None]
        lines += [f'Over the {len(seeds)} training seeds of the default one-month scenario '
                  f'({", ".join(str(r["seed"]) for r in seeds)}): '
                  f'{sum(r["feasible"] for r in seeds)}/{sum(r["episodes"] for r in seeds)} '
                  'rollouts feasible'
                  + (f'; best J {min(js):.3f} to {max(js):.3f}' if js else '')
                  + (f'; held-out J of the chosen schedule {min(held):.3f} to {max(held):.3f}'
                     if held else '') + '.', '']
    return lines


def _selection_section(bench: Bench) -> List[str]:
    """Return whether a held-out gap is the policy's fit to seed 0 or the best-of-N selection."""
    robust = [r for r in (bench.load(f'robustness_{k}') for k in robustness_runs(bench.p)) if r]
    if not robust:
        return []
    lines = ['## Held-out J: the policy or the selection?', '',
             'Every feasible rollout of a run scored on seed 0 (the J every planner '
             'optimised and the best-of-N is chosen by) and on the held-out seeds 1-4. '
             'If the median rollout is as good held-out as on seed 0, a held-out gap of the '
             'chosen schedule is the best-of-N selection on seed 0\'s noise; if the '
             'median is worse held-out, the policy itself is fitted to seed 0.', '',
             '| run | feasible rollouts | median J, seed 0 | median J, held-out | '
             'chosen (best on seed 0): J, seed 0 / held-out |', '|---|---|---|---|---|']
    for r in robust:
        d = bench.load(r['run'])
        chosen = (f'{d["best_J"]:.3f} / {_fmt(d["row"].get("J_heldout"))}'
                  if d and d.get('best_J') is not None else '—')
        lines.append(f'| {r["run"]} | {r["feasible"]}/{r["episodes"]} | '
                     f'{_fmt(r["median_J_seed0"])} | {_fmt(r["median_J_heldout"])} | '
                     f'{chosen} |')
    lines.append('')
    h = bench.load('heuristics_one_month')
    ref = [r for r in (h['rows'] if h else []) if r.get('J_heldout') is not None]
    if ref:
        lines += ['For reference, the heuristics, which learn nothing from a noise draw '
                  '(each is the best of its variants on seed 0), J on seed 0 / held-out: '
                  + '; '.join(f'{r["method"]} {r["cost"]:.3f} / {r["J_heldout"]:.3f}'
                              for r in ref) + '.', '']
    return lines


def _ablation_section(bench: Bench) -> List[str]:
    """Return the masking ablation: plain PPO, same rewards and budget, no action mask."""
    a = bench.load('ablation_one_month')
    lines = ['## Masking ablation (one month)', '']
    if a:
        lines += [f'Plain PPO with the same rewards and budget ({a["training"]["timesteps"]:,} '
                  f'steps), no action mask (a masked block is executed anyway, so the validator '
                  f'sees what the policy chose): **{a["feasible"]}/{a["episodes"]} feasible**; '
                  'failed checks: '
                  + (', '.join(f'{k} x{v}' for k, v in sorted(a['failed_by'].items())) or 'none')
                  + f'. Best J among all its episodes: {a["row"]["cost"]:.3f}.', '']
    else:
        lines += ['not run', '']
    return lines


def _kept_of(counts: Dict[str, Dict[str, int]], region: str) -> str:
    """'k of n': the approved blocks of a region a repair kept, of those it had."""
    k = counts[region]
    return f'{k["kept"]} of {k["kept"] + k["moved"] + k["removed"]}'


def _repair_table(bench: Bench, repair: Dict[str, Any]) -> List[str]:
    """Return the repair of the DRL plan after the shift, by the heuristic and by the policy."""
    lines = ['', 'As the scheduler replans now (docs/replanning.md): a **repair** of the '
             f'DRL plan above ({repair["approved_blocks"]} blocks), mission time day '
             f'{repair["now_s"] // 86400}, blocks of the next 24 h frozen; every '
             'approved block still feasible kept at its second, the planner filling '
             'only the freed time. Policy: ' + (
                 'the run above' if repair['policy'] != 'shipped'
                 else 'the shipped one-month policy (this run\'s model is not on disk)')
             + '.', '',
             '| repair by | wall time (s) | feasible | '
             'J (seed 0, the scheduler\'s own score) | '
             'kept frozen | kept near the '
             'change (±12 h) | kept elsewhere | moved / removed / added |',
             '|---|---|---|---|---|---|---|---|']
    for planner, label in (('heuristic', 'D-optimal heuristic'),
                           ('drl', f'DRL policy, {bench.p["episodes"]} rollouts')):
        r = repair[planner]
        c = r['counts']
        changed = [sum(c[g][k] for g in c) for k in ('moved', 'removed', 'added')]
        lines.append(f'| {label} ({r["method"]}) | {r["wall_s"]:.0f} | '
                     f'{"yes" if r["feasible"] else "NO"} | {r["cost"]:.3f} | '
                     f'{_kept_of(c, "frozen")} | {_kept_of(c, "near_change")} | '
                     f'{_kept_of(c, "elsewhere")} | '
                     + ' / '.join(map(str, changed)) + ' |')
    return lines


def _agility_section(bench: Bench) -> List[str]:
    """Return the readiness test: the maneuver shifted, replanned each way, and the repair."""
    lines = ['## Agility: the readiness test replanned', '']
    ag = {k: bench.load(f'agility_{k}') for k in ('as_is', 'warm', 'heuristic', 'retrain')}
    if not ag['as_is']:
        return lines + ['not run', '']
    lines += [f'Maneuver blackout `{ag["as_is"]["maneuver"]}` shifted by '
              f'{ag["as_is"]["shift_days"]:+.0f} days; the paper needed about six hours to '
              'retrain for such a change.', '',
              '| replanning | wall time (s) | feasible rollouts | J | blocks of the original '
              'plan kept (same second / within 1 h) |', '|---|---|---|---|---|',
              f'| trained policy as is (rollout only) | {ag["as_is"]["rollout_wall_s"]:.0f} | '
              f'{ag["as_is"]["feasible"]}/{ag["as_is"]["episodes"]} | '
              f'{_fmt(ag["as_is"]["best_J"])} | |']
    base = bench.load('drl_one_month_s0')
    for key, label in (('warm', 'warm start from the trained policy'),
                       ('retrain', 'full retrain from scratch')):
        r = ag[key]
        if r:
            lines.append(f'| {label} ({r["training"]["timesteps"]:,} steps) | '
                         f'{r["training"]["wall_s"] + r["rollout_wall_s"]:.0f} | '
                         f'{r["feasible"]}/{r["episodes"]} | {_fmt(r["best_J"])} | '
                         f'{_kept(bench, base, r)} |')
        else:
            lines.append(f'| {label} | not run | | | |')
    if ag['heuristic']:
        lines.append(f'| D-optimal heuristic | {ag["heuristic"]["wall_s"]:.0f} | 1/1 | '
                     f'{ag["heuristic"]["row"]["cost"]:.3f} | |')
    lines += ['', 'Blocks kept: of the one-month DRL plan before the shift, how many the '
              'replanned best schedule still has (the same block at the same second, or '
              'within an hour: `planning_cycle.kept_blocks`, what the scheduler\'s plan '
              'stability counts). The bench picks the best J, not the most stable candidate.']
    repair = bench.load('agility_repair')
    if repair:
        lines += _repair_table(bench, repair)
    lines.append('')
    return lines


def _throughput_section(bench: Bench) -> List[str]:
    """Return the environment, training, rollout, validator and J speeds against their targets."""
    t = bench.load('throughput')
    d1 = bench.load('drl_one_month_s0')
    lines = ['## Throughput', '']
    if not t:
        return lines + ['not run', '']
    lines += ['| figure | value | target |', '|---|---|---|',
              f'| environment steps/s with masks, no J\' (one core) | '
              f'{t["env_steps_per_s_without_J_prime"]:,.0f} | ≥ 5,000 |',
              f'| environment steps/s with masks and J\' every 2 days | '
              f'{t["env_steps_per_s_with_J_prime"]:,.0f} | |']
    if d1:
        # Each one-month training run's own figure: the machine was not always quiet (the
        # first runs shared it with other steps and development work).
        speeds = [(f'seed {r["seed"]}' + (', pool' if r.get('cost_seeds') else ''),
                   r['training']['steps_per_s'])
                  for r in map(bench.load, seed_runs(bench.p) + ['drl_one_month_pool']) if r]
        lines.append(f'| training steps/s end to end (2 cores, profile '
                     f'{bench.training_profile}), one month | '
                     + '; '.join(f'{v:,.0f} ({k})' for k, v in speeds) + ' | ≥ 1,000 |')
        lines.append(f'| rollout: {d1["episodes"]} episodes, one month '
                     f'({d1["rollout_workers"]} worker(s)) | {d1["rollout_wall_s"]:.1f} s | |')
    if 'validator_s' in t:
        lines += [f'| validator, one-month schedule ({t["images"]} images) | '
                  f'{t["validator_s"] * 1000:.0f} ms | |',
                  f'| J (full, 10 ground truths) of that schedule | '
                  f'{t["J_s"] * 1000:.0f} ms | |',
                  f'| J\' (one ground truth) | {t["J_partial_s"] * 1000:.0f} ms | |']
    lines.append('')
    return lines


def _pictures_section(pictures: List[str]) -> List[str]:
    """Return the pictures (file names next to the page), or nothing when there are none."""
    if not pictures:
        return []
    lines = ['## Pictures', '']
    for name in pictures:
        lines += [f'![{name}]({name})', '']
    return lines


def _commands_section(bench: Bench) -> List[str]:
    """Return the commands that make the page and each of its parts by hand."""
    return ['## Commands', '',
            f'- whole page: `.venv/bin/python bench/results.py --profile {bench.name}`',
            '- one DRL run by hand: `.venv/lib/carruthers_ros/drl plan --horizon one_month '
            '--profile small --out runs/drl` (train, then 50 rollouts, table row and timeline '
            'in runs/drl/plan)',
            '- heuristics: `.venv/lib/carruthers_ros/plan --horizon one_month`',
            '- CP-SAT: `.venv/bin/python bench/bench_cpsat.py`',
            '- environment and training speed alone: `.venv/bin/python bench/bench_env.py`', '']


def write_page(bench: Bench, path: pathlib.Path, pictures: List[str]) -> None:
    """Write the results page from the step results there are, section by section."""
    lines = (_header_section(bench) + _tables_section(bench) + _feasibility_section(bench)
             + _selection_section(bench) + _ablation_section(bench) + _agility_section(bench)
             + star_time_section(bench.p['horizons']) + _throughput_section(bench)
             + _pictures_section(pictures) + _commands_section(bench))
    path.write_text('\n'.join(lines))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--profile', choices=sorted(PROFILES), default='quick')
    parser.add_argument('--runs', default=None, help='step results (default runs/bench/<profile>)')
    parser.add_argument('--page', default=None, help='default docs/RESULTS.md (full) or '
                        'docs/RESULTS-quick.md (quick)')
    parser.add_argument('--fresh', action='store_true', help='redo every step')
    parser.add_argument('--page-only', action='store_true', help='only rewrite the page')
    parser.add_argument('--ray', nargs='?', const='', default=None, metavar='ADDRESS',
                        help='first train the independent DRL trainings as Ray tasks: on the '
                        'cluster at ADDRESS (or RAY_ADDRESS), else on a local Ray on this '
                        "machine's cores (docs/scale.md); --runs must be a folder every node "
                        'sees')
    parser.add_argument('--pretrain-only', action='store_true',
                        help='with --ray: only those trainings, then stop')
    options = parser.parse_args(argv)
    if options.pretrain_only and options.ray is None:
        parser.error('--pretrain-only needs --ray')
    runs = (pathlib.Path(options.runs) if options.runs
            else ROOT / 'runs' / 'bench' / options.profile)
    bench = Bench(options.profile, runs.resolve(), options.fresh)
    docs = ROOT / 'docs'
    page = pathlib.Path(options.page) if options.page else docs / (
        'RESULTS.md' if options.profile == 'full' else f'RESULTS-{options.profile}.md')
    started = time.perf_counter()
    bench.after_step = lambda: write_page(bench, page, bench.pictures(page.parent))
    if options.ray is not None and not options.page_only:
        from carruthers_ros.drl.cluster import ClusterUnreachable, check_address, resolve_address
        try:
            address = resolve_address(options.ray or None)
            if address:
                check_address(address)              # within seconds, before anything is built
            pretrain(bench, options.ray or None)
        except ClusterUnreachable as exc:
            print(f'results: {exc}', file=sys.stderr)
            return 2
        if options.pretrain_only:
            log(f'trainings done in {time.perf_counter() - started:.0f} s; the page is not '
                'written (--pretrain-only)')
            return 0
    if not options.page_only:
        # Cheapest and most asked-for first; the long trainings last (each resumable).
        p = bench.p
        base = None
        for horizon in p['horizons']:
            bench.heuristics(horizon)
            bench.cpsat(horizon)
            if horizon == 'one_month':
                base = bench.drl('drl_one_month_s0', horizon, p['drl_steps'][horizon])
                bench.agility(base, retrain=False)
                bench.agility_repair(base)
                bench.throughput()
        for horizon in p['horizons']:
            if horizon != 'one_month':
                bench.drl(f'drl_{horizon}_s0', horizon, p['drl_steps'][horizon])
        bench.drl('ablation_one_month', 'one_month', p['ablation_steps'], masking=False)
        if base is not None:
            bench.agility(base, retrain=True)
        for seed in p['extra_seeds']:
            bench.drl(f'drl_one_month_s{seed}', 'one_month', p['drl_steps']['one_month'],
                      seed=seed)
        if p.get('cost_pool'):
            bench.drl('drl_one_month_pool', 'one_month', p['drl_steps']['one_month'],
                      env_overrides={'cost_seeds': list(p['cost_pool'])})
        for key, (_, over, _) in REWARD_VARIANTS.items():
            bench.drl(key, 'one_month', p['drl_steps']['one_month'], env_overrides=over)
        for key in robustness_runs(p):
            bench.robustness(key)
        for horizon, steps in p.get('long_steps', {}).items():
            bench.longer(horizon, steps)
    pictures = bench.pictures(page.parent)
    write_page(bench, page, pictures)
    log(f'{page} written ({time.perf_counter() - started:.0f} s)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
