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
"""The DRL environment, training smoke run and rollout (issue 5) on a 4-day horizon.

The science cost is a small fake with ScienceCost's interface (the real J is
tested in test_cost.py and takes longer); everything else is the mission model.
"""

import json
import math
import time

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from carruthers_ros.drl import env as se
from carruthers_ros.model.validator import PAPER, validate

pytestmark = pytest.mark.unit

START, END = '2025-11-10T00:00:00Z', '2025-11-14T00:00:00Z'


class FakeCost:
    """ScienceCost's interface: J' falls as stars accumulate on a combination."""

    n_ground_truths = 3

    def __init__(self):
        self.calls = 0

    def observations_from_images(self, images):
        out = {}
        for im in images:
            if im.target.startswith('star:') and im.filter != 'BLOCKED':
                out.setdefault((im.channel, im.filter), []).append((im.target, im.duration))
        return out

    def J_partial(self, observations, g):
        self.calls += 1
        return float(sum((1.0 + g) / (1.0 + 1e-3 * sum(s for _, s in rows))
                         for rows in observations.values() if rows))

    def J(self, observations):
        unobserved = 10 - len([k for k, v in observations.items() if v])
        return sum(self.J_partial(observations, g) for g in range(3)) + 3.0 * unobserved


@pytest.fixture(scope='module')
def problem():
    return se.shared_problem(None, START, END)


def make(problem, **config):
    scenario, tables = problem
    return se.ScheduleEnv(scenario=scenario, tables=tables, cost=FakeCost(), config=config)


NO_GUARD = {'guard': {'sci3': False, 'sci5': False, 'sci4_urgent_remaining': 0.0}}


def test_the_env_reads_its_settings_from_training_yaml_only(problem):
    """config/training.yaml's env section is the one source: the held pointing is on."""
    scenario, tables = problem
    section = se.load_training_config()['env']
    env = make(problem)
    assert env.cfg == se.EnvConfig.from_mapping(section)
    assert env.builder.hold_to_next_event is section['hold_to_next_event'] is True
    off = make(problem, hold_to_next_event=False)
    assert off.builder.hold_to_next_event is False
    typed = se.ScheduleEnv(scenario=scenario, tables=tables, cost=FakeCost(),
                           config=env.cfg.replace({'star_visits': 2}))
    assert typed.star_visits == 2 and typed.builder.hold_to_next_event is True
    with pytest.raises(se.EnvConfigError, match='unknown key hold_to_next_evnt'):
        make(problem, hold_to_next_evnt=False)


def random_episode(env, seed, policy=None):
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    trace = [obs]
    rewards = []
    while True:
        mask = env.action_masks()
        raw = super(se._Builder, env.builder).mask()
        assert not (mask[:-1] & ~raw).any(), 'the guard only ever removes choices'
        if not env.guard.on:
            assert mask[env.noop] or env.builder.idle_holds_star(), \
                'without the guard do-nothing is allowed but on a star held past its charge'
        elif not mask[env.noop]:
            assert mask[:-1].any(), ('do-nothing is masked only for a due required sequence '
                                     'or a star held past its charge')
        if env.masking and env.builder.idle_holds_star() and mask[:-1].any():
            assert not mask[env.noop], 'idling on a star outside Regime 1 past its charge'
        a = policy(env, rng) if policy else int(rng.choice(np.flatnonzero(mask)))
        assert mask[a]
        obs, r, term, trunc, info = env.step(a)
        assert env.observation_space.contains(obs)
        assert not trunc
        trace.append(obs)
        rewards.append(r)
        if term:
            return trace, rewards, info


def required_first(env, rng):
    """Random, but takes SCI-3, SCI-4 and a well-timed SCI-5 when the mask allows them."""
    mask, b = env.action_masks(), env.builder
    if mask[env.cal_block] and min(b.earth_imaging().values()) >= 21 * 3600:
        return env.cal_block
    if mask[env.earth_block] and b.time // 86400 not in b.earth_days:
        return env.earth_block
    sci4 = [k for k in env.sci4_blocks if mask[k]]
    if sci4:
        return int(sci4[0])
    stars = np.flatnonzero(mask[:env.n_blocks] & env.is_star)
    if len(stars) and (rng.random() < 0.7 or not mask[env.noop]):
        return int(rng.choice(stars))
    return env.noop if mask[env.noop] else int(rng.choice(np.flatnonzero(mask)))


def test_check_env(problem):
    check_env(make(problem), skip_render_check=True)


def test_registered_and_made_by_id(problem):
    env = gym.make(se.ENV_ID, start_utc=START, end_utc=END, cost=FakeCost())
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    mask = env.unwrapped.action_masks()
    assert mask.dtype == bool and mask.shape == (env.action_space.n,)
    assert env.action_space.n == len(problem[0].blocks) + 1


