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
"""bench/star_tradeoff.py pair: the paired difference of two written points, from their JSON."""

import json
import pathlib
import sys

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench import star_tradeoff  # noqa: E402
from bench.paired_j import interval  # noqa: E402

pytestmark = pytest.mark.unit


def _write(folder: pathlib.Path, key: str, j, seeds=(1, 2, 3, 4), pct=50.0) -> None:
    row = {'key': key, 'seeds': list(seeds), 'J': list(j), 'pct_time_on_stars': pct}
    (folder / f'{key}.json').write_text(json.dumps(row))


def test_pair_prints_the_paired_mean_and_interval(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(star_tradeoff, 'OUT', tmp_path)
    _write(tmp_path, 'a', [11.6, 11.7, 11.5, 11.65], pct=60.0)
    _write(tmp_path, 'b', [11.5, 11.65, 11.5, 11.6], pct=70.0)
    assert star_tradeoff.main(['pair', 'a', 'b']) == 0
    d = np.array([0.1, 0.05, 0.0, 0.05])
    out = capsys.readouterr().out
    assert f'a - b: {d.mean():+.3f} ± {interval(d):.3f}' in out
    assert '60.0 % against 70.0 %' in out


def test_pair_refuses_points_scored_on_other_seeds(tmp_path, monkeypatch):
    monkeypatch.setattr(star_tradeoff, 'OUT', tmp_path)
    _write(tmp_path, 'a', [1, 2, 3, 4])
    _write(tmp_path, 'b', [1, 2, 3, 4], seeds=(5, 6, 7, 8))
    with pytest.raises(SystemExit, match='different seeds'):
        star_tradeoff.main(['pair', 'a', 'b'])
    with pytest.raises(SystemExit, match='pair needs'):
        star_tradeoff.main(['pair', 'a'])


def test_regimes_counts_star_blocks_by_the_worst_regime_of_their_span(
        tmp_path, monkeypatch, capsys, small_scenario):
    """Issue #17: `regimes` classes placed star blocks from the regime cells themselves."""
    from carruthers_ros.drl import env
    from carruthers_ros.model.builder import MaskTables
    tables = MaskTables(small_scenario)
    monkeypatch.setattr(env, 'shared_problem', lambda horizon: (small_scenario, tables))
    monkeypatch.setattr(star_tradeoff, 'OUT', tmp_path)
    regime = small_scenario.regimes.regime
    placements, worst = [], []
    for b, block in enumerate(small_scenario.blocks):
        if block.kind != 'star' or len(placements) == 6:
            continue
        cells = np.flatnonzero(tables.static_ok[:, b])
        if len(cells):
            c = int(cells[len(cells) // 2])
            placements.append((b, c * small_scenario.step))
            t = tables.target_index[b]
            worst.append(int(regime[t, c + tables.first[b]:c + tables.end[b]].max()))
    (tmp_path / 'p.json').write_text(json.dumps({'placements': placements}))
    assert star_tradeoff.main(['regimes', 'p']) == 0
    out = capsys.readouterr().out
    counts = ', '.join(f'R{k} {worst.count(k)}' for k in sorted(set(worst)))
    assert f'p: star blocks by the worst regime of their span: {counts};' in out
    stars = {small_scenario.blocks[b].target for b, _ in placements}
    assert f'; {len(stars)} stars;' in out



def test_choose_variant_takes_the_lowest_selection_j_and_feasible_first(monkeypatch):
    """Heuristic variants are chosen on the selection seeds, as the DRL's rollouts are."""
    from types import SimpleNamespace

    import carruthers_ros.model.schedule as schedule

    class Cost:
        def __init__(self, bias):
            self.bias = bias

        def observations_from_images(self, images):
            return images

        def J(self, images):
            return images[0] + self.bias

    class Planner:
        scenario = None
        # variant: (its J on the selection seeds before their bias, feasible)
        table = {0: (3.0, True), 1: (1.0, False), 2: (2.0, True), 3: (2.5, True)}

        def plan_variant(self, v):
            j, ok = self.table[v]
            return SimpleNamespace(variant=v, feasible=ok, placements=[j])

        def plan(self, variants):
            return self.plan_variant(0)

    monkeypatch.setattr(schedule, 'schedule_of',
                        lambda scenario, placements: SimpleNamespace(images=placements))
    select = [Cost(0.0), Cost(0.1)]
    assert star_tradeoff.choose_variant(Planner(), 4, select).variant == 2
    assert star_tradeoff.choose_variant(Planner(), 2, select).variant == 0
    assert star_tradeoff.choose_variant(Planner(), 1, select).variant == 0
