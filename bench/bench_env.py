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
"""Speed of the DRL environment and of MaskablePPO training (issue 5 targets).

1. Environment steps per second on one core, a uniform random policy over
   ``action_masks()`` (the mask is computed every step), with the J' reward every
   two simulated days (the mission's ScienceCost) and without it.
   Target: >= 5,000 steps/s.
2. Training: environment steps per second end to end (collection + updates) for a
   training profile, measured over a short run. Target: >= 1,000 steps/s on 2 cores.
   With ``--slot-env``, the slot env's training too (``slots: {k: 16}`` on the paper's
   month, each ``--env-config`` file's levers merged in), beside the env's.

BLAS runs one thread (as bench_cost.py): the env's products are small, and a second
thread on a loaded 2-core machine made them several times slower.

    .venv/bin/python bench/bench_env.py [--horizon one_month] [--episodes 10]
        [--train-profile small] [--train-steps 20480] [--skip-train]
        [--env-config config/drl_levers/oed_objective.yaml ...] [--slot-env]

Figures go to stdout.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import sys
import tempfile
import time

for _var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

import numpy as np  # noqa: E402
import yaml  # noqa: E402

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

from carruthers_ros.drl import env as se  # noqa: E402


def env_speed(horizon: str, episodes: int, with_cost: bool, config=None,
              slots: bool = False) -> dict:
    scenario, tables = se.shared_problem(horizon)
    kind = se.ScheduleEnv
    if slots:
        from carruthers_ros.drl.slots import SlotScheduleEnv as kind
        config = se.deep_merge({'slots': {}}, config)
    env = kind(scenario=scenario, tables=tables, cost=None if with_cost else False,
               config=config)
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    steps, t0 = 0, time.perf_counter()
    for ep in range(episodes):
        env.reset(seed=ep)
        while True:
            mask = env.action_masks()
            ok = np.flatnonzero(mask)
            _, _, term, _, _ = env.step(int(ok[rng.integers(len(ok))]))
            steps += 1
            if term:
                break
    wall = time.perf_counter() - t0
    return {'steps': steps, 'wall_s': wall, 'steps_per_s': steps / wall,
            'steps_per_episode': steps / episodes}


def train_speed(horizon: str, profile: str, steps: int, config=None) -> dict:
    from carruthers_ros.drl.training import ProblemSpec, train
    with tempfile.TemporaryDirectory() as out:
        r = train(ProblemSpec(horizon), profile=profile, out=out, total_timesteps=steps,
                  progress_bar=False, verbose=0, profile_overrides={'checkpoint_every': 0},
                  env_overrides=config)
    return {'steps': r.new_timesteps, 'wall_s': r.wall_s, 'steps_per_s': r.steps_per_s}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--horizon', default='one_month')
    p.add_argument('--episodes', type=int, default=10)
    p.add_argument('--train-profile', action='append', default=None,
                   help='profile(s) to time (default: small)')
    p.add_argument('--train-steps', type=int, default=20480)
    p.add_argument('--skip-train', action='store_true')
    p.add_argument('--env-config', action='append', default=[], metavar='YAML',
                   help='also time the env with these overrides (e.g. config/drl_levers/*.yaml)')
    p.add_argument('--slot-env', action='store_true',
                   help='also time the slot env (carruthers/SlotScheduleEnv-v1, drl/slots.py), '
                        "J' off and on, in the same run")
    o = p.parse_args(argv)
    t = time.perf_counter()
    scenario, _ = se.shared_problem(o.horizon)
    print(f'scenario {scenario.name}: {len(scenario.blocks)} blocks, '
          f'{scenario.horizon // scenario.step} cells; scenario + MaskTables '
          f'{time.perf_counter() - t:.1f} s; {os.cpu_count()} cores', flush=True)
    for with_cost in (False, True):
        r = env_speed(o.horizon, o.episodes, with_cost)
        print(f"env, random masked policy, J' {'on ' if with_cost else 'off'}: "
              f"{r['steps_per_s']:,.0f} steps/s ({r['steps']} steps, "
              f"{r['steps_per_episode']:.0f} per episode, {r['wall_s']:.1f} s)", flush=True)
    if o.slot_env:
        for with_cost in (False, True):
            r = env_speed(o.horizon, o.episodes, with_cost, slots=True)
            print(f"slot env, random masked policy, J' {'on ' if with_cost else 'off'}: "
                  f"{r['steps_per_s']:,.0f} steps/s ({r['steps']} steps, "
                  f"{r['steps_per_episode']:.0f} per episode, {r['wall_s']:.1f} s)", flush=True)
    for path in o.env_config:
        with open(path, encoding='utf-8') as f:
            over = yaml.safe_load(f) or {}
        r = env_speed(o.horizon, o.episodes, True, over)
        print(f"env, random masked policy, {path}: {r['steps_per_s']:,.0f} steps/s "
              f"({r['steps']} steps, {r['wall_s']:.1f} s)", flush=True)
        if o.slot_env:
            r = env_speed(o.horizon, o.episodes, True, over, slots=True)
            print(f"slot env, random masked policy, {path}: {r['steps_per_s']:,.0f} steps/s "
                  f"({r['steps']} steps, {r['wall_s']:.1f} s)", flush=True)
    if not o.skip_train:
        levers = {}
        for path in o.env_config:
            with open(path, encoding='utf-8') as f:
                levers = se.deep_merge(levers, yaml.safe_load(f) or {})
        for profile in o.train_profile or ['small']:
            r = train_speed(o.horizon, profile, o.train_steps)
            print(f"training, profile {profile}: {r['steps_per_s']:,.0f} env steps/s end to end "
                  f"({r['steps']} steps in {r['wall_s']:.1f} s)", flush=True)
            if o.slot_env:
                over = se.deep_merge(levers, {'slots': {'k': 16}})
                r = train_speed(o.horizon, profile, o.train_steps, over)
                print(f"training the slot env, profile {profile}"
                      f"{', ' + ' + '.join(o.env_config) if o.env_config else ''}: "
                      f"{r['steps_per_s']:,.0f} env steps/s end to end "
                      f"({r['steps']} steps in {r['wall_s']:.1f} s)", flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
