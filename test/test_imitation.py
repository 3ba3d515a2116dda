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
"""Imitation warm start (issue #17): the replay of a heuristic's plan and the clone's contract."""

import numpy as np
import pytest

from carruthers_ros.drl.imitation import build_model, clone, replay
from carruthers_ros.drl.training import ProblemSpec, make_env
from carruthers_ros.planners.heuristics import HeuristicPlanner

pytestmark = pytest.mark.unit

START, END = '2025-11-10T00:00:00Z', '2025-11-14T00:00:00Z'


class NoScience:
    """A cost that pays nothing (the replay needs no J')."""

    n_ground_truths = 1

    def observations_from_images(self, images):
        return {}

    def J_partial(self, observations, g):
        return 0.0

    def J(self, observations):
        return 0.0


@pytest.fixture(scope='module')
def spec():
    return ProblemSpec(None, START, END)


@pytest.fixture(scope='module')
def expert(spec):
    scenario, tables = spec.problem()
    plan = HeuristicPlanner(scenario, 'baseline', tables=tables).plan_variant(0)
    env = make_env(spec, {'masking': True}, NoScience())
    return plan, env, replay(env, plan.placements)


def test_replay_records_legal_decisions_and_rebuilds_the_plan(expert):
    plan, env, ep = expert
    n = ep.decisions
    assert ep.observations.shape == (n, env.observation_space.shape[0])
    assert ep.masks.shape == (n, env.action_space.n)
    assert ep.masks[np.arange(n), ep.actions].all(), 'every expert action is allowed'
    # The heuristic and the env walk the same builder, but the guard runs the SCI-4 targets at
    # their first chance where the heuristic runs the day's Earth sequence first: the first
    # hours part (31 of 50 blocks rebuilt on these 4 days when written; 94.5 % on the month).
    assert ep.match_rate >= 0.55, (ep.matched, len(ep.planned))
    assert ep.built[-1] in ep.planned, 'the replay comes back into step with the plan'
    assert ep.built == env.placements()


def test_replaying_the_envs_own_schedule_is_exact(expert):
    _, env, ep = expert
    again = replay(env, ep.built)
    assert again.built == ep.built and again.match_rate == 1.0 and again.fallbacks == 0
    assert np.array_equal(again.actions, ep.actions)


@pytest.mark.slow
def test_the_clone_fits_saves_and_loads_as_maskable_ppo(spec, expert, tmp_path):
    from sb3_contrib import MaskablePPO
    _, _, ep = expert
    model, _, _ = build_model(spec, 'smoke', seed=0, cost=NoScience())
    losses, acc = clone(model, [ep], epochs=8, batch_size=64, learning_rate=3e-3)
    assert losses[-1] < losses[0]
    assert acc > 0.5
    path = tmp_path / 'model.zip'
    model.save(str(path))
    loaded = MaskablePPO.load(str(path), device='cpu')
    obs, masks = ep.observations[:16], ep.masks[:16]
    a1, _ = model.predict(obs, action_masks=masks, deterministic=True)
    a2, _ = loaded.predict(obs, action_masks=masks, deterministic=True)
    assert np.array_equal(a1, a2)
    assert masks[np.arange(16), a2].all()


@pytest.mark.slow
def test_training_continues_from_the_clone(spec, expert, tmp_path):
    import torch
    from sb3_contrib import MaskablePPO
    from carruthers_ros.drl.training import train
    _, _, ep = expert
    model, _, _ = build_model(spec, 'smoke', seed=0, cost=NoScience())
    clone(model, [ep], epochs=2, batch_size=64)
    model.save(str(tmp_path / 'bc.zip'))
    # One update (2 envs x 64 steps) with the policy frozen: only the value head moves.
    result = train(spec, profile='smoke', out=tmp_path / 'ft', cost=NoScience(),
                   progress_bar=False, verbose=0, init_model=tmp_path / 'bc.zip',
                   total_timesteps=128, critic_warmup=1)
    assert result.resumed_from == str(tmp_path / 'bc.zip') and result.timesteps >= 128
    after = MaskablePPO.load(result.model_path, device='cpu').policy.state_dict()
    before = model.policy.state_dict()
    moved = {k for k in before if not torch.equal(before[k], after[k])}
    assert moved and all(k.startswith(('mlp_extractor.value_net', 'value_net')) for k in moved)
