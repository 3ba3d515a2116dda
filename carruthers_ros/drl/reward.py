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
"""The environment's science rewards: the paper's partial validation J' and the OED potential.

The env's docstring (carruthers_ros/drl/env.py, Rewards) lists every reward term; the
required sequences' rewards and penalties are counted where the env executes blocks, these
two here, each with the state it carries through an episode.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Dict, Optional

import numpy as np

from carruthers_ros.drl.env_config import OEDPotentialConfig, PartialConfig


def alpha(theta: float, lo: float = 1.0, hi: float = 30.0) -> float:
    """Return the paper's J' reward factor: (hi - lo) (1 - cos(pi theta^2)) / 2 + lo, 1 -> 30."""
    return (hi - lo) * (1.0 - math.cos(math.pi * theta * theta)) / 2.0 + lo


class PartialValidation:
    """The paper's partial validation J' (config ``reward.partial``), one episode at a time.

    The first evaluation gives ``-first_scale * scale * J'``, each later one
    ``scale * alpha(theta) * (J'_prev - J')``, theta the share of the horizon elapsed.
    """

    def __init__(self, config: PartialConfig):
        self.config = config
        self.fresh_g = config.ground_truth == 'per_evaluation'
        self._empty: Dict[int, float] = {}
        self.reset()

    def reset(self) -> None:
        """Start an episode: no J' yet."""
        self.last: Optional[float] = None
        self._snapshot: Optional[Dict] = None

    def empty_value(self, cost, n_gt: int) -> float:
        """Return J' of nothing observed: the cost's unobserved penalty, J({}) / |G|."""
        key = id(cost)                            # the unobserved penalty is the cost's
        if key not in self._empty:
            self._empty[key] = float(cost.J({})) / n_gt
        return self._empty[key]

    def evaluate(self, cost, n_gt: int, observations: Callable[[], Any], g: int,
                 draw_g: Callable[[], int], dense: Optional[np.ndarray], elapsed: float,
                 n_star_blocks: int) -> float:
        """Return this evaluation's reward (0 without a cost).

        :param observations: the stars observed so far, as the cost reads them.
        :param g: the episode's ground truth (``per_episode``).
        :param draw_g: draws a fresh one (``per_evaluation``).
        :param dense: the dense (combination, star) seconds, where the cost offers them.
        :param elapsed: the share of the horizon elapsed (theta; capped at 1).
        :param n_star_blocks: star blocks executed so far.
        """
        if cost is None:
            return 0.0
        p = self.config
        previous = self.last
        if n_star_blocks == 0:
            if p.before_first_star == 'skip':
                return 0.0
            value = self.empty_value(cost, n_gt)
        elif self.fresh_g:
            # A fresh g each time; the previous schedule is re-scored on it (like with like).
            g = draw_g()
            value = float(cost.J_partial(observations(), g))
            if previous is not None:
                snap = self._snapshot
                previous = (float(cost.J_partial(snap, g)) if snap
                            else self.empty_value(cost, n_gt))
        elif dense is not None:
            value = float(cost.J_partial_dense(dense, g))
        else:
            value = float(cost.J_partial(observations(), g))
        if self.fresh_g:
            self._snapshot = observations()
        if previous is None:
            reward = -p.first_scale * p.scale * value
        else:
            factor = alpha(min(1.0, elapsed), p.alpha_min, p.alpha_max)
            reward = p.scale * factor * (previous - value)
        self.last = value
        return reward


class OEDPotential:
    """Potential-based shaping ``gamma Phi(s') - Phi(s)`` (config ``reward.oed_potential``).

    ``Phi = -scale * criterion`` of the noise-free OED state (prior plus the Fisher
    information of the stars so far): ``log_a``, the log of the A-criterion, or ``a``; A is
    capped at ``a_cap`` (0: not). With ``gamma`` the PPO discount it leaves the optimal policy
    as it is (Ng et al. 1999); with ``gamma: 1`` its sum over an episode is the criterion's drop.
    """

    def __init__(self, config: OEDPotentialConfig):
        self.config = config
        self.on = config.scale > 0
        self.phi = 0.0

    def value(self, oed) -> float:
        """Return Phi of an OED state."""
        a = oed.a_value()
        if self.config.a_cap > 0:            # the prior's huge variance: constant until below
            a = min(a, self.config.a_cap)
        return -self.config.scale * (math.log(a) if self.config.criterion == 'log_a' else a)

    def reset(self, oed) -> None:
        """Start an episode at the OED state ``oed`` (None: shaping off)."""
        self.phi = self.value(oed) if oed is not None and self.on else 0.0

    def shaping(self, oed) -> float:
        """Return gamma Phi(s') - Phi(s) for the step just taken (``oed``: the state after it)."""
        phi = self.value(oed)
        reward = self.config.gamma * phi - self.phi
        self.phi = phi
        return reward


__all__ = ['OEDPotential', 'PartialValidation', 'alpha']
