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
"""The CP-SAT planner's model: its groups of constraints, the hint and the hold cuts.

`carruthers_ros.planners.cpsat.CpsatPlanner` is made of these mixins. Each adds one group of
constraints to the planner's model (``self.model``, a presence literal ``self.x[i]`` per
candidate) from the tables the planner built before: the candidates' blocks, slots, spans
and kinds (``cb``, ``ck``, ``c_*``, ``span_a``/``span_b``), the fixed blocks of a repair
(``f_*``), ``tables``, ``limits``, ``scenario`` and ``config``. The model is described in
cpsat.py's docstring, its reasoning in docs/cpsat.md.
"""

from __future__ import annotations

import bisect
from collections import Counter, defaultdict
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from carruthers_ros.model.blocks import CALIBRATION_SEQUENCE, EARTH_KIND
from carruthers_ros.model.builder import MaskTables, _diff
from carruthers_ros.model.schedule import CHANNELS
from carruthers_ros.model.validator import PAPER
from carruthers_ros.planners.star_budget import star_seconds

Placements = Sequence[Tuple[int, int]]


class SchedulingConstraints:
    """No overlap, SCI-3 (an Earth block a day), SCI-4 (each target once) and the star caps."""

    def _no_overlap(self) -> None:
        """Allow one footprint per slot (exact for starts on the grid); a NoOverlap as well."""
        t, m, x, n = self.tables, self.model, self.x, self.n_cand
        lengths = self.c_last_slot - self.ck + 1
        rep = np.repeat(np.arange(n), lengths)
        slots = np.repeat(self.ck, lengths) + (np.arange(lengths.sum())
                                                - np.repeat(np.cumsum(lengths) - lengths, lengths))
        order = np.argsort(slots, kind='stable')
        rep, slots = rep[order], slots[order]
        cuts = np.flatnonzero(np.diff(slots)) + 1
        for grp_c in np.split(rep, cuts):
            if len(grp_c) > 1:
                m.AddAtMostOne([x[i] for i in grp_c.tolist()])
        if self.config.no_overlap:
            intervals = [m.NewOptionalFixedSizeIntervalVar(int(self.c_start[i]),
                                                           int(t.end[self.cb[i]]), x[i],
                                                           f'iv{i}') for i in range(n)]
            m.AddNoOverlap(intervals)

    def _sci3(self) -> None:
        """Require one Earth block per full UTC day, at most one in a partial first or last day."""
        t, m, x, by_kind = self.tables, self.model, self.x, self.by_kind
        earth_by_day = defaultdict(list)
        for i in by_kind[EARTH_KIND]:
            earth_by_day[int(self.c_day[i])].append(x[i])
        # A day whose Earth sequence is fixed has no Earth candidate (`_free_slots`), nor
        # t0's day when it had its sequence before t0 (rules.HorizonStart). The days are UTC
        # days (t0 may lie into its day): a partial first or last day needs none.
        kept_days = {int(t.day_of(f)) for f, k in zip(self.f_first, self.f_kind)
                     if k == EARTH_KIND}
        if self.scenario.rules.start.earth_sequence_today:
            kept_days.add(0)
        for d in range(int(t.day_of(t.n_cells - 1)) + 1):
            lits = earth_by_day.get(d, [])
            if d in kept_days:
                continue
            if t.day_start(d) >= 0 and t.day_start(d + 1) <= t.n_cells:
                if lits:
                    m.AddExactlyOne(lits)
                else:
                    self.notes.append(f'SCI-3 cannot be met on day {d}: no Earth slot')
            elif lits:
                m.AddAtMostOne(lits)

    def _sci4(self) -> None:
        """Require each SCI-4 target once where it has a slot; the notes name the rest."""
        m, x, by_block = self.model, self.x, self.by_block
        fixed_blocks = set(self.f_block.tolist())
        no_room = []
        for b in self.sci4_blocks:
            if by_block.get(b):
                m.AddExactlyOne([x[i] for i in by_block[b]])
            elif (b not in fixed_blocks and self.kept is not None
                  and self.scenario.blocks[b].block_id not in self.unobservable):
                no_room.append(self.scenario.blocks[b].block_id)
        if self.unobservable:
            self.notes.append('SCI-4 cannot be met in this horizon: no feasible slot for '
                              + ', '.join(self.unobservable))
        if no_room:
            self.notes.append('SCI-4 cannot be met in the time the kept blocks leave free: '
                              'no slot for ' + ', '.join(no_room))

    def _star_caps(self) -> None:
        """Cap the time on stars and the visits of each star, the fixed blocks counted."""
        m, x, by_block = self.model, self.x, self.by_block
        fixed_blocks = set(self.f_block.tolist())
        if self.star_budget.active:
            span = {int(b): star_seconds(self.scenario.blocks[int(b)])
                    for b in set(self.cb[self._star_cand].tolist()) | fixed_blocks}
            fixed_s = sum(span[int(b)] for b in self.f_block.tolist())
            m.Add(sum(span[int(self.cb[i])] * x[i] for i in self._star_cand)
                  <= max(0, int(self.star_budget.fraction * self.scenario.horizon) - fixed_s))
        if self.star_budget.capped:
            # At most `visits` blocks of each star, the fixed ones counted.
            fixed_count = Counter(int(b) for b in self.f_block.tolist())
            for b in set(self.cb[self._star_cand].tolist()):
                room = max(0, self.star_budget.visits - fixed_count[int(b)])
                m.Add(sum(x[i] for i in by_block[int(b)]) <= room)


