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
"""The required-sequence guard (ours, config ``env.guard``): SCI-3, -4, -5 by construction.

The paper leaves SCI-3/4/5 to rewards, so a stochastic rollout can still miss them
(measured: 12 % of one-month rollouts, all two-month ones on cal:andromeda). The guard
removes the choices that make a miss certain and, when a required sequence is due and
possible now, leaves it as the only choice (do-nothing included):

* SCI-3: while a day's Earth sequence is pending, no other block may end after that day's
  last possible Earth start; at that start the sequence is the only choice.
* SCI-5: the calibration is masked before 21 h of Earth imaging (it would break the gap's
  lower bound) and is the only choice once due (>= 21 h) and possible, so the 24 h bound is
  only at risk while the calibration is impossible.
* SCI-4: a pending target is the only choice when possible and at most
  ``sci4_urgent_remaining`` of its statically possible starts are left (1: first chance).
"""

from __future__ import annotations

from typing import Tuple

import numpy as np

from carruthers_ros.drl.env_config import GuardConfig
from carruthers_ros.model.blocks import CALIBRATION_TARGET
from carruthers_ros.model.builder import MaskTables, ScheduleBuilder
from carruthers_ros.model.rules import DAY
from carruthers_ros.model.scenario import Scenario
from carruthers_ros.model.schedule import CHANNELS


class RequiredSequenceGuard:
    """The guard of one scenario: what it reads is set up once, `apply` runs per decision.

    :param scenario: the scenario.
    :param tables: its MaskTables.
    :param config: ``env.guard``.
    :param masking: False (the unmasked ablation) turns the guard off.
    """

    def __init__(self, scenario: Scenario, tables: MaskTables, config: GuardConfig,
                 masking: bool = True):
        t = tables
        self.tables = t
        self.sci3 = config.sci3 and masking
        self.sci5 = config.sci5 and masking
        self.sci4 = config.sci4_urgent_remaining if masking else 0.0
        self.on = self.sci3 or self.sci5 or self.sci4 > 0
        self.sci3_slack = int(round(config.sci3_slack_min * 60)) // scenario.step
        self.n_blocks = t.n_blocks
        self.earth_block, self.cal_block = t.earth_block, t.cal_block
        self.cal_min = scenario.rules.limits.earth_cal_min
        n_days = scenario.horizon // DAY                    # days SCI-3 must serve (full days)
        e = t.earth_block
        # SCI-3 counts the day of the sequence's first image: the last start cell whose first
        # image falls in day d and that is statically possible (-1: none that day).
        starts = np.flatnonzero(t.static_ok[:, e])
        days = t.day_of(starts + t.first[e])
        self.earth_last = np.full(n_days + 2, -1, dtype=np.int64)
        keep = days < len(self.earth_last)
        np.maximum.at(self.earth_last, days[keep], starts[keep])
        self.earth_last[n_days:] = -1              # only full days must hold SCI-3
        self.not_earth = np.ones(t.n_blocks, dtype=bool)
        self.not_earth[e] = False
        # SCI-4: the statically possible start cells of each target, for "chances left".
        self.sci4_blocks = np.flatnonzero([b.kind == CALIBRATION_TARGET for b in scenario.blocks])
        self.sci4_chances = [np.flatnonzero(t.static_ok[:, b]) for b in self.sci4_blocks]
        self.cal_first = scenario.blocks[self.cal_block].first_image_offset

    def apply(self, b: ScheduleBuilder, allowed: np.ndarray) -> Tuple[np.ndarray, bool]:
        """Return the guarded mask of ``allowed`` now, and whether it is urgent.

        Urgent: a required sequence is due and possible, and the mask holds only those (the
        env then masks do-nothing too).
        """
        t = self.tables
        c = b.cell
        allowed = allowed.copy()
        urgent = np.zeros(self.n_blocks, dtype=bool)
        e = self.earth_block
        if self.sci3:
            d0 = int(t.day_of(c))
            for d in (d0, d0 + 1):
                last = self.earth_last[d] if d < len(self.earth_last) else -1
                if last < c or d in b.earth_days:
                    continue
                allowed &= ~(self.not_earth & (c + t.end > last))
                if allowed[e] and c >= last - self.sci3_slack:
                    urgent[e] = True
        if self.sci5 and allowed[self.cal_block]:
            at = b.time + self.cal_first
            imaging = [b.earth_closed[ch] + (max(0, at - b.earth_open[ch])
                                            if b.earth_open[ch] is not None else 0)
                       for ch in CHANNELS]
            if min(imaging) < self.cal_min:
                allowed[self.cal_block] = False
            else:
                urgent[self.cal_block] = True
        if self.sci4 > 0:
            for k, blk in enumerate(self.sci4_blocks):
                if allowed[blk]:
                    chances = self.sci4_chances[k]
                    left = len(chances) - int(np.searchsorted(chances, c))
                    if left <= self.sci4 * len(chances):
                        urgent[blk] = True
        urgent &= allowed
        if urgent.any():
            return urgent, True
        return allowed, False


__all__ = ['RequiredSequenceGuard']
