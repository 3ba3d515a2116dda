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
"""The slot env (candidate-independent spaces): slots, masks, windows, draws, one policy.

Short horizons and few stars; the science cost of the J' rewards is off (the slots' gains
are the mission ScienceCost's noise-free OED state, as ScheduleEnv's gains).
"""

import json
import math
from datetime import datetime, timedelta

import gymnasium as gym
import numpy as np
import pytest
import yaml
from gymnasium.utils.env_checker import check_env

from carruthers_ros.drl import env as se
from carruthers_ros.drl import slots as sl
from carruthers_ros.model.paths import find_data_file
from carruthers_ros.model.validator import validate_readings

pytestmark = pytest.mark.unit

START, END = '2025-11-10T00:00:00Z', '2025-11-14T00:00:00Z'
K = 8


@pytest.fixture(scope='module')
def problem():
    return se.shared_problem(None, START, END)


def make(problem, k=K, **config):
    scenario, tables = problem
    return sl.SlotScheduleEnv(scenario=scenario, tables=tables, cost=False,
                              config={'slots': {'k': k}, **config})


def test_check_env_and_registered_id(problem):
    check_env(make(problem), skip_render_check=True)
    env = gym.make(sl.SLOT_ENV_ID, start_utc=START, end_utc=END, cost=False,
                   config={'slots': {'k': K}})
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert env.action_space.n == K + 4
    assert info['horizon'] == (START, END)
    names = env.unwrapped.observation_names()
    assert len(names) == len(set(names)) == env.observation_space.shape[0]


def test_slots_hold_the_best_allowed_stars_by_gain_per_second(problem):
    env = make(problem)
    inner = env.inner
    rng = np.random.default_rng(3)
    env.reset(seed=3)
    checked = 0
    done = False
    while not done:
        mask, blocks, inner_mask = env.action_masks(), env.slot_blocks(), inner.action_masks()
        # Star slots: the K allowed star blocks with the largest gain per second, best first.
        allowed = inner.star_blocks[inner_mask[inner.star_blocks]]
        rate = {int(b): g / max(s, 1.0) for b, g, s in zip(
            inner.star_blocks, inner.star_gains(), inner.star_span_s[inner.star_blocks])}
        ranked = sorted(allowed, key=lambda b: -rate[int(b)])
        want = ranked[:K]
        got = [int(b) for b in blocks[:K] if b >= 0]
        assert len(got) == min(K, len(allowed))
        assert [rate[b] for b in got] == pytest.approx([rate[int(b)] for b in want])
        assert sorted(rate[b] for b in got) == [rate[b] for b in reversed(got)]
        # The required sequences and do-nothing, each in its own slot, when allowed.
        assert (blocks[K] >= 0) == inner_mask[inner.earth_block]
        assert (blocks[K + 1] >= 0) == inner_mask[inner.cal_block]
        sci4 = [b for b in inner.sci4_blocks if inner_mask[b]]
        if sci4:
            last = dict(zip(inner.sci4_blocks, inner.sci4_last))
            assert last[blocks[K + 2]] == min(last[b] for b in sci4)
        else:
            assert blocks[K + 2] == -1
        assert blocks[-1] == inner.noop and mask[-1] == inner_mask[inner.noop]
        # A slot is allowed exactly when it holds a block the wrapped env allows.
        assert (mask[:-1] == (blocks[:-1] >= 0)).all()
        assert all(inner_mask[b] for b in blocks[:-1] if b >= 0)
        checked += int(len(got) > 1)
        a = int(rng.choice(np.flatnonzero(mask)))
        before = len(env.placements())
        _, _, done, _, _ = env.step(a)
        if a != env.noop_slot:
            assert env.placements()[before][0] == blocks[a], 'a slot executes its block'
    assert checked > 10


