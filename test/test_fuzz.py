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
"""Fuzzed inputs: every bad blackout update or scenario config ends in a clear error.

"Clear" means a ValueError subclass whose message names the problem: never another
exception type escaping into a node's callback, and never a silently changed state.
"""

import copy

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from carruthers_interfaces.msg import Blackout as BlackoutMsg
from carruthers_interfaces.msg import BlackoutUpdate
from builtin_interfaces.msg import Time

from carruthers_ros.interfaces.convert import blackout_change_from_msg
from carruthers_ros.model.blackouts import BlackoutUpdateError, apply_change
from carruthers_ros.model.scenario import ScenarioError, load_config, load_scenario

pytestmark = pytest.mark.unit

T0 = 1762732800                      # 2025-11-10T00:00:00Z, the small scenario's start

ids = st.text(alphabet='abcdefghijk-0123456789', min_size=0, max_size=12)
seconds = st.one_of(st.integers(-10 ** 7, 10 ** 7), st.sampled_from([0, 30, 3600, 86400]))
stamps = st.builds(lambda s, n: Time(sec=s, nanosec=n),
                   st.integers(0, 2 ** 31 - 1), st.integers(0, 999_999_999))
windows = st.builds(lambda i, t, d, r: BlackoutMsg(id=i, start=t, duration_s=d, reason=r),
                    ids, st.one_of(stamps, st.builds(lambda o: Time(sec=T0 + o), seconds)),
                    st.integers(0, 2 ** 32 - 1), st.text(max_size=10))


@st.composite
def updates(draw, current_ids):
    n = draw(st.integers(0, 3))
    shift_ids = draw(st.lists(st.one_of(ids, st.sampled_from(current_ids)), max_size=3))
    n_shift = len(shift_ids) + draw(st.sampled_from([0, 0, 0, 1, -1]))
    return BlackoutUpdate(
        update_id=draw(ids), base_revision=draw(st.sampled_from([0, 1, 2, 2 ** 63])),
        add=draw(st.lists(windows, max_size=n)),
        remove=draw(st.lists(st.one_of(ids, st.sampled_from(current_ids)), max_size=3)),
        shift_ids=shift_ids,
        shift_by_s=draw(st.lists(seconds, min_size=max(0, n_shift), max_size=max(0, n_shift))),
        operator_id=draw(ids), reason=draw(st.text(max_size=20)))


@pytest.fixture(scope='module')
def current(small_scenario):
    return small_scenario, [w.window_id for w in small_scenario.blackouts.windows]


@pytest.mark.slow
def test_fuzzed_blackout_updates_are_applied_or_rejected_with_a_reason(current):
    scenario, current_ids = current

    @settings(max_examples=400, deadline=None, suppress_health_check=list(HealthCheck))
    @given(updates(current_ids))
    def check(msg):
        before = scenario.blackouts
        try:
            change = blackout_change_from_msg(scenario, msg)
            after = apply_change(before, change, scenario.blackout_rules)
        except (BlackoutUpdateError, ValueError) as exc:
            assert str(exc)                                   # a reason for the operator
        else:
            assert after.revision == before.revision + 1
            scenario.with_blackouts(after)                    # a valid set the planners accept
        assert scenario.blackouts is before                   # the current set never changes

    check()


BASE = load_config()


def mutate(cfg, path, value):
    node = cfg
    for key in path[:-1]:
        node = node[key] if isinstance(node, dict) else node[int(key)]
    if isinstance(node, dict):
        node[path[-1]] = value
    else:
        node[int(path[-1])] = value
    return cfg


def leaf_paths(node, prefix=()):
    if isinstance(node, dict):
        for k, v in node.items():
            yield from leaf_paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from leaf_paths(v, prefix + (str(i),))
    else:
        yield prefix


PATHS = [p for p in leaf_paths(BASE) if p[0] not in ('horizons', 'default')]
JUNK = st.one_of(st.none(), st.integers(-5, 10 ** 6), st.floats(allow_nan=True),
                 st.text(max_size=6), st.lists(st.integers(), max_size=2),
                 st.dictionaries(st.text(max_size=3), st.integers(), max_size=2))


@pytest.mark.slow
@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.sampled_from(PATHS), JUNK)
def test_fuzzed_scenario_configs_load_or_fail_clearly(path, junk):
    cfg = mutate(copy.deepcopy(BASE), path, junk)
    try:
        load_scenario(config=cfg, start_utc='2025-11-10T00:00:00Z',
                      end_utc='2025-11-11T00:00:00Z')
    except (ScenarioError, ValueError) as exc:
        assert str(exc)


@pytest.mark.slow
@settings(max_examples=200, deadline=None)
@given(st.text(max_size=200))
def test_fuzzed_config_text_fails_clearly(tmp_path_factory, text):
    path = tmp_path_factory.mktemp('cfg') / 'scenario.yaml'
    path.write_text(text)
    try:
        cfg = load_config(path)
    except ScenarioError as exc:
        assert 'scenario config' in str(exc) or 'expected a mapping' in str(exc)
    else:
        assert isinstance(cfg, dict)
