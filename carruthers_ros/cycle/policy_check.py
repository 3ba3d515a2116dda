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
"""The policies a DRL scheduler may start its cycles from, read once when it is configured.

An operator's ``policy_path``, else every policy shipped under policies/<horizon>/ (the
cycle takes the one for its horizon, `drl_cycle.plan_cycle`). Each is read now, for its digest
and the scenario it was trained on, so a policy that cannot be read fails the configure
transition with the reason instead of every planning cycle after it. No torch.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Tuple

from carruthers_ros.cycle.request import PlannerSettings
from carruthers_ros.drl.policies import policy_fingerprint
from carruthers_ros.model.digests import sha256_file
from carruthers_ros.model.paths import find_data_file


@dataclass(frozen=True)
class PolicyFile:
    """A policy file as read at configure."""

    path: str
    sha256: str
    trained_on: str          # the scenario fingerprint in its training.json ('' not recorded)

    def describe(self) -> str:
        return (f'{self.path} (sha256 {self.sha256[:12]}, trained on scenario '
                f'{self.trained_on or "not recorded"})')


def read_policy(path: str) -> PolicyFile:
    """Read one policy file; ValueError when it cannot be read."""
    digest = sha256_file(Path(path).expanduser())
    if not digest:
        raise ValueError(f'policy {path!r} cannot be read')
    return PolicyFile(str(path), digest, policy_fingerprint(str(Path(path).expanduser())) or '')


def load_policies(settings: PlannerSettings) -> Tuple[PolicyFile, ...]:
    """Return the policies the planner may start from (none for the heuristic planner).

    :raises ValueError: ``policy_path`` cannot be read, or the DRL planner has no policy at
        all and may not fall back to the heuristic.
    """
    if settings.planner != 'drl':
        return ()
    if settings.policy_path:
        return (read_policy(settings.policy_path),)
    try:
        shipped = sorted(find_data_file('policies').glob('*/model.zip'))
    except FileNotFoundError:
        shipped = []
    if not shipped and not settings.fallback_heuristic and not settings.warm_start_steps:
        raise ValueError('planner drl: no policy_path, no policy shipped under policies/, '
                         'no warm start (warm_start_steps 0) and no heuristic fallback')
    return tuple(read_policy(str(p)) for p in shipped)


__all__ = ['PolicyFile', 'load_policies', 'read_policy']
