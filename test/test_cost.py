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
"""The science cost J (eq. 2), its retrieval (eq. 1), J' and the OED scores."""

import dataclasses
import pathlib

import numpy as np
import pytest
import yaml

from carruthers_ros.model.cost import (
    BlockPlan, ScienceCost, a_optimal_gain, d_optimal_gain, first_difference, load_cost_config,
    observations_from_images, parse_cost_config, retrieve)
from carruthers_ros.model.instrument import load_instrument
from carruthers_ros.model.schedule import Image
from carruthers_ros.model.stars import load_stars, required_integration

pytestmark = pytest.mark.unit

CONFIG = pathlib.Path(__file__).resolve().parents[1] / 'config' / 'cost.yaml'


@pytest.fixture(scope='module')
def inst():
    return load_instrument()


@pytest.fixture(scope='module')
def stars():
    return load_stars()


@pytest.fixture(scope='module')
def required(inst, stars):
    return required_integration(stars, inst)


@pytest.fixture(scope='module')
def cost(inst, stars):
    return ScienceCost(inst, stars, seed=0)


@pytest.fixture(scope='module')
def targets(required):
    return sorted({k[0] for k in required})


def block_obs(cost, required, targets, combos=None):
    """Each star on every listed combination for its SCI-2 time (as a star block)."""
    obs = {}
    for s in targets:
        for cf in combos or cost.combinations:
            obs.setdefault(cf, []).append((s, max(300, required[(s,) + cf])))
    return obs


def with_config(inst, stars, **changes):
    return ScienceCost(inst, stars, dataclasses.replace(load_cost_config(), **changes))


# ---------------------------------------------------------------- config

def test_config_has_documented_ground_truths():
    cfg = load_cost_config(CONFIG)
    assert len(cfg.ground_truths) >= 4
    assert all(g.rationale for g in cfg.ground_truths)
    assert cfg.trials == 100 and cfg.std_weight == 0.25


def test_broken_config_names_the_key():
    with open(CONFIG) as fh:
        raw = yaml.safe_load(fh)
    raw['ground_truths'][0].pop('rationale')
    with pytest.raises(ValueError, match=r'ground_truths\[0\]\.rationale'):
        parse_cost_config(raw)
    raw = yaml.safe_load(CONFIG.read_text())
    raw['gamma'] = 'big'
    with pytest.raises(ValueError, match='gamma'):
        parse_cost_config(raw)


# ---------------------------------------------------------------- eq. 1

def test_first_difference():
    assert np.array_equal(first_difference(3) @ np.array([1.0, 4.0, 9.0]), [3.0, 5.0])


def test_noiseless_prior_is_returned_exactly():
    rng = np.random.default_rng(3)
    p = np.exp(-np.linspace(0, 2, 30))
    L = rng.uniform(0.5, 2.0, (5, 30)) * 1e4
    r = retrieve(L, L @ p, np.sqrt(L @ p), p, gamma=1e4, ridge=1e-3)
    assert np.allclose(r, p, rtol=1e-13, atol=0)