class PowerConstraints:
    """POWER-3/4 (regime budgets), POWER-5 (recovery stretches), POWER-2 (negative chains)."""

    # POWER-3 / POWER-4: regime seconds of each candidate's span per fixed block.
    def _power_budgets(self) -> None:
        t, lim, m, x = self.tables, self.limits, self.model, self.x
        start = self.scenario.rules.start
        # The days and 4-week blocks need not start at t0, and the first ones may carry what
        # was used before t0 (rules.HorizonStart; the largest of either channel and reading:
        # one span serves both), in cells rounded up.
        for k, size, off, limit, carried in (
                (2, t.day, t.day_offset, lim.regime2_per_day // t.step,
                 -(-start.regime2_used_most() // t.step)),
                (3, t.period, t.period_offset, lim.regime3_per_period // t.step,
                 -(-start.regime3_used_most() // t.step))):
            terms = defaultdict(list)
            for i, blk, cells in _split_spans(t, k, size, self.cb, self.span_a, self.span_b,
                                              off):
                terms[blk].append((x[i], cells))
            # The fixed blocks' regime time is a constant part of each budget.
            used = defaultdict(int)
            if carried:
                used[0] += carried
            for _, blk, cells in _split_spans(t, k, size, self.f_block, self.f_span_a,
                                              self.f_span_b, off):
                used[blk] += cells
            for blk in sorted(set(terms) | set(used)):
                tl, room = terms.get(blk, []), limit - used.get(blk, 0)
                if room < 0:
                    self.notes.append(f'POWER-{k + 1}: the fixed blocks alone exceed the '
                                      f'regime-{k} budget of block {blk} by {-room * t.step} s')
                    m.AddBoolOr([])                     # the model is infeasible: say so
                    continue
                # Skip the days / 28-day blocks where even every candidate at once fits.
                if sum(c for _, c in tl) <= room:
                    continue
                m.Add(sum(c * v for v, c in tl) <= room)

    # POWER-5: 8 h Regime-1 recovery stretches, disjoint from all non-Regime-1 pointing.
    def _power5(self) -> None:
        """Every 24 h window holds 8 h of continuous Regime-1 pointing.

        Recovery stretches r = 0, 1, ... are intervals of >= 8 h (30 s cells, free start and
        length) in a NoOverlap with the non-Regime-1 hull of each candidate's pointing span
        (its first to last non-Regime-1 cell): a stretch lies where only Regime-1 pointing
        (or Earth, or a blackout) can be. Stretch [s, e) serves the windows starting in
        [s + 8 h - 24 h, e - 8 h] (the validator's reading), so: s_0 <= 16 h; the next starts
        at most 8 h after one ends; the last ends at >= t_f - 16 h. The stretches are
        disjoint (maximal stretches are), and optional (a prefix) so that their number varies.
        After a history only the windows from the planned horizon's start on are modelled.
        """
        t, lim, m, x = self.tables, self.limits, self.model, self.x
        step = t.step
        T = self.scenario.horizon
        if T < lim.recovery_window:
            return
        L = -(-lim.recovery_min // step)
        D = lim.recovery_window // step
        n = t.n_cells
        rows = t.target_index[self.cb]
        a, b = self.span_a, self.span_b
        r1 = _diff(t.cum[1], rows, a, b)
        regime = self.scenario.regimes.regime
        intervals = []
        self.n_bad_hulls = 0
        for i in np.flatnonzero(r1 < b - a).tolist():
            bad = np.flatnonzero(regime[rows[i], a[i]:b[i]] != 1)
            lo, hi = int(a[i] + bad[0]), int(a[i] + bad[-1] + 1)
            intervals.append(m.NewOptionalFixedSizeIntervalVar(lo, hi - lo, x[i], ''))
        # The fixed blocks' hulls are where no recovery stretch can be, whatever is chosen.
        f_rows = t.target_index[self.f_block]
        fa, fb = self.f_span_a, self.f_span_b
        for i in range(len(self.f_block)):
            bad = np.flatnonzero(regime[f_rows[i], fa[i]:fb[i]] != 1)
            if len(bad):
                lo, hi = int(fa[i] + bad[0]), int(fa[i] + bad[-1] + 1)
                intervals.append(m.NewFixedSizeIntervalVar(lo, hi - lo, ''))
        self.n_bad_hulls = len(intervals)
        if not intervals:
            return
        R = n // L + 1
        last_end = -(-(T - lim.recovery_window) // step) + L
        starts, ends, present = [], [], []
        for r in range(R):
            s = m.NewIntVar(0, n - L, f'run{r}')
            e = m.NewIntVar(L, n, f'run{r}_end')
            size = m.NewIntVar(L, n, f'run{r}_len')
            p = m.NewBoolVar(f'run{r}_on') if r else True
            intervals.append(m.NewOptionalIntervalVar(s, size, e, p, f'runiv{r}') if r
                             else m.NewIntervalVar(s, size, e, f'runiv{r}'))
            starts.append(s)
            ends.append(e)
            present.append(p)
        # The first stretch serves the first window; after a history, the windows that start
        # in it are the history's (the validator still judges them, so its verdict says so
        # where the history alone breaks one): the first stretch serves the window at the
        # planned horizon's start.
        m.Add(starts[0] <= max(D - L, t.plan_cell + D - L))
        for r in range(R - 1):
            nxt = present[r + 1]
            if r:
                m.AddImplication(nxt, present[r])
            m.Add(starts[r + 1] >= ends[r]).OnlyEnforceIf(nxt)
            m.Add(starts[r + 1] <= ends[r] + D - 2 * L).OnlyEnforceIf(nxt)
            last = [nxt.Not()] + ([present[r]] if r else [])
            m.Add(ends[r] >= last_end).OnlyEnforceIf(last)
            m.Add(starts[r + 1] == starts[r]).OnlyEnforceIf(nxt.Not())   # park the unused
            m.Add(ends[r + 1] == ends[r]).OnlyEnforceIf(nxt.Not())
        m.Add(ends[R - 1] >= last_end).OnlyEnforceIf(present[R - 1])
        m.AddNoOverlap(intervals)

    # POWER-2: chains of negative blocks with no positive event in between last <= 8 h.
    def _power2(self) -> None:
        """Model POWER-2's chain state slot by slot.

        ``o`` (a chain is open after the slot) and ``cs`` (the cell of its first negative image).
        In a slot, a blackout comes first (it started before or at the boundary), then a
        candidate's first image at the boundary, then a fixed block's first image inside the slot
        (never both: they would overlap). A fixed block follows the builder: negative unless each
        image has Regime-1 time, and a negative one whose last image has Regime-1 time closes its
        chain.
        """
        t, lim, m, x, G = self.tables, self.limits, self.model, self.x, self.G
        neg = np.flatnonzero(~self.c_positive)
        f_neg = np.flatnonzero(~self.f_positive)
        if not len(neg) and not len(f_neg):
            return
        slot_s = self.config.slot_s
        ns = defaultdict(list)
        br = defaultdict(list)
        for i in range(self.n_cand):
            (br if self.c_positive[i] else ns)[int(self.c_first_slot[i])].append(x[i])
        # A blackout is a positive event; one starting inside a slot closes from the next.
        br_const = {-(-w.start // slot_s) for w in self.scenario.blackouts.windows}
        limit = lim.power_negative_max // t.step                  # cells
        ends = defaultdict(list)
        for i in neg.tolist():
            ends[int(self.c_end_slot[i])].append((x[i], int(self.c_end[i]) - limit))
        fixed_at = {int(f // G): k for k, f in enumerate(self.f_first.tolist())}
        # Before the first negative first image no chain is open (none is at t0).
        first = min([int(self.c_first_slot[i]) for i in neg.tolist()]
                    + [int(self.f_first[k] // G) for k in f_neg[:1]])
        last = max(list(ends) + [int(self.f_first[k] // G) for k in f_neg[-1:]])
        open_prev, cs_prev = 0, 0            # literal or 0/1; cell (IntVar or int)
        for j in range(first, last + 1):
            ns_l = _literal(self.model, ns.get(j, []))
            br_l = 1 if j in br_const else _literal(self.model, br.get(j, []))
            # The chain goes on from the previous slot unless a positive event breaks it; a
            # negative first image here starts one if none goes on.
            cont = _conj(m, open_prev, _neg(br_l))
            o = _disj(m, ns_l, cont)
            if _zero(ns_l) or _one(cont):
                cs = cs_prev
            elif _zero(cont):
                cs = j * G
            else:
                cs = m.NewIntVar(0, t.n_cells, f'cs{j}')
                m.Add(cs == cs_prev).OnlyEnforceIf(cont)
                m.Add(cs == j * G).OnlyEnforceIf(cont.Not())
            k = fixed_at.get(j)
            if k is not None:
                o, cs = self._fixed_chain(k, o, cs, limit)
            for lit, lowest in ends.get(j, []):
                _at_least(m, cs, lowest, [lit])
            open_prev, cs_prev = o, cs

    def _fixed_chain(self, k: int, o, cs, limit: int):
        """Return the chain state after fixed block k's first image, given the state before it."""
        m = self.model
        if self.f_positive[k]:
            return 0, cs
        a, e = int(self.f_first[k]), int(self.f_end[k])
        lowest = e - limit                    # the chain it ends must start at or after this
        if _one(o):
            start = cs
        elif _zero(o):
            start = a
        else:
            start = m.NewIntVar(0, self.tables.n_cells, '')
            m.Add(start == cs).OnlyEnforceIf(o)
            m.Add(start == a).OnlyEnforceIf(o.Not())
        if isinstance(start, int) and start < lowest:
            self.notes.append(f'POWER-2: the fixed block '
                              f'{self.scenario.blocks[int(self.f_block[k])].block_id} at '
                              f'{int(self.f_start[k]) * self.tables.step} s ends a negative '
                              'chain of more than 8 h')
        _at_least(m, start, lowest, [])
        return (0, start) if self.f_last_r1[k] else (1, start)


class Sci5Constraints:
    """SCI-5: Earth-hold flags and an accumulator of Earth imaging reset by calibrations."""

    # SCI-5: Earth-hold flags and a resetting accumulator of Earth imaging seconds.
    def _sci5(self) -> None:
        """Build the Earth-hold flags and the accumulator, slot by slot.

        Events at a slot's boundary (a candidate's first image, a blackout starting there)
        set the slot's flag h. Events inside a slot are constants, *marks*: a blackout
        starting there, or a fixed block's first image (a repair; off the grid). After a
        mark the hold is known: on after a fixed Earth sequence, off after anything else; a
        fixed calibration needs the seconds accrued up to it in [21 h, 24 h] and resets.
        """
        t, lim, m, x = self.tables, self.limits, self.model, self.x
        slot_s = self.config.slot_s
        ev = defaultdict(list)
        es = defaultdict(list)
        cal_at: Dict[int, object] = {}
        for i in range(self.n_cand):
            j = int(self.c_first_slot[i])
            ev[j].append(x[i])
            if self.c_kind[i] == EARTH_KIND:
                es[j].append(x[i])
            elif self.c_kind[i] == CALIBRATION_SEQUENCE:
                cal_at[j] = x[i]
        bl_event = set()
        marks: Dict[int, List[Tuple[int, str, int]]] = defaultdict(list)  # (offset s, kind, k)
        for w in self.scenario.blackouts.windows:
            if w.start % slot_s == 0:
                bl_event.add(w.start // slot_s)
            else:
                marks[w.start // slot_s].append((w.start % slot_s, 'off', -1))
        for k, (f, kind) in enumerate(zip(self.f_first.tolist(), self.f_kind)):
            at = f * t.step
            marks[at // slot_s].append((at % slot_s, 'earth' if kind == EARTH_KIND else
                                        'cal' if kind == CALIBRATION_SEQUENCE else 'off', k))
        lo, hi = lim.earth_cal_min, lim.earth_cal_max
        # The Earth imaging carried into t0 (rules.HorizonStart) opens the first gap: the
        # accumulator starts at the larger channel's, and while the first gap may still be
        # open a calibration needs the difference to the smaller one more (conservative).
        carried = [self.scenario.rules.start.earth_since_calibration(c) for c in CHANNELS]
        self.sci5_shift = max(carried) - min(carried)
        h_prev = 0
        acc_base = None                     # IntVar, or None for 0
        terms: Dict[object, int] = {}
        const = max(carried)                # seconds accrued after marks (constants)
        self.h = []
        for j in range(self.n_slots):
            # h: Earth imaging is being counted through slot j (an Earth block's first image
            # opened it, no event has closed it). Earth first images are events too.
            ES = _literal(self.model, es.get(j, []))
            evs = ev.get(j, [])
            blackout = j in bl_event
            if not evs and not blackout:
                h = h_prev
            elif _zero(ES) and (_zero(h_prev) or blackout):
                h = 0
            else:
                EV = (_literal(self.model, evs) if evs else 0) + (1 if blackout else 0)
                h = m.NewBoolVar(f'h{j}')
                if not _zero(ES):
                    m.AddImplication(ES, h)
                m.Add(h <= h_prev + ES)
                m.Add(h <= 1 - EV + ES)
                if not _zero(h_prev):
                    m.Add(h >= h_prev - EV)
            self.h.append(h)
            length = min(slot_s, self.scenario.horizon - j * slot_s)
            inside = sorted(p for p in marks.get(j, ()) if p[0] < length)
            seconds = inside[0][0] if inside else length       # up to the first mark
            cal = cal_at.get(j)
            if cal is not None:
                pre = self._accrued(acc_base, terms, const)
                if not isinstance(pre, int):
                    m.Add(pre >= lo + self.sci5_shift).OnlyEnforceIf(cal)
                    m.Add(pre <= hi)
                elif pre < lo + self.sci5_shift:
                    m.AddBoolOr([_not(cal)])
                acc = m.NewIntVar(0, hi, f'acc{j}')
                m.Add(acc == 0).OnlyEnforceIf(cal)
                m.Add(acc == pre + (seconds * h if not _zero(h) else 0)).OnlyEnforceIf(_not(cal))
                acc_base, terms, const = acc, {}, 0
            elif not _zero(h):
                terms[h] = terms.get(h, 0) + seconds
            for n, (offset, kind, k) in enumerate(inside):
                if kind == 'cal':
                    self._fixed_calibration(k, self._accrued(acc_base, terms, const))
                    acc_base, terms, const = None, {}, 0
                    self.sci5_shift = 0           # the first gap is closed
                h = 1 if kind == 'earth' else 0
                until = inside[n + 1][0] if n + 1 < len(inside) else length
                const += (until - offset) * h
            h_prev = h
        final = self._accrued(acc_base, terms, const)
        if not isinstance(final, int):
            m.Add(final <= hi)
        elif final > hi:
            self.notes.append(f'SCI-5: the fixed blocks leave {final / 3600:.1f} h of Earth '
                              'imaging after the last calibration')
            m.AddBoolOr([])

    @staticmethod
    def _accrued(acc_base, terms: Dict[object, int], const: int):
        """Earth seconds since the last calibration: an expression, or an int."""
        total = (acc_base if acc_base is not None else 0) + const
        return total + sum(c * v for v, c in terms.items()) if terms else total

    def _fixed_calibration(self, k: int, pre) -> None:
        """Constrain a fixed calibration: the Earth imaging before it lies in [21 h, 24 h]."""
        lim, m = self.limits, self.model
        if isinstance(pre, int):
            if not lim.earth_cal_min + self.sci5_shift <= pre <= lim.earth_cal_max:
                self.notes.append(f'SCI-5: the fixed calibration at '
                                  f'{int(self.f_start[k]) * self.tables.step} s follows '
                                  f'{pre / 3600:.1f} h of Earth imaging')
                m.AddBoolOr([])
            return
        m.Add(pre >= lim.earth_cal_min + self.sci5_shift)
        m.Add(pre <= lim.earth_cal_max)


class HintAndCuts:
    """The hint (completed by a solve with it fixed) and the hold cuts of the paper reading.

    Both need the planner's ``index`` ((block, slot) -> candidate), ``hint_slots`` and
    ``_placements``.
    """

    def _set_hint(self, time_limit_s: float = 20.0) -> str:
        """Hint the hint's placements; complete the hint by solving with them fixed.

        A complete, feasible hint is taken by CP-SAT as its first solution at once; an
        incomplete one has to be repaired, which on these models is slow. So the model is
        solved once with the hinted literals fixed (it propagates in well under a second),
        and every variable of that solution becomes the hint. If the hinted placements break
        one of the model's (conservative) constraints, only the placements are hinted.
        """
        self.model.ClearHints()
        self.completed_hint: Optional[List[Tuple[int, int]]] = None
        if not self.hint_slots:
            return 'none'
        chosen = {self.index[(b, k)] for b, k in self.hint_slots if (b, k) in self.index}
        cp = self.cp
        for i, v in enumerate(self.x):
            self.model.AddHint(v, i in chosen)
        solver = cp.CpSolver()
        p = solver.parameters
        p.max_time_in_seconds = time_limit_s
        p.num_workers = 1
        p.fix_variables_to_their_hinted_value = True
        for key, value in self.config.parameters.items():
            setattr(p, key, value)
        # A copy is solved: the search proper then solves a model no solver has seen (with
        # repair_hint where only the placements are hinted; see _hold_cut_rounds on why).
        status = solver.Solve(self.model.clone())
        if status in (cp.OPTIMAL, cp.FEASIBLE):
            values = [int(solver.Value(self.model.GetIntVarFromProtoIndex(n)))
                      for n in range(len(self.model.Proto().variables))]
            # A solution of the model already: the result if the search finds none in time.
            self.completed_hint = self._placements(solver.BooleanValue)
            self.model.ClearHints()
            for n, value in enumerate(values):
                self.model.AddHint(self.model.GetIntVarFromProtoIndex(n), value)
            return 'complete'
        return f'placements only (with them fixed the model is {solver.StatusName(status)})'

    def _hold_cuts(self, placements: Placements, report) -> int:
        """Lazy cuts for the paper's reading: offending blocks must be followed at once.

        In the paper's reading a block's last target stays pointed until the next event, so a
        non-Earth block followed by idle holds its target longer than the model counts. Each
        such placed block involved in a violation of the paper's reading only (by its images,
        or for POWER-5 by lying within two days after the violation) is left out: added to
        ``left_out``, which the next solve assumes false. Returns the number of new cuts.
        """
        t = self.tables
        rules = self.scenario.rules
        step = t.step
        paper_only = [v for v in report.violations if v.only_in == PAPER]
        if not paper_only:
            return 0
        fixed = set(self.fixed)
        # Each placement in time order: its candidate (None for a fixed block) and start cell.
        placed = [(None if (b, s) in fixed else self.index[(b, s // self.config.slot_s)],
                   s // step, b) for b, s in sorted(placements, key=lambda p: p[1])]
        owner: List[Optional[int]] = []           # schedule image index -> candidate
        for i, _, b in placed:
            owner += [i] * len(self.scenario.blocks[b].images)
        involved = {owner[n] for v in paper_only for n in v.images if n < len(owner)}
        times = [v.time // step for v in paper_only if not v.images]
        bo_start = sorted(w.start // step for w in self.scenario.blackouts.windows)
        cuts = 0
        for n, (i, _, b) in enumerate(placed):
            if i is None or self.scenario.blocks[b].target == rules.earth_sequence.target:
                continue
            # Followed at once: the next block starts where the model's span assumed it.
            follow = int(self.span_b[i]) - t.tail
            nxt = placed[n + 1][1] if n + 1 < len(placed) else None
            if nxt is not None and nxt <= follow:
                continue
            end = int(self.span_b[i])
            k = bisect.bisect_left(bo_start, int(self.c_end[i]))
            if (k < len(bo_start) and bo_start[k] <= end) or end >= t.n_cells:
                continue                           # a blackout or t_f ends the hold in time
            late = any(0 <= int(self.c_end[i]) - a <= 2 * t.day for a in times)
            if (i not in involved and not late) or i in self.left_out:
                continue
            # Leave the block out: forcing a follower instead made CP-SAT's hint repair find
            # no solution in 30 s (one month, measured).
            self.left_out.add(i)
            cuts += 1
        return cuts


def _literal(m, terms: List[object]):
    """0 for no terms, the literal itself for one, else a new literal equal to their sum."""
    if not terms:
        return 0
    if len(terms) == 1:
        return terms[0]
    v = m.NewBoolVar('')
    m.Add(v == sum(terms))
    return v


def _split_spans(t: MaskTables, regime: int, size: int, blocks: np.ndarray, a: np.ndarray,
                 b: np.ndarray, offset: int = 0) -> List[Tuple[int, int, int]]:
    """Split each span's regime-``regime`` cells over the fixed budget blocks it touches.

    Returns (index, budget block, cells) for each fixed budget block of ``size`` cells a span
    touches (a span is shorter than a day: at most two). Budget block k is
    [k size - offset, (k + 1) size - offset): t0 lies ``offset`` cells into block 0.
    """
    if not len(blocks):
        return []
    rows = t.target_index[blocks]
    blk = (a + offset) // size
    edge = (blk + 1) * size - offset
    first = _diff(t.cum[regime], rows, a, np.minimum(b, edge)).astype(np.int64)
    second = np.where(b > edge, _diff(t.cum[regime], rows, np.minimum(edge, b), b), 0)
    out = [(i, int(blk[i]), int(first[i])) for i in np.flatnonzero(first > 0).tolist()]
    out += [(i, int(blk[i]) + 1, int(second[i])) for i in np.flatnonzero(second > 0).tolist()]
    return out


def _neg(v):
    """Not v, for a literal or a 0/1 constant."""
    return 1 - v if isinstance(v, int) else v.Not()


def _conj(m, a, b):
    """Return a and b, for literals or 0/1 constants.

    A new literal only where both are literals.
    """
    if _zero(a) or _zero(b):
        return 0
    if _one(a):
        return b
    if _one(b):
        return a
    o = m.NewBoolVar('')
    m.AddBoolAnd([a, b]).OnlyEnforceIf(o)
    m.AddBoolOr([o, a.Not(), b.Not()])
    return o


def _disj(m, a, b):
    """Return a or b, for literals or 0/1 constants."""
    if _one(a) or _one(b):
        return 1
    if _zero(a):
        return b
    if _zero(b):
        return a
    o = m.NewBoolVar('')
    m.AddBoolOr([a, b]).OnlyEnforceIf(o)
    m.AddImplication(a, o)
    m.AddImplication(b, o)
    return o


def _at_least(m, value, lowest: int, enforce: List[object]) -> None:
    """Add value >= lowest (value an IntVar or an int) where every literal of ``enforce`` holds."""
    if isinstance(value, int):
        if value < lowest:
            m.AddBoolOr([lit.Not() for lit in enforce])    # empty: the model is infeasible
        return
    ct = m.Add(value >= lowest)
    if enforce:
        ct.OnlyEnforceIf(enforce)


def _zero(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v == 0


def _one(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v == 1


def _not(lit):
    return lit.Not()


def _and_not(m, a, b):
    """Return a new literal o = a and not b."""
    o = m.NewBoolVar('')
    m.AddImplication(o, a)
    m.AddImplication(o, b.Not())
    m.AddBoolOr([o, a.Not(), b])
    return o