def test_observation_layout(problem):
    env = make(problem)
    names = env.observation_names()
    assert len(names) == env.observation_space.shape[0] == len(set(names))
    assert names[0] == 'clock'
    assert sum(n.startswith('stars_') for n in names) == 10
    assert sum(n.startswith('count_') for n in names) == env.n_blocks
    assert env.action_names()[-1] == 'do_nothing'


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_mask_matches_builder_and_schedules_pass_inst_power(problem, seed):
    env = make(problem)
    policy = required_first if seed == 2 else None
    _, _, info = random_episode(env, seed, policy)
    assert env.builder.hold_to_next_event              # config/training.yaml's default
    report = validate(env.schedule(), problem[0].rules)
    hard = [v for v in report.violations if v.constraint.startswith(('INST', 'POWER'))]
    assert not hard, report.summary()
    # The paper's reading too: the mask charges a star's held pointing to the next image.
    paper = validate(env.schedule(), problem[0].rules, readings=PAPER)
    assert not [v for v in paper.violations if v.constraint.startswith(('INST', 'POWER'))], \
        paper.summary()
    # The env's SCI-3/4/5 bookkeeping (its rewards) agrees with the validator.
    by = report.by_constraint()
    summary = info['episode_summary']
    assert summary['sci3_missing'] == len(by.get('SCI-3', []))
    assert summary['sci4_missing'] == len(by.get('SCI-4', []))
    assert (summary['sci5_violations'] > 0) == ('SCI-5' in by)


def test_action_masks_are_the_builders(problem):
    env = make(problem, **NO_GUARD)
    env.reset(seed=3)
    rng = np.random.default_rng(3)
    for _ in range(40):
        mask = env.action_masks()
        assert np.array_equal(mask[:-1], super(se._Builder, env.builder).mask())
        _, _, term, _, _ = env.step(int(rng.choice(np.flatnonzero(mask))))
        if term:
            break


@pytest.mark.parametrize('seed', [0, 1, 2, 3])
def test_guard_makes_required_sequences_hold_for_a_random_policy(problem, seed):
    """A uniformly random policy: the guard alone keeps SCI-3/4/5 (and the validator agrees)."""
    env = make(problem)
    _, _, info = random_episode(env, seed)
    report = validate(env.schedule(), problem[0].rules)
    # Only a target with no possible start in the horizon may be missed: no schedule could
    # hold it. (None here: Jupiter, not visible before day 19, is not due in these 4 days.)
    never = {env.scenario.blocks[b].target for k, b in enumerate(env.sci4_blocks)
             if not len(env.guard.sci4_chances[k])}
    left = [v for v in report.violations
            if not (v.constraint == 'SCI-4' and any(repr(t) in v.message for t in never))]
    assert not left, report.summary()
    summary = info['episode_summary']
    assert summary['sci3_missing'] == 0 and summary['sci5_violations'] == 0
    assert summary['sci4_missing'] == len(never)


def test_without_the_guard_a_random_policy_misses_required_sequences(problem):
    """The guard test above can fail: the same random policy, unguarded, breaks SCI-3/4/5."""
    missed = set()
    for seed in range(4):
        env = make(problem, **NO_GUARD)
        random_episode(env, seed)
        by = validate(env.schedule(), problem[0].rules).by_constraint()
        missed |= {k for k in by if k.startswith('SCI-')}
    assert missed & {'SCI-3', 'SCI-4', 'SCI-5'}, missed


def test_guard_forces_a_due_calibration(problem):
    """Once 21 h of Earth imaging have accrued, a possible calibration is the only choice."""
    env = make(problem, guard={'sci4_urgent_remaining': 0.0})     # SCI-4 would be urgent too
    env.reset(seed=0)
    b = env.builder
    while not b.done:
        mask = env.action_masks()
        imaging = min(b.earth_imaging().values())
        if mask[env.cal_block]:
            assert imaging >= env.cal_min - env.guard.cal_first
            assert mask.sum() == 1 and not mask[env.noop]
            return
        # Earth whenever possible (imaging accrues fastest), else wait.
        env.step(env.earth_block if mask[env.earth_block] else env.noop)
    pytest.fail('no calibration became possible in the horizon')


def test_dense_j_partial_is_the_list_form(problem):
    from carruthers_ros.model.cost import ScienceCost
    scenario = problem[0]
    cost = ScienceCost(scenario.instrument, scenario.stars[:40], seed=3)
    dense = cost.dense_seconds()
    obs = {}
    rng = np.random.default_rng(0)
    for (ch, flt) in cost.combinations[:4]:
        for star in rng.choice(40, 6, replace=False):
            target = scenario.stars[int(star)].target
            seconds = int(rng.integers(60, 600))
            obs.setdefault((ch, flt), []).append((target, seconds))
            ci, k = cost.dense_index(ch, flt, target)
            dense[ci, k] += seconds
    for g in range(cost.n_ground_truths):
        assert cost.J_partial_dense(dense, g) == pytest.approx(cost.J_partial(obs, g), rel=1e-12)
    channel = scenario.instrument.channels[0]
    assert cost.dense_index(channel.name, channel.blocked_filter.name,
                            scenario.stars[0].target) is None     # the dark frame: no signal


def test_determinism_with_seed(problem):
    a = random_episode(make(problem), 7)
    b = random_episode(make(problem), 7)
    assert len(a[0]) == len(b[0])
    assert all(np.array_equal(x, y) for x, y in zip(a[0], b[0]))
    assert a[1] == b[1]


def test_masked_action_waits_or_raises(problem):
    env = make(problem)
    env.reset(seed=0)
    masked = np.flatnonzero(~env.action_masks())
    assert len(masked), 'expected some masked block at t0'
    t = env.builder.time
    _, r, _, _, info = env.step(int(masked[0]))
    assert info.get('invalid_action') and env.builder.time > t and not env.builder.placements
    strict = make(problem, invalid_action='raise')
    strict.reset(seed=0)
    with pytest.raises(ValueError, match='masked'):
        strict.step(int(np.flatnonzero(~strict.action_masks())[0]))


