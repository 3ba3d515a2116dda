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
"""The embedded default scenario and what a broken configuration says."""

import copy

import pytest

from carruthers_ros.model.blackouts import BlackoutSet
from carruthers_ros.model.scenario import ScenarioError, load_config, load_scenario
from carruthers_ros.model.schedule import Blackout

pytestmark = pytest.mark.unit


def test_default_scenario_is_the_papers_one_month():
    s = load_scenario()
    assert s.name == 'one_month' and s.horizon == 30 * 86400 and s.step == 30
    assert 200 <= len(s.stars) <= 400
    kinds = [b.kind for b in s.blocks]
    assert kinds.count('calibration_target') == 18
    assert kinds.count('earth') == 1 and kinds.count('calibration_sequence') == 1
    assert s.blackouts.revision == 1 and len(s.blackouts.windows) > 10
    # Earth is always Regime 1 (the nominal attitude is power-positive).
    assert (s.regimes.regime[s.regimes.index['earth']] == 1).all()


@pytest.mark.slow
def test_two_month_horizon_holds_the_halo_insertion_maneuver():
    s = load_scenario('two_month')
    assert 'maneuver-hoi' in s.blackouts.by_id()
    assert 280 <= len(s.stars) <= 400                  # the paper: 321 visible stars


def test_with_blackouts_changes_the_fingerprint(small_scenario):
    moved = BlackoutSet(2, (Blackout(7200, 3600, 'maneuver', 'm'),), 'test')
    other = small_scenario.with_blackouts(moved)
    assert other.blackouts.revision == 2
    assert other.fingerprint() != small_scenario.fingerprint()


@pytest.mark.parametrize('edit, message', [
    (lambda c: c.pop('sequences'), "missing key 'sequences'"),
    (lambda c: c['sequences']['earth']['steps'].update(NFI=[['NOPE', 300]]), "no filter 'NOPE'"),
    (lambda c: c['sequences']['earth'].pop('target'), 'needs target and steps'),
    (lambda c: c['blackouts']['cadence'].append(
        {'reason': 'maneuver', 'id': 'x', 'start_utc': 'not a date', 'duration_h': 1}),
     'not an ISO-8601'),
])
def test_broken_config_names_the_problem(edit, message):
    cfg = copy.deepcopy(load_config())
    edit(cfg)
    with pytest.raises(ValueError, match=message):
        load_scenario(config=cfg, start_utc='2025-11-10T00:00:00Z', end_utc='2025-11-12T00:00:00Z')


def test_unknown_horizon_and_bad_length():
    with pytest.raises(ScenarioError, match='unknown horizon'):
        load_scenario('one_year')
    with pytest.raises(ScenarioError, match='positive multiple'):
        load_scenario(start_utc='2025-11-10T00:00:00Z', end_utc='2025-11-10T00:00:10Z')


def test_unreadable_config_file(tmp_path):
    bad = tmp_path / 'scenario.yaml'
    bad.write_text('horizons: [unclosed')
    with pytest.raises(ScenarioError, match='cannot read scenario config'):
        load_scenario(config=bad)


@pytest.mark.slow
def test_the_times_of_a_named_horizon_are_that_horizon():
    """A planning cycle rebuilds the scenario from the constraint set's times: it must be the
    named horizon (same name and fingerprint), or the shipped policy for it is not found."""
    import yaml
    named = load_scenario('one_month')
    config = yaml.safe_load(yaml.safe_dump(named.config, sort_keys=True))   # as sent
    again = load_scenario('one_month', config=config, start_utc='2025-11-10T00:00:00Z',
                          end_utc='2025-12-10T00:00:00Z')
    assert again.name == 'one_month' and again.fingerprint() == named.fingerprint()
    other = load_scenario(config=config, start_utc='2025-11-10T00:00:00Z',
                          end_utc='2025-11-14T00:00:00Z')
    assert other.name == '2025-11-10T00:00:00Z..2025-11-14T00:00:00Z'
    assert other.fingerprint() != named.fingerprint()
