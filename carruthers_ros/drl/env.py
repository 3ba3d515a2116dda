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
"""The paper's scheduling MDP as a Gymnasium environment, ``carruthers/ScheduleEnv-v1``.

## Description

One episode builds one schedule of the planning horizon chronologically on the
30 s grid (paper, DRL-Based Scheduling Architecture). At each decision the agent
executes one activity block now (the clock jumps to the block's end) or does
nothing for 30 s. `action_masks()` gives the paper's dynamic mask
(ScheduleBuilder.mask: SCI-4's single execution, POWER-1..6, INST-8), so every
schedule built through it satisfies them by construction; the mission-model
validator re-checks that in the tests. On top of it, the required-sequence guard
(ours, config ``env.guard``, see `carruthers_ros.drl.guard`) masks the choices that would
make a SCI-3, SCI-4 or SCI-5 miss certain, and when one of those sequences is due
and possible it is the only action allowed (do-nothing then masked too). With
``star_visits`` (ours, config ``env.star_visits``, 0 by default) a star already observed
that many times in the episode is masked as well; with ``new_stars_first`` (ours, off by
default) a repeat is masked while some star not yet observed is allowed; with
``ration_regime3`` (ours, off by default) a star block may enter Regime 3 only if its star
has no start outside it, and then only near its cheapest (`MaskTables.regime3_rationed`). With
``star_budget`` (ours, none by default) a star block that would take time on stars over the
budget (`planners.star_budget.StarBudget`, as the heuristics count it) is masked.

With ``hold_to_next_event`` (ours, on by default) the mask also keeps the
paper's reading of the held pointing, where a channel idle after a star holds it until the
next image with no 600 s cap (docs/validator.md, "Readings"): the builder charges a star's
hold to where an Earth sequence, a blackout or the horizon's end surely ends it, hands back
what a sooner image cuts off, and do-nothing is masked while it would idle on a star outside
Regime 1 past that charge with a block allowed. Without it, 1-3 of 50 rollouts broke POWER-3,
-4, -5 or -6 in the paper's reading (the mission reading held in all). Not in a replan from
kept blocks (`ScheduleBuilder`: there the mission reading's mask).

## Action Space

``Discrete(n_blocks + 1)``: action k < n_blocks executes ``scenario.blocks[k]``
(the stars in catalog order, the 18 SCI-4 calibration targets, ``earth`` (SCI-3),
``calibration`` (SCI-5)); action n_blocks is do-nothing (30 s), always allowed
except while the guard makes a due required sequence the only choice, or it would idle on
a held star past its charge (``hold_to_next_event``); the paper's mask alone (``env.guard``
and ``hold_to_next_event`` off) always allows it.
`action_names()` lists them.

## Observation Space

``Box(0, 1, (n,), float32)``, `observation_names()` lists every entry:

| entries | meaning | normalised by |
|---|---|---|
| 1 | clock (30 s cells since t0) | cells in the horizon |
| 2 | remaining regime-2 budget today, regime-3 budget this 4-week block | 8 h, 12 h |
| 3 | recovery: regime-1 run, POWER-5 slack, time since a regime-1 image | 8 h, 8 h, 24 h |
| 10 | stars observed per open (channel, filter) | number of stars |
| 2 | Earth imaging per channel since the last SCI-5 (the SCI-5 clock) | 24 h |
| n_blocks | execution count of each block | 1 (stars, SCI-4), days (SCI-3, SCI-5) |
| 4 (extras) | time of day, SCI-3 done today, POWER-2 chain age, SCI-5 due | 24 h, 1, 8 h, 1 |
| 3 per star (chances) | starts left: span all Regime 1, at most Regime 2, any | log1p(cells) |
| 1 per star (gains) | the block's drop in the A-criterion now, over A | log10, gain_decades |

The chances (ours, ``observation.chances``, off by default) say how long each star stays
visible and at what power cost: the regime budgets bound how many distinct stars a schedule
holds, and a star with Regime-1 starts to come need not take Regime-3 budget now. They are
counted on a ``chance_grid_s`` grid (600 s; the next grid point at or after the clock), so
they never count a start that has passed.

The gains (ours, ``observation.gains``, off by default) are each star block's marginal
information now: the drop in the noise-free OED state's A-criterion (prior plus the Fisher
information of the stars so far, as the OED potential reads it) if the block were added next,
relative to A, on a log scale that maps ``10**-gain_decades`` to 0 and 1 (all of A) to 1. A
greedy A-optimal heuristic ranks by exactly this; with it and the clock the policy can weigh a
star's gain against its time and the stars to come. After a star block, only the parts of the
combinations it observed are recomputed (`OEDState.drops`: Sherman-Morrison for all stars
at once, on products kept up to date by the same rank-one step).

The paper lists "time spent in Regime 1 over the last 24 hours"; the POWER-5
slack (how long non-regime-1 pointing may still go on before the next 8 h
regime-1 stretch must start) says what that figure is wanted for, exactly.

## Rewards

Every constant is in config/training.yaml, section ``env.reward`` (`EnvConfig.reward`); the
required sequences' rewards, J' and the OED potential are computed in
`carruthers_ros.drl.reward`:

* ``sci3_done`` for the first SCI-3 sequence of a day, ``sci4_done`` per SCI-4 target,
  ``sci5_done`` per calibration inside its 21-24 h window (ours; the paper rewards
  SCI-3/4 only);
* ``do_nothing`` each time the agent chooses do-nothing (forced waits are not charged);
* ``star_second`` (ours, 0 by default) per second of star time a star block takes (first
  image to last image end, as the results table counts time on stars), a cost on time;
* ``oed_potential`` (ours, ``scale`` 0 by default): potential-based shaping
  ``gamma * Phi(s') - Phi(s)`` on every step with ``Phi = -scale * criterion`` of the OED
  state (prior plus the Fisher information of the stars executed so far, no noise draw):
  ``log_a``, the log of the A-criterion (ScienceCost.oed_state().a_value()), or ``a``.
  With ``gamma`` the PPO discount it leaves the optimal policy as it is (Ng et al. 1999);
  with ``gamma: 1`` its sum over an episode is the criterion's drop, a noise-free objective;
* partial validation every ``partial.every_days`` simulated days: the first gives
  ``-first_scale * scale * J'``, each later one ``scale * alpha(theta) * (J'_prev - J')``
  with ``alpha = (alpha_max - alpha_min) (1 - cos(pi theta^2)) / 2 + alpha_min``,
  theta the fraction of the horizon elapsed (paper: 1 -> 30). J' uses one ground
  truth per episode (``partial.ground_truth``), so successive values compare; before
  any star is observed J' is the cost's unobserved penalty, J({}) / |G|
  (``partial.before_first_star``);
* ``sci5_violation`` when a SCI-5 gap breaks, when it happens: a calibration after
  < 21 h of Earth imaging, or a gap passing 24 h (and again at every further 24 h
  without a calibration, so that never calibrating does not come cheap);
* ``sci3_missing`` per day without SCI-3 and ``sci4_missing`` per SCI-4 target not
  executed: at the episode end (``*_missing_at: episode_end``, the paper's wording) or
  as soon as the miss is certain (``day_end``: when the day is over; ``last_chance``:
  when the clock passes the target's last statically possible start). Same
  penalties, charged earlier: credit assignment over a ~400-decision episode.

The episode summary (``info['episode_summary']``) is the env's own bookkeeping of
SCI-3/4/5, not the validator's verdict. With the mask on the two agree (every masked
rollout is validated). Without it (the ablation) they can differ in one known way: a block
placed across a blackout (an INST-8 break) has its Earth imaging closed at the blackout's
start here, while the validator carries the sticky span of the images after the blackout's
start to the next event, so SCI-5 gaps count up to a few hours more there. That schedule is
infeasible either way; the env does not model overlapping a blackout beyond executing it.

## Starting State

t0 of the scenario, nothing executed. The ground truth g used by J' is drawn from
``self.np_random`` at reset (``options={'ground_truth': g}`` fixes it). With ``cost_seeds``
(ours) the ScienceCost's noise seed is drawn there too, from that pool
(``options={'cost_seed': s}`` fixes it): J' on one noise draw rewards a schedule fitted to
that draw. The pool applies only when the env builds its own cost (``cost`` None).

A replan (ours) resets from the approved plan: ``options={'kept_plan': KeptPlan}`` (see
`carruthers_ros.model.builder.KeptPlan`) pins its blocks, and each is executed at its
approved start when the mask still allows it (passed over without a decision, with its
rewards); the agent decides only in the time the kept blocks leave free, and before the
freeze not at all.

A scenario with the mission's history (model/mission.py) starts after it: the schedule
builder executes the history blocks at reset (their rewards are not the agent's) and the
first decision is at ``plan_start_s``; its days are UTC days (``day_offset_s``). The shipped
policies were trained on the paper's month only.

A replan whose kept blocks leave no decision at all (a quiet replan of a plan that fills
the horizon) ends at reset: the reset info then holds ``terminated`` True, the
``episode_summary`` and the episode's ``episode_return``, and `step` must not be called
until the next reset.

## Episode End

Terminated when the clock reaches the horizon end; never truncated. With
``skip_idle`` the clock fast-forwards over cells where no block is statically
possible (blackouts, guard windows), and with ``auto_wait_forced`` over cells where
the mask leaves only do-nothing: those are not decisions, so an episode of one
month takes a few hundred steps, not 86,400.

## Arguments

``gymnasium.make('carruthers/ScheduleEnv-v1', horizon='one_month')``, or any of
`ScheduleEnv`'s keyword arguments (a prepared ``scenario``/``tables`` pair, a
``cost`` object, ``config`` overrides of the ``env`` section, merged key by key onto
config/training.yaml's, or an `EnvConfig`). A missing, unknown or out-of-range setting
raises `EnvConfigError` (a ValueError) naming the key and what it allows.

## Version History

* v1: the held pointing (``hold_to_next_event``, on by default): a star block's span is
  charged to where its hold surely ends, as the paper holds a star to the next image; a reset
  whose kept blocks leave nothing to decide is a finished episode (``info['terminated']``),
  never stepped. The shipped policies were trained on v0 and are rolled out on v1, where they
  were measured; a policy's training.json records its env id from v1 on (``env_id``).
* v0: first version (a block's hold charged 600 s).
"""

