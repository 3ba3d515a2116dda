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
"""Process-wide settings of the DRL layer, in one place.

Importing a module of the project changes nothing in the process. Each entry point that
runs a policy (``train``, the rollout's episode runner in every worker process or Ray task,
``imitate``) calls `use_policy_settings` before it builds or loads one. The module-level
caches of prepared problems and noise-seeded costs live in `carruthers_ros.drl.env`
(``shared_problem``, ``register_problem``, ``shared_cost``).
"""

from __future__ import annotations

import torch


def use_policy_settings() -> None:
    """Apply torch settings for running a masked policy; idempotent, for the whole process.

    sb3-contrib's MaskableCategorical builds a new distribution on every masking, and
    torch re-validates its arguments each time by default: a large share of a rollout's
    time, for checks that the mask code already guarantees (probabilities from a softmax).
    """
    torch.distributions.Distribution.set_default_validate_args(False)


__all__ = ['use_policy_settings']
