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
"""Time on stars as a second objective: a budget on the share of the horizon.

Star time is counted as the results table counts "% time on stars": each star block from
its first image to its last image end (``ActivityBlock.duration - first_image_offset``).
The heuristics stop placing stars once a block would take the total over the budget; with
``pacing: linear`` also once it would run ahead of ``fraction x elapsed share + slack`` at
the block's end. CP-SAT takes the total as a linear constraint. ``visits`` caps the star
blocks of one star (0: no cap): a repeat adds photon counts to a star already observed, but
not another star's independent spectral error, so a new star is usually worth more (issue
#17, docs/drl.md). Settings in config/planners.yaml (``star_budget``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Optional, Union

import numpy as np
import yaml

from carruthers_ros.model.blocks import ActivityBlock, STAR
from carruthers_ros.model.paths import find_data_file

PACINGS = ('none', 'linear')
RANKS = ('gain', 'gain_per_s')


@dataclass(frozen=True)
class StarBudget:
    """The most of the horizon spent on stars.

    :param fraction: share of the horizon (0..1]; 1 or more: no budget.
    :param pacing: 'none' or 'linear' (at most ``fraction x elapsed + slack`` at any time).
    :param slack: share of the horizon the linear pace may run ahead.
    :param rank: how the OED heuristics rank stars while the budget is active: 'gain' (the
        rule's own score) or 'gain_per_s' (score per second of star time).
    :param visits: the most star blocks of any one star (0: no cap).
    :param save_regimes: defer a star block whose span is worse than Regime 1 throughout (or
        than at most Regime 2) while the star still has a later static start that is not, so
        the POWER-3/4 budgets go to the stars that have no cheaper chance.
    :param new_first: offer a repeat only where no star not yet observed is a candidate.
    :param ration_regime3: POWER-4's Regime-3 budget only for the stars without a start
        outside Regime 3, at starts within ``ration_slack_min`` minutes of Regime 3 of their
        cheapest (`MaskTables.regime3_rationed`).
    """

    fraction: float = 1.0
    pacing: str = 'none'
    slack: float = 0.05
    rank: str = 'gain'
    visits: int = 0
    save_regimes: bool = False
    new_first: bool = False
    ration_regime3: bool = False
    ration_slack_min: float = 30.0

    def __post_init__(self):
        if not self.fraction > 0:
            raise ValueError(f'star_budget.fraction must be > 0, got {self.fraction!r}')
        if self.pacing not in PACINGS:
            raise ValueError(f'star_budget.pacing must be one of {PACINGS}, got {self.pacing!r}')
        if self.rank not in RANKS:
            raise ValueError(f'star_budget.rank must be one of {RANKS}, got {self.rank!r}')
        if self.slack < 0:
            raise ValueError(f'star_budget.slack must be >= 0, got {self.slack!r}')
        if isinstance(self.visits, bool) or not isinstance(self.visits, int) or self.visits < 0:
            raise ValueError(f'star_budget.visits must be an integer >= 0, got {self.visits!r}')
        if not self.ration_slack_min >= 0:
            raise ValueError('star_budget.ration_slack_min must be >= 0, got '
                             f'{self.ration_slack_min!r}')
        for name in ('save_regimes', 'new_first', 'ration_regime3'):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f'star_budget.{name} must be true or false, got '
                                 f'{getattr(self, name)!r}')

    @property
    def active(self) -> bool:
        """False for fraction >= 1: no star is ever refused (the planners as before)."""
        return self.fraction < 1.0

    @property
    def capped(self) -> bool:
        """True when a star may be observed at most ``visits`` times."""
        return self.visits > 0

    def allowed_s(self, at_s, horizon_s: float):
        """Star seconds allowed in all by time ``at_s`` (seconds from t0; scalar or array)."""
        total = self.fraction * horizon_s
        if self.pacing == 'linear':
            return np.minimum(total, self.fraction * np.asarray(at_s, dtype=float)
                              + self.slack * horizon_s)
        return np.full(np.shape(at_s), total)

    @classmethod
    def from_mapping(cls, cfg: Optional[Mapping[str, Any]]) -> 'StarBudget':
        cfg = dict(cfg or {})
        known = {'fraction', 'pacing', 'slack', 'rank', 'visits', 'save_regimes', 'new_first',
                 'ration_regime3', 'ration_slack_min'}
        unknown = set(cfg) - known
        if unknown:
            raise ValueError(f'star_budget: unknown keys {sorted(unknown)} '
                             f'({", ".join(sorted(known))})')
        visits = cfg.get('visits', 0)
        if isinstance(visits, float) and visits.is_integer():
            visits = int(visits)
        return cls(float(cfg.get('fraction', 1.0)), str(cfg.get('pacing', 'none')),
                   float(cfg.get('slack', 0.05)), str(cfg.get('rank', 'gain')), visits,
                   cfg.get('save_regimes', False), cfg.get('new_first', False),
                   cfg.get('ration_regime3', False), float(cfg.get('ration_slack_min', 30.0)))

    @classmethod
    def from_config(cls, path: Union[str, Path, None] = None) -> 'StarBudget':
        """config/planners.yaml's ``star_budget`` (or ``path``'s)."""
        path = Path(path) if path is not None else find_data_file('config/planners.yaml')
        with open(path, encoding='utf-8') as f:
            cfg = yaml.safe_load(f) or {}
        return cls.from_mapping(cfg.get('star_budget'))


def star_seconds(block: ActivityBlock) -> int:
    """Return a block's star time: first image to last image end.

    0 for a block that is no star.
    """
    return block.duration - block.first_image_offset if block.kind == STAR else 0


__all__ = ['PACINGS', 'RANKS', 'StarBudget', 'star_seconds']
