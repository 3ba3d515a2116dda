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
"""Training callbacks: episode summaries in the log, torch threads, the critic's warm-up."""

from __future__ import annotations

from typing import Any, Dict, List

import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback


class EpisodeSummaryCallback(BaseCallback):
    """Logs the environments' episode summaries (required sequences, stars, J') per rollout."""

    KEYS = ('required_ok', 'sci3_missing', 'sci4_missing', 'sci4_repeated', 'sci5_violations',
            'star_blocks', 'blocks', 'decisions', 'j_partial')

    def __init__(self, verbose: int = 0):
        super().__init__(verbose)
        self._rows: List[Dict[str, Any]] = []

    def _on_step(self) -> bool:
        for info in self.locals.get('infos', ()):
            summary = info.get('episode_summary')
            if summary is not None:
                self._rows.append(summary)
        return True

    def _on_rollout_end(self) -> None:
        if not self._rows:
            return
        for key in self.KEYS:
            values = [float(r[key]) for r in self._rows if r.get(key) is not None]
            if values:
                self.logger.record(f'schedule/{key}', float(np.mean(values)))
        self.logger.record('schedule/episodes', len(self._rows))
        self._rows = []


class ThreadsCallback(BaseCallback):
    """Torch threads: ``collect`` while the workers step, ``update`` while they idle."""

    def __init__(self, collect: int, update: int):
        super().__init__()
        self.collect, self.update = int(collect), int(update)

    def _on_rollout_start(self) -> None:
        torch.set_num_threads(self.collect)

    def _on_rollout_end(self) -> None:
        torch.set_num_threads(self.update)

    def _on_step(self) -> bool:
        return True


class CriticWarmupCallback(BaseCallback):
    """For the first ``rollouts`` updates only the value head learns; the policy is frozen.

    A warm start (an imitation clone) comes with a policy worth keeping and a value head
    that knows nothing: PPO's first advantages are then noise, and a full update moves the
    policy far (approx KL 0.38 in the first update from the clone, measured).
    """

    def __init__(self, rollouts: int):
        super().__init__()
        self.rollouts = int(rollouts)
        self._seen = 0

    def _policy_params(self):
        p = self.model.policy
        return list(p.mlp_extractor.policy_net.parameters()) + list(p.action_net.parameters())

    def _on_rollout_end(self) -> None:
        self._seen += 1                      # train() on this rollout comes next
        frozen = self._seen <= self.rollouts
        for param in self._policy_params():
            param.requires_grad_(not frozen)
        self.logger.record('train/policy_frozen', float(frozen))

    def _on_training_end(self) -> None:
        for param in self._policy_params():
            param.requires_grad_(True)

    def _on_step(self) -> bool:
        return True


__all__ = ['CriticWarmupCallback', 'EpisodeSummaryCallback', 'ThreadsCallback']