def test_slot_gains_and_choice_equal_the_reinverted_reference(problem):
    """The incremental gains (OEDState.add_block, block_drops) against a slow reference.

    The reference re-inverts each combination's information after every star block
    (OEDState.add) and scores every star block from scratch (ScienceCost.score_candidates);
    the star slots are the reference's best allowed by gain per second, ties aside.
    """
    env = make(problem)
    inner = env.inner
    cost = inner._oed_cost
    env.reset(seed=11)
    exact = cost.oed_state()
    candidates = [(inner.star_items[n][0][1], {cf: t for cf, _, t in inner.star_items[n]})
                  for n in inner.star_blocks]
    span = np.maximum(inner.star_span_s[inner.star_blocks], 1.0)
    row_of = {int(b): r for r, b in enumerate(inner.star_blocks)}
    rng = np.random.default_rng(11)
    done, stars = False, 0
    while not done:
        ref = cost.score_candidates(exact, candidates, 'A') / exact.a_value()
        assert inner.star_gains() == pytest.approx(ref, rel=1e-7, abs=0)
        allowed = np.flatnonzero(inner.action_masks()[inner.star_blocks])
        want = np.sort(ref[allowed] / span[allowed])[::-1][:K]
        got = env.slot_blocks()[:K]
        rows = [row_of[int(b)] for b in got if b >= 0]
        assert ref[rows] / span[rows] == pytest.approx(want, rel=1e-7)
        before = len(env.placements())
        _, _, done, _, _ = env.step(int(rng.choice(np.flatnonzero(env.action_masks()))))
        for b, _ in env.placements()[before:]:
            for (ch, flt), target, t in inner.star_items[b]:
                exact.add(target, ch, flt, t)
            stars += int(b in row_of)
    assert stars > 20


def test_slot_features_say_the_block_they_hold(problem):
    env = make(problem)
    t = env.tables
    obs, _ = env.reset(seed=1)
    width = len(sl.SLOT_FEATURES)
    n_global = len(env.observation_names()) - env.n_slots * width
    col = {f: i for i, f in enumerate(sl.SLOT_FEATURES)}
    rng = np.random.default_rng(1)
    seen = 0
    for _ in range(60):
        c = env.builder.cell
        feats = obs[n_global:].reshape(env.n_slots, width)
        for slot, b in enumerate(env.slot_blocks()[:-1]):
            if b < 0:
                assert feats[slot, col['filled']] == 0
                continue
            seen += 1
            assert feats[slot, col['filled']] == 1
            run = np.flatnonzero(~t.static_ok[c:, b])
            visible = run[0] if run.size else t.n_cells - c
            assert feats[slot, col['visible']] == pytest.approx(min(1, visible / t.day), abs=1e-6)
            n2 = t.span_cells_in(b, 2)[c] / (t.end[b] - t.first[b])
            n3 = t.span_cells_in(b, 3)[c] / (t.end[b] - t.first[b])
            assert feats[slot, col['regime2']] == pytest.approx(n2, abs=1e-6)
            assert feats[slot, col['regime3']] == pytest.approx(n3, abs=1e-6)
            assert feats[slot, col['new']] == float(env.builder.executed[b] == 0)
            kind = 'star' if slot < K else sl.SLOT_KINDS[slot - K + 1]
            assert feats[slot, col[f'kind_{kind}']] == 1
            assert feats[slot, [col[f'kind_{k}'] for k in sl.SLOT_KINDS]].sum() == 1
        if (env.slot_blocks()[:K] >= 0).sum() > 1:
            rates = feats[:K, col['gain_rate']]
            assert rates[0] == 1 and (np.diff(rates[rates > 0]) <= 1e-6).all()
        obs, _, done, _, _ = env.step(int(rng.choice(np.flatnonzero(env.action_masks()))))
        if done:
            break
    assert seen > 50


def test_start_windows_count_the_static_starts_of_each_block(problem):
    t = problem[1]
    w = sl.StartWindows(t)
    rng = np.random.default_rng(0)
    blocks = rng.integers(t.n_blocks, size=300)
    cells = rng.integers(t.n_cells, size=300)
    for b, c in zip(blocks, cells):
        visible, left = w.at(np.array([b]), int(c))
        ok = t.static_ok[c:, b]
        stop = np.flatnonzero(~ok)
        assert visible[0] == (stop[0] if stop.size else ok.size)
        assert left[0] == ok.sum()
    # Many blocks in one call agree with one at a time.
    c = int(cells[0])
    vis, left = w.at(np.arange(t.n_blocks), c)
    for b in range(0, t.n_blocks, 7):
        one = w.at(np.array([b]), c)
        assert (vis[b], left[b]) == (one[0][0], one[1][0])


