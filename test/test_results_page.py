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
"""bench/results.py's page from step results (synthetic JSON: no planner runs here)."""

import importlib.util
import json
import pathlib

import pytest

pytestmark = pytest.mark.unit

ROOT = pathlib.Path(__file__).resolve().parents[1]


@pytest.fixture(scope='module')
def results():
    spec = importlib.util.spec_from_file_location('bench_results', ROOT / 'bench' / 'results.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def row(method, cost, heldout, feasible=True):
    return {'method': method, 'cost': cost, 'J_heldout': heldout, 'stars': 80,
            'pct_time_on_stars': 50.0, 'blocks': 300, 'images': 4000, 'feasible': feasible,
            'wall_s': 10.0}


def drl(seed, cost, heldout, feasible=50, cost_seeds=()):
    return {'row': row('DRL', cost, heldout), 'seed': seed, 'episodes': 50,
            'feasible': feasible, 'best_J': cost, 'median_J': cost + 0.1, 'failed_by': {},
            'training': {'timesteps': 1000, 'wall_s': 100.0, 'steps_per_s': 10.0},
            'rollout_wall_s': 5.0, 'rollout_workers': 1, 'cost_seeds': list(cost_seeds)}


def test_page_reports_seeds_and_the_cost_seed_pool(results, tmp_path):
    runs = tmp_path / 'runs'
    bench = results.Bench('full', runs, fresh=False)
    steps = {
        'heuristics_one_month': {'rows': [row('heuristic-a-optimal', 11.6, 11.5)]},
        'drl_one_month_s0': drl(0, 11.55, 11.9),
        'drl_one_month_s1': drl(1, 11.70, 11.8, feasible=49),
        'drl_one_month_pool': drl(0, 11.62, 11.45, cost_seeds=range(10, 18)),
        'heuristics_two_month': {'rows': [row('heuristic-a-optimal', 11.3, 11.2)]},
        'drl_two_month_s0': drl(0, 11.65, 12.0),
        'drl_two_month_long': dict(drl(0, 11.4, 11.9), training={
            'timesteps': 3_000_000, 'wall_s': 3400.0, 'steps_per_s': 880.0}),
    }
    for key, value in steps.items():
        (runs / f'{key}.json').write_text(json.dumps(value))
    page = tmp_path / 'RESULTS.md'
    results.write_page(bench, page, [])
    text = page.read_text()
    assert '| DRL, cost-seed pool | 11.620 | 11.450 |' in text
    assert 'the DRL (11.550) beats every heuristic' in text
    assert 'held-out J (seeds 1-4): the DRL (11.900) **does not beat** every heuristic' in text
    assert 'held-out J (seeds 1-4): the DRL, cost-seed pool (11.450) beats every heuristic' in text
    assert '[10, 11, 12, 13, 14, 15, 16, 17]' in text
    assert '| DRL, 3.0 M steps | 11.400 | 11.900 |' in text
    assert ('two_month, J on seed 0 (what every planner optimised): the DRL, 3.0 M steps '
            '(11.400) **does not beat** every heuristic') in text
    assert '| drl_one_month_s2 | one_month | default | | | not run |' in text
    # Seeds 0 and 1 (seed 2 not run yet): 99 of 100 rollouts, J and held-out J ranges.
    assert ('Over the 2 training seeds of the default one-month scenario (0, 1): 99/100 rollouts '
            'feasible; best J 11.550 to 11.700; held-out J of the chosen schedule 11.800 to '
            '11.900.') in text


def test_star_time_section_says_met_tie_or_not_met(results, monkeypatch):
    """Issue #17's verdict: met, met but a tie within the paired interval, or not met."""
    from bench import star_tradeoff

    def point(key, planner, j, pct):
        return {'key': key, 'planner': planner, 'label': key, 'J': list(j), 'J_mean':
                sum(j) / len(j), 'pct_time_on_stars': pct, 'feasible': True, 'stars': 100,
                **({'episodes': 50, 'feasible_episodes': 50} if planner == 'drl' else {})}

    best = point('a_optimal', 'a_optimal', [11.50, 11.60, 11.55, 11.45], 70.0)
    cases = {
        'not met': point('drl', 'drl', [11.51, 11.61, 11.56, 11.46], 55.0),
        'met, but a tie': point('drl', 'drl', [11.49, 11.62, 11.54, 11.44], 55.0),
        '**met**': point('drl', 'drl', [11.40, 11.50, 11.46, 11.36], 55.0),
    }
    for verdict, drl_point in cases.items():
        monkeypatch.setattr(star_tradeoff, 'load_points', lambda h, p=drl_point: [best, p])
        text = '\n'.join(results.star_time_section(['one_month']))
        assert verdict in text, text
        assert 'at <= 59.50 % on stars' in text
    # Two points meet it, the tie loaded first: the verdict is the lower-J point's.
    tie, win = cases['met, but a tie'], dict(cases['**met**'], key='drl2', label='drl2')
    monkeypatch.setattr(star_tradeoff, 'load_points', lambda h: [best, tie, win])
    text = '\n'.join(results.star_time_section(['one_month']))
    assert '**met**' in text and 'a tie' not in text, text
    assert '| 50/50 |' in text
    # Where the DRL loses stays on the page: the paper's rollout without the gain prior.
    prior = dict(win, gain_prior=30.0)
    monkeypatch.setattr(star_tradeoff, 'load_points', lambda h: [best, tie, prior])
    text = '\n'.join(results.star_time_section(['one_month']))
    assert "| DRL, the paper's rollout (no gain prior), lowest J at <= 59.5 % on stars | drl |" \
        in text, text
    # The winner with one rollout of its 50 infeasible does not count (100 % of rollouts).
    partial = dict(win, feasible_episodes=49)
    monkeypatch.setattr(star_tradeoff, 'load_points', lambda h: [best, tie, partial])
    text = '\n'.join(results.star_time_section(['one_month']))
    assert 'a tie' in text and 'drl2' not in text, text


def test_header_names_the_commits_the_step_results_came_from(results, tmp_path, monkeypatch):
    # --page-only rewrites the page at today's commit from older step results: the header
    # must not pass them off as today's code.
    runs = tmp_path / 'runs'
    bench = results.Bench('full', runs, fresh=False)
    (runs / 'heuristics_one_month.json').write_text(json.dumps(
        {'rows': [row('heuristic-a-optimal', 11.6, 11.5)]}))
    (runs / 'cpsat_one_month.json').write_text(json.dumps({'rows': [], 'commit': 'abc1234'}))
    (runs / 'drl_one_month_s0.json').write_text(json.dumps(dict(drl(0, 11.5, 11.6),
                                                                commit='abc1234')))
    monkeypatch.setattr(results, 'short_commit', lambda: 'fff9999')
    assert results.step_commits(runs) == {'unrecorded': 1, 'abc1234': 2}
    header = '\n'.join(results._header_section(bench))
    assert 'at commit `fff9999`' in header
    assert ('its step results were made at commits `abc1234` (2), unrecorded (1)') in header
    # A step computed now carries the commit it was computed at, and a page of only such
    # steps says nothing more.
    for path in runs.glob('*.json'):
        path.unlink()
    bench.cached('throughput', lambda: {'steps_per_s': 1.0})
    assert json.loads((runs / 'throughput.json').read_text())['commit'] == 'fff9999'
    assert 'its step results were made' not in '\n'.join(results._header_section(bench))
