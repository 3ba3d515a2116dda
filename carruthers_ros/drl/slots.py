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
"""The scheduling MDP with candidate-independent spaces, ``carruthers/SlotScheduleEnv-v1``.

## Description

`ScheduleEnv` (``carruthers/ScheduleEnv-v1``) with its actions and observation made
independent of the candidate set, so that one policy serves any horizon: its observation
and actions are the blocks of one scenario (a one-month policy has 302 observation entries
and cannot load for another month). Here, at every decision, a fixed number of action
*slots* is filled with the blocks the mask allows now:

* ``k`` star slots (``env.slots.k``, 16): the allowed star blocks with the largest marginal
  A-criterion gain per second of star time now (`ScheduleEnv.star_gains`, the drop in the
  noise-free OED state's A-criterion over A, divided by the block's time on stars: what
  greedy A-optimal ranks by), best first;
* one slot per required sequence kind: the Earth sequence (SCI-3), the calibration
  (SCI-5) and the SCI-4 target whose last static start comes soonest, each when allowed;
* do-nothing.

A slot with no block is masked. The dynamics, the mask, the guard, every lever and every
reward are `ScheduleEnv`'s, unchanged: a slot is translated to its block and the wrapped
env steps it. So every schedule built through the slots holds what the wrapped env's
schedules hold.

## Action Space

``Discrete(k + 4)``: slots 0..k-1 the star blocks best by gain per second, k the Earth
sequence, k+1 the calibration, k+2 the SCI-4 target due soonest, k+3 do-nothing.
`action_masks()` gives the slots that hold a block the wrapped env's mask allows (and
do-nothing when it allows it); `slot_blocks()` gives each slot's block index.

## Observation Space

``Box(0, 1, (n_global + (k + 4) * 15,), float32)``; `observation_names()` lists every entry.

Global entries (the wrapped env's, by name): clock, regime-2 budget left today, regime-3
budget left this 4-week block, regime-1 run, POWER-5 slack, time since a regime-1 image,
stars per open (channel, filter), Earth imaging per channel since the last SCI-5, time of
day, SCI-3 done today, POWER-2 chain age, SCI-5 due; and ours: the horizon's length (over
60 days), SCI-4 targets left (over the scenario's), distinct stars observed (over the
candidates), time on stars so far (over the horizon) and the star budget's room (over the
horizon; 1 without a budget).

Per slot, 15 entries:

| entry | meaning | normalised by |
|---|---|---|
| filled | the slot holds a block | 1 |
| gain | its drop in A now over A (stars) | log10, ``gain_decades`` (as ``observation.gains``) |
| gain_rate | its gain per second of star time | the best star slot's |
| visible | static starts left in its current window | 1 day |
| starts_left | static starts left in the horizon | log1p(cells of 60 days) |
| regime2, regime3 | share of its span (first image to end) in Regime 2, 3, started now | 1 |
| length | its duration | 8 h |
| visits | its executions so far | 4 (stars, SCI-4), days (SCI-3, SCI-5) |
| new | not executed yet | 1 |
| star, earth, calibration, sci4, do_nothing | its kind, one-hot | 1 |

## Rewards

The wrapped `ScheduleEnv`'s (config ``env.reward``). A slot chosen while masked (reachable
only with ``invalid_action: wait``) waits 30 s with the ``invalid_action`` reward, as the
wrapped env does for a masked block.

## Starting State

The wrapped env's reset (``options`` pass through: ``kept_plan``, ``ground_truth``,
``cost_seed``). With ``env.slots.draws`` (a mapping, see `MissionDraws` and
config/training_general.yaml) the scenario itself is drawn at reset: the horizon's start
among the training months and its length; a worker keeps a draw for
``episodes_per_draw`` episodes, since a scenario and its tables take seconds to build.
A policy's training.json keeps the draws apart (``draws``) from its env settings
(``env_overrides``, `without_draws`): its rollouts and warm starts plan the horizon given.

## Episode End

The wrapped env's: terminated when the clock reaches the horizon's end, never truncated.

## Arguments

``gymnasium.make('carruthers/SlotScheduleEnv-v1', horizon='one_month')``, or any of
`ScheduleEnv`'s keyword arguments; ``config`` overrides the ``env`` section, its
``slots`` mapping (``k``, ``gain_decades``, ``draws``) this env's own settings.
`carruthers_ros.drl.training.make_env` builds this env instead of `ScheduleEnv` when the
env settings hold a ``slots`` mapping (a lever file with ``slots: {k: 16}``).

## Version History

* v1: first version, on `ScheduleEnv` v1 (the held pointing).
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass
from datetime import datetime, timedelta, timezone
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from carruthers_ros.drl import env as base
from carruthers_ros.drl.env import ScheduleEnv, env_config
from carruthers_ros.drl.env_config import SlotsConfig
from carruthers_ros.model.builder import MaskTables
from carruthers_ros.model.rules import DAY
from carruthers_ros.model.scenario import Scenario, load_scenario

SLOT_ENV_ID = 'carruthers/SlotScheduleEnv-v1'
DEFAULT_K = SlotsConfig.k      # the star slots when a slots mapping leaves k out
# The wrapped env's observation entries that the slot env keeps, by name (those that do not
# depend on the candidate set). The per-combination star counts are added by prefix.
GLOBAL_NAMES = ('clock', 'regime2_budget_left', 'regime3_budget_left', 'regime1_run',
                'power5_slack', 'since_regime1_image', 'earth_imaging_NFI', 'earth_imaging_WFI',
                'time_of_day', 'sci3_done_today', 'power2_chain_age', 'sci5_due')
OWN_GLOBAL_NAMES = ('horizon_length', 'sci4_left', 'stars_observed', 'star_time_used',
                    'star_budget_room')
SLOT_FEATURES = ('filled', 'gain', 'gain_rate', 'visible', 'starts_left', 'regime2',
                 'regime3', 'length', 'visits', 'new', 'kind_star', 'kind_earth',
                 'kind_calibration', 'kind_sci4', 'kind_do_nothing')
SLOT_KINDS = ('star', 'earth', 'calibration', 'sci4', 'do_nothing')
# Normalisers that do not depend on the horizon, so that one policy reads every horizon alike.
HORIZON_SCALE_DAYS = 60.0
LENGTH_SCALE_S = 8 * 3600.0
VISIT_SCALE = 4.0


# ------------------------------------------------------------------ static start windows

class StartWindows:
    """Each block's runs of statically possible start cells, for "how long it stays visible".

    For blocks ``b`` at cell ``c``: the starts left in the run that holds ``c`` (0 when ``c``
    is not a static start) and the static starts left in the horizon from ``c`` on. One
    sorted search for any number of blocks at once.
    """

    def __init__(self, tables: MaskTables):
        n = tables.n_cells
        ok = tables.static_ok.T                                # (blocks, cells)
        edges = np.zeros((ok.shape[0], n + 2), dtype=np.int8)
        edges[:, 1:n + 1] = ok
        d = np.diff(edges, axis=1)                             # +1 at a run's start, -1 at end
        sb, sc = np.nonzero(d == 1)
        eb, ec = np.nonzero(d == -1)
        self.stride = n + 1
        self.run_block = sb
        self.start = sc.astype(np.int64)
        self.end = ec.astype(np.int64)                         # exclusive
        self.start_key = sb * self.stride + self.start
        self.end_key = eb * self.stride + self.end
        lengths = self.end - self.start
        self.cum_before = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64)
        total = np.zeros(tables.n_blocks, dtype=np.int64)
        np.add.at(total, sb, lengths)
        first = np.zeros(tables.n_blocks, dtype=np.int64)
        counts = np.bincount(sb, minlength=tables.n_blocks)
        first[1:] = np.cumsum(counts)[:-1]
        # Starts of block b in runs from the first run of b on: its cumulative end.
        self.block_end = np.zeros(tables.n_blocks, dtype=np.int64)
        has = counts > 0
        self.block_end[has] = self.cum_before[first[has]] + total[has]

    def at(self, blocks: np.ndarray, cell: int) -> Tuple[np.ndarray, np.ndarray]:
        """Return (starts left in the run holding ``cell``, static starts left) of ``blocks``."""
        blocks = np.asarray(blocks, dtype=np.int64)
        key = blocks * self.stride + cell
        i = np.searchsorted(self.end_key, key, side='right')
        valid = i < self.end_key.size
        i = np.minimum(i, self.end_key.size - 1)
        valid &= self.run_block[i] == blocks
        inside = valid & (self.start_key[i] <= key)
        visible = np.where(inside, self.end[i] - cell, 0)
        passed = np.where(inside, cell - self.start[i], 0)
        left = np.where(valid, self.block_end[blocks] - self.cum_before[i] - passed, 0)
        return visible, left


_WINDOWS: Dict[int, Tuple[MaskTables, StartWindows]] = {}


def shared_windows(tables: MaskTables) -> StartWindows:
    """Return the `StartWindows` of ``tables``, once per process (forked workers share it)."""
    key = id(tables)
    if key not in _WINDOWS:
        # The tables are kept with their windows: alive, their id cannot be reused.
        _WINDOWS[key] = (tables, StartWindows(tables))
    return _WINDOWS[key][1]


# ------------------------------------------------------------------------ mission draws

def _utc(text: str) -> datetime:
    return datetime.strptime(text, '%Y-%m-%dT%H:%M:%SZ').replace(tzinfo=timezone.utc)


def _text(at: datetime) -> str:
    return at.strftime('%Y-%m-%dT%H:%M:%SZ')


@dataclass(frozen=True)
class MissionDraws:
    """Which horizons a training episode is drawn from (config/training_general.yaml).

    :param first_start_utc: the first month's start (00:00 UTC).
    :param last_start_utc: the last month's start; months are ``month_days`` apart.
    :param month_days: a month's length, days.
    :param held_out_starts: months never trained on (their starts, UTC): no drawn horizon
        overlaps one.
    :param horizon_days: the horizon lengths drawn (days, each at most ``month_days``).
    :param horizon_weights: their probabilities (normalised; empty: uniform).
    :param start_step_days: a shorter horizon starts this many days apart inside its month.
    :param episodes_per_draw: episodes an env runs on one draw before drawing again.
    :param cache: drawn problems (scenario, tables) kept per process.
    :param max_stars: cap on candidate stars (tests).
    """

    first_start_utc: str
    last_start_utc: str
    month_days: int = 30
    held_out_starts: Tuple[str, ...] = ()
    horizon_days: Tuple[int, ...] = (30,)
    horizon_weights: Tuple[float, ...] = ()
    start_step_days: int = 1
    episodes_per_draw: int = 8
    cache: int = 2
    max_stars: Optional[int] = None

    KEYS = ('first_start_utc', 'last_start_utc', 'month_days', 'held_out_starts',
            'horizon_days', 'horizon_weights', 'start_step_days', 'episodes_per_draw', 'cache',
            'max_stars')

    def __post_init__(self):
        bad = []
        try:
            first, last = _utc(self.first_start_utc), _utc(self.last_start_utc)
        except (TypeError, ValueError):
            raise ValueError('slots.draws: first_start_utc and last_start_utc must be '
                             f'YYYY-MM-DDTHH:MM:SSZ, got {self.first_start_utc!r}, '
                             f'{self.last_start_utc!r}') from None
        if last < first:
            bad.append('last_start_utc is before first_start_utc')
        if self.month_days <= 0:
            bad.append(f'month_days={self.month_days} (> 0)')
        elif (last - first).days % self.month_days or (last - first).seconds:
            bad.append(f'last_start_utc is not a whole number of {self.month_days}-day '
                       'months after first_start_utc')
        if not self.horizon_days or any(d <= 0 or d > self.month_days
                                        for d in self.horizon_days):
            bad.append(f'horizon_days={list(self.horizon_days)} (each 1..month_days)')
        if self.horizon_weights and (len(self.horizon_weights) != len(self.horizon_days)
                                     or min(self.horizon_weights) < 0
                                     or sum(self.horizon_weights) <= 0):
            bad.append(f'horizon_weights={list(self.horizon_weights)} (one >= 0 per '
                       'horizon length, not all 0)')
        for name in ('start_step_days', 'episodes_per_draw', 'cache'):
            if getattr(self, name) < 1:
                bad.append(f'{name}={getattr(self, name)} (>= 1)')
        for s in self.held_out_starts:
            try:
                _utc(s)
            except (TypeError, ValueError):
                bad.append(f'held_out_starts: {s!r} is not YYYY-MM-DDTHH:MM:SSZ')
        if not bad and not self.training_months():
            bad.append('every month is held out: nothing to train on')
        if bad:
            raise ValueError('slots.draws: ' + '; '.join(bad))

    @classmethod
    def from_mapping(cls, cfg: Mapping[str, Any]) -> 'MissionDraws':
        unknown = set(cfg) - set(cls.KEYS)
        if unknown:
            raise ValueError(f'slots.draws: unknown keys {sorted(unknown)} (known: '
                             f'{", ".join(cls.KEYS)})')
        kw = dict(cfg)
        for name in ('held_out_starts', 'horizon_days', 'horizon_weights'):
            if name in kw:
                kw[name] = tuple(kw[name] or ())
        return cls(**kw)

    def months(self) -> List[str]:
        """Return every month's start from the first to the last (held out or not)."""
        first, last = _utc(self.first_start_utc), _utc(self.last_start_utc)
        n = (last - first).days // self.month_days + 1
        return [_text(first + timedelta(days=k * self.month_days)) for k in range(n)]

    def training_months(self) -> List[str]:
        """Return the months drawn from: every month whose span overlaps no held-out month."""
        held = [_utc(s) for s in self.held_out_starts]
        span = timedelta(days=self.month_days)
        out = []
        for m in self.months():
            a = _utc(m)
            if all(a + span <= h or h + span <= a for h in held):
                out.append(m)
        return out

    def draw(self, rng: np.random.Generator) -> Tuple[str, str]:
        """Return one horizon (start_utc, end_utc): a training month, a length, a start in it."""
        months = self.training_months()
        month = _utc(months[int(rng.integers(len(months)))])
        weights = np.asarray(self.horizon_weights or [1.0] * len(self.horizon_days), float)
        days = int(self.horizon_days[int(rng.choice(len(weights), p=weights / weights.sum()))])
        offsets = (self.month_days - days) // self.start_step_days + 1
        start = month + timedelta(days=int(rng.integers(offsets)) * self.start_step_days)
        return _text(start), _text(start + timedelta(days=days))


    def horizons(self) -> List[Tuple[str, str]]:
        """Return every horizon `draw` can give (start_utc, end_utc), in order."""
        out = []
        for m in self.training_months():
            month = _utc(m)
            for days in sorted(set(self.horizon_days)):
                for k in range((self.month_days - days) // self.start_step_days + 1):
                    start = month + timedelta(days=k * self.start_step_days)
                    out.append((_text(start), _text(start + timedelta(days=days))))
        return out


def draws_of(cfg: Optional[Mapping[str, Any]]) -> Optional[Dict[str, Any]]:
    """Return the ``slots.draws`` mapping of env settings (None without one)."""
    slots = (cfg or {}).get('slots')
    draws = slots.get('draws') if isinstance(slots, Mapping) else None
    return dict(draws) if draws else None


def without_draws(cfg: Mapping[str, Any]) -> Dict[str, Any]:
    """Return env settings without ``slots.draws``: what a trained policy's rollouts use.

    The draws are the training's (horizons drawn per episode); a rollout, a warm start or a
    fine-tuning run plans the horizon it is given.
    """
    out = dict(cfg)
    if isinstance(out.get('slots'), Mapping) and 'draws' in out['slots']:
        out['slots'] = {k: v for k, v in out['slots'].items() if k != 'draws'}
    return out


_DRAWN: 'OrderedDict[Tuple[str, str, Optional[int]], Tuple[Scenario, MaskTables]]' = OrderedDict()


def _forget(scenario: Scenario, tables: MaskTables) -> None:
    """Drop the per-process tables the env module and this one keep for a drawn problem."""
    _WINDOWS.pop(id(tables), None)
    for cache, key_id in ((base._CHANCES, id(tables)), (base._RATIONED, id(tables)),
                          (base._COSTS, id(scenario))):
        for key in [k for k in cache if k[0] == key_id]:
            del cache[key]


def drawn_problem(start_utc: str, end_utc: str, max_stars: Optional[int], keep: int
                  ) -> Tuple[Scenario, MaskTables]:
    """Return the (scenario, tables) of a drawn horizon, the ``keep`` latest kept per process."""
    key = (start_utc, end_utc, max_stars)
    if key in _DRAWN:
        _DRAWN.move_to_end(key)
        return _DRAWN[key]
    scenario = load_scenario(None, start_utc=start_utc, end_utc=end_utc, max_stars=max_stars)
    _DRAWN[key] = (scenario, MaskTables(scenario))
    while len(_DRAWN) > keep:
        _, old = _DRAWN.popitem(last=False)
        _forget(*old)
    return _DRAWN[key]


def prepare_draws(draws: MissionDraws, cost_seeds: Sequence[int] = (0,)) -> int:
    """Build every drawn horizon's problem now, up to ``draws.cache``; return how many.

    Its scenario, tables, start windows and the mission's cost on ``cost_seeds`` (what the
    env's gains and J' use). Called before forking env workers (`training.make_vec_env`):
    they then share them copy-on-write instead of each building and keeping its own (a
    month's ~7 s and 100-300 MB).
    """
    horizons = draws.horizons()[:draws.cache]
    for start, end in horizons:
        scenario, tables = drawn_problem(start, end, draws.max_stars, draws.cache)
        shared_windows(tables)
        for seed in cost_seeds:
            base.shared_cost(scenario, seed)
    return len(horizons)


# ----------------------------------------------------------------------------- the env

class SlotScheduleEnv(gym.Env):
    """`ScheduleEnv` behind a fixed set of action slots: one policy for any candidate set.

    :param horizon: scenario horizon name ('one_month', 'two_month'; None: the default).
    :param start_utc: custom horizon start (with ``end_utc``).
    :param end_utc: custom horizon end.
    :param max_stars: cap on candidate stars (tests).
    :param scenario: a prepared Scenario (then ``tables`` should come with it).
    :param tables: MaskTables of ``scenario``.
    :param cost: as `ScheduleEnv`'s (None: the mission's; False: no J' rewards).
    :param config: overrides of the ``env`` section; its ``slots`` mapping holds ``k``,
        ``gain_decades`` and ``draws`` (`MissionDraws`).
    :param cost_seed: seed of the ScienceCost built when ``cost`` is None.
    """

    metadata = {'render_modes': []}

    def __init__(self, horizon: Optional[str] = None, *, start_utc: Optional[str] = None,
                 end_utc: Optional[str] = None, max_stars: Optional[int] = None,
                 scenario: Optional[Scenario] = None, tables: Optional[MaskTables] = None,
                 cost: Any = None, config: Optional[Mapping[str, Any]] = None,
                 cost_seed: int = 0, render_mode: Optional[str] = None):
        super().__init__()
        self.config = dict(config or {})
        # The slots mapping, checked (k >= 1, gain_decades > 0) with the rest of the env section.
        slots = env_config(self.config).slots or SlotsConfig()
        self.k = slots.k
        self.gain_decades = slots.gain_decades
        self.draws = MissionDraws.from_mapping(slots.draws) if slots.draws else None
        if self.draws is not None and cost not in (None, False):
            raise ValueError('env.slots.draws builds each drawn scenario its own cost: '
                             'pass cost None (the mission\'s) or False')
        self._cost_arg, self._cost_seed = cost, cost_seed
        self._episodes_on_draw = 0
        self.render_mode = render_mode
        self._wrap(ScheduleEnv(horizon, start_utc=start_utc, end_utc=end_utc,
                               max_stars=max_stars, scenario=scenario, tables=tables,
                               cost=cost, config=self.config, cost_seed=cost_seed))

        self.n_slots = self.k + 4
        self.earth_slot, self.cal_slot, self.sci4_slot = self.k, self.k + 1, self.k + 2
        self.noop_slot = self.k + 3
        kind_of_slot = np.zeros(self.n_slots, dtype=np.int64)
        kind_of_slot[self.k:] = [1, 2, 3, 4]
        # What every slot shows before it is filled: its kind, and do-nothing's 30 s.
        self._template = np.zeros((self.n_slots, len(SLOT_FEATURES)), dtype=np.float32)
        self._template[np.arange(self.n_slots), 10 + kind_of_slot] = 1.0
        self._template[-1, 7] = min(1.0, self.inner.step_s / LENGTH_SCALE_S)
        self._names = self._build_names()
        self.observation_space = spaces.Box(0.0, 1.0, (len(self._names),), dtype=np.float32)
        self.action_space = spaces.Discrete(self.n_slots)
        self._slot_block = np.full(self.n_slots, -1, dtype=np.int64)
        self._mask = np.zeros(self.n_slots, dtype=bool)
        self._features = np.zeros((self.n_slots, len(SLOT_FEATURES)), dtype=np.float32)

    # ------------------------------------------------------------- the wrapped env
    def _wrap(self, inner: ScheduleEnv) -> None:
        """Take ``inner`` as the wrapped env: its scenario's static per-block arrays."""
        self.inner = inner
        inner.enable_star_gains()
        t = inner.tables
        self.windows = shared_windows(t)
        self.star_blocks = inner.star_blocks
        self.star_span_s = np.maximum(inner.star_span_s[self.star_blocks], 1.0)
        self.sci4_blocks = inner.sci4_blocks
        self.sci4_order = self.sci4_blocks[np.argsort(inner.sci4_last, kind='stable')]
        blocks = inner.scenario.blocks
        self.length = np.minimum(
            np.array([b.duration for b in blocks], dtype=np.float64) / LENGTH_SCALE_S, 1.0)
        self.visit_cap = np.full(inner.n_blocks, VISIT_SCALE)
        self.visit_cap[[inner.earth_block, inner.cal_block]] = inner.count_cap[
            [inner.earth_block, inner.cal_block]]
        self.start_scale = math.log1p(HORIZON_SCALE_DAYS * DAY / inner.step_s)
        self._span = np.maximum(t.end - t.first, 1).astype(np.float64)
        self._gain_floor = 10.0 ** -self.gain_decades
        names = inner.observation_names()
        wanted = [n for n in GLOBAL_NAMES if n in names] + [
            n for n in names if n.startswith('stars_')]
        self._global_index = np.array([names.index(n) for n in wanted], dtype=np.int64)
        self._global_names = wanted
        self._horizon_length = min(1.0, inner.scenario.horizon / (HORIZON_SCALE_DAYS * DAY))
        self._n_sci4 = max(1, len(self.sci4_blocks))
        self._n_stars = max(1, len(self.star_blocks))

    def _redraw(self) -> None:
        """Draw the next horizon (``slots.draws``) and wrap a ScheduleEnv on it."""
        start, end = self.draws.draw(self.np_random)
        scenario, tables = drawn_problem(start, end, self.draws.max_stars, self.draws.cache)
        self._wrap(ScheduleEnv(scenario=scenario, tables=tables, cost=self._cost_arg,
                               config=self.config, cost_seed=self._cost_seed))

    # ------------------------------------------------------------------ helpers
    def _build_names(self) -> List[str]:
        names = list(self._global_names) + list(OWN_GLOBAL_NAMES)
        labels = [f'star{i}' for i in range(self.k)] + list(SLOT_KINDS[1:])
        for label in labels:
            names += [f'{label}_{f}' for f in SLOT_FEATURES]
        return names

    def observation_names(self) -> List[str]:
        """Return what each observation entry is, in order."""
        return list(self._names)

    def action_names(self) -> List[str]:
        """Each slot's block id now ('' for an empty slot); the last is 'do_nothing'."""
        blocks = self.inner.scenario.blocks
        return [blocks[b].block_id if b >= 0 else '' for b in self._slot_block[:-1]] + [
            'do_nothing']

    def slot_blocks(self) -> np.ndarray:
        """Each slot's block index in the wrapped env now (-1: empty; do-nothing its noop)."""
        return self._slot_block.copy()

    def action_masks(self) -> np.ndarray:
        """Slots allowed now: those holding a block the wrapped env's mask allows."""
        return self._mask.copy()

    @property
    def scenario(self) -> Scenario:
        return self.inner.scenario

    @property
    def tables(self) -> MaskTables:
        return self.inner.tables

    @property
    def builder(self):
        return self.inner.builder

    def schedule(self):
        """Return the schedule built so far (the wrapped env's)."""
        return self.inner.schedule()

    def placements(self) -> List[Tuple[int, int]]:
        """(block index, start s) of every executed block, in order."""
        return self.inner.placements()

    def star_observations(self):
        return self.inner.star_observations()

    # ------------------------------------------------------------------ the slots
    def _fill(self) -> None:
        """Fill the slots from the wrapped env's mask and its gains now."""
        inner, k = self.inner, self.k
        mask = inner._action_mask
        rel = inner.star_gains()
        allowed = np.flatnonzero(mask[self.star_blocks])
        rate = rel[allowed] / self.star_span_s[allowed]
        if allowed.size > k:
            top = np.argpartition(rate, allowed.size - k)[allowed.size - k:]
            allowed, rate = allowed[top], rate[top]
        order = np.argsort(-rate, kind='stable')
        rows, rate = allowed[order], rate[order]
        n = rows.size
        slot_block = self._slot_block
        slot_block.fill(-1)
        slot_block[:n] = self.star_blocks[rows]
        if mask[inner.earth_block]:
            slot_block[self.earth_slot] = inner.earth_block
        if mask[inner.cal_block]:
            slot_block[self.cal_slot] = inner.cal_block
        if self.sci4_order.size:
            due = self.sci4_order[mask[self.sci4_order]]
            if due.size:
                slot_block[self.sci4_slot] = due[0]
        slot_block[-1] = inner.noop
        filled = self._mask
        np.greater_equal(slot_block, 0, out=filled)
        filled[-1] = mask[inner.noop]

        f = self._features
        f[:] = self._template
        f[-1, 0] = filled[-1]
        where = np.flatnonzero(filled[:-1])
        if where.size == 0:
            return
        blocks = slot_block[where]
        t, b = inner.tables, inner.builder
        c = min(b.cell, t.n_cells - 1)
        cols = np.zeros((where.size, 10))
        cols[:, 0] = 1.0
        if n:                                   # the star slots come first, all filled
            cols[:n, 1] = 1.0 + np.log10(np.maximum(rel[rows], self._gain_floor)
                                         ) / self.gain_decades
            if rate[0] > 0:
                cols[:n, 2] = rate / rate[0]
        visible, left = self.windows.at(blocks, c)
        cols[:, 3] = visible / t.day
        cols[:, 4] = np.log1p(left) / self.start_scale
        target = t.target_index[blocks]
        a, e = c + t.first[blocks], c + t.end[blocks]
        span = self._span[blocks]
        # The cumulative regime counts are uint16: their difference wraps as they do.
        cols[:, 5] = (t.cum[2][target, e] - t.cum[2][target, a]) / span
        cols[:, 6] = (t.cum[3][target, e] - t.cum[3][target, a]) / span
        cols[:, 7] = self.length[blocks]
        executed = b.executed[blocks]
        cols[:, 8] = executed / self.visit_cap[blocks]
        cols[:, 9] = executed == 0
        np.clip(cols, 0.0, 1.0, out=cols)
        f[where, :10] = cols

    def _observation(self, inner_obs: np.ndarray) -> np.ndarray:
        inner = self.inner
        own = np.empty(len(OWN_GLOBAL_NAMES), dtype=np.float32)
        own[0] = self._horizon_length
        own[1] = float((inner.builder.executed[self.sci4_blocks] == 0).sum()) / self._n_sci4
        own[2] = float((inner.builder.executed[self.star_blocks] > 0).sum()) / self._n_stars
        horizon = float(inner.scenario.horizon)
        own[3] = inner._star_used_s / horizon
        budget = inner.star_budget
        if budget is not None and budget.active:
            end = (inner.builder.cell * inner.step_s)
            own[4] = (float(budget.allowed_s(end, horizon)) - inner._star_used_s) / horizon
        else:
            own[4] = 1.0
        obs = np.concatenate([inner_obs[self._global_index], own, self._features.ravel()])
        np.clip(obs, 0.0, 1.0, out=obs)
        return obs

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None):
        super().reset(seed=seed)
        if self.draws is not None:
            if self._episodes_on_draw % self.draws.episodes_per_draw == 0:
                self._redraw()
            self._episodes_on_draw += 1
        # The wrapped env's randomness follows this env's: one seed fixes both.
        inner_seed = int(self.np_random.integers(2 ** 31))
        obs, info = self.inner.reset(seed=inner_seed, options=options)
        sc = self.inner.scenario
        info['horizon'] = (_text(sc.t0), _text(sc.t_end))
        self._fill()
        return self._observation(obs), info

    def step(self, action):
        a = int(action)
        if not 0 <= a < self.n_slots:
            raise ValueError(f'action {action!r} is outside Discrete({self.n_slots})')
        inner = self.inner
        block = int(self._slot_block[a])
        if block >= 0:
            # A filled slot is its block (do-nothing the wrapped env's do-nothing, which it
            # takes as its own do-nothing whatever its mask says).
            obs, reward, terminated, truncated, info = inner.step(block)
        elif inner.invalid_action == 'raise':
            raise ValueError(f'slot {a} is empty at t = {inner.builder.time} s')
        else:
            # An empty slot chosen: wait 30 s with the invalid_action reward, as the wrapped
            # env does for a masked block (its do-nothing waits the same 30 s).
            obs, reward, terminated, truncated, info = inner.step(inner.noop)
            reward += inner.rw.invalid_action - inner.rw.do_nothing
            info['invalid_action'] = True
        self._fill()
        return self._observation(obs), float(reward), terminated, truncated, info


def register() -> None:
    """Register ``carruthers/SlotScheduleEnv-v1`` with Gymnasium (idempotent)."""
    if SLOT_ENV_ID not in gym.registry:
        gym.register(id=SLOT_ENV_ID, entry_point='carruthers_ros.drl.slots:SlotScheduleEnv')


register()

__all__ = ['DEFAULT_K', 'GLOBAL_NAMES', 'MissionDraws', 'SLOT_ENV_ID', 'SLOT_FEATURES',
           'SLOT_KINDS', 'SlotScheduleEnv', 'StartWindows', 'drawn_problem', 'draws_of',
           'prepare_draws', 'register', 'shared_windows', 'without_draws']