from __future__ import annotations

from typing import Any, Dict, List, Mapping, Optional, Tuple, Union

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from carruthers_ros.drl.env_config import (EnvConfig, EnvConfigError, deep_merge, env_config,
                                           load_training_config)
# The per-process problem cache: _CHANCES, _COSTS and _RATIONED are the same dicts here, for
# what reads them by this module's name (the slot env's cache of drawn problems).
from carruthers_ros.drl.guard import RequiredSequenceGuard
from carruthers_ros.drl.observation import Observation
from carruthers_ros.drl.reward import (OEDPotential, PartialValidation,
                                       RequiredSequenceRewards, alpha)
from carruthers_ros.drl.problems import (_CHANCES, _COSTS, _PROBLEMS, _RATIONED,  # noqa: F401
                                         CHANCE_KINDS, n_ground_truths, observations_of,
                                         prepared_problem, register_problem, shared_chances,
                                         shared_cost, shared_problem, shared_rationing)
from carruthers_ros.model.blocks import CALIBRATION_SEQUENCE, STAR
from carruthers_ros.model.builder import MaskTables, ScheduleBuilder
from carruthers_ros.model.cost import BlockPlan
from carruthers_ros.model.rules import DAY
from carruthers_ros.model.scenario import Scenario
from carruthers_ros.model.schedule import Schedule

