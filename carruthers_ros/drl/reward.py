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
"""The environment's rewards: the required sequences', the paper's J', the OED potential.

The env's docstring (carruthers_ros/drl/env.py, Rewards) lists every reward term. Each class
here keeps what it carries through an episode; the env calls it as its clock moves
(`carruthers_ros.drl.env.ScheduleEnv`). The cost per second of star time and the do-nothing
and invalid-action rewards are the env's own, one line each.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Dict, Optional, Tuple

import numpy as np

from carruthers_ros.drl.env_config import OEDPotentialConfig, PartialConfig, RewardConfig
from carruthers_ros.model.blocks import CALIBRATION_TARGET, EARTH_KIND
from carruthers_ros.model.builder import MaskTables, ScheduleBuilder
from carruthers_ros.model.rules import DAY
from carruthers_ros.model.scenario import Scenario
from carruthers_ros.model.schedule import CHANNELS


def alpha(theta: float, lo: float = 1.0, hi: float = 30.0) -> float:
    """Return the paper's J' reward factor: (hi - lo) (1 - cos(pi theta^2)) / 2 + lo, 1 -> 30."""
    return (hi - lo) * (1.0 - math.cos(math.pi * theta * theta)) / 2.0 + lo


class RequiredSequenceRewards:
    """SCI-3, SCI-4 and SCI-5: their rewards and penalties, one episode at a time.

    ``sci3_done`` for the first SCI-3 sequence of a day, ``sci4_done`` per SCI-4 target,
    ``sci5_done`` per calibration inside its 21-24 h window; ``sci5_violation`` when a SCI-5
    gap breaks (and at every further 24 h without a calibration); ``sci3_missing`` per day
    without SCI-3 and ``sci4_missing`` per target not executed, at the episode end or as soon
    as the miss is certain (``*_missing_at``).

    :param scenario: the scenario.
    :param tables: its MaskTables.
    :param config: ``env.reward``.
    """

    def __init__(self, scenario: Scenario, tables: MaskTables, config: RewardConfig):
        t = tables
        self.config = config
        self.tables = t
        self.n_cells = t.n_cells
        self.n_days = scenario.horizon // DAY               # days SCI-3 must serve (full days)
        limits = scenario.rules.limits
        self.cal_min, self.cal_max = limits.earth_cal_min, limits.earth_cal_max
        self.sci4_blocks = np.flatnonzero([b.kind == CALIBRATION_TARGET for b in scenario.blocks])
        # The last cell at which each SCI-4 block is statically possible (-1: never).
        self.sci4_last = np.array([int(np.flatnonzero(t.static_ok[:, b])[-1])
                                   if t.static_ok[:, b].any() else -1
                                   for b in self.sci4_blocks], dtype=np.int64)
        self.reset()

    def reset(self) -> None:
        """Start an episode: nothing charged."""
        self.sci5_over = 0                   # SCI-5 penalties charged in the current gap
        self.sci5_violations = 0
        self.sci3_missing_paid = 0           # days already charged (day_end mode)
        self.day_checked = 0
        self.sci4_charged = np.zeros(len(self.sci4_blocks), dtype=bool)

    def at_calibration(self, b: ScheduleBuilder, first_image_offset: int) -> float:
        """SCI-5 at a calibration's first image: its gap must hold 21..24 h of Earth imaging."""
        rw = self.config
        now = b.time
        reward = 0.0
        low = False
        for ch in CHANNELS:
            seconds = b.earth_closed[ch]
            if b.earth_open[ch] is not None:
                seconds += max(0, now + first_image_offset - b.earth_open[ch])
            if seconds > self.cal_max and not self.sci5_over:
                self.sci5_over = 1
                self.sci5_violations += 1
                reward += rw.sci5_violation
            low |= seconds < self.cal_min
        if low:
            self.sci5_violations += 1
            reward += rw.sci5_violation
        elif not self.sci5_over:
            reward += rw.sci5_done
        self.sci5_over = 0                   # a new gap starts after this calibration
        return reward

    def executed(self, b: ScheduleBuilder, a: int, kind: str, earth_days_before: int) -> float:
        """Return ``sci3_done`` or ``sci4_done`` for block ``a`` just executed, if it earns it."""
        if kind == EARTH_KIND:
            if len(b.earth_days) > earth_days_before and max(b.earth_days) < self.n_days:
                return self.config.sci3_done
        elif kind == CALIBRATION_TARGET:
            if b.executed[a] == 1:
                return self.config.sci4_done
        return 0.0

    def settle(self, b: ScheduleBuilder, reward: float) -> float:
        """Add to ``reward`` what the clock has crossed; return the sum.

        SCI-5's upper bound, charged when a gap passes 24 h of Earth imaging and again at every
        further 24 h without a calibration (each a calibration missed), so never calibrating
        is not cheaper than calibrating on time; and the misses certain by now.
        """
        rw = self.config
        over = math.ceil(max(b.earth_imaging().values()) / self.cal_max) - 1
        while self.sci5_over < over:
            self.sci5_over += 1
            self.sci5_violations += 1
            reward += rw.sci5_violation
        if rw.sci3_missing_at == 'day_end':
            reward += self._charge_days(b, min(int(self.tables.day_of(b.cell)), self.n_days))
        if rw.sci4_missing_at == 'last_chance':
            reward += self._charge_sci4(b, b.cell)
        return reward

    def finish(self, b: ScheduleBuilder, reward: float) -> Tuple[float, Dict[str, Any]]:
        """Add the episode end's penalties to ``reward``; return the sum and the summary."""
        rw = self.config
        missing_days = [d for d in range(self.n_days) if d not in b.earth_days]
        if rw.sci3_missing_at == 'episode_end':
            reward += rw.sci3_missing * len(missing_days)
        else:
            reward += self._charge_days(b, self.n_days)
        missing4 = int((b.executed[self.sci4_blocks] == 0).sum())
        if rw.sci4_missing_at == 'episode_end':
            reward += rw.sci4_missing * missing4
        else:
            reward += self._charge_sci4(b, self.n_cells + 1)
        # SCI-4 is "exactly once": the mask forbids a repeat, the unmasked ablation does not,
        # and the validator fails a repeated target just as a missing one.
        repeated4 = int((b.executed[self.sci4_blocks] > 1).sum())
        summary = {'sci3_missing': len(missing_days), 'sci4_missing': missing4,
                   'sci4_repeated': repeated4, 'sci5_violations': self.sci5_violations,
                   'required_ok': (not missing_days and not missing4 and not repeated4
                                   and not self.sci5_violations)}
        return reward, summary

    def _charge_days(self, b: ScheduleBuilder, upto: int) -> float:
        """sci3_missing for each day before ``upto`` not yet charged and without SCI-3."""
        reward = 0.0
        for day in range(self.day_checked, upto):
            if day not in b.earth_days:
                reward += self.config.sci3_missing
                self.sci3_missing_paid += 1
        self.day_checked = max(self.day_checked, upto)
        return reward

    def _charge_sci4(self, b: ScheduleBuilder, cell: int) -> float:
        """sci4_missing for each SCI-4 target whose last chance (before ``cell``) went by."""
        due = (self.sci4_last < cell) & ~self.sci4_charged
        if not due.any():
            return 0.0
        due &= b.executed[self.sci4_blocks] == 0
        self.sci4_charged |= self.sci4_last < cell
        return float(self.config.sci4_missing * due.sum())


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


__all__ = ['OEDPotential', 'PartialValidation', 'RequiredSequenceRewards', 'alpha']