@pytest.mark.parametrize('seed', [0, 1])
def test_slot_episodes_pass_the_validator_but_sci4(problem, seed):
    # A 4-day horizon cannot hold all 18 SCI-4 targets; everything else holds by the mask.
    env = make(problem)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    done = False
    while not done:
        _, _, done, _, info = env.step(int(rng.choice(np.flatnonzero(env.action_masks()))))
    report = validate_readings(env.schedule(), env.scenario.rules)
    assert set(report.constraints) <= {'SCI-4'}
    assert info['episode_summary']['sci3_missing'] == 0
    assert info['episode_summary']['sci5_violations'] == 0


def test_an_empty_slot_waits_or_raises(problem):
    env = make(problem)
    env.reset(seed=0)
    while (env.slot_blocks()[:K] >= 0).all():
        env.step(int(np.flatnonzero(env.action_masks())[-1]))
    empty = int(np.flatnonzero(env.slot_blocks()[:K] < 0)[0])
    cell = env.builder.cell
    _, reward, _, _, info = env.step(empty)
    assert info['invalid_action'] and env.builder.cell >= cell + 1
    assert reward <= env.inner.rw.invalid_action + 1e-9 or env.builder.cell > cell + 1
    strict = make(problem, invalid_action='raise')
    strict.reset(seed=0)
    while (strict.slot_blocks()[:K] >= 0).all():
        strict.step(int(np.flatnonzero(strict.action_masks())[-1]))
    with pytest.raises(ValueError, match='empty'):
        strict.step(int(np.flatnonzero(strict.slot_blocks()[:K] < 0)[0]))


def test_same_seed_same_episode(problem):
    runs = []
    for _ in range(2):
        env = make(problem)
        rng = np.random.default_rng(7)
        obs, _ = env.reset(seed=7)
        trace = [obs]
        done = False
        while not done:
            obs, _, done, _, _ = env.step(int(rng.choice(np.flatnonzero(env.action_masks()))))
            trace.append(obs)
        runs.append((np.array(trace), env.placements()))
    assert (runs[0][0] == runs[1][0]).all() and runs[0][1] == runs[1][1]


# ------------------------------------------------------------------------- draws

def draws(**kw):
    base = dict(first_start_utc='2025-11-10T00:00:00Z', last_start_utc='2025-11-19T00:00:00Z',
                month_days=3, held_out_starts=('2025-11-13T00:00:00Z',),
                horizon_days=(2, 3), start_step_days=1, episodes_per_draw=2, cache=2,
                max_stars=6)
    base.update(kw)
    return sl.MissionDraws(**base)


def test_draws_keep_clear_of_the_held_out_months():
    d = draws()
    assert d.months() == ['2025-11-10T00:00:00Z', '2025-11-13T00:00:00Z',
                          '2025-11-16T00:00:00Z', '2025-11-19T00:00:00Z']
    assert d.training_months() == ['2025-11-10T00:00:00Z', '2025-11-16T00:00:00Z',
                                   '2025-11-19T00:00:00Z']
    held = datetime(2025, 11, 13), datetime(2025, 11, 16)
    rng = np.random.default_rng(0)
    seen = set()
    for _ in range(200):
        a, b = (datetime.strptime(x, '%Y-%m-%dT%H:%M:%SZ') for x in d.draw(rng))
        assert (b - a).days in (2, 3)
        assert b <= held[0] or a >= held[1]
        month = max(m for m in d.training_months()
                    if datetime.strptime(m, '%Y-%m-%dT%H:%M:%SZ') <= a)
        assert b <= datetime.strptime(month, '%Y-%m-%dT%H:%M:%SZ') + timedelta(days=3)
        seen.add((a, b))
    assert len(seen) == 3 + 3 * 2       # each month: one 3-day horizon, two 2-day ones


