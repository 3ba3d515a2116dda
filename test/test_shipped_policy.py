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
from carruthers_ros.drl.policies import shipped_policy
from carruthers_ros.drl.rollout import rollout
from carruthers_ros.drl.training import ProblemSpec

pytestmark = pytest.mark.unit

ROOT = pathlib.Path(__file__).resolve().parents[1]
SHIPPED = sorted(d for d in (ROOT / 'policies').glob('*') if (d / 'model.zip').exists())


def test_a_policy_ships_for_the_default_horizon():
    assert 'one_month' in [d.name for d in SHIPPED]
    readme = (ROOT / 'policies' / 'README.md').read_text()
    for d in SHIPPED:
        assert f'| `{d.name}` |' in readme             # its command and hashes are written down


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