def test_unregularised_retrieval_recovers_truth_with_enough_stars():
    rng = np.random.default_rng(4)
    n = 25
    p = np.exp(-np.linspace(0, 2, n))
    g = p * (1.0 - 0.3 * np.linspace(1, 0, n) ** 2)          # contamination-like truth
    L = rng.uniform(0.1, 1.0, (40, n))                        # 40 independent spectra
    r = retrieve(L, L @ g, np.ones(40), p, gamma=0.0, ridge=0.0)
    assert np.allclose(r, g, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize('mode', ['truth', 'retrieval'])
def test_fast_path_matches_the_direct_solve(inst, stars, required, targets, mode):
    sc = with_config(inst, stars, apply_to=mode)
    cf = ('NFI', 'CAF2')
    obs = block_obs(sc, required, targets[:12], [cf])
    c = sc._combo(*cf)
    idx, secs = sc._rows(obs)[c.index]
    gsel = np.arange(len(sc.ground_truth_names))
    S, L, sigma2 = sc._simulate(c, idx, secs, gsel)
    delta = sc._errors(c, idx, secs, gsel, full=True)
    for t in (0, 57):
        Lt = L if L.ndim == 2 else L[t]
        st = sigma2 if sigma2.ndim == 1 else sigma2[t]
        r = retrieve(Lt, S[:, t, :], np.sqrt(st), c.p, sc.config.gamma, sc.config.ridge)
        assert np.allclose(r, c.p[:, None] + delta[t], rtol=1e-8, atol=1e-10)
    _, r_fast, _ = sc.retrieve_trials(obs, *cf, 0)
    assert np.allclose(r_fast / c.p_max, c.p[None] + delta[:, :, 0])


# ---------------------------------------------------------------- eq. 2

def test_seed_reproducible_and_seed_dependent(inst, stars, required, targets):
    obs = block_obs(None, required, targets[:20],
                    [('NFI', 'LYA'), ('WFI', 'SIO2')])
    a = ScienceCost(inst, stars, seed=7).J(obs)
    b = ScienceCost(inst, stars, seed=7).J(obs)
    c = ScienceCost(inst, stars, seed=8).J(obs)
    assert a == b
    assert a != c


def test_star_noise_does_not_depend_on_the_other_stars(cost, required, targets):
    cf = ('WFI', 'BAF2')
    one = cost.retrieve_trials({cf: [(targets[0], 600)]}, *cf, 2)[1]
    again = cost.retrieve_trials({cf: [(targets[0], 600)]}, *cf, 2)[1]
    assert np.array_equal(one, again)
    assert cost._drawn[cost._star(targets[0])]


def test_adding_a_well_exposed_star_lowers_J(cost, required, targets):
    cf = ('NFI', 'SAPPHIRE')
    base = block_obs(cost, required, targets[:5], [('NFI', 'LYA')])
    more = dict(base)
    more[cf] = [(targets[10], required[(targets[10],) + cf])]
    assert cost.J(more) < cost.J(base)
    before, after = cost.J_breakdown(base), cost.J_breakdown(more)
    for g in cost.ground_truth_names:
        assert after[cf + (g,)] < before[cf + (g,)]


def test_more_stars_help_on_average(cost, required, targets):
    rng = np.random.default_rng(0)
    order = list(rng.permutation(targets))
    few = cost.J(block_obs(cost, required, order[:3]))
    many = cost.J(block_obs(cost, required, order[:100]))
    assert many < few


def test_no_star_cost_exceeds_every_observed_value(cost, required, targets):
    penalty = cost.J_breakdown({})
    assert len(penalty) == 10 * len(cost.ground_truth_names)
    assert cost.J({}) == pytest.approx(sum(penalty.values()))
    worst = 0.0
    rng = np.random.default_rng(1)
    for s in rng.choice(targets, 40, replace=False):
        for cf in cost.combinations:
            for secs in (300, required[(s,) + cf]):
                v = cost.J_breakdown({cf: [(s, secs)]})
                worst = max(worst, max(v[cf + (g,)] for g in cost.ground_truth_names))
    n_crit = 4
    assert worst < cost.config.unobserved_penalty * n_crit
    assert all(v == cost.config.unobserved_penalty * n_crit for v in penalty.values())


def test_breakdown_sums_to_J(cost, required, targets):
    obs = block_obs(cost, required, targets[30:45])
    assert sum(cost.J_breakdown(obs).values()) == pytest.approx(cost.J(obs), rel=1e-12)


def test_J_partial_is_one_ground_truth_on_observed_combinations(cost, required, targets):
    combos = [('NFI', 'LYA'), ('WFI', 'MGF2')]
    obs = block_obs(cost, required, targets[50:60], combos)
    bd = cost.J_breakdown(obs)
    for g, name in enumerate(cost.ground_truth_names):
        expect = sum(bd[cf + (name,)] for cf in combos)
        assert cost.J_partial(obs, g) == pytest.approx(expect, rel=1e-12)
    assert cost.J_partial({}, 0) == 0.0
    with pytest.raises(ValueError):
        cost.J_partial(obs, len(cost.ground_truth_names))


def test_repeats_sum_their_seconds(cost, targets):
    cf = ('WFI', 'CAF2')
    split = {cf: [(targets[3], 300), (targets[3], 300)]}
    whole = {cf: [(targets[3], 600)]}
    assert cost.J(split) == cost.J(whole)


def test_bad_observations_are_refused(cost, targets):
    with pytest.raises(ValueError, match='unknown star'):
        cost.J({('NFI', 'LYA'): [('star:HIP0', 300)]})
    with pytest.raises(ValueError, match='no open combination'):
        cost.J({('NFI', 'MGF2'): [(targets[0], 300)]})
    with pytest.raises(ValueError, match='bad seconds'):
        cost.J({('NFI', 'LYA'): [(targets[0], -5)]})
    # The blank carries no stellar signal: ignored, not an error.
    assert cost.J({('NFI', 'BLOCKED'): [(targets[0], 300)]}) == cost.J({})


def test_observations_from_images(inst, cost, targets):
    s = targets[0]
    images = [Image(0, 300, 'NFI', 'BLOCKED', s), Image(330, 600, 'NFI', 'LYA', s),
              Image(960, 600, 'NFI', 'LYA', s), Image(0, 300, 'WFI', 'MGF2', 'earth'),
              Image(400, 300, 'WFI', 'MGF2', 'cal:moon'), Image(800, 120, 'WFI', 'SIO2', s)]
    obs = observations_from_images(images, inst)
    assert obs == {('NFI', 'LYA'): [(s, 600), (s, 600)], ('WFI', 'SIO2'): [(s, 120)]}
    assert ('NFI', 'BLOCKED') in observations_from_images(images)
    assert cost.observations_from_images(images) == obs
    assert cost.n_ground_truths == len(cost.ground_truth_names) >= 4


# ---------------------------------------------------------------- OED

def test_prior_covariance_inverts_the_regulariser(cost):
    P = cost.prior_precision('WFI', 'SIO2')
    assert np.allclose(P @ cost.prior_covariance('WFI', 'SIO2'), np.eye(P.shape[0]), atol=1e-8)


def test_fisher_is_rank_one_and_grows_with_time(cost, targets):
    f1 = cost.fisher_information(targets[0], 'NFI', 'BAF2', 300)
    f2 = cost.fisher_information(targets[0], 'NFI', 'BAF2', 600)
    assert np.linalg.matrix_rank(f1) == 1
    assert np.trace(f2) > np.trace(f1)


def test_scores_prefer_the_more_informative_candidate(cost, required, targets):
    state = cost.oed_state(block_obs(cost, required, targets[:10]))
    cf = ('NFI', 'CAF2')
    s = targets[20]
    short, long_ = (s, {cf: 300}), (s, {cf: 3000})
    unobserved = cost.oed_state()
    for rule in 'AD':
        g = cost.score_candidates(state, [short, long_], rule)
        assert g[1] > g[0] > 0
        # A star on a combination with no star yet beats the same star on a well-covered one.
        assert cost.score_candidates(unobserved, [short], rule)[0] > g[0]


def test_fast_scores_match_the_general_gains(cost, required, targets):
    state = cost.oed_state(block_obs(cost, required, targets[:8]))
    s = targets[40]
    integ = {cf: required[(s,) + cf] for cf in cost.combinations}
    a = sum(a_optimal_gain(state.information(*cf), cost.fisher_information(s, *cf, t),
                           cost.critical_weights(*cf)) for cf, t in integ.items())
    d = sum(d_optimal_gain(state.information(*cf), cost.fisher_information(s, *cf, t))
            for cf, t in integ.items())
    assert cost.score_candidates(state, [(s, integ)], 'A')[0] == pytest.approx(a, rel=1e-6)
    assert cost.score_candidates(state, [(s, integ)], 'D')[0] == pytest.approx(d, rel=1e-9)
    before = state.d_value()
    for cf, t in integ.items():
        state.add(s, *cf, t)
    assert before - state.d_value() == pytest.approx(d, rel=1e-9)


@pytest.mark.slow
def test_rank_one_update_matches_the_reinversion(cost, required, targets):
    """OEDState.add_rank_one (Sherman-Morrison) agrees with add (re-inverted), repeats too."""
    exact, fast = cost.oed_state(), cost.oed_state()
    for s in targets[:6] + targets[:2]:
        for cf in cost.combinations:
            t = required[(s,) + cf]
            exact.add(s, *cf, t)
            fast.add_rank_one(s, *cf, t)
    for cf in cost.combinations:
        assert np.allclose(fast.covariance(*cf), exact.covariance(*cf), rtol=1e-8, atol=1e-12)
    assert fast.a_value() == pytest.approx(exact.a_value(), rel=1e-9)
    assert fast.a_value() < cost.oed_state().a_value()


def test_block_drops_follow_the_reinverted_state(cost, required, targets):
    """OEDState.add_block and block_drops agree with add (re-inverted) and score_candidates.

    A block of one star on every combination, and one that repeats a combination (its items
    compound); copies are independent and a fresh state from the cost is unchanged.
    """
    blocks = [[(s, *cf, required[(s,) + cf]) for cf in cost.combinations] for s in targets[:12]]
    cf = cost.combinations[1]
    blocks.append([(targets[3], *cf, 300), (targets[3], *cf, 600)])
    plan = BlockPlan(cost, blocks)
    fast, exact = cost.oed_state(), cost.oed_state()
    fast.track_blocks(plan)

    def reference():
        cand = []
        for items in blocks:
            integration = {}
            for _, ch, flt, t in items:
                integration[(ch, flt)] = integration.get((ch, flt), 0) + t
            cand.append((items[0][0], integration))
        return cost.score_candidates(exact, cand, 'A')

    # (The repeating block's drop is its items' each alone, not their joint gain: left out.)
    assert fast.block_drops()[:-1] == pytest.approx(reference()[:-1], rel=1e-9)
    before = fast.copy()
    for row in (0, 5, 12, 0, 7):
        fast.add_block(plan, row)
        for s, ch, flt, t in blocks[row]:
            exact.add(s, ch, flt, t)
        assert fast.a_value() == pytest.approx(exact.a_value(), rel=1e-9)
        for c in cost.combinations:
            assert np.allclose(fast.covariance(*c), exact.covariance(*c), rtol=1e-8, atol=1e-12)
        assert fast.block_drops()[:-1] == pytest.approx(reference()[:-1], rel=1e-7)
    # add_rank_one keeps the tracked drops too.
    fast.add_rank_one(targets[9], *cf, 450)
    exact.add(targets[9], *cf, 450)
    assert fast.block_drops()[:-1] == pytest.approx(reference()[:-1], rel=1e-7)
    assert before.a_value() == pytest.approx(cost.oed_state().a_value(), rel=1e-12)
    assert before.block_drops()[0] > fast.block_drops()[0]
    fresh = cost.oed_state()
    fresh.track_blocks(plan)                # from the cached start: the same drops as at first
    assert np.array_equal(fresh.block_drops(), before.block_drops())
