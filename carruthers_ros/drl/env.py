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
(ours, config ``env.guard``, see `ScheduleEnv._guard`) masks the choices that would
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

Every constant is in config/training.yaml, section ``env.reward``:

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
``cost`` object, ``config`` overrides of the ``env`` section).

## Version History

* v1: the held pointing (``hold_to_next_event``, on by default): a star block's span is
  charged to where its hold surely ends, as the paper holds a star to the next image; a reset
  whose kept blocks leave nothing to decide is a finished episode (``info['terminated']``),
  never stepped.
* v0: first version (a block's hold charged 600 s).
"""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Tuple, Union

import gymnasium as gym
import numpy as np
import yaml
from gymnasium import spaces

from carruthers_ros.model.blocks import CALIBRATION_SEQUENCE, CALIBRATION_TARGET, EARTH_KIND, STAR
from carruthers_ros.model.builder import MaskTables, ScheduleBuilder
from carruthers_ros.model.cost import BlockPlan, ScienceCost, observations_from_images
from carruthers_ros.model.paths import find_data_file
from carruthers_ros.model.rules import DAY
from carruthers_ros.model.scenario import Scenario, load_scenario
from carruthers_ros.model.schedule import CHANNELS, Schedule
from carruthers_ros.planners.star_budget import StarBudget

ENV_ID = 'carruthers/ScheduleEnv-v1'
# The regime classes of a star block's remaining chances (observation.chances).
CHANCE_KINDS = ('regime1', 'regime12', 'any')


# ------------------------------------------------------------------------ configuration

def load_training_config(path: Union[str, Path, None] = None) -> Dict[str, Any]:
    """config/training.yaml (or ``path``) as a dict."""
    path = Path(path) if path is not None else find_data_file('config/training.yaml')
    with open(path, encoding='utf-8') as f:
        cfg = yaml.safe_load(f)
    if not isinstance(cfg, dict):
        raise ValueError(f'{path}: expected a mapping at the top level')
    return cfg


def deep_merge(base: Mapping[str, Any], over: Optional[Mapping[str, Any]]) -> Dict[str, Any]:
    """Return ``base`` with ``over``'s keys replaced recursively (neither is modified)."""
    out = copy.deepcopy(dict(base))
    for key, value in (over or {}).items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def env_config(overrides: Optional[Mapping[str, Any]] = None,
               path: Union[str, Path, None] = None) -> Dict[str, Any]:
    """Return the ``env`` section of the training config with ``overrides`` applied."""
    return deep_merge(load_training_config(path)['env'], overrides)


def alpha(theta: float, lo: float = 1.0, hi: float = 30.0) -> float:
    """Return the paper's J' reward factor: (hi - lo) (1 - cos(pi theta^2)) / 2 + lo, 1 -> 30."""
    return (hi - lo) * (1.0 - math.cos(math.pi * theta * theta)) / 2.0 + lo


# --------------------------------------------------------- per-process shared problem

_PROBLEMS: Dict[Any, Tuple[Scenario, MaskTables]] = {}
_COSTS: Dict[Tuple[int, int], Tuple[Scenario, Any]] = {}
_CHANCES: Dict[Tuple[int, int], Tuple[MaskTables, np.ndarray]] = {}
_RATIONED: Dict[Tuple[int, int], Tuple[MaskTables, np.ndarray]] = {}


def shared_problem(horizon: Optional[str] = None, start_utc: Optional[str] = None,
                   end_utc: Optional[str] = None, max_stars: Optional[int] = None
                   ) -> Tuple[Scenario, MaskTables]:
    """Return the scenario and its MaskTables, built once per process (the tables take seconds).

    Build it before forking workers and they share it copy-on-write.
    """
    key = (horizon, start_utc, end_utc, max_stars)
    if key not in _PROBLEMS:
        scenario = load_scenario(horizon, start_utc=start_utc, end_utc=end_utc,
                                 max_stars=max_stars)
        _PROBLEMS[key] = (scenario, MaskTables(scenario))
    return _PROBLEMS[key]


def register_problem(scenario: Scenario, tables: Optional[MaskTables] = None) -> str:
    """Make a prepared scenario (e.g. one with a new blackout revision) reachable by key.

    Environments built in this process, or in workers forked from it, find it with
    `prepared_problem`; the key is the scenario's fingerprint.
    """
    key = f'prepared:{scenario.fingerprint()}'
    if key not in _PROBLEMS:
        _PROBLEMS[key] = (scenario, tables if tables is not None else MaskTables(scenario))
    return key


def prepared_problem(key: str) -> Tuple[Scenario, MaskTables]:
    """Return the (scenario, tables) registered under ``key`` by `register_problem`."""
    try:
        return _PROBLEMS[key]
    except KeyError:
        raise ValueError(f'no prepared scenario {key!r} in this process: register_problem() it '
                         'before creating environments (workers must be forked after that)'
                         ) from None


def shared_chances(t: MaskTables, grid: int) -> np.ndarray:
    """Return the star blocks' remaining static starts on a clock grid, once per process.

    Row g, star block i (in block order), kind k (CHANCE_KINDS): how many statically
    possible start cells at or after cell ``g * grid`` the block has whose span (first image
    to end) is Regime 1 throughout, at most Regime 2, or any, as
    ``log1p(count) / log1p(n_cells)``. The regime budgets (POWER-3: 8 h a day in Regime 2,
    POWER-4: 12 h a 4-week block in Regime 3) bound how many distinct stars a schedule holds;
    a star whose Regime-1 chances are over can only be had from them (docs/drl.md).
    """
    key = (id(t), int(grid))
    if key in _CHANCES:
        return _CHANCES[key][1]
    n = t.n_cells
    stars = [b for b, kind in enumerate(t.kind) if kind == STAR]
    rows = np.minimum(np.arange(0, n + grid, grid), n)
    table = np.zeros((len(rows), len(stars), len(CHANCE_KINDS)), dtype=np.float32)
    scale = math.log1p(n)
    left = np.zeros(n + 1, dtype=np.int64)
    for i, b in enumerate(stars):
        for k, possible in enumerate(t.span_regime_starts(b)):
            left[:n] = np.cumsum(possible[::-1])[::-1]
            table[:, i, k] = np.log1p(left[rows]) / scale
    # The tables are kept with their chances: alive, their id cannot be reused.
    _CHANCES[key] = (t, table)
    return table


def shared_rationing(t: MaskTables, slack_s: float) -> np.ndarray:
    """Return ``t.regime3_rationed(slack_s)`` once per process (forked workers share it)."""
    key = (id(t), float(slack_s))
    if key not in _RATIONED:
        # The tables are kept with their rationing: alive, their id cannot be reused.
        _RATIONED[key] = (t, t.regime3_rationed(slack_s))
    return _RATIONED[key][1]


def shared_cost(scenario: Scenario, seed: int = 0):
    """Return the mission's ScienceCost for ``scenario``, one per process and seed."""
    key = (id(scenario), int(seed))
    if key not in _COSTS:
        # The scenario is kept with its cost: alive, its id cannot be reused by another one.
        _COSTS[key] = (scenario, ScienceCost(scenario.instrument, scenario.stars, seed=seed))
    return _COSTS[key][1]


def n_ground_truths(cost) -> int:
    """|G| of a ScienceCost (or of a stand-in with ``n_ground_truths``)."""
    if hasattr(cost, 'n_ground_truths'):
        return int(cost.n_ground_truths)
    cfg = getattr(cost, 'config', None)
    gts = cfg.get('ground_truths') if isinstance(cfg, Mapping) else getattr(cfg, 'ground_truths')
    return len(gts)


def observations_of(cost, images, instrument) -> Any:
    """Return the cost's observations of a list of images.

    Its method if it has one, else the module's.
    """
    if hasattr(cost, 'observations_from_images'):
        return cost.observations_from_images(images)
    return observations_from_images(images, instrument)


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
    :param config: overrides of the ``env`` section of config/training.yaml.
    :param cost_seed: seed of the ScienceCost built when ``cost`` is None.
    """

    metadata = {'render_modes': []}

    def __init__(self, horizon: Optional[str] = None, *, start_utc: Optional[str] = None,
                 end_utc: Optional[str] = None, max_stars: Optional[int] = None,
                 scenario: Optional[Scenario] = None, tables: Optional[MaskTables] = None,
                 cost: Any = None, config: Optional[Mapping[str, Any]] = None,
                 cost_seed: int = 0, render_mode: Optional[str] = None):
        super().__init__()
        if scenario is None:
            scenario, tables = shared_problem(horizon, start_utc, end_utc, max_stars)
        elif tables is None:
            tables = MaskTables(scenario)
        self.scenario = scenario
        self.tables = tables
        self.cfg = env_config(config)
        self._check_config(self.cfg)
        # A pool of cost noise seeds, one drawn per episode (the env's own cost only).
        self.cost_pool: Dict[int, Any] = {}
        if cost is None:
            self.cost_pool = {int(s): shared_cost(scenario, int(s))
                              for s in self.cfg['cost_seeds']}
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
        self.masking = bool(self.cfg['masking'])
        self.star_visits = int(self.cfg.get('star_visits', 0))
        self.new_stars_first = bool(self.cfg.get('new_stars_first', False))
        budget = self.cfg.get('star_budget')
        self.star_budget = StarBudget.from_mapping(budget) if budget else None
        self._rationed = (shared_rationing(
            tables, 60 * float(self.cfg.get('ration_regime3_slack_min', 30)))
            if self.cfg.get('ration_regime3', False) else None)
        self.skip_idle = bool(self.cfg['skip_idle'])
        self.auto_wait = bool(self.cfg['auto_wait_forced']) and self.masking
        self.invalid_action = str(self.cfg['invalid_action'])
        rw = self.cfg['reward']
        self.rw = rw
        self.partial = rw['partial']
        self.eval_cells = int(round(float(self.partial['every_days']) * DAY)) // self.step_s
        self.n_gt = n_ground_truths(self.cost) if self.cost is not None else 1
        self.instrument = scenario.instrument
        limits = scenario.rules.limits
        self.cal_min, self.cal_max = limits.earth_cal_min, limits.earth_cal_max

        blocks = scenario.blocks
        self.kind = [b.kind for b in blocks]
        self.is_star = np.array([k == STAR for k in self.kind])
        self.sci4_blocks = np.flatnonzero([k == CALIBRATION_TARGET for k in self.kind])
        # The last cell at which each SCI-4 block is statically possible (-1: never).
        self.sci4_last = np.array([int(np.flatnonzero(t.static_ok[:, b])[-1])
                                   if t.static_ok[:, b].any() else -1
                                   for b in self.sci4_blocks], dtype=np.int64)
        self.earth_block = t.earth_block
        self.cal_block = t.cal_block
        self._init_guard(scenario, t)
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

        # Observation layout.
        obs_cfg = self.cfg['observation']
        self.extras = bool(obs_cfg['extras'])
        self.chances = bool(obs_cfg.get('chances', False))
        self.star_blocks = np.flatnonzero(self.is_star)
        self.chance_grid = int(obs_cfg.get('chance_grid_s', 600))
        if self.chance_grid <= 0 or self.chance_grid % t.step:
            raise ValueError(f'observation.chance_grid_s={self.chance_grid} (a positive '
                             f'multiple of the {t.step} s grid)')
        self.chance_grid //= t.step
        self._chance_table = shared_chances(t, self.chance_grid) if self.chances else None
        self.gains = bool(obs_cfg.get('gains', False))
        self.gain_decades = float(obs_cfg.get('gain_decades', 6.0))
        if not self.gain_decades > 0:
            raise ValueError(f'observation.gain_decades={self.gain_decades} (> 0)')
        n_stars = max(1, int(self.is_star.sum()))
        self.star_scale = float(obs_cfg['star_count_scale'] or n_stars)
        self.count_cap = np.ones(self.n_blocks)
        self.count_cap[self.earth_block] = max(1, -(-scenario.horizon // DAY))
        self.count_cap[self.cal_block] = max(1, -(-scenario.horizon // DAY))
        self._names = self._build_names()
        self._obs = np.zeros(len(self._names), dtype=np.float32)
        self.observation_space = spaces.Box(0.0, 1.0, (len(self._names),), dtype=np.float32)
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
        self.star_second = float(rw.get('star_second', 0.0))
        pot = dict(rw.get('oed_potential') or {})
        self.pot_scale = float(pot.get('scale', 0.0))
        self.pot_gamma = float(pot.get('gamma', 0.99))
        self.pot_criterion = str(pot.get('criterion', 'log_a'))
        self.pot_cap = float(pot.get('a_cap', 0.0))
        self._oed_cost = None
        self._cost_seed = cost_seed
        self._tracks_gains = False
        self._oed_plan: Optional[BlockPlan] = None
        if self.pot_scale or self.gains:
            self._ensure_oed()
        if self.gains:
            self.enable_star_gains()
        self.builder = _Builder(
            scenario, tables, hold_to_next_event=bool(self.cfg.get('hold_to_next_event', False)))
        self._j_empty: Dict[int, float] = {}
        self._started = False

    # ------------------------------------------------------------------ helpers
    @staticmethod
    def _check_config(cfg: Mapping[str, Any]) -> None:
        rw = cfg['reward']
        bad = []
        if cfg['invalid_action'] not in ('wait', 'raise'):
            bad.append(f"invalid_action={cfg['invalid_action']!r} (wait | raise)")
        if rw['sci3_missing_at'] not in ('episode_end', 'day_end'):
            bad.append(f"reward.sci3_missing_at={rw['sci3_missing_at']!r} (episode_end | day_end)")
        if rw['sci4_missing_at'] not in ('episode_end', 'last_chance'):
            bad.append(f"reward.sci4_missing_at={rw['sci4_missing_at']!r} "
                       '(episode_end | last_chance)')
        p = rw['partial']
        if p['ground_truth'] not in ('per_episode', 'per_evaluation'):
            bad.append(f"reward.partial.ground_truth={p['ground_truth']!r} "
                       '(per_episode | per_evaluation)')
        if p['before_first_star'] not in ('unobserved', 'skip'):
            bad.append(f"reward.partial.before_first_star={p['before_first_star']!r} "
                       '(unobserved | skip)')
        pot = rw.get('oed_potential') or {}
        if pot.get('criterion', 'log_a') not in ('log_a', 'a'):
            bad.append(f"reward.oed_potential.criterion={pot.get('criterion')!r} (log_a | a)")
        if not 0 < float(pot.get('gamma', 0.99)) <= 1:
            bad.append(f"reward.oed_potential.gamma={pot.get('gamma')!r} (0 < gamma <= 1)")
        if float(rw.get('star_second', 0.0)) < 0 or float(pot.get('scale', 0.0)) < 0:
            bad.append('reward.star_second and reward.oed_potential.scale must be >= 0')
        if not float(p['every_days']) > 0:
            bad.append(f"reward.partial.every_days={p['every_days']!r} (must be > 0)")
        visits = cfg.get('star_visits', 0)
        if isinstance(visits, bool) or not isinstance(visits, int) or visits < 0:
            bad.append(f'star_visits={visits!r} (an integer >= 0; 0: no cap)')
        for name in ('new_stars_first', 'ration_regime3', 'hold_to_next_event'):
            if not isinstance(cfg.get(name, False), bool):
                bad.append(f'{name}={cfg.get(name)!r} (true | false)')
        budget = cfg.get('star_budget')
        if budget:
            if not isinstance(budget, dict) or set(budget) - {'fraction', 'pacing', 'slack'}:
                bad.append(f'star_budget={budget!r} (fraction, pacing, slack)')
            else:
                try:
                    StarBudget.from_mapping(budget)
                except ValueError as exc:
                    bad.append(str(exc))
        slack = cfg.get('ration_regime3_slack_min', 30)
        if isinstance(slack, bool) or not isinstance(slack, (int, float)) or not slack >= 0:
            bad.append(f'ration_regime3_slack_min={slack!r} (minutes, >= 0)')
        seeds = cfg.get('cost_seeds')
        if not isinstance(seeds, (list, tuple)) or not all(
                isinstance(x, int) and not isinstance(x, bool) and x >= 0 for x in seeds):
            bad.append(f'cost_seeds={seeds!r} (a list of non-negative integers)')
        if bad:
            raise ValueError('training config env section: ' + '; '.join(bad))

    def _init_guard(self, scenario: Scenario, t: MaskTables) -> None:
        """Set up what the required-sequence guard reads.

        SCI-3's last start per day, SCI-4's chances.
        """
        g = self.cfg['guard']
        self.guard_sci3 = bool(g['sci3']) and self.masking
        self.guard_sci5 = bool(g['sci5']) and self.masking
        self.guard_sci4 = float(g['sci4_urgent_remaining']) if self.masking else 0.0
        self.guarding = self.guard_sci3 or self.guard_sci5 or self.guard_sci4 > 0
        self.sci3_slack = int(round(float(g['sci3_slack_min']) * 60)) // scenario.step
        e = t.earth_block
        # SCI-3 counts the day of the sequence's first image: the last start cell whose first
        # image falls in day d and that is statically possible (-1: none that day).
        starts = np.flatnonzero(t.static_ok[:, e])
        days = t.day_of(starts + t.first[e])
        self.earth_last = np.full(self.n_days + 2, -1, dtype=np.int64)
        keep = days < len(self.earth_last)
        np.maximum.at(self.earth_last, days[keep], starts[keep])
        self.earth_last[self.n_days:] = -1        # only full days must hold SCI-3
        self.not_earth = np.ones(t.n_blocks, dtype=bool)
        self.not_earth[e] = False
        # SCI-4: the statically possible start cells of each target, for "chances left".
        self.sci4_chances = [np.flatnonzero(t.static_ok[:, b]) for b in self.sci4_blocks]
        self.cal_first = self.scenario.blocks[self.cal_block].first_image_offset

    def _guard(self, allowed: np.ndarray) -> Tuple[np.ndarray, bool]:
        """Apply the required-sequence guard (ours, beyond the paper's mask).

        SCI-3, -4, -5 by construction.

        The paper leaves SCI-3/4/5 to rewards, so a stochastic rollout can still miss them
        (measured: 12 % of one-month rollouts, all two-month ones on cal:andromeda). The
        guard removes the choices that make a miss certain and, when a required sequence is
        due and possible now, leaves it as the only choice (do-nothing included):

        * SCI-3: while a day's Earth sequence is pending, no other block may end after that
          day's last possible Earth start; at that start the sequence is the only choice.
        * SCI-5: the calibration is masked before 21 h of Earth imaging (it would break the
          gap's lower bound) and is the only choice once due (>= 21 h) and possible, so the
          24 h bound is only at risk while the calibration is impossible.
        * SCI-4: a pending target is the only choice when possible and at most
          ``sci4_urgent_remaining`` of its statically possible starts are left (1: first
          chance).
        Returns the guarded mask and whether it is urgent (do-nothing then masked too).
        """
        b, t = self.builder, self.tables
        c = b.cell
        allowed = allowed.copy()
        urgent = np.zeros(self.n_blocks, dtype=bool)
        e = self.earth_block
        if self.guard_sci3:
            d0 = int(t.day_of(c))
            for d in (d0, d0 + 1):
                last = self.earth_last[d] if d < len(self.earth_last) else -1
                if last < c or d in b.earth_days:
                    continue
                allowed &= ~(self.not_earth & (c + t.end > last))
                if allowed[e] and c >= last - self.sci3_slack:
                    urgent[e] = True
        if self.guard_sci5 and allowed[self.cal_block]:
            at = b.time + self.cal_first
            imaging = [b.earth_closed[ch] + (max(0, at - b.earth_open[ch])
                                            if b.earth_open[ch] is not None else 0)
                       for ch in CHANNELS]
            if min(imaging) < self.cal_min:
                allowed[self.cal_block] = False
            else:
                urgent[self.cal_block] = True
        if self.guard_sci4 > 0:
            for k, blk in enumerate(self.sci4_blocks):
                if allowed[blk]:
                    chances = self.sci4_chances[k]
                    left = len(chances) - int(np.searchsorted(chances, c))
                    if left <= self.guard_sci4 * len(chances):
                        urgent[blk] = True
        urgent &= allowed
        if urgent.any():
            return urgent, True
        return allowed, False

    def _build_names(self) -> List[str]:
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

    def observation_names(self) -> List[str]:
        """Return what each observation entry is, in order."""
        return list(self._names)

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
            if self.guarding:
                allowed, urgent = self._guard(allowed)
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
        b, t, o = self.builder, self.tables, self._obs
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
        o[k:k + n] = self._star_counts / self.star_scale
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
            row = self._chance_table[-(-c // self.chance_grid)]
            o[k:k + row.size] = row.ravel()
            k += row.size
        if self.gains:
            o[k:k + self.star_blocks.size] = self._gain_features()
        np.clip(o, 0.0, 1.0, out=o)
        return o.copy()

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
        self._last_j: Optional[float] = None
        self._last_obs_snapshot: Optional[Dict] = None
        self._next_eval = self.eval_cells
        self._sci5_over = 0                # SCI-5 penalties charged in the current gap
        self._sci5_violations = 0
        self._sci3_missing_paid = 0        # days already charged (day_end mode)
        self._day_checked = 0
        self._sci4_charged = np.zeros(len(self.sci4_blocks), dtype=bool)
        self._returns = 0.0
        self._decisions = 0
        if self._oed_cost is not None:
            self._oed = self._oed_cost.oed_state()
            self._phi = self._potential() if self.pot_scale else 0.0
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
            if self.pot_scale:
                self._returns += self._shaping()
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
            reward += self.rw['do_nothing']
            b.wait(1)
        elif not self.masking:
            reward += self._execute(a, check=False)
        elif self._action_mask[a]:
            reward += self._execute(a, check=True)
        elif self.invalid_action == 'raise':
            raise ValueError(f'action {a} ({self.scenario.blocks[a].block_id}) is masked at '
                             f't = {b.time} s')
        else:
            reward += self.rw['invalid_action']
            info['invalid_action'] = True
            b.wait(1)
        reward += self._advance()
        terminated = b.done
        if terminated:
            reward += self._finish(info)
        if self.pot_scale:
            reward += self._shaping()
        self._refresh_mask()
        self._returns += reward
        return self._observe(), float(reward), terminated, False, info

    # --------------------------------------------------------------- dynamics
    def _execute(self, a: int, check: bool) -> float:
        b = self.builder
        reward = 0.0
        kind = self.kind[a]
        if kind == CALIBRATION_SEQUENCE:
            reward += self._sci5_at_calibration(a)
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
        elif kind == EARTH_KIND:
            if len(b.earth_days) > days_before and max(b.earth_days) < self.n_days:
                reward += self.rw['sci3_done']
        elif kind == CALIBRATION_TARGET:
            if b.executed[a] == 1:
                reward += self.rw['sci4_done']
        return reward

    def _sci5_at_calibration(self, a: int) -> float:
        """SCI-5 at a calibration's first image: its gap must hold 21..24 h of Earth imaging."""
        b = self.builder
        offset = self.scenario.blocks[a].first_image_offset
        now = b.time
        reward = 0.0
        low = False
        for ch in CHANNELS:
            seconds = b.earth_closed[ch]
            if b.earth_open[ch] is not None:
                seconds += max(0, now + offset - b.earth_open[ch])
            if seconds > self.cal_max and not self._sci5_over:
                self._sci5_over = 1
                self._sci5_violations += 1
                reward += self.rw['sci5_violation']
            low |= seconds < self.cal_min
        if low:
            self._sci5_violations += 1
            reward += self.rw['sci5_violation']
        elif not self._sci5_over:
            reward += self.rw['sci5_done']
        self._sci5_over = 0                 # a new gap starts after this calibration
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
        # SCI-5's upper bound: charged when a gap passes 24 h of Earth imaging, and again
        # at every further 24 h without a calibration (each a calibration missed), so never
        # calibrating is not cheaper than calibrating on time.
        over = math.ceil(max(b.earth_imaging().values()) / self.cal_max) - 1
        while self._sci5_over < over:
            self._sci5_over += 1
            self._sci5_violations += 1
            reward += self.rw['sci5_violation']
        if self.rw['sci3_missing_at'] == 'day_end':
            reward += self._charge_days(min(int(self.tables.day_of(b.cell)), self.n_days))
        if self.rw['sci4_missing_at'] == 'last_chance':
            reward += self._charge_sci4(b.cell)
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

    def _potential(self) -> float:
        """Phi = -scale * (log) A-criterion of the OED state (noise-free), A capped at a_cap."""
        a = self._oed.a_value()
        if self.pot_cap > 0:                 # the prior's huge variance: constant until below
            a = min(a, self.pot_cap)
        return -self.pot_scale * (math.log(a) if self.pot_criterion == 'log_a' else a)

    def _shaping(self) -> float:
        """Return gamma Phi(s') - Phi(s) for the step just taken (Phi of the state after it)."""
        phi = self._potential()
        reward = self.pot_gamma * phi - self._phi
        self._phi = phi
        return reward

    def _charge_days(self, upto: int) -> float:
        """sci3_missing for each day before ``upto`` not yet charged and without SCI-3."""
        reward = 0.0
        for day in range(self._day_checked, upto):
            if day not in self.builder.earth_days:
                reward += self.rw['sci3_missing']
                self._sci3_missing_paid += 1
        self._day_checked = max(self._day_checked, upto)
        return reward

    def _charge_sci4(self, cell: int) -> float:
        """sci4_missing for each SCI-4 target whose last chance (before ``cell``) went by."""
        due = (self.sci4_last < cell) & ~self._sci4_charged
        if not due.any():
            return 0.0
        due &= self.builder.executed[self.sci4_blocks] == 0
        self._sci4_charged |= self.sci4_last < cell
        return float(self.rw['sci4_missing'] * due.sum())

    def _j_partial(self, observations, g: int) -> float:
        return float(self.cost.J_partial(observations, g))

    def _empty_value(self) -> float:
        key = id(self.cost)                       # the unobserved penalty is the cost's
        if key not in self._j_empty:
            self._j_empty[key] = float(self.cost.J({})) / self.n_gt
        return self._j_empty[key]

    def _evaluate(self) -> float:
        """Return the paper's partial validation J' (improvement-based after the first)."""
        if self.cost is None:
            return 0.0
        p = self.partial
        fresh_g = p['ground_truth'] == 'per_evaluation'
        previous = self._last_j
        if self._n_star_blocks == 0:
            if p['before_first_star'] == 'skip':
                return 0.0
            value = self._empty_value()
        elif fresh_g:
            # A fresh g each time; the previous schedule is re-scored on it (like with like).
            g = int(self.np_random.integers(self.n_gt))
            value = self._j_partial(self.star_observations(), g)
            if previous is not None:
                snap = self._last_obs_snapshot
                previous = self._j_partial(snap, g) if snap else self._empty_value()
        elif self._dense_items is not None:
            value = float(self.cost.J_partial_dense(self._dense, self._gt))
        else:
            value = self._j_partial(self.star_observations(), self._gt)
        if fresh_g:
            self._last_obs_snapshot = self.star_observations()
        scale = float(p['scale'])
        if previous is None:
            reward = -float(p['first_scale']) * scale * value
        else:
            theta = min(1.0, self.builder.time / self.scenario.horizon)
            factor = alpha(theta, float(p['alpha_min']), float(p['alpha_max']))
            reward = scale * factor * (previous - value)
        self._last_j = value
        return reward

    def _finish(self, info: Dict[str, Any]) -> float:
        """End-of-horizon rewards and the episode summary."""
        b = self.builder
        reward = 0.0
        if self.partial['final']:
            reward += self._evaluate()
        missing_days = [d for d in range(self.n_days) if d not in b.earth_days]
        if self.rw['sci3_missing_at'] == 'episode_end':
            reward += self.rw['sci3_missing'] * len(missing_days)
        else:
            reward += self._charge_days(self.n_days)
        missing4 = int((b.executed[self.sci4_blocks] == 0).sum())
        if self.rw['sci4_missing_at'] == 'episode_end':
            reward += self.rw['sci4_missing'] * missing4
        else:
            reward += self._charge_sci4(self.n_cells + 1)
        # SCI-4 is "exactly once": the mask forbids a repeat, the unmasked ablation does not,
        # and the validator fails a repeated target just as a missing one.
        repeated4 = int((b.executed[self.sci4_blocks] > 1).sum())
        info['episode_summary'] = {
            'sci3_missing': len(missing_days), 'sci4_missing': missing4,
            'sci4_repeated': repeated4, 'sci5_violations': self._sci5_violations,
            'required_ok': (not missing_days and not missing4 and not repeated4
                            and not self._sci5_violations),
            'blocks': len(b.placements), 'star_blocks': self._n_star_blocks,
            'decisions': self._decisions, 'j_partial': self._last_j,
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

__all__ = ['CHANCE_KINDS', 'ENV_ID', 'ScheduleEnv', 'alpha', 'deep_merge', 'env_config',
           'load_training_config', 'n_ground_truths', 'observations_of', 'prepared_problem',
           'register', 'register_problem', 'shared_chances', 'shared_cost', 'shared_problem',
           'shared_rationing']