@pytest.mark.parametrize('bad, match', [
    (dict(last_start_utc='2025-11-18T00:00:00Z'), 'whole number'),
    (dict(horizon_days=(4,)), 'horizon_days'),
    (dict(horizon_weights=(1.0,)), 'horizon_weights'),
    (dict(held_out_starts=('2025-11-10T00:00:00Z', '2025-11-13T00:00:00Z',
                           '2025-11-16T00:00:00Z', '2025-11-19T00:00:00Z')), 'nothing to train'),
    (dict(episodes_per_draw=0), 'episodes_per_draw'),
])
def test_draws_refuse_bad_settings(bad, match):
    with pytest.raises(ValueError, match=match):
        draws(**bad)
    with pytest.raises(ValueError, match='unknown keys'):
        sl.MissionDraws.from_mapping({'first_start_utc': START, 'last_start_utc': START,
                                      'month': 30})


@pytest.mark.slow
def test_env_with_draws_changes_horizon_every_few_episodes(problem):
    d = draws()
    cfg = {'slots': {'k': K, 'draws': {f: getattr(d, f) for f in sl.MissionDraws.KEYS}}}
    scenario, tables = problem
    env = sl.SlotScheduleEnv(scenario=scenario, tables=tables, cost=False, config=cfg)
    shape = env.observation_space.shape
    horizons = []
    rng = np.random.default_rng(0)
    for episode in range(6):
        obs, info = env.reset(seed=episode)
        horizons.append(info['horizon'])
        assert obs.shape == shape
        done = False
        while not done:
            obs, _, done, _, _ = env.step(int(rng.choice(np.flatnonzero(env.action_masks()))))
            assert obs.shape == shape
    assert horizons[0] == horizons[1] and horizons[2] == horizons[3]
    assert len(set(horizons)) > 1
    assert len(sl._DRAWN) <= d.cache
    with pytest.raises(ValueError, match='its own cost'):
        sl.SlotScheduleEnv(scenario=scenario, tables=tables, cost=object(), config=cfg)


def test_the_general_training_config():
    with open(find_data_file('config/training_general.yaml'), encoding='utf-8') as f:
        cfg = yaml.safe_load(f)
    d = sl.MissionDraws.from_mapping(cfg['slots']['draws'])
    held = d.held_out_starts
    assert len(held) >= 6 and set(held) <= set(d.months())
    # One held-out month per season at least (the month's middle decides).
    season = {12: 'winter', 1: 'winter', 2: 'winter', 3: 'spring', 4: 'spring', 5: 'spring',
              6: 'summer', 7: 'summer', 8: 'summer', 9: 'autumn', 10: 'autumn', 11: 'autumn'}
    mids = [datetime.strptime(h, '%Y-%m-%dT%H:%M:%SZ') + timedelta(days=d.month_days / 2)
            for h in held]
    assert {season[m.month] for m in mids} == {'winter', 'spring', 'summer', 'autumn'}
    assert '2025-11-10T00:00:00Z' in d.training_months()      # the paper's month
    assert not set(held) & set(d.training_months())
    assert sorted(d.horizon_days) == [7, 30]
    # Every horizon it draws, listed (what prepare_draws builds before forking): 6 months and
    # 24 weeks, all kept (the cache holds them all).
    horizons = d.horizons()
    assert len(horizons) == len(set(horizons)) == 30 <= d.cache
    rng = np.random.default_rng(0)
    assert {d.draw(rng) for _ in range(400)} == set(horizons)
    # The file is env settings: the env config takes it as a lever file.
    env = se.env_config(cfg)
    assert env.slots.k == cfg['slots']['k'] and env.star_visits == 2


@pytest.mark.slow
def test_prepare_draws_builds_every_horizon_once():
    d = draws(cache=8)
    assert len(d.horizons()) == 3 * (2 + 1)         # 3 training months x (two 2-day, one 3-day)
    sl._DRAWN.clear()
    assert sl.prepare_draws(d) == 8                 # up to the cache
    built = dict(sl._DRAWN)
    assert set(built) == {(a, b, d.max_stars) for a, b in d.horizons()[:8]}
    for (a, b, m), (scenario, tables) in built.items():
        assert sl.drawn_problem(a, b, m, d.cache)[0] is scenario    # kept: not rebuilt
        assert id(tables) in sl._WINDOWS and (id(scenario), 0) in se._COSTS


# -------------------------------------------------------------------- one policy

