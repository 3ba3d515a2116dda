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
"""One source of every env default: config/training.yaml's env section, typed as EnvConfig."""

import json
import pathlib
import typing
from dataclasses import MISSING, fields, is_dataclass

import pytest
import yaml

from carruthers_ros.drl.env_config import (EnvConfig, EnvConfigError, SlotsConfig, env_config,
                                           field_names, load_training_config)

pytestmark = pytest.mark.unit

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _dotted(mapping, where=''):
    """Every key of a nested mapping, dotted; the mappings that turn a setting on are leaves."""
    out = []
    for key, value in mapping.items():
        out.append(where + key)
        if isinstance(value, dict) and key not in ('star_budget', 'slots'):
            out += _dotted(value, f'{where}{key}.')
    return out


def test_training_yaml_env_keys_are_the_dataclass_fields():
    section = load_training_config(ROOT / 'config' / 'training.yaml')['env']
    assert _dotted(section) == list(field_names()), 'same settings, in the same order'


def _sections(cls):
    """EnvConfig and its nested sections (not the ones null turns off: slots, star_budget)."""
    yield cls
    hints = typing.get_type_hints(cls)
    for f in fields(cls):
        if is_dataclass(hints[f.name]):
            yield from _sections(hints[f.name])


def test_the_dataclass_holds_no_default_of_the_env_section():
    with_default = [f'{cls.__name__}.{f.name}' for cls in _sections(EnvConfig)
                    for f in fields(cls)
                    if f.default is not MISSING or f.default_factory is not MISSING]
    assert len(list(_sections(EnvConfig))) == 6
    assert with_default == [], 'config/training.yaml is the one source of these'


def test_the_yaml_section_round_trips_and_holds_the_held_pointing():
    section = load_training_config(ROOT / 'config' / 'training.yaml')['env']
    config = EnvConfig.from_mapping(section)
    assert config.to_mapping() == section
    assert EnvConfig.from_mapping(config.to_mapping()) == config
    assert config.hold_to_next_event is True and config.slots is None
    assert env_config() == config


def test_a_missing_key_is_refused_by_name():
    section = load_training_config(ROOT / 'config' / 'training.yaml')['env']
    del section['reward']['oed_potential']['a_cap']
    with pytest.raises(EnvConfigError, match=r'missing key reward\.oed_potential\.a_cap'):
        EnvConfig.from_mapping(section)


@pytest.mark.parametrize('over, says', [
    ({'hold_to_next_evnt': True}, 'unknown key hold_to_next_evnt (known at the top: skip_idle'),
    ({'reward': {'partial': {'scale': 1.0, 'every': 2}}},
     'unknown key reward.partial.every (known at reward.partial: every_days'),
    ({'slots': {'kk': 4}}, 'unknown key slots.kk (known at slots: k, gain_decades, draws)'),
    ({'hold_to_next_event': 'yes'}, "hold_to_next_event='yes' (true | false)"),
    ({'invalid_action': 'explode'}, "invalid_action='explode' (wait | raise)"),
    ({'star_visits': 1.5}, 'star_visits=1.5 (an integer >= 0; 0: no cap)'),
    ({'star_visits': True}, 'star_visits=True (an integer >= 0'),
    ({'cost_seeds': [1, -2]}, 'cost_seeds[1]=-2 (an integer >= 0)'),
    ({'cost_seeds': 3}, 'cost_seeds=3 (a list of'),
    ({'guard': {'sci4_urgent_remaining': 2}}, 'guard.sci4_urgent_remaining=2 (a number >= 0 '
                                              'and <= 1)'),
    ({'reward': {'oed_potential': {'gamma': 0}}}, 'reward.oed_potential.gamma=0 (a number > 0 '
                                                  'and <= 1)'),
    ({'reward': {'oed_potential': {'criterion': 'e'}}}, "criterion='e' (log_a | a)"),
    ({'reward': {'star_second': -1.0}}, 'reward.star_second=-1.0 (a number >= 0)'),
    ({'reward': {'partial': {'every_days': float('nan')}}}, 'reward.partial.every_days=nan'),
    ({'observation': {'chance_grid_s': 0}}, 'observation.chance_grid_s=0 (an integer > 0'),
    ({'reward': 3}, 'reward must be a mapping'),
    ({'star_budget': {'fraction': 0}}, 'star_budget: star_budget.fraction must be > 0'),
    ({'star_budget': {'fraction': 0.5, 'visits': 2}}, 'star_budget='),
    ({'slots': {'k': 0}}, 'slots.k=0 (an integer >= 1)'),
    ({'slots': {'draws': [1]}}, 'slots.draws=[1] (null or a mapping'),
])
def test_a_bad_setting_is_refused_naming_the_key_and_what_it_allows(over, says):
    with pytest.raises(EnvConfigError) as exc:
        env_config(over)
    assert says in str(exc.value)
    assert isinstance(exc.value, ValueError)


def test_overrides_merge_key_by_key_and_leave_the_rest_at_the_yaml_values():
    base = env_config()
    config = env_config({'reward': {'oed_potential': {'scale': 5.0}}, 'slots': {'k': 4}})
    assert config.reward.oed_potential.scale == 5.0
    assert config.reward.oed_potential.gamma == base.reward.oed_potential.gamma
    assert config.reward.partial == base.reward.partial
    assert config.slots == SlotsConfig(k=4)
    assert base.replace({'star_visits': 2}).star_visits == 2 and base.star_visits == 0
    assert env_config(config) is config


@pytest.mark.parametrize('path', sorted((ROOT / 'config' / 'drl_levers').glob('*.yaml'))
                         + [ROOT / 'config' / 'training_general.yaml'], ids=lambda p: p.name)
def test_every_lever_file_is_env_settings(path):
    over = yaml.safe_load(path.read_text(encoding='utf-8'))
    config = env_config(over)
    assert config.replace(over) == config


@pytest.mark.parametrize('policy', ['one_month', 'two_month'])
def test_the_shipped_policies_env_settings_still_read(policy):
    meta = json.loads((ROOT / 'policies' / policy / 'training.json').read_text())
    for over in [meta['env_overrides']] + [s['env_overrides'] for s in meta.get('segments', [])]:
        config = env_config(over)
        # Recorded before the held pointing was a setting: today's default holds for it.
        assert 'hold_to_next_event' not in over and config.hold_to_next_event is True
        assert config.star_visits == over['star_visits']