def test_unmasked_ablation_executes_anything(problem):
    masked = make(problem)
    masked.reset(seed=0)
    blocked = np.flatnonzero(~masked.action_masks())
    env = make(problem, masking=False)
    env.reset(seed=0)
    assert env.action_masks().all()
    env.step(int(blocked[0]))
    assert len(env.builder.placements) == 1


def test_unmasked_repeat_of_a_sci4_target_is_not_counted_as_met(problem):
    """SCI-4 is 'exactly once': an unmasked repeat fails the summary as it fails the validator."""
    env = make(problem, masking=False)
    env.reset(seed=0)
    target = next(int(b) for k, b in enumerate(env.sci4_blocks) if len(env.guard.sci4_chances[k]))
    env.step(target)
    env.step(target)
    term, info = False, {}
    while not term:
        _, _, term, _, info = env.step(env.noop)
    summary = info['episode_summary']
    assert summary['sci4_repeated'] == 1 and not summary['required_ok']
    twice = [v for v in validate(env.schedule(), problem[0].rules).by_constraint()['SCI-4']
             if 'occurs 2 times' in v.message]
    assert len(twice) == 1, twice


def test_alpha_schedule():
    assert se.alpha(0.0) == pytest.approx(1.0)
    assert se.alpha(1.0) == pytest.approx(30.0)
    assert se.alpha(0.5) == pytest.approx(29 * (1 - math.cos(math.pi / 4)) / 2 + 1)
    assert all(se.alpha(x) <= se.alpha(x + 0.1) for x in np.linspace(0, 0.9, 10))


def test_partial_rewards_telescope(problem):
    """With alpha fixed at 1 and one g, the J' rewards sum to -scale * (last J')."""
    zero = {k: 0.0 for k in ('do_nothing', 'sci3_done', 'sci4_done', 'sci5_done',
                             'sci3_missing', 'sci4_missing', 'sci5_violation')}
    zero['partial'] = {'alpha_min': 1.0, 'alpha_max': 1.0, 'scale': 2.0, 'every_days': 1}
    env = make(problem, reward=zero)
    _, rewards, info = random_episode(env, 4)
    assert env.cost.calls >= 3
    last = info['episode_summary']['j_partial']
    assert sum(rewards) == pytest.approx(-2.0 * last)


@pytest.mark.slow
def test_training_smoke_and_rollout(problem, tmp_path):
    from carruthers_ros.drl.rollout import rollout
    from carruthers_ros.drl.training import ProblemSpec, latest_checkpoint, train
    spec = ProblemSpec(None, START, END)
    started = time.perf_counter()
    result = train(spec, profile='smoke', out=tmp_path, cost=FakeCost(), progress_bar=False,
                   verbose=0, profile_overrides={'checkpoint_every': 128})
    assert result.timesteps >= 256
    assert latest_checkpoint(tmp_path) is not None
    again = train(spec, profile='smoke', out=tmp_path, cost=FakeCost(), progress_bar=False,
                  verbose=0, resume=True, total_timesteps=384)
    assert again.resumed_from and again.timesteps >= 384
    # training.json keeps every segment, each with its own command and env settings: a
    # policy trained in phases with different lever files says what each phase was.
    meta = json.loads((tmp_path / 'training.json').read_text())
    assert meta['env_id'] == se.ENV_ID, 'a policy records the env it was trained on'
    segments = meta['segments']
    assert [s['timesteps_to'] for s in segments] == [result.timesteps, again.timesteps]
    assert segments[0]['timesteps_from'] == 0 and segments[0]['resumed_from'] is None
    assert segments[1]['timesteps_from'] <= result.timesteps
    assert segments[1]['resumed_from'] == again.resumed_from
    assert all(s['argv'] and 'env_overrides' in s for s in segments)
    ro = rollout(spec, result.model_path, episodes=2, workers=1, cost=FakeCost(),
                 progress=False)
    assert len(ro.episodes) == 2
    for e in ro.episodes:
        assert not any(c.startswith(('INST', 'POWER')) for c in e.constraints)
    assert time.perf_counter() - started < 30
    # The rollout as the result type every planner returns (what `drl rollout` writes).
    plan = ro.plan_result(spec.problem()[0])
    chosen = ro.chosen()
    assert plan.method == 'DRL' and plan.variant == chosen.episode
    assert plan.placements == chosen.placements and plan.cost == chosen.cost
    assert plan.feasible == chosen.feasible
    # The A-criterion prior on the star choice: the mask still rules every action.
    prior = rollout(spec, result.model_path, episodes=2, workers=1, cost=FakeCost(),
                    progress=False, gain_prior=2.0)
    for e in prior.episodes:
        assert not any(c.startswith(('INST', 'POWER')) for c in e.constraints)
    with pytest.raises(ValueError, match='gain_prior'):
        rollout(spec, result.model_path, episodes=1, workers=1, cost=FakeCost(),
                progress=False, gain_prior=-1.0)


