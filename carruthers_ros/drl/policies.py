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
"""Which trained policy a scenario can use: the shipped ones, and what a policy was trained on.

A policy's ``training.json`` (written beside ``model.zip`` by `train`) records the scenario
fingerprint, the env settings it was trained with and the env's registered id
(``env_id``); its action space must be the scenario's block library. A policy whose
training.json records another version of the env than this package's is refused, with the
reason: the env's version history (its docstring) says what changed. One that records no id
was trained before training.json recorded it (the shipped ones): it runs on this package's env,
as its rollouts in policies/README.md were measured.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Dict, Optional

from carruthers_ros.model.paths import find_data_file


GENERAL_POLICY = 'general'


def shipped_policy(scenario, general: bool = True) -> Optional[str]:
    """Return the policy shipped with the package for this scenario, if one fits it.

    The specialist of its horizon (policies/<name>/model.zip), whose actions are that
    horizon's block library, when it fits; else the general policy
    (policies/general/model.zip), trained on the slot env across the mission's months, which
    fits any horizon: a rolled week, another month, a changed constraint set (not with
    ``general`` False).
    """
    for name in (scenario.name, GENERAL_POLICY) if general else (scenario.name,):
        try:
            path = find_data_file(f'policies/{name}/model.zip')
        except FileNotFoundError:
            continue
        try:
            check_policy(str(path), scenario)
        except ValueError:
            continue
        return str(path)
    return None


def policy_fingerprint(policy: str) -> Optional[str]:
    """Return the scenario fingerprint a policy was trained on (its training.json), if known."""
    try:
        return json.loads((Path(policy).parent / 'training.json').read_text()).get('fingerprint')
    except (OSError, ValueError, AttributeError):
        return None


def trained_env(policy: str) -> Dict[str, Any]:
    """Return the env settings a policy was trained with (training.json beside it), if known."""
    meta = Path(policy).parent / 'training.json'
    try:
        return dict(json.loads(meta.read_text()).get('env_overrides') or {})
    except (OSError, ValueError):
        return {}


def trained_env_id(policy: str) -> Optional[str]:
    """Return the registered env id a policy was trained on (training.json), if recorded."""
    try:
        value = json.loads((Path(policy).parent / 'training.json').read_text()).get('env_id')
    except (OSError, ValueError, AttributeError):
        return None
    return str(value) if value is not None else None


def check_env_id(policy: str, recorded: Optional[str], expected: str) -> None:
    """Refuse a policy trained on another env (or another version of it) than ``expected``."""
    if recorded is None or recorded == expected:
        return
    name, _, version = recorded.rpartition('-v')
    if name == expected.rpartition('-v')[0] and version.isdigit():
        raise ValueError(f'policy {policy} was trained on {recorded}, this package runs '
                         f'{expected}: the env changed since (its Version History, in the '
                         'module docstring of carruthers_ros/drl/env.py or slots.py, says '
                         'how); retrain it')
    raise ValueError(f'policy {policy} was trained on {recorded}, but its env settings build '
                     f'{expected}: its training.json does not match it')


def check_policy(policy: str, scenario) -> None:
    """Check that a policy fits a scenario.

    A policy fits a scenario only if its action space is the scenario's block library, or
    it was trained on the slot env (``slots`` in its training.json's env settings), whose
    actions fit any scenario; and if it was trained on this package's version of the env
    (`check_env_id`).
    """
    # Lazy: stable_baselines3 imports torch, which a caller that only asks for a
    # fingerprint should not pay for.
    from stable_baselines3.common.save_util import load_from_zip_file
    # Lazy: the envs load gymnasium, which a fingerprint lookup need not either.
    from carruthers_ros.drl.env import ENV_ID
    from carruthers_ros.drl.slots import DEFAULT_K, SLOT_ENV_ID  # lazy: as the line above
    if not Path(policy).exists():
        raise ValueError(f'policy {policy} does not exist')
    data, _, _ = load_from_zip_file(policy, device='cpu', load_data=True)
    n = getattr(data.get('action_space'), 'n', None)
    slots = trained_env(policy).get('slots')
    check_env_id(policy, trained_env_id(policy), SLOT_ENV_ID if slots is not None else ENV_ID)
    if slots is not None:
        # The slot env's actions are slots, not blocks: it fits any scenario (drl/slots.py).
        k = int(slots.get('k', DEFAULT_K)) if isinstance(slots, dict) else DEFAULT_K
        if n is not None and int(n) != k + 4:
            raise ValueError(f'policy {policy} has {int(n)} actions, its slot env '
                             f'{k + 4} (k = {k}): its training.json does not match it')
        return
    if n is not None and int(n) != len(scenario.blocks) + 1:
        raise ValueError(f'policy {policy} has {int(n) - 1} block actions, scenario '
                         f'{scenario.name} has {len(scenario.blocks)} blocks: retrain it '
                         '(warm_start_steps > 0 without policy_path) for this horizon')


__all__ = ['GENERAL_POLICY', 'check_env_id', 'check_policy', 'policy_fingerprint',
           'shipped_policy', 'trained_env', 'trained_env_id']
