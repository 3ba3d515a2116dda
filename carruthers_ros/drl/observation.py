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
"""The environment's observation: its entries and how each is computed from the builder.

The table of entries is in the env's docstring (carruthers_ros/drl/env.py, Observation
Space); `Observation.names` lists them in order, config ``env.observation`` turns the optional
ones on.
"""

from __future__ import annotations

from typing import Callable, List, Optional, Sequence, Tuple

import numpy as np
from gymnasium import spaces

from carruthers_ros.drl.env_config import EnvConfigError, ObservationConfig
from carruthers_ros.drl.problems import CHANCE_KINDS, shared_chances
from carruthers_ros.model.builder import MaskTables, ScheduleBuilder
from carruthers_ros.model.rules import DAY
from carruthers_ros.model.scenario import Scenario
from carruthers_ros.model.schedule import CHANNELS


class Observation:
    """The observation vector of one scenario: its layout (`names`, `space`) and `fill`.

    :param scenario: the scenario.
    :param tables: its MaskTables.
    :param config: ``env.observation``.
    :param combos: the open (channel, filter) combinations, in the order of the star counts.
    :param star_blocks: the star blocks' indices (the chances' and gains' order).
    """

    def __init__(self, scenario: Scenario, tables: MaskTables, config: ObservationConfig,
                 combos: Sequence[Tuple[str, str]], star_blocks: np.ndarray):
        t = tables
        self.scenario, self.tables = scenario, t
        self.combos = list(combos)
        self.star_blocks = star_blocks
        self.n_blocks = t.n_blocks
        self.extras, self.chances, self.gains = config.extras, config.chances, config.gains
        if config.chance_grid_s % t.step:
            raise EnvConfigError(f'training config env: observation.chance_grid_s='
                                 f'{config.chance_grid_s} (a positive multiple of the '
                                 f'{t.step} s grid)')
        self.chance_grid = config.chance_grid_s // t.step
        self.chance_table = shared_chances(t, self.chance_grid) if self.chances else None
        self.gain_decades = config.gain_decades
        self.star_scale = float(config.star_count_scale or max(1, star_blocks.size))
        limits = scenario.rules.limits
        self.cal_min, self.cal_max = limits.earth_cal_min, limits.earth_cal_max
        # Execution counts: 1 for a star or a SCI-4 target, the days for SCI-3 and SCI-5.
        self.count_cap = np.ones(self.n_blocks)
        self.count_cap[t.earth_block] = max(1, -(-scenario.horizon // DAY))
        self.count_cap[t.cal_block] = max(1, -(-scenario.horizon // DAY))
        self.names = self._names()
        self._obs = np.zeros(len(self.names), dtype=np.float32)
        self.space = spaces.Box(0.0, 1.0, (len(self.names),), dtype=np.float32)

    def _names(self) -> List[str]:
        names = ['clock', 'regime2_budget_left', 'regime3_budget_left',
                 'regime1_run', 'power5_slack', 'since_regime1_image']
        names += [f'stars_{c}_{f}' for c, f in self.combos]
        names += [f'earth_imaging_{c}' for c in CHANNELS]
        names += [f'count_{b.block_id}' for b in self.scenario.blocks]
        if self.extras:
            names += ['time_of_day', 'sci3_done_today', 'power2_chain_age', 'sci5_due']
        if self.chances:
            for n in self.star_blocks:
                block_id = self.scenario.blocks[n].block_id
                names += [f'{kind}_starts_left_{block_id}' for kind in CHANCE_KINDS]
        if self.gains:
            names += [f'a_gain_{self.scenario.blocks[n].block_id}' for n in self.star_blocks]
        return names

    def fill(self, b: ScheduleBuilder, star_counts: np.ndarray,
             gains: Optional[Callable[[], np.ndarray]] = None) -> np.ndarray:
        """Return the observation of the builder's state now (a new array).

        :param star_counts: stars observed per open combination (``combos``' order).
        :param gains: the star blocks' gain features now (with ``observation.gains``).
        """
        t, o = self.tables, self._obs
        c = min(b.cell, t.n_cells)
        o[0] = c / t.n_cells
        o[1] = 1.0 - b.used2[t.day_of(min(c, t.n_cells - 1))] / b.r2_max
        o[2] = 1.0 - b.used3[t.period_of(min(c, t.n_cells - 1))] / b.r3_max
        rec = b.recovery
        run = c - b.run_start
        o[3] = run / rec
        current = c if run >= rec else b.last_qual_end
        o[4] = 1.0 if current >= t.n_cells - 2 * rec else (current + rec - c) / rec
        o[5] = (c * t.step - b.last_r1_image_end) / DAY
        k = 6
        n = len(self.combos)
        o[k:k + n] = star_counts / self.star_scale
        k += n
        earth = b.earth_imaging()
        for ch in CHANNELS:
            o[k] = earth[ch] / self.cal_max
            k += 1
        o[k:k + self.n_blocks] = np.minimum(b.executed, self.count_cap) / self.count_cap
        k += self.n_blocks
        if self.extras:
            o[k] = (c - t.day_start(t.day_of(c))) / t.day
            o[k + 1] = float(t.day_of(c) in b.earth_days)
            o[k + 2] = 0.0 if b.chain_start is None else (c - b.chain_start) / b.chain_max
            o[k + 3] = float(min(earth.values()) >= self.cal_min)
            k += 4
        if self.chances:
            row = self.chance_table[-(-c // self.chance_grid)]
            o[k:k + row.size] = row.ravel()
            k += row.size
        if self.gains:
            o[k:k + self.star_blocks.size] = gains()
        np.clip(o, 0.0, 1.0, out=o)
        return o.copy()


__all__ = ['Observation']