def test_star_gains_are_had_without_the_observation(problem):
    # A rollout's prior on the star choice reads the drops the gains observation shows,
    # from a policy trained without that observation: the observation must not change.
    seen = make(problem, observation={'gains': True, 'gain_decades': 6})
    plain = make(problem)
    width = len(plain.observation_names())
    with pytest.raises(RuntimeError, match='enable_star_gains'):
        plain.reset(seed=5)
        plain.star_gains()
    plain.enable_star_gains()
    first = seen.observation_names().index(
        f'a_gain_{problem[0].blocks[seen.star_blocks[0]].block_id}')
    obs_seen, _ = seen.reset(seed=5)
    obs_plain, _ = plain.reset(seed=5)
    rng = np.random.default_rng(5)
    star_steps = 0
    while star_steps < 4:
        assert obs_plain.shape == (width,)
        rel = np.maximum(plain.star_gains(), 1e-6)
        assert obs_seen[first:] == pytest.approx(1.0 + np.log10(rel) / 6, abs=1e-6)
        mask = plain.action_masks()
        assert (mask == seen.action_masks()).all()
        stars = np.flatnonzero(mask[:plain.n_blocks] & plain.is_star)
        a = int(rng.choice(stars)) if len(stars) else int(rng.choice(np.flatnonzero(mask)))
        star_steps += int(plain.is_star[a]) if a < plain.n_blocks else 0
        obs_seen, *_ = seen.step(a)
        obs_plain, *_ = plain.step(a)


def test_star_choice_reweighted_keeps_when_and_reorders_which_star():
    import torch
    from carruthers_ros.drl.rollout import star_choice_reweighted
    probs = torch.tensor([0.4, 0.3, 0.2, 0.0, 0.1])     # actions 1..3 are stars, 3 masked
    stars, gains = np.array([1, 2, 3]), np.array([1e-4, 4e-4, 1.0])
    same = star_choice_reweighted(probs, stars, gains, 0.0)
    assert same.tolist() == pytest.approx(probs.tolist())
    out = star_choice_reweighted(probs, stars, gains, 1.0)
    assert float(out[stars].sum()) == pytest.approx(0.5)          # when: the policy's
    assert float(out[0]) == pytest.approx(0.4) and float(out[4]) == pytest.approx(0.1)
    assert float(out[3]) == 0.0                                   # masked stays masked
    # which star: p_k g_k^beta, so star 2 now outweighs star 1 by 0.2*4 : 0.3*1
    assert float(out[2] / out[1]) == pytest.approx(0.2 * 4 / 0.3)
    sharp = star_choice_reweighted(probs, stars, gains, 50.0)
    assert float(sharp[2]) == pytest.approx(0.5) and float(sharp[1]) < 1e-12


@pytest.mark.slow
def test_grouped_vec_env_matches_dummy(problem):
    from stable_baselines3.common.vec_env import DummyVecEnv
    from carruthers_ros.drl.training import GroupedSubprocVecEnv
    fns = [lambda: make(problem) for _ in range(3)]
    grouped, dummy = GroupedSubprocVecEnv(fns, 2), DummyVecEnv(fns)
    try:
        for v in (grouped, dummy):
            v.seed(5)
        oa, ob = grouped.reset(), dummy.reset()
        assert np.array_equal(oa, ob)
        for _ in range(30):
            ma = np.stack(grouped.env_method('action_masks'))
            mb = np.stack(dummy.env_method('action_masks'))
            assert np.array_equal(ma, mb)
            actions = np.array([int(np.flatnonzero(m)[-2 if m.sum() > 1 else -1]) for m in ma])
            oa, ra, da, _ = grouped.step(actions)
            ob, rb, db, _ = dummy.step(actions)
            assert np.array_equal(oa, ob) and np.allclose(ra, rb) and np.array_equal(da, db)
    finally:
        grouped.close()


def _first_window_moved(scenario):
    """The scenario after a blackout update: its first window two hours later."""
    from carruthers_ros.model.blackouts import BlackoutChange, apply_change
    w = scenario.blackouts.windows[0]
    return scenario.with_blackouts(apply_change(
        scenario.blackouts,
        BlackoutChange(scenario.blackouts.revision, shift=((w.window_id, 7200),)),
        scenario.blackout_rules))