@pytest.mark.slow
def test_one_policy_plans_other_months_and_horizon_lengths(tmp_path):
    from carruthers_ros.drl.policies import check_policy
    from carruthers_ros.drl.rollout import rollout
    from carruthers_ros.drl.training import ProblemSpec, make_env, train
    over = {'slots': {'k': K}, 'reward': {'partial': {'scale': 0.0}}}
    month = ProblemSpec(None, '2025-11-10T00:00:00Z', '2025-12-10T00:00:00Z', max_stars=8)
    result = train(month, profile='smoke', out=tmp_path, env_overrides=over, progress_bar=False,
                   verbose=0)
    meta = json.loads((tmp_path / 'training.json').read_text())
    assert meta['env_id'] == sl.SLOT_ENV_ID
    # The whole effective section: the slots mapping with its defaults, less the draws.
    assert meta['env_overrides']['slots'] == {'k': K, 'gain_decades': 6.0}
    others = [ProblemSpec(None, '2025-12-10T00:00:00Z', '2026-01-09T00:00:00Z', max_stars=12),
              ProblemSpec(None, '2026-03-10T00:00:00Z', '2026-03-17T00:00:00Z', max_stars=5)]
    for spec in others:
        scenario = spec.problem()[0]
        assert len(scenario.blocks) != len(month.problem()[0].blocks)
        check_policy(result.model_path, scenario)
        env = make_env(spec, meta['env_overrides'], cost=False)
        assert isinstance(env, sl.SlotScheduleEnv)
        ro = rollout(spec, result.model_path, episodes=1, workers=1,
                     env_overrides=meta['env_overrides'], progress=False)
        (episode,) = ro.episodes
        # Feasible or not (an untrained policy), it plans the whole horizon: the validator
        # judged a schedule of the new scenario's blocks.
        assert episode.placements and episode.decisions > 0
        assert isinstance(episode.feasible, bool) and math.isfinite(episode.cost)
        assert max(start for _, start in episode.placements) < scenario.horizon
        assert all(0 <= b < len(scenario.blocks) for b, _ in episode.placements)


@pytest.mark.slow
def test_training_on_draws_leaves_them_out_of_the_policys_env(tmp_path):
    from carruthers_ros.drl.policies import trained_env
    from carruthers_ros.drl.training import ProblemSpec, make_env, train
    d = draws()
    drawn = {f: getattr(d, f) for f in sl.MissionDraws.KEYS}
    over = {'slots': {'k': K, 'draws': drawn}, 'reward': {'partial': {'scale': 0.0}}}
    spec = ProblemSpec(None, START, END, max_stars=6)
    result = train(spec, profile='smoke', out=tmp_path, env_overrides=over, progress_bar=False,
                   verbose=0)
    meta = json.loads((tmp_path / 'training.json').read_text())
    assert meta['draws']['held_out_starts'] == list(d.held_out_starts)
    # The whole effective section: the slots mapping with its defaults, less the draws.
    assert meta['env_overrides']['slots'] == {'k': K, 'gain_decades': 6.0}
    assert meta['segments'][-1]['env_overrides']['slots']['draws'] == meta['draws']
    # Its rollouts plan the horizon they are given, not a drawn one.
    env = make_env(spec, trained_env(result.model_path), cost=False)
    _, info = env.reset(seed=0)
    assert env.draws is None and info['horizon'] == (START, END)


@pytest.mark.slow
def test_forked_workers_get_the_drawn_problems_built_before(monkeypatch):
    from carruthers_ros.drl import training
    d = draws()
    over = {'slots': {'k': K, 'draws': {f: getattr(d, f) for f in sl.MissionDraws.KEYS}},
            'reward': {'partial': {'scale': 0.0}}}
    calls = []
    monkeypatch.setattr(training, 'default_start_method', lambda: 'fork')
    monkeypatch.setattr(training, 'prepare_draws',
                        lambda draws, seeds: calls.append((draws, list(seeds))) or 0)
    spec = training.ProblemSpec(None, START, END, max_stars=6)
    training.make_vec_env(spec, 2, n_workers=0, env_overrides=over).close()
    assert calls == []                                    # in-process envs: built as drawn
    vec = training.make_vec_env(spec, 2, n_workers=1, env_overrides=over)
    try:
        assert len(calls) == 1 and calls[0][1] == [0]
        assert calls[0][0].horizons() == d.horizons()
        assert vec.reset().shape[0] == 2
    finally:
        vec.close()
