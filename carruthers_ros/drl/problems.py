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
"""The environment's problem, built once per process: scenario, mask tables, costs, chances.

A month's MaskTables take seconds, so every env of a process (and of the workers forked from
it, copy-on-write) shares them; so do the ScienceCosts, the chances of
``observation.chances`` and the Regime-3 rationing of ``ration_regime3``.
"""

from __future__ import annotations

import math
from typing import Any, Dict, Mapping, Optional, Tuple

import numpy as np

from carruthers_ros.model.blocks import STAR
from carruthers_ros.model.builder import MaskTables
from carruthers_ros.model.cost import ScienceCost, observations_from_images
from carruthers_ros.model.scenario import Scenario, load_scenario

# The regime classes of a star block's remaining chances (observation.chances).
CHANCE_KINDS = ('regime1', 'regime12', 'any')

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


__all__ = ['CHANCE_KINDS', 'n_ground_truths', 'observations_of', 'prepared_problem',
           'register_problem', 'shared_chances', 'shared_cost', 'shared_problem',
           'shared_rationing']