@pytest.mark.slow
def test_plan_cycle_warm_start_then_policy(problem, tmp_path):
    """The scheduler node's DRL cycle: train on a prepared scenario, then reuse the policy;
    after a blackout change the previous cycle's policy is warm-started, never restarted."""
    from carruthers_ros.cycle.drl_cycle import plan_cycle
    from carruthers_ros.cycle.request import PlannerSettings
    from carruthers_ros.drl.policies import policy_fingerprint
    scenario = problem[0]
    seen = []
    first = plan_cycle(scenario, PlannerSettings(scratch_steps=128, rollouts=2,
                                                 training_profile='smoke', general_policy=False,
                                                 run_dir=str(tmp_path / 'c1')),
                       lambda *a: seen.append(a))
    assert {a[0] for a in seen} == {'training', 'rollout'}
    assert len(first.episodes) == 2 and first.placements
    assert not any(c.startswith(('INST', 'POWER')) for c in first.episodes[0].constraints)
    assert policy_fingerprint(first.policy_path) == scenario.fingerprint()
    # Same scenario: the policy is used as is, even with warm_start_steps set.
    again = plan_cycle(scenario, PlannerSettings(last_policy=first.policy_path, rollouts=1,
                                                 warm_start_steps=128, training_profile='smoke',
                                                 run_dir=str(tmp_path / 'c2')), lambda *a: None)
    assert again.policy_path == first.policy_path and len(again.episodes) == 1
    assert any('no retraining' in n for n in again.notes), again.notes
    # The rollout's A-criterion prior on the star choice, from the settings, said in notes.
    prior = plan_cycle(scenario, PlannerSettings(last_policy=first.policy_path, rollouts=1,
                                                 rollout_gain_prior=2.0), lambda *a: None)
    assert any('to the power 2 (rollout_gain_prior)' in n for n in prior.notes), prior.notes
    assert not any(c.startswith(('INST', 'POWER')) for c in prior.episodes[0].constraints)
    with pytest.raises(ValueError, match='rollout_gain_prior'):
        PlannerSettings(rollout_gain_prior=float('nan')).check()
    # A blackout update: the previous policy is trained further on the new revision.
    moved = _first_window_moved(scenario)
    third = plan_cycle(moved, PlannerSettings(last_policy=first.policy_path, rollouts=1,
                                              warm_start_steps=128, training_profile='smoke',
                                              run_dir=str(tmp_path / 'c3')), lambda *a: None)
    assert third.policy_path == str(tmp_path / 'c3' / 'model.zip')
    assert any(f'from {first.policy_path}' in n for n in third.notes), third.notes
    assert policy_fingerprint(third.policy_path) == moved.fingerprint()
    with pytest.raises(ValueError, match='policy_path'):
        plan_cycle(scenario, PlannerSettings(general_policy=False), lambda *a: None)
    with pytest.raises(ValueError, match='no policy'):       # warm starts need a policy
        plan_cycle(scenario, PlannerSettings(warm_start_steps=128, general_policy=False),
                   lambda *a: None)


@pytest.mark.slow
def test_a_warm_start_trains_on_in_the_env_its_policy_learned_in(problem, tmp_path):
    """A policy trained with env levers (the shipped one: one visit a star) keeps them."""
    from carruthers_ros.cycle.drl_cycle import plan_cycle
    from carruthers_ros.cycle.request import PlannerSettings
    from carruthers_ros.drl.policies import trained_env
    from carruthers_ros.drl.training import ProblemSpec, train
    scenario, tables = problem
    base = train(ProblemSpec.of(scenario, tables), profile='smoke', out=tmp_path / 'base',
                 total_timesteps=128, env_overrides={'star_visits': 1}, progress_bar=False,
                 verbose=0)
    assert trained_env(base.model_path)['star_visits'] == 1
    moved = _first_window_moved(scenario)
    warm = plan_cycle(moved, PlannerSettings(last_policy=base.model_path, rollouts=1,
                                             warm_start_steps=128, training_profile='smoke',
                                             run_dir=str(tmp_path / 'warm')), lambda *a: None)
    assert warm.policy_path == str(tmp_path / 'warm' / 'model.zip')
    assert trained_env(warm.policy_path)['star_visits'] == 1


@pytest.mark.slow
def test_drl_cycle_without_a_policy_falls_back_to_the_heuristic_and_says_so(problem):
    from dataclasses import replace
    from carruthers_ros.cycle.planning_cycle import run_planning_cycle
    from carruthers_ros.cycle.request import CycleRequest, PlannerSettings
    scenario = problem[0]
    request = CycleRequest(config=scenario.config, start_utc=START, end_utc=END,
                           blackouts=tuple((w.start, w.duration, w.reason, w.window_id)
                                           for w in scenario.blackouts.windows),
                           revision=scenario.blackouts.revision, cycle=1,
                           settings=PlannerSettings(planner='drl', heuristic='baseline',
                                                    variants=1, warm_start_steps=0,
                                                    general_policy=False))
    result = run_planning_cycle(request, lambda *a: None)
    assert result.method.startswith('heuristic') and result.feasible in (True, False)
    assert 'drl planner unavailable' in result.notes[0] and result.policy_path == ''
    with pytest.raises(ValueError, match='no policy'):
        run_planning_cycle(replace(request, settings=replace(request.settings,
                                                             fallback_heuristic=False)),
                           lambda *a: None)


def test_cost_seed_pool_draws_one_noise_seed_per_episode(problem):
    scenario, tables = problem
    env = se.ScheduleEnv(scenario=scenario, tables=tables, config={'cost_seeds': [3, 5]})
    drawn = {env.reset(seed=s)[1]['cost_seed'] for s in range(12)}
    assert drawn == {3, 5}
    assert env.cost is se.shared_cost(scenario, env.cost_seed)
    # The same trajectory scored on two noise draws: J' (the reward) differs.
    finals = {}
    for s in (3, 5):
        env.reset(seed=0, options={'cost_seed': s})
        rng = np.random.default_rng(0)
        term, info = False, {}
        while not term:
            _, _, term, _, info = env.step(required_first(env, rng))
        finals[s] = info['episode_summary']['j_partial']
    assert finals[3] != pytest.approx(finals[5], rel=1e-6), finals
    with pytest.raises(ValueError, match='not in the pool'):
        env.reset(seed=0, options={'cost_seed': 7})
    # A cost handed in is used as is (rollouts score on their own seed).
    fixed = se.ScheduleEnv(scenario=scenario, tables=tables, cost=FakeCost(),
                           config={'cost_seeds': [3, 5]})
    assert not fixed.cost_pool and isinstance(fixed.cost, FakeCost)
    with pytest.raises(ValueError, match='cost_seeds'):
        se.ScheduleEnv(scenario=scenario, tables=tables, cost=FakeCost(),
                       config={'cost_seeds': [-1]})


