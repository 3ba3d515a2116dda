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
"""The policies shipped in policies/ fit today's default scenario and plan feasibly.

If the scenario (configuration, blackouts, star catalog) changes, its fingerprint changes and
this fails: retrain and re-ship (scripts/ship_policy.py), or the scheduler would warm-start
every first cycle.
"""

import json
import pathlib

import pytest

from carruthers_ros.model.scenario import load_scenario
from carruthers_ros.drl.policies import GENERAL_POLICY, shipped_policy, trained_env
from carruthers_ros.drl.rollout import rollout
from carruthers_ros.drl.training import ProblemSpec

pytestmark = pytest.mark.unit

ROOT = pathlib.Path(__file__).resolve().parents[1]
ALL = sorted(d for d in (ROOT / 'policies').glob('*') if (d / 'model.zip').exists())
#: The specialists: each acts on its horizon's block library.
SHIPPED = [d for d in ALL if d.name != GENERAL_POLICY]


def test_a_policy_ships_for_the_default_horizon_and_a_general_one():
    assert 'one_month' in [d.name for d in SHIPPED]
    assert GENERAL_POLICY in [d.name for d in ALL]
    readme = (ROOT / 'policies' / 'README.md').read_text()
    for d in ALL:
        assert f'| `{d.name}` |' in readme             # its command and hashes are written down


@pytest.mark.slow
def test_the_general_policy_plans_a_week_no_policy_was_trained_on():
    # 2026-02-09..16: inside a held-out month of its training (2026-02-08..03-10).
    scenario = load_scenario(start_utc='2026-02-09T00:00:00Z', end_utc='2026-02-16T00:00:00Z')
    general = str(ROOT / 'policies' / GENERAL_POLICY / 'model.zip')
    assert shipped_policy(scenario) == general
    assert shipped_policy(scenario, general=False) is None
    assert shipped_policy(load_scenario('one_month')) == str(ROOT / 'policies' / 'one_month'
                                                             / 'model.zip')
    ro = rollout(ProblemSpec.of(scenario), general, episodes=2, workers=1,
                 env_overrides=trained_env(general), progress=False)
    assert all(e.feasible for e in ro.episodes), [e.constraints for e in ro.episodes]


@pytest.mark.slow
@pytest.mark.parametrize('folder', SHIPPED, ids=[d.name for d in SHIPPED])
def test_shipped_policy_fits_its_scenario_and_plans_feasibly(folder):
    meta = json.loads((folder / 'training.json').read_text())
    scenario = load_scenario(folder.name)
    assert meta['fingerprint'] == scenario.fingerprint(), 'retrain: the scenario changed'
    assert shipped_policy(scenario) == str(folder / 'model.zip')
    ro = rollout(ProblemSpec(horizon=folder.name), str(folder / 'model.zip'), episodes=2,
                 workers=1, env_overrides=meta['env_overrides'], progress=False)
    assert all(e.feasible for e in ro.episodes), [e.constraints for e in ro.episodes]


# ---------------------------------------------------------------- the env a policy ran on

@pytest.mark.parametrize('module, env_id', [('carruthers_ros.drl.env', 'ENV_ID'),
                                            ('carruthers_ros.drl.slots', 'SLOT_ENV_ID')])
def test_the_env_id_is_the_newest_version_in_its_version_history(module, env_id):
    import importlib
    import re
    import gymnasium as gym
    mod = importlib.import_module(module)
    current = getattr(mod, env_id)
    history = mod.__doc__.split('## Version History', 1)[1]
    versions = [int(v) for v in re.findall(r'^\* v(\d+):', history, flags=re.M)]
    assert versions and versions == sorted(versions, reverse=True), 'newest first'
    assert current == f'{current.rpartition("-v")[0]}-v{versions[0]}'
    assert current in gym.registry and f'``{current}``' in mod.__doc__.splitlines()[0]


def _copy_policy(tmp_path, env_id):
    import shutil
    folder = tmp_path / 'one_month'
    shutil.copytree(ROOT / 'policies' / 'one_month', folder)
    meta = json.loads((folder / 'training.json').read_text())
    if env_id is not None:
        meta['env_id'] = env_id
    (folder / 'training.json').write_text(json.dumps(meta))
    return str(folder / 'model.zip')


def test_a_policy_trained_on_another_version_of_the_env_is_refused_with_the_reason(tmp_path):
    from carruthers_ros.drl.env import ENV_ID
    from carruthers_ros.drl.policies import check_policy, trained_env_id
    scenario = load_scenario('one_month')
    # The shipped policies record no id (trained before training.json kept it): today's env.
    assert trained_env_id(str(ROOT / 'policies' / 'one_month' / 'model.zip')) is None
    check_policy(_copy_policy(tmp_path / 'a', None), scenario)
    check_policy(_copy_policy(tmp_path / 'b', ENV_ID), scenario)
    old = _copy_policy(tmp_path / 'c', 'carruthers/ScheduleEnv-v0')
    with pytest.raises(ValueError, match=r'trained on carruthers/ScheduleEnv-v0, this package '
                                         r'runs carruthers/ScheduleEnv-v1.*Version History'):
        check_policy(old, scenario)
    other = _copy_policy(tmp_path / 'd', 'carruthers/SlotScheduleEnv-v1')
    with pytest.raises(ValueError, match='its env settings build carruthers/ScheduleEnv-v1'):
        check_policy(other, scenario)