ENV_ID = 'carruthers/ScheduleEnv-v1'


# ------------------------------------------------------------------------- the builder

class _Builder(ScheduleBuilder):
    """A ScheduleBuilder whose mask is computed once per state (execute() re-asks for it)."""

    def reset(self) -> None:
        self._cached: Optional[np.ndarray] = None
        super().reset()

    def mask(self) -> np.ndarray:
        if self._cached is None:
            self._cached = super().mask()
        return self._cached

    def execute(self, b: int, check: bool = True):
        if not check:                        # the unmasked ablation: place it regardless
            self._cached = np.ones(self.tables.n_blocks, dtype=bool)
        try:
            return super().execute(b)
        finally:
            self._cached = None

    def wait(self, cells: int = 1) -> None:
        self._cached = None
        super().wait(cells)

    def _drop(self, b: int, cell: int, reason: str) -> None:
        self._cached = None                  # a dropped kept block frees time
        super()._drop(b, cell, reason)

    def skip_to_opportunity(self) -> int:
        skipped = super().skip_to_opportunity()
        if skipped:
            self._cached = None
        return skipped


# ----------------------------------------------------------------------------- the env

class ScheduleEnv(gym.Env):
    """Chronological activity-block scheduling with the paper's dynamic action mask.

    :param horizon: scenario horizon name ('one_month', 'two_month'; None: the default).
    :param start_utc: custom horizon start (with ``end_utc``), e.g. '2025-11-10T00:00:00Z'.
    :param end_utc: custom horizon end.
    :param max_stars: cap on candidate stars (tests).
    :param scenario: a prepared Scenario (then ``tables`` should come with it).
    :param tables: MaskTables of ``scenario`` (built if missing: seconds for a month).
    :param cost: a ScienceCost (``J_partial``, ``observations_from_images`` and its ground
        truths); None builds the mission's; False disables the J' rewards.
    :param config: overrides of the ``env`` section of config/training.yaml (or an
        `EnvConfig`).
    :param cost_seed: seed of the ScienceCost built when ``cost`` is None.
    """

    metadata = {'render_modes': []}

    def __init__(self, horizon: Optional[str] = None, *, start_utc: Optional[str] = None,
                 end_utc: Optional[str] = None, max_stars: Optional[int] = None,
                 scenario: Optional[Scenario] = None, tables: Optional[MaskTables] = None,
                 cost: Any = None, config: Union[Mapping[str, Any], EnvConfig, None] = None,
                 cost_seed: int = 0, render_mode: Optional[str] = None):
        super().__init__()
        if scenario is None:
            scenario, tables = shared_problem(horizon, start_utc, end_utc, max_stars)
        elif tables is None:
            tables = MaskTables(scenario)
        self.scenario = scenario
        self.tables = tables
        self.cfg: EnvConfig = env_config(config)
        cfg = self.cfg
        # A pool of cost noise seeds, one drawn per episode (the env's own cost only).
        self.cost_pool: Dict[int, Any] = {}
        if cost is None:
            self.cost_pool = {s: shared_cost(scenario, s) for s in cfg.cost_seeds}
            cost = shared_cost(scenario, cost_seed)
        self.cost = cost if cost is not False else None
        self.cost_seed = int(getattr(self.cost, 'seed', cost_seed))
        self.render_mode = render_mode

        t = tables
        self.n_blocks = t.n_blocks
        self.noop = t.n_blocks
        self.step_s = scenario.step
        self.n_cells = t.n_cells
        self.n_days = scenario.horizon // DAY                # days SCI-3 must serve (full days)
        self.masking = cfg.masking
        self.star_visits = cfg.star_visits
        self.new_stars_first = cfg.new_stars_first
        self.star_budget = cfg.star_budget
        self._rationed = (shared_rationing(tables, 60 * cfg.ration_regime3_slack_min)
                          if cfg.ration_regime3 else None)
        self.skip_idle = cfg.skip_idle
        self.auto_wait = cfg.auto_wait_forced and self.masking
        self.invalid_action = cfg.invalid_action
        self.rw = cfg.reward
        self.partial = cfg.reward.partial
        self.eval_cells = int(round(self.partial.every_days * DAY)) // self.step_s
        self.n_gt = n_ground_truths(self.cost) if self.cost is not None else 1
        self.instrument = scenario.instrument
        limits = scenario.rules.limits
        self.cal_min, self.cal_max = limits.earth_cal_min, limits.earth_cal_max

        blocks = scenario.blocks
        self.kind = [b.kind for b in blocks]
        self.is_star = np.array([k == STAR for k in self.kind])
        self.required = RequiredSequenceRewards(scenario, t, cfg.reward)
        self.sci4_blocks, self.sci4_last = self.required.sci4_blocks, self.required.sci4_last
        self.earth_block = t.earth_block
        self.cal_block = t.cal_block
        self.guard = RequiredSequenceGuard(scenario, t, cfg.guard, self.masking)
        # Open (channel, filter) combinations and what each star block adds to them.
        self.combos = [(c.name, f.name) for c, f in scenario.instrument.open_combinations()]
        combo_index = {k: n for n, k in enumerate(self.combos)}
        self.coverage = np.zeros((self.n_blocks, len(self.combos)), dtype=np.float64)
        self.star_items: List[List[Tuple[Tuple[str, str], str, int]]] = [[] for _ in blocks]
        for n, b in enumerate(blocks):
            if b.kind != STAR:
                continue
            for key, seconds in sorted(b.integration().items()):
                if key in combo_index and seconds > 0:
                    self.coverage[n, combo_index[key]] = 1.0
                    self.star_items[n].append((key, b.target, int(seconds)))

        # Observation layout (`Observation`; the docstring's table).
        self.star_blocks = np.flatnonzero(self.is_star)
        layout = Observation(scenario, t, cfg.observation, self.combos, self.star_blocks)
        self.obs_layout = layout
        self.extras, self.chances, self.gains = layout.extras, layout.chances, layout.gains
        self.gain_decades = layout.gain_decades
        self.count_cap = layout.count_cap
        self.observation_space = layout.space
        self.action_space = spaces.Discrete(self.n_blocks + 1)
        self._action_mask = np.ones(self.n_blocks + 1, dtype=bool)

        # J' from a dense (combination, star) seconds array where the cost offers it: the
        # per-evaluation parsing of observation lists was a third of J''s time.
        self._dense_items: Optional[List[List[Tuple[int, int, int]]]] = None
        if self.cost is not None and hasattr(self.cost, 'J_partial_dense'):
            self._dense_items = []
            for items in self.star_items:
                row = []
                for (ch, flt), target, seconds in items:
                    where = self.cost.dense_index(ch, flt, target)
                    if where is not None:
                        row.append((where[0], where[1], seconds))
                self._dense_items.append(row)
        # Ours: a cost per second of star time, and the OED potential (both off by default).
        self.star_span_s = np.array([b.duration - b.first_image_offset if b.kind == STAR
                                     else 0 for b in blocks], dtype=np.float64)
        self.star_second = self.rw.star_second
        self.potential = OEDPotential(self.rw.oed_potential)
        self.jprime = PartialValidation(self.partial)
        self._oed_cost = None
        self._cost_seed = cost_seed
        self._tracks_gains = False
        self._oed_plan: Optional[BlockPlan] = None
        if self.potential.on or self.gains:
            self._ensure_oed()
        if self.gains:
            self.enable_star_gains()
        self.builder = _Builder(scenario, tables, hold_to_next_event=cfg.hold_to_next_event)
        self._started = False

    # ------------------------------------------------------------------ helpers
    def observation_names(self) -> List[str]:
        """Return what each observation entry is, in order."""
        return list(self.obs_layout.names)

    def action_names(self) -> List[str]:
        """Block id of each action; the last is 'do_nothing'."""
        return [b.block_id for b in self.scenario.blocks] + ['do_nothing']

    def action_masks(self) -> np.ndarray:
        """Actions allowed now: the builder's mask plus the always-allowed do-nothing."""
        return self._action_mask.copy()

    def _offered(self, allowed: np.ndarray) -> np.ndarray:
        """Return the builder's mask less the stars at their visit cap (``star_visits``, ours).

        With ``ration_regime3``, also less the star starts that rationing takes away; with
        ``star_budget``, less the star blocks that would take time on stars over it.

        Not a constraint of the paper, so the validator does not check it: a policy choice
        that a new star is worth more than a repeat (docs/drl.md).
        """
        if self._rationed is not None and self.builder.cell < self.n_cells:
            allowed = allowed & self._rationed[self.builder.cell]
        if self.star_budget is not None and self.star_budget.active:
            # Time on stars as a mask: as the heuristics' StarBudget counts it.
            ends = (self.builder.cell + self.tables.end) * self.step_s
            room = self.star_budget.allowed_s(ends, self.scenario.horizon) - self._star_used_s
            allowed = allowed & ~(self.is_star & (self.star_span_s > room))
        if not self.star_visits:
            return allowed
        return allowed & ~(self.is_star & (self.builder.executed >= self.star_visits))

    def _new_first(self, allowed: np.ndarray) -> np.ndarray:
        """Return ``allowed`` less the repeats while a new star is in it (``new_stars_first``).

        Applied after the guard, so "a new star is allowed" means in the final mask. Issue
        #17: at two visits repeats crowded new stars out (164 stars against 191 at one).
        """
        executed = self.builder.executed
        if self.new_stars_first and (allowed & self.is_star & (executed == 0)).any():
            return allowed & ~(self.is_star & (executed > 0))
        return allowed

    def _refresh_mask(self) -> None:
        b = self.builder
        if b.done:
            self._action_mask[:self.n_blocks] = False
        elif self.masking:
            allowed = self._offered(b.mask())
            if self.guard.on:
                allowed, urgent = self.guard.apply(b, allowed)
            else:
                urgent = False
            self._action_mask[:self.n_blocks] = self._new_first(allowed)
            # The paper's reading holds a star's pointing to the next event: idling on one
            # outside Regime 1 past its charged span spends budget, so a block ends the hold.
            held = b.idle_holds_star() and bool(self._action_mask[:self.n_blocks].any())
            self._action_mask[self.noop] = not (urgent or held)
            return
        else:
            self._action_mask[:self.n_blocks] = True     # the ablation: nothing is masked
        self._action_mask[self.noop] = True

    def _observe(self) -> np.ndarray:
        return self.obs_layout.fill(self.builder, self._star_counts,
                             self._gain_features if self.gains else None)

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None):
        super().reset(seed=seed)
        self.builder.keep((options or {}).get('kept_plan'))
        self._star_counts = np.zeros(len(self.combos))
        # Star seconds per (channel, filter) and target: the cost sums repeats anyway, and
        # one row per star keeps its parsing short.
        self._star_secs: Dict[Tuple[str, str], Dict[str, int]] = {}
        self._n_star_blocks = 0
        self._star_used_s = 0
        if self._dense_items is not None:
            self._dense = self.cost.dense_seconds()
        self.jprime.reset()
        self._next_eval = self.eval_cells
        self.required.reset()
        self._returns = 0.0
        self._decisions = 0
        if self._oed_cost is not None:
            self._oed = self._oed_cost.oed_state()
            self.potential.reset(self._oed if self.potential.on else None)
        if self._tracks_gains:
            self._oed.track_blocks(self._oed_plan)
            self._gain_rel = None
        chosen = (options or {}).get('cost_seed')
        if chosen is not None or self.cost_pool:
            pool = sorted(self.cost_pool)
            if chosen is None:
                chosen = pool[int(self.np_random.integers(len(pool)))]
            if int(chosen) not in self.cost_pool:
                raise ValueError(f'options cost_seed {chosen!r} is not in the pool {pool}')
            self.cost, self.cost_seed = self.cost_pool[int(chosen)], int(chosen)
        g = (options or {}).get('ground_truth')
        self._gt = int(g) if g is not None else int(self.np_random.integers(self.n_gt))
        if not 0 <= self._gt < self.n_gt:
            raise ValueError(f'options ground_truth must be 0..{self.n_gt - 1}, got {g!r}')
        self._started = True
        reward = self._advance()            # t0 may lie where nothing is possible
        self._pending = reward              # paid with the first step (reset has no reward)
        info: Dict[str, Any] = {'ground_truth': self._gt, 'cost_seed': self.cost_seed}
        if self.builder.done:
            # Nothing left to decide (kept blocks to the horizon end): a finished episode,
            # never to be stepped. Its rewards are the return of an episode of no decisions.
            self._pending, self._returns = 0.0, reward
            self._returns += self._finish(info)
            if self.potential.on:
                self._returns += self.potential.shaping(self._oed)
            info['terminated'] = True
            info['episode_return'] = float(self._returns)
        self._refresh_mask()
        return self._observe(), info

    def step(self, action):
        if not self._started:
            raise RuntimeError('ScheduleEnv.step() called before reset()')
        b = self.builder
        if b.done:
            raise RuntimeError('ScheduleEnv.step() called after the episode terminated; '
                               "call reset() (a reset whose info has 'terminated' True "
                               'ended the episode already: no decision was left)')
        a = int(action)
        if not 0 <= a <= self.noop:
            raise ValueError(f'action {action!r} is outside Discrete({self.noop + 1})')
        reward, self._pending = self._pending, 0.0
        info: Dict[str, Any] = {}
        self._decisions += 1
        if a == self.noop:
            reward += self.rw.do_nothing
            b.wait(1)
        elif not self.masking:
            reward += self._execute(a, check=False)
        elif self._action_mask[a]:
            reward += self._execute(a, check=True)
        elif self.invalid_action == 'raise':
            raise ValueError(f'action {a} ({self.scenario.blocks[a].block_id}) is masked at '
                             f't = {b.time} s')
        else:
            reward += self.rw.invalid_action
            info['invalid_action'] = True
            b.wait(1)
        reward += self._advance()
        terminated = b.done
        if terminated:
            reward += self._finish(info)
        if self.potential.on:
            reward += self.potential.shaping(self._oed)
        self._refresh_mask()
        self._returns += reward
        return self._observe(), float(reward), terminated, False, info

    # --------------------------------------------------------------- dynamics
    def _execute(self, a: int, check: bool) -> float:
        b = self.builder
        reward = 0.0
        kind = self.kind[a]
        if kind == CALIBRATION_SEQUENCE:
            reward += self.required.at_calibration(b, self.scenario.blocks[a].first_image_offset)
        days_before = len(b.earth_days)
        b.execute(a, check=check)
        if kind == STAR:
            self._star_counts += self.coverage[a]
            for key, target, seconds in self.star_items[a]:
                per_star = self._star_secs.setdefault(key, {})
                per_star[target] = per_star.get(target, 0) + seconds
            if self._dense_items is not None:
                for ci, k, seconds in self._dense_items[a]:
                    self._dense[ci, k] += seconds
            self._n_star_blocks += 1
            self._star_used_s += int(self.star_span_s[a])
            reward -= self.star_second * self.star_span_s[a]
            if self._oed_cost is not None:
                # Its items on every combination in one Sherman-Morrison step.
                self._oed.add_block(self._oed_plan, int(self._oed_row[a]))
                self._gain_rel = None
        else:
            reward += self.required.executed(b, a, kind, days_before)
        return reward

    def _advance(self) -> float:
        """Pass the cells that hold no decision, then settle what the clock has crossed."""
        b = self.builder
        reward = 0.0
        while not b.done:
            if b.kept is not None:
                # A replan: kept blocks run at their approved start, and a required sequence
                # they leave no room for runs first (the kept stars in its way go), as the
                # heuristics' repair does; neither is the agent's decision.
                pin = b.due_pin()
                if pin is None or not self.tables.is_required[pin]:
                    room = b.make_room(b.required_due(b.paper_mask()))
                    pin = room if room is not None else pin
                if pin is not None:
                    reward += self._execute(pin, check=True)
                    continue
            if self.skip_idle:
                if b.skip_to_opportunity() and b.kept is not None:
                    continue                 # landed on a kept block's start, perhaps
                if b.done:
                    break
            if not self.auto_wait or self._offered(b.mask()).any():
                break
            b.wait(1)
        reward = self.required.settle(b, reward)     # SCI-5's upper bound, misses now certain
        if b.cell >= self._next_eval and not b.done:
            reward += self._evaluate()
            self._next_eval = (b.cell // self.eval_cells + 1) * self.eval_cells
        return reward

    def enable_star_gains(self) -> None:
        """Keep each star block's drop in the A-criterion through every episode from now.

        The ``gains`` observation turns it on; a rollout can too, for `star_gains`, without
        the observation changing (call it before `reset`).
        """
        self._ensure_oed()
        self._tracks_gains = True

    def _ensure_oed(self) -> None:
        """Set up the noise-free OED state's cost and the star blocks' items (star_blocks)."""
        if self._oed_cost is None:
            self._oed_cost = (self.cost if hasattr(self.cost, 'oed_state')
                              else shared_cost(self.scenario, self._cost_seed))
        if self._oed_plan is None:
            self._oed_plan = BlockPlan(self._oed_cost, [
                [(target, ch, flt, seconds) for (ch, flt), target, seconds in self.star_items[n]]
                for n in self.star_blocks])
            self._oed_row = np.full(self.n_blocks, -1, dtype=np.int64)
            self._oed_row[self.star_blocks] = np.arange(self.star_blocks.size)

    def star_gains(self) -> np.ndarray:
        """Each star block's drop in the A-criterion now, over A (rows as ``star_blocks``).

        The noise-free OED state's, as greedy A-optimal ranks the stars; needs
        `enable_star_gains` (or the ``gains`` observation) before the episode's reset.
        """
        if not self._tracks_gains:
            raise RuntimeError('star_gains needs enable_star_gains() before reset()')
        if self._gain_rel is None:          # a star block was observed since the last call
            self._gain_rel = self._oed.block_drops() / self._oed.a_value()
            self._gain_cache = None
        return self._gain_rel

    def _gain_features(self) -> np.ndarray:
        """Each star block's drop in A now over A, log-scaled (the ``gains`` entries)."""
        rel = self.star_gains()
        if self._gain_cache is None:        # nothing observed since: the last ones hold
            rel = np.maximum(rel, 10.0 ** -self.gain_decades)
            self._gain_cache = 1.0 + np.log10(rel) / self.gain_decades
        return self._gain_cache

    def _evaluate(self) -> float:
        """Return the paper's partial validation J' now (`PartialValidation`)."""
        return self.jprime.evaluate(
            self.cost, self.n_gt, self.star_observations, self._gt,
            lambda: int(self.np_random.integers(self.n_gt)),
            self._dense if self._dense_items is not None else None,
            self.builder.time / self.scenario.horizon, self._n_star_blocks)

    def _finish(self, info: Dict[str, Any]) -> float:
        """End-of-horizon rewards and the episode summary."""
        b = self.builder
        reward = 0.0
        if self.partial.final:
            reward += self._evaluate()
        reward, required = self.required.finish(b, reward)
        info['episode_summary'] = {
            **required,
            'blocks': len(b.placements), 'star_blocks': self._n_star_blocks,
            'decisions': self._decisions, 'j_partial': self.jprime.last,
            'return': self._returns + reward,
        }
        return reward

    # ---------------------------------------------------------------- results
    def star_observations(self) -> Dict[Tuple[str, str], List[Tuple[str, int]]]:
        """Return the cost's observations of the stars executed so far: combo -> [(target, s)]."""
        return {k: list(v.items()) for k, v in self._star_secs.items()}

    def schedule(self) -> Schedule:
        """Return the schedule built so far (images and blackouts)."""
        return self.builder.schedule()

    def placements(self) -> List[Tuple[int, int]]:
        """(block index, start s) of every executed block, in order."""
        return [(p.block, p.start) for p in self.builder.placements]


def register() -> None:
    """Register ``carruthers/ScheduleEnv-v1`` with Gymnasium (idempotent)."""
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point='carruthers_ros.drl.env:ScheduleEnv')


register()

__all__ = ['CHANCE_KINDS', 'ENV_ID', 'EnvConfig', 'EnvConfigError', 'ScheduleEnv', 'alpha',
           'deep_merge', 'env_config', 'load_training_config', 'n_ground_truths',
           'observations_of', 'prepared_problem', 'register', 'register_problem',
           'shared_chances', 'shared_cost', 'shared_problem', 'shared_rationing']