def _episode_with_actions(env, seed):
    """A required_first episode; returns its actions, per-step rewards and final info."""
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    actions, rewards, term, info = [], [], False, {}
    while not term:
        a = required_first(env, rng)
        _, r, term, _, info = env.step(a)
        actions.append(a)
        rewards.append(r)
    return actions, np.array(rewards), info


def test_star_second_charges_each_star_block_its_star_time(problem):
    """Issue #17: reward.star_second costs exactly c x (first image to last image end)."""
    c = 1e-4
    base = _episode_with_actions(make(problem), 2)
    env = make(problem, reward={'star_second': c})
    costed = _episode_with_actions(env, 2)
    assert base[0] == costed[0], 'the policy does not see rewards: same actions'
    spans = np.array([env.star_span_s[a] if a < env.n_blocks else 0.0 for a in base[0]])
    assert (spans > 0).sum() > 5
    assert np.allclose(costed[1] - base[1], -c * spans)
    blk = env.scenario.blocks[int(np.flatnonzero(env.is_star)[0])]
    assert env.star_span_s[int(np.flatnonzero(env.is_star)[0])] == (
        blk.duration - blk.first_image_offset)


@pytest.mark.parametrize('cap', [0.0, 1.0])
def test_oed_potential_with_gamma_one_sums_to_the_criterions_drop(problem, cap):
    """gamma 1: the shaping telescopes to -scale (log A_T - log A_0), A capped at a_cap."""
    scale = 3.0
    base = _episode_with_actions(make(problem), 5)
    env = make(problem, reward={'oed_potential': {'scale': scale, 'gamma': 1.0,
                                                  'a_cap': cap}})
    shaped = _episode_with_actions(env, 5)
    assert base[0] == shaped[0]
    # The criterion re-computed from scratch (re-inverted, not rank-one updated).
    fresh = env._oed_cost.oed_state(env.star_observations())
    a0, a_t = env._oed_cost.oed_state().a_value(), fresh.a_value()
    if cap:
        a0, a_t = min(a0, cap), min(a_t, cap)
    assert a_t < a0
    assert float(np.sum(shaped[1] - base[1])) == pytest.approx(
        -scale * (math.log(a_t) - math.log(a0)), rel=1e-6)


def test_oed_potential_with_gamma_below_one_is_gamma_phi_next_minus_phi(problem):
    env = make(problem, reward={'oed_potential': {'scale': 2.0, 'gamma': 0.9}})
    base = _episode_with_actions(make(problem), 1)
    shaped = _episode_with_actions(env, 1)
    d = shaped[1] - base[1]
    # Phi after each step, recomputed from the same actions on a fresh env.
    env2 = make(problem, reward={'oed_potential': {'scale': 2.0, 'gamma': 0.9}})
    env2.reset(seed=1)
    phis = [env2.potential.phi]
    for a in base[0]:
        env2.step(a)
        phis.append(env2.potential.phi)
    phis = np.array(phis)
    assert np.allclose(d, 0.9 * phis[1:] - phis[:-1], rtol=1e-9, atol=1e-9)
    assert (d[np.array(base[0]) == env.noop] != 0).any(), 'a wait is charged (gamma-1) Phi'


def test_star_cost_and_oed_potential_are_off_by_default(problem):
    env = make(problem)
    assert env.star_second == 0.0 and env._oed_cost is None
    with pytest.raises(ValueError, match='oed_potential.criterion'):
        make(problem, reward={'oed_potential': {'scale': 1.0, 'criterion': 'e'}})
    with pytest.raises(ValueError, match='star_second'):
        make(problem, reward={'star_second': -1.0})


def test_star_visits_masks_a_star_once_it_has_been_observed_that_often(problem):
    """Issue #17: env.star_visits (ours) takes repeats out of the mask, nothing else."""
    from collections import Counter
    capped = make(problem, star_visits=1)
    rng = np.random.default_rng(3)
    capped.reset(seed=3)
    done, offered_again = False, 0
    while not done:
        mask = capped.action_masks()
        seen = capped.is_star & (capped.builder.executed >= 1)
        offered_again += int((mask[:capped.n_blocks] & seen).sum())
        stars = np.flatnonzero(mask[:capped.n_blocks] & capped.is_star)
        a = int(rng.choice(stars)) if len(stars) else int(rng.choice(np.flatnonzero(mask)))
        _, _, done, _, _ = capped.step(a)
    assert offered_again == 0
    sc = capped.scenario
    counts = Counter(sc.blocks[b].target for b, _ in capped.placements()
                     if sc.blocks[b].kind == 'star')
    assert counts and max(counts.values()) == 1
    # Uncapped, the same star-first policy repeats stars.
    free = make(problem)
    rng = np.random.default_rng(3)
    free.reset(seed=3)
    done = False
    while not done:
        mask = free.action_masks()
        stars = np.flatnonzero(mask[:free.n_blocks] & free.is_star)
        a = int(rng.choice(stars)) if len(stars) else int(rng.choice(np.flatnonzero(mask)))
        _, _, done, _, _ = free.step(a)
    again = Counter(sc.blocks[b].target for b, _ in free.placements()
                    if sc.blocks[b].kind == 'star')
    assert max(again.values()) > 1
    for bad in (-1, 0.5, True):
        with pytest.raises(ValueError, match='star_visits'):
            make(problem, star_visits=bad)


