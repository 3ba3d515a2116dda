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
"""The CP-SAT planner's slot grid and its candidates (block, start slot).

`carruthers_ros.planners.cpsat.CpsatPlanner` is made of this mixin and those of
`cpsat_model`: it reads the planner's ``tables``, ``scenario``, ``config``, ``fixed``,
``kept``, ``freeze_cell``, ``hint_placements`` and ``extra_slots``, and sets the slot grid
(``G``, ``n_slots``), the fixed blocks' cells (``f_*``) and the candidates' tables (``cb``,
``ck``, ``c_*``, ``span_a``/``span_b``, ``index``, ``hint_slots``) the model is built from.
"""

from __future__ import annotations

import math
from typing import List, Sequence, Tuple

import numpy as np

from carruthers_ros.model.blocks import CALIBRATION_TARGET, EARTH_KIND, STAR
from carruthers_ros.model.rules import DAY

Placements = Sequence[Tuple[int, int]]


class CandidateGrid:
    """The slot grid, the fixed blocks' cells (a repair) and the candidates on the grid."""

    # ------------------------------------------------------------------ geometry
    def _geometry(self) -> None:
        t, sc, cfg = self.tables, self.scenario, self.config
        step = t.step
        if cfg.slot_s % step or DAY % cfg.slot_s:
            raise ValueError(f'slot_s must be a multiple of {step} s that divides a day')
        self.G = cfg.slot_s // step                             # cells per slot
        if np.any(t.first % self.G):
            raise ValueError(f'slot_s={cfg.slot_s} must divide every block\'s lead-in')
        self.n_slots = -(-t.n_cells // self.G)
        limits = sc.rules.limits
        self.limits = limits
        self.star_blocks = np.array([n for n, b in enumerate(sc.blocks) if b.kind == STAR],
                                    dtype=np.int64)
        self.sci4_blocks = [n for n, b in enumerate(sc.blocks) if b.kind == CALIBRATION_TARGET]
        self.unobservable = [sc.blocks[b].block_id for b in self.sci4_blocks
                             if not t.static_ok[t.plan_cell:, b].any()]

    def _fixed_geometry(self) -> None:
        """Cells of the fixed blocks (a repair): footprint, first image, kinds, POWER-2 flags.

        Their pointing spans need the free slots: `_fixed_spans`.
        """
        t = self.tables
        self.f_block = np.array([b for b, _ in self.fixed], dtype=np.int64)
        self.f_start = np.array([s // t.step for _, s in self.fixed], dtype=np.int64)
        b, c = self.f_block, self.f_start
        self.f_end = c + t.end[b]
        self.f_first = c + t.first[b]
        self.f_span_a = self.f_first
        self.f_span_b = self.f_end + t.tail           # until _fixed_spans knows the free slots
        self.f_kind = [t.kind[int(k)] for k in b]
        self.f_positive = t.all_r1[c, b] if len(b) else np.zeros(0, dtype=bool)
        self.f_last_r1 = t.last_r1[c, b] if len(b) else np.zeros(0, dtype=bool)

    def _fixed_spans(self, free: np.ndarray) -> None:
        """Set the fixed blocks' spans.

        A fixed block's span runs, like a candidate's, to where the next block can start plus its
        lead-in: the next fixed block's start, else the first slot after it where any candidate may
        start (in frozen time none may: the hold lasts), and no later than the next blackout's
        start. The hold of both readings when the next block follows as soon as it can.
        """
        t, G = self.tables, self.G
        if not len(self.f_block):
            return
        n_slots = free.shape[0]
        nxt = np.full(n_slots + 1, n_slots, dtype=np.int64)       # first slot >= j with one
        idx = np.flatnonzero(free.any(axis=1))
        nxt[idx] = idx
        nxt = np.minimum.accumulate(nxt[::-1])[::-1]
        slot = np.minimum(-(-self.f_end // G), n_slots)
        follow = np.minimum(nxt[slot] * G, np.r_[self.f_start[1:], [t.n_cells]])
        bo = np.array(sorted(w.start // t.step for w in self.scenario.blackouts.windows)
                      + [t.n_cells], dtype=np.int64)
        blackout = bo[np.searchsorted(bo, self.f_end, side='left')]
        self.f_span_b = np.minimum(np.minimum(follow + t.tail, blackout), t.n_cells)

    def _free_slots(self) -> np.ndarray:
        """(n_slots, n_blocks): where a new block may start.

        Everywhere ``static_ok`` holds for a plan from scratch; in a repair, only in the time the
        fixed blocks leave free, after the freeze, no second Earth sequence on a day that keeps its
        own, no kept SCI-4 target again.
        """
        t, G = self.tables, self.G
        ok = t.static_ok[::G].copy()
        if self.kept is None:
            return ok
        n_slots = ok.shape[0]
        starts = np.arange(n_slots, dtype=np.int64) * G
        occupied = np.zeros(t.n_cells + t.pad + 1, dtype=np.int64)
        for a, e in zip(self.f_start, self.f_end):
            occupied[a:e] = 1
        cum = np.zeros(len(occupied) + 1, dtype=np.int64)
        np.cumsum(occupied, out=cum[1:])
        for b in range(t.n_blocks):
            e = np.minimum(starts + t.end[b], len(occupied))
            ok[:, b] &= cum[e] == cum[starts]
        ok[starts < self.freeze_cell] = False
        earth_days = {int(t.day_of(f)) for f, k in zip(self.f_first, self.f_kind)
                      if k == EARTH_KIND}
        if self.scenario.rules.start.earth_sequence_today:
            earth_days.add(0)                   # t0's day had its sequence before t0
        days = t.day_of(starts + t.first[t.earth_block])
        ok[np.isin(days, sorted(earth_days)), t.earth_block] = False
        for b in {int(b) for b in self.f_block if t.is_sci4[b]}:
            ok[:, b] = False
        return ok

    # ---------------------------------------------------------------- candidates
    def _candidates(self) -> None:
        t, cfg, G = self.tables, self.config, self.G
        grid_ok = self._free_slots()                              # (n_slots, n_blocks)
        self._fixed_spans(grid_ok)
        chosen: List[Tuple[np.ndarray, np.ndarray]] = []
        rng = np.random.default_rng(cfg.seed)
        # Stars: a budget spread evenly over each star's feasible slots.
        feas = [np.flatnonzero(grid_ok[:, b]) for b in self.star_blocks]
        counts = np.array([len(f) for f in feas], dtype=np.int64)
        # A repair's budget is per slot where a star may start: its free time is small.
        if self.kept is None:
            slots = self.n_slots
        else:
            slots = int(grid_ok[:, self.star_blocks].any(axis=1).sum()) if len(
                self.star_blocks) else 0
        budget = (cfg.star_candidates if cfg.star_candidates is not None
                  else int(cfg.star_per_slot * slots))
        per = _star_budget(counts, budget) if len(counts) else counts
        for b, f, k in zip(self.star_blocks, feas, per):
            if len(f) > k and k > 0:
                # A random phase so that different stars do not share one sampling comb.
                stride = len(f) / k
                idx = np.floor(rng.uniform(0, stride) + stride * np.arange(k)).astype(np.int64)
                f = f[np.minimum(idx, len(f) - 1)]
            chosen.append((np.full(len(f), b), f))
        for b in self.sci4_blocks:
            f = _spread(np.flatnonzero(grid_ok[:, b]), cfg.sci4_max)
            chosen.append((np.full(len(f), b), f))
        for b, stride in ((t.earth_block, cfg.earth_stride), (t.cal_block, cfg.cal_stride)):
            f = np.flatnonzero(grid_ok[:, b])
            if b == t.earth_block and stride > 1:
                # Keep every day's first and last slot so no day loses its Earth block.
                day = t.day_of(f * G + t.first[b])
                keep = np.zeros(len(f), dtype=bool)
                keep[::stride] = True
                keep[np.r_[True, day[1:] != day[:-1]]] = True
                keep[np.r_[day[1:] != day[:-1], True]] = True
                f = f[keep]
            else:
                f = f[::max(1, stride)]
            chosen.append((np.full(len(f), b), f))
        # The hint's placements, snapped to the grid.
        self.hint_slots = self._snap_all(self.hint_placements, grid_ok)
        if self.hint_slots or self.extra_slots:
            hb, hk = zip(*(self.hint_slots + self.extra_slots))
            chosen.append((np.array(hb), np.array(hk)))
        blocks = np.concatenate([c[0] for c in chosen]).astype(np.int64)
        slots = np.concatenate([c[1] for c in chosen]).astype(np.int64)
        pairs = np.unique(np.stack([blocks, slots], axis=1), axis=0)
        order = np.lexsort((pairs[:, 0], pairs[:, 1]))
        pairs = pairs[order]
        self.cb, self.ck = pairs[:, 0], pairs[:, 1]
        self.n_cand = len(self.cb)
        self.index = {(int(b), int(k)): n for n, (b, k) in enumerate(pairs)}
        self._cand_geometry()

    def _snap_all(self, placements: Placements, grid_ok: np.ndarray) -> List[Tuple[int, int]]:
        """Snap placements (seconds) to slots, in time order, without overlaps.

        Each block goes to the feasible slot nearest its start (within two slots) that does
        not overlap the block before it; a star that has none is dropped, a required block
        (Earth, SCI-4, SCI-5) may move up to six slots later. On-grid placements of a
        non-overlapping schedule come back unchanged.
        """
        t, G = self.tables, self.G
        out: List[Tuple[int, int]] = []
        free = 0                                                   # first slot not taken
        for b, start in sorted(placements, key=lambda p: p[1]):
            exact = start / self.config.slot_s
            base = math.floor(exact)
            near = sorted(range(base - 2, base + 4), key=lambda k: (abs(k - exact), -k))
            if t.kind[b] != STAR:
                near += list(range(base + 4, base + 7))
            k = next((k for k in near if free <= k < grid_ok.shape[0] and grid_ok[k, b]), None)
            if k is None:
                continue
            out.append((int(b), int(k)))
            free = (k * G + int(t.end[b]) - 1) // G + 1
        return out

    def _cand_geometry(self) -> None:
        t, G = self.tables, self.G
        b, k = self.cb, self.ck
        self.c_start = k * G                                     # cells
        self.c_end = self.c_start + t.end[b]                     # footprint end (cells)
        self.c_first_slot = k + t.first[b] // G                  # slot of the first image
        self.c_last_slot = (self.c_end - 1) // G                 # last slot of the footprint
        self.c_end_slot = self.c_last_slot
        kinds = np.array(t.kind, dtype=object)[b]
        self.c_kind = kinds
        self.c_positive = t.all_r1[self.c_start, b]
        self._star_cand = [i for i in range(self.n_cand) if kinds[i] == STAR]
        self.span_a = self.c_start + t.first[b]
        # The pointing span runs to the next slot (where the next block can start, or a
        # fixed block's start before it) plus that block's lead-in: the hold of both
        # readings when the next block follows at once.
        follow = (self.c_last_slot + 1) * G
        if len(self.f_start):
            k = np.searchsorted(self.f_start, self.c_end, side='left')
            after = np.r_[self.f_start, np.array([t.n_cells], dtype=np.int64)][k]
            follow = np.minimum(follow, after)
        self.span_b = np.minimum(follow + t.tail, t.n_cells)
        self.c_day = t.day_of(self.span_a)


def _spread(cells: np.ndarray, k: int) -> np.ndarray:
    """At most k of the sorted cells, evenly spread over the list."""
    if len(cells) <= k:
        return cells
    if k <= 0:
        return cells[:0]
    idx = np.unique(np.round(np.linspace(0, len(cells) - 1, k)).astype(np.int64))
    return cells[idx]


def _star_budget(counts: np.ndarray, budget: int) -> np.ndarray:
    """Water-filling: each star gets min(count, level) candidates, levels summing to budget."""
    if counts.sum() <= budget:
        return counts.copy()
    lo, hi = 0, int(counts.max())
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if np.minimum(counts, mid).sum() <= budget:
            lo = mid
        else:
            hi = mid - 1
    return np.minimum(counts, max(lo, 1))