@pytest.mark.slow
def test_chances_count_the_static_starts_left_by_the_regime_of_the_span(problem):
    """Issue #17: observation.chances, checked against the regimes read cell by cell."""
    scenario, tables = problem
    env = make(problem, observation={'chances': True, 'chance_grid_s': 600})
    names = env.observation_names()
    first = names.index(f'regime1_starts_left_{scenario.blocks[env.star_blocks[0]].block_id}')
    assert len(names) == len(make(problem).observation_names()) + 3 * len(env.star_blocks)
    regime = scenario.regimes.regime
    grid = 600 // scenario.step
    scale = np.log1p(tables.n_cells)
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    checked = 0
    previous = obs[first:]
    while True:
        c = env.builder.cell
        row = -(-c // grid) * grid
        for i in rng.choice(len(env.star_blocks), 3, replace=False):
            b = env.star_blocks[i]
            target = tables.target_index[b]
            counts = [0, 0, 0]
            for s in np.flatnonzero(tables.static_ok[row:, b]) + row:
                worst = regime[target, s + tables.first[b]:s + tables.end[b]].max()
                counts[0] += worst == 1
                counts[1] += worst <= 2
                counts[2] += 1
            expected = np.log1p(counts) / scale
            np.testing.assert_allclose(obs[first + 3 * i:first + 3 * i + 3], expected, atol=1e-6)
            checked += 1
        assert (obs[first:] <= previous + 1e-7).all(), 'chances only ever run out'
        previous = obs[first:]
        mask = env.action_masks()
        obs, _, done, _, _ = env.step(int(rng.choice(np.flatnonzero(mask))))
        if done or checked > 60:
            break
    for bad in (0, 45, -600):
        with pytest.raises(ValueError, match='chance_grid_s'):
            make(problem, observation={'chances': True, 'chance_grid_s': bad})


def test_new_stars_first_masks_repeats_only_while_a_new_star_is_allowed(problem):
    """Issue #17: env.new_stars_first (ours) on top of star_visits."""
    env = make(problem, star_visits=2, new_stars_first=True)
    plain = make(problem, star_visits=2)
    rng = np.random.default_rng(5)
    env.reset(seed=5)
    plain.reset(seed=5)
    repeats_offered = repeats_masked = 0
    done = False
    while not done:
        mask = env.action_masks()
        # The same state without the rule: what it leaves out is exactly the repeats, and
        # only while a star not yet observed is allowed.
        plain.builder, plain.is_star = env.builder, env.is_star
        plain._refresh_mask()
        other = plain.action_masks()
        executed = env.builder.executed
        new = other[:env.n_blocks] & env.is_star & (executed == 0)
        repeat = other[:env.n_blocks] & env.is_star & (executed > 0)
        expected = other.copy()
        if new.any():
            expected[:env.n_blocks] &= ~repeat
            repeats_masked += int(repeat.sum())
        else:
            repeats_offered += int(repeat.sum())
        np.testing.assert_array_equal(mask, expected)
        stars = np.flatnonzero(mask[:env.n_blocks] & env.is_star)
        a = int(rng.choice(stars)) if len(stars) else int(rng.choice(np.flatnonzero(mask)))
        _, _, done, _, _ = env.step(a)
    assert repeats_masked and repeats_offered
    with pytest.raises(ValueError, match='new_stars_first'):
        make(problem, new_stars_first='yes')


def allowed_without_the_rule(plain, env):
    """Return what ``plain`` (the env without the rule under test) allows in ``env``'s state."""
    plain.builder = env.builder
    plain._refresh_mask()
    return plain.action_masks()


def test_regime3_rationing_keeps_regime3_for_the_stars_that_need_it(problem):
    """Issue #17: MaskTables.regime3_rationed, checked against the regimes read cell by cell."""
    scenario, tables = problem
    slack = 60                                       # cells
    rationed = tables.regime3_rationed(slack * scenario.step)
    regime = scenario.regimes.regime
    assert rationed.shape == tables.static_ok.shape
    assert not (rationed & ~tables.static_ok).any(), 'rationing only takes starts away'
    others = [b for b, kind in enumerate(tables.kind) if kind != 'star']
    np.testing.assert_array_equal(rationed[:, others], tables.static_ok[:, others])
    kinds = {'outside': 0, 'only_regime3': 0}
    for b in [b for b, kind in enumerate(tables.kind) if kind == 'star']:
        starts = np.flatnonzero(tables.static_ok[:, b])
        if not len(starts):
            continue
        # Regime-3 cells of each start's span (first image to end), by a sliding window.
        row = np.concatenate((regime[tables.target_index[b]] == 3,
                              np.zeros(tables.end[b], dtype=bool)))
        width = int(tables.end[b] - tables.first[b])
        windows = np.lib.stride_tricks.sliding_window_view(row, width).sum(axis=1)
        in3 = windows[starts + tables.first[b]]
        kept = rationed[starts, b]
        if (in3 == 0).any():
            kinds['outside'] += 1
            np.testing.assert_array_equal(kept, in3 == 0)
        else:
            kinds['only_regime3'] += 1
            np.testing.assert_array_equal(kept, in3 <= in3.min() + slack)
    assert kinds['outside'] and kinds['only_regime3'], kinds


def test_ration_regime3_masks_exactly_the_rationed_star_starts(problem):
    """Issue #17: env.ration_regime3 (ours): the mask less the starts rationing takes away."""
    scenario, tables = problem
    env = make(problem, ration_regime3=True, ration_regime3_slack_min=30)
    plain = make(problem)
    rationed = tables.regime3_rationed(30 * 60)
    rng = np.random.default_rng(3)
    env.reset(seed=3)
    plain.reset(seed=3)
    removed = 0
    done = False
    while not done:
        mask = env.action_masks()
        other = allowed_without_the_rule(plain, env)
        stars = env.is_star
        c = env.builder.cell
        expected = other[:env.n_blocks] & (rationed[c] | ~stars)
        np.testing.assert_array_equal(mask[:env.n_blocks], expected)
        removed += int((other[:env.n_blocks] & ~expected).sum())
        _, _, done, _, _ = env.step(int(rng.choice(np.flatnonzero(mask))))
    assert removed, 'rationing never took a start away: the test proves nothing'
    for bad in ({'ration_regime3': 'yes'}, {'ration_regime3_slack_min': -1}):
        with pytest.raises(ValueError, match='ration_regime3'):
            make(problem, **bad)


def test_star_budget_masks_exactly_the_star_blocks_that_would_go_over_it(problem):
    """Issue #17: env.star_budget (ours), time on stars as a mask, counted as StarBudget does."""
    scenario, tables = problem
    budget = {'fraction': 0.3, 'pacing': 'linear', 'slack': 0.02}
    env = make(problem, star_budget=budget)
    plain = make(problem)
    rng = np.random.default_rng(11)
    env.reset(seed=11)
    plain.reset(seed=11)
    span = np.array([b.duration - b.first_image_offset if b.kind == 'star' else 0
                     for b in scenario.blocks])
    used, removed = 0, 0
    done = False
    while not done:
        mask = env.action_masks()
        other = allowed_without_the_rule(plain, env)
        c = env.builder.cell
        ends = (c + tables.end) * scenario.step
        room = np.minimum(0.3 * scenario.horizon, 0.3 * ends + 0.02 * scenario.horizon) - used
        expected = other[:env.n_blocks] & ~(env.is_star & (span > room))
        np.testing.assert_array_equal(mask[:env.n_blocks], expected)
        removed += int((other[:env.n_blocks] & ~expected).sum())
        stars = np.flatnonzero(mask[:env.n_blocks] & env.is_star)
        a = int(rng.choice(stars)) if len(stars) else int(rng.choice(np.flatnonzero(mask)))
        used += int(span[a]) if a < env.n_blocks else 0
        _, _, done, _, _ = env.step(a)
    assert removed, 'the budget never bound: the test proves nothing'
    assert used <= 0.3 * scenario.horizon
    for bad in ({'fraction': 0}, {'fraction': 0.5, 'visits': 2}, 'half'):
        with pytest.raises(ValueError, match='star_budget'):
            make(problem, star_budget=bad)


@pytest.mark.slow
def test_gains_are_each_star_blocks_drop_in_the_a_criterion_now(problem):
    """Issue #17: observation.gains, checked against OED states re-built from scratch.

    The env keeps the gains by Sherman-Morrison, combination by combination; here each one is
    re-derived from `ScienceCost.oed_state(observations)` (Cholesky re-inversion) with and
    without the block.
    """
    scenario, _ = problem
    env = make(problem, observation={'gains': True, 'gain_decades': 6})
    names = env.observation_names()
    first = names.index(f'a_gain_{scenario.blocks[env.star_blocks[0]].block_id}')
    assert len(names) == len(make(problem).observation_names()) + len(env.star_blocks)
    cost = env._oed_cost
    obs, _ = env.reset(seed=3)
    rng = np.random.default_rng(3)
    star_steps = checked = 0
    while star_steps < 6:
        seen = {key: sorted(per.items()) for key, per in env._star_secs.items()}
        a_now = cost.oed_state(seen).a_value()
        for i in rng.choice(len(env.star_blocks), 4, replace=False):
            b = int(env.star_blocks[i])
            more = {key: list(rows) for key, rows in seen.items()}
            for key, target, seconds in env.star_items[b]:
                more.setdefault(key, []).append((target, seconds))
            rel = (a_now - cost.oed_state(more).a_value()) / a_now
            expected = max(0.0, 1.0 + math.log10(max(rel, 1e-6)) / 6)
            assert obs[first + i] == pytest.approx(expected, abs=1e-5), (b, rel)
            checked += 1
        mask = env.action_masks()
        stars = np.flatnonzero(mask[:env.n_blocks] & env.is_star)
        a = int(rng.choice(stars)) if len(stars) else int(rng.choice(np.flatnonzero(mask)))
        star_steps += int(env.is_star[a]) if a < env.n_blocks else 0
        obs, _, done, _, _ = env.step(a)
        assert not done
    assert checked >= 24
    assert obs[first:].max() < 1.0, 'after the first stars no block is worth all of A'
    with pytest.raises(ValueError, match='gain_decades'):
        make(problem, observation={'gains': True, 'gain_decades': 0})
