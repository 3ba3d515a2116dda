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
"""Chronological schedule construction with the paper's dynamic action mask.

A ScheduleBuilder walks the 30 s clock forward: at each decision time a planner
(the DRL policy or a heuristic) executes one activity block now, or waits. The
mask says which blocks can run now without breaking SCI-4's single execution,
POWER-1..6 or INST-8, so any schedule built through it satisfies them by
construction; the independent validator (validator.py, no shared code) checks
that claim on every schedule in the tests.

Pointing model (the reading shared with the validator, see docs/validator.md):
after an image the channel stays on its target until its next event, but for at
most 600 s (the INST-6 slew allowance, the paper's "conservative approximation
for slews"), after which an idle spacecraft is back on Earth, its science
attitude. Blackouts are Earth-pointed.

The mask is deliberately conservative where that makes it exact and fast: one
pointing span per block for both channels, [first image, block end + 600 s);
a span with any non-Regime-1 cell counts as non-Regime-1 throughout (POWER-5);
a block breaks a POWER-2 chain only if each of its images has Regime-1 time.
Conservative means stricter than the validator, never looser.

The paper's reading of the held pointing (``hold_to_next_event``, docs/validator.md): s_c(i)
is the next event's start, with no 600 s cap, so an idle spell after a star image keeps the
star's regime time running. With the option on, a block's span runs to the first cell at
which the hold surely ends (an Earth sequence can start, a blackout starts, or the horizon
ends: `MaskTables.hold_ends`) when that is later than the 600 s tail; when the next event
comes sooner, the charge for the time it cut off is handed back, and idle time past the
charged span is charged as it passes. The schedules then hold in both readings where the
clock does not idle on a star with a block that could end the hold allowed (the
environment masks do-nothing there).

Replanning (KeptPlan): a builder can be given the approved blocks to keep. Each is
executed at its approved start when the mask still allows it there (else it is dropped,
with the reason: the blackout that rules it out is named); no new block may run into a kept
one, and before the freeze (mission time + the uplink lead) no new block starts at all.
Inside the frozen window safety comes first: a replan there only removes what the new
blackouts rule out. Only with the operator's consent (``KeptPlan.change_frozen``, which means
a new uplink for the day) may a required sequence that had to go start again elsewhere there,
after mission time. The planner fills only the time in between, from the state the kept blocks
leave behind.

The mission's history (``Scenario.history``, model/mission.py): the blocks executed before the
planned horizon are run first, at their executed starts and regardless of the mask (they are
the past, never dropped nor given up), and the clock then starts at ``Scenario.plan_start_s``:
no new block starts before it. A KeptPlan of a replan is kept around them (its copies of
the history blocks are the history). The clocks the history carries into t0
(``MissionRules.start``, rules.HorizonStart) start the builder's bookkeeping: SCI-5's Earth
imaging per channel, POWER-3's UTC days (``day_offset_s``: day k is [k 24 h - offset,
(k+1) 24 h - offset)) with the regime-2 time already used in the first, SCI-3's Earth sequence
of the first day, POWER-4's 4-week blocks counted from the mission epoch with the regime-3
time already used in the first. The mask reads one pointing span for both channels, so it
charges the largest carried use of either channel and reading. With a history the mask keeps
the mission reading of the held pointing, as in a replan.

Cell arithmetic: regime counts are per-target cumulative sums in uint16 taken
modulo 2**16; a difference over a span shorter than 2**16 cells (546 h) is exact.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from .blocks import CALIBRATION_SEQUENCE, CALIBRATION_TARGET, EARTH_KIND, STAR, ActivityBlock
from .rules import DAY, is_unplanned_blackout
from .scenario import Scenario
from .schedule import CHANNELS, EARTH, Schedule, schedule_of

TAIL = 600  # seconds a channel stays on its target after an image when idle


def _diff(cum: np.ndarray, rows, a, b) -> np.ndarray:
    """cum[rows, b] - cum[rows, a] for uint16 modular cumulative counts."""
    return (cum[rows, b].astype(np.int32) - cum[rows, a].astype(np.int32)) & 0xFFFF


@dataclass(frozen=True)
class KeptPlan:
    """The approved blocks a replan keeps, and the freeze.

    :param pins: (block index, start s) of each approved block to keep at its start.
    :param freeze_s: blocks starting before this (mission time + uplink lead, seconds from
        t0) are frozen: already uplinked, never moved; no new block starts before it.
    :param change_frozen: the operator's consent to change the frozen window: a required
        sequence (calibration, Earth, SCI-4 target) the new blackouts ruled out at its frozen
        start may then start again elsewhere in it, after ``now_s`` (False: the frozen window
        only loses what they rule out).
    :param now_s: mission time, seconds from t0: nothing new ever starts before it (the past).
    """

    pins: Tuple[Tuple[int, int], ...]
    freeze_s: int = 0
    change_frozen: bool = False
    now_s: int = 0


@dataclass(frozen=True)
class DroppedBlock:
    """A kept block the builder could not execute at its approved start, and why."""

    block: int
    start: int
    frozen: bool
    reason: str


@dataclass
class Placement:
    """A block executed at a start time (seconds from t0)."""

    block: int
    start: int


class MaskTables:
    """Everything the mask reads that depends only on the scenario and its blackouts."""

    def __init__(self, scenario: Scenario, tail: int = TAIL):
        self.scenario = scenario
        step = scenario.step
        self.step = step
        self.n_cells = scenario.horizon // step
        self.tail = tail // step
        self.day = DAY // step
        limits = scenario.rules.limits
        self.period = limits.regime3_period // step
        # POWER-3's / SCI-3's UTC days and POWER-4's 4-week blocks need not start at t0
        # (rules.HorizonStart): t0 lies this many cells into its day and its block.
        start = scenario.rules.start
        if start.day_offset_s % step or start.regime3_block_offset_s % step:
            raise ValueError(f'the horizon start clocks (day offset {start.day_offset_s} s, '
                             f'4-week block offset {start.regime3_block_offset_s} s) must lie '
                             f'on the {step} s grid')
        self.day_offset = (start.day_offset_s % DAY) // step
        self.period_offset = (start.regime3_block_offset_s % limits.regime3_period) // step
        # The clock of a scenario with history starts where the planned horizon does.
        self.plan_cell = -(-int(scenario.plan_start_s) // step)
        blocks = scenario.blocks
        self.n_blocks = len(blocks)
        regimes = scenario.regimes
        self.target_index = np.array([regimes.index[b.target] for b in blocks])
        for b in blocks:
            for i in b.images:
                if i.offset % step or i.duration % step:
                    raise ValueError(f'block {b.block_id}: images must lie on the {step} s grid')
        self.first = np.array([b.first_image_offset // step for b in blocks])
        self.end = np.array([b.duration // step for b in blocks])
        if int((self.end - self.first).max()) + self.tail >= limits.regime2_per_day // step:
            raise ValueError('a block span longer than 8 h breaks the mask\'s day-split shortcut')
        self.kind = [b.kind for b in blocks]
        self.is_sci4 = np.array([k == CALIBRATION_TARGET for k in self.kind])
        self.earth_block = next(n for n, k in enumerate(self.kind) if k == EARTH_KIND)
        self.cal_block = next(n for n, k in enumerate(self.kind) if k == CALIBRATION_SEQUENCE)
        self.is_earth_target = np.array([b.target == EARTH for b in blocks])
        self.is_required = self.is_sci4.copy()
        self.is_required[[self.earth_block, self.cal_block]] = True

        pad = int(self.end.max()) + self.tail + 2
        self.pad = pad
        regime = regimes.regime
        n_t = regime.shape[0]
        self.cum = {}
        for k in (1, 2, 3):
            c = np.zeros((n_t, self.n_cells + pad + 1), dtype=np.uint16)
            np.cumsum(regime == k, axis=1, dtype=np.uint16, out=c[:, 1:self.n_cells + 1])
            c[:, self.n_cells + 1:] = c[:, self.n_cells:self.n_cells + 1]
            self.cum[k] = c
        self._static(scenario)

    def day_of(self, cell):
        """Return the UTC day (POWER-3, SCI-3) of cell(s), counted from t0's day (day 0)."""
        return (cell + self.day_offset) // self.day

    def day_start(self, day):
        """Return the first cell of a day (negative for a first day that began before t0)."""
        return day * self.day - self.day_offset

    def period_of(self, cell):
        """Return the POWER-4 4-week block of cell(s), counted from t0's block (block 0)."""
        return (cell + self.period_offset) // self.period

    def period_start(self, k):
        return k * self.period - self.period_offset

    @property
    def n_day_slots(self) -> int:
        """Enough per-day entries for every day the horizon touches, and one more."""
        return (self.n_cells + self.day_offset) // self.day + 2

    def _static(self, scenario: Scenario) -> None:
        """Fill the static tables per (start cell, block).

        POWER-1, INST-2, INST-8, POWER-6, SCI-3 shape, POWER-2 flags.
        """
        n, step = self.n_cells, self.step
        total = n + self.pad + 1
        blackout = np.zeros(total - 1, dtype=bool)
        guard = np.zeros(total - 1, dtype=bool)
        g = scenario.rules.limits.blackout_guard // step
        self.blackouts = sorted(scenario.blackouts.windows, key=lambda w: w.start)
        for w in self.blackouts:
            s, e = w.start // step, -(-w.end // step)
            blackout[s:e] = True
            if not is_unplanned_blackout(w.reason):     # a safe mode: its recovery only
                guard[max(0, s - g):s] = True
            guard[e:e + g] = True
        self._guard_cells = guard
        cum_blackout = np.zeros(total, dtype=np.int32)
        np.cumsum(blackout, out=cum_blackout[1:])
        starts = np.arange(n)
        self.static_ok = np.zeros((n, self.n_blocks), dtype=bool)
        self.all_r1 = np.zeros((n, self.n_blocks), dtype=bool)
        self.last_r1 = np.zeros((n, self.n_blocks), dtype=bool)

        def at(cum, offset):
            # cum[start + offset] for every start cell, as a view: the pad past the horizon
            # holds every block's span and tail, so no index runs off the end (a gather of
            # 86,400 cells per image was most of a month's table time).
            return cum[offset:offset + n]

        per_target = {}
        for b, block in enumerate(scenario.blocks):
            t = self.target_index[b]
            if t not in per_target:
                per_target[t] = (
                    (self.cum[1][t].astype(np.int32) + self.cum[2][t] + self.cum[3][t]) & 0xFFFF,
                    self.cum[1][t].astype(np.int32), self._guard_outside_r1(t))
            cum_open, cum1, bad = per_target[t]
            ok = starts + self.end[b] <= n                              # INST-2
            all_r1 = np.ones(n, dtype=bool)
            last_r1 = np.ones(n, dtype=bool)
            for channel in CHANNELS:
                images = block.images_on(channel)
                for k, image in enumerate(images):
                    a, e = image.offset // step, (image.offset + image.duration) // step
                    length = image.duration // step
                    ok &= ((at(cum_open, e) - at(cum_open, a)) & 0xFFFF) == length   # POWER-1
                    ok &= at(cum_blackout, e) == at(cum_blackout, a)                # INST-8
                    r1 = ((at(cum1, e) - at(cum1, a)) & 0xFFFF) > 0
                    all_r1 &= r1
                    if k == len(images) - 1:
                        last_r1 &= r1
            # POWER-6: the pointing span inside a guard window must be Regime 1 throughout.
            ok &= at(bad, self.end[b] + self.tail) == at(bad, self.first[b])
            if self.kind[b] == EARTH_KIND:
                # SCI-3: the daily sequence must lie wholly inside one UTC day block.
                ok &= (self.day_of(starts + self.first[b])
                       == self.day_of(starts + self.end[b] - 1))
            self.static_ok[:, b] = ok
            self.all_r1[:, b] = all_r1
            self.last_r1[:, b] = last_r1
        self.any_static = self.static_ok.any(axis=1)
        # Next cell (>= c) at which some block is statically possible, for fast-forwarding.
        nxt = np.full(n + 1, n, dtype=np.int64)
        idx = np.flatnonzero(self.any_static)
        nxt[idx] = idx
        self.next_opportunity = np.minimum.accumulate(nxt[::-1])[::-1]

    def _guard_outside_r1(self, target: int) -> np.ndarray:
        """Cumulative cells of ``target`` outside Regime 1 inside blackout guard windows.

        Past the horizon counts as outside (POWER-6's static tables).
        """
        n = self.n_cells
        row = np.ones(len(self._guard_cells), dtype=bool)
        row[:n] = self.scenario.regimes.regime[target] != 1
        bad = np.zeros(len(row) + 1, dtype=np.int32)
        np.cumsum(self._guard_cells & row, out=bad[1:])
        return bad

    def hold_ends(self) -> np.ndarray:
        """Return, per cell x in [0, n_cells], the first cell >= x at which a hold surely ends.

        A channel idle after a star image holds the star (the paper's reading) until its next
        event; one surely comes where the Earth sequence is statically possible (Regime 1,
        any budget allows it), where a blackout starts, or at the horizon's end.
        """
        if getattr(self, '_hold_ends', None) is None:
            n = self.n_cells
            ends = np.full(n + 1, n, dtype=np.int64)
            earth = np.flatnonzero(self.static_ok[:, self.earth_block])
            ends[earth] = earth
            for w in self.blackouts:
                s = w.start // self.step
                if 0 <= s < n:
                    ends[s] = s
            self._hold_ends = np.minimum.accumulate(ends[::-1])[::-1]
        return self._hold_ends

    def held_span_end(self, start_cell, blocks=None) -> np.ndarray:
        """Return the end cell of each block's pointing span when started at ``start_cell``.

        The 600 s tail, or on to where the hold surely ends (`hold_ends`) when later: the
        paper's reading. An Earth-pointed block holds Earth, which costs nothing: its tail.
        """
        end = self.end if blocks is None else self.end[blocks]
        earth = self.is_earth_target if blocks is None else self.is_earth_target[blocks]
        stop = start_cell + end
        ends = self.hold_ends()[np.minimum(stop, self.n_cells)]
        return np.where(earth, stop + self.tail, np.maximum(stop + self.tail, ends))

    def held_static_ok(self) -> np.ndarray:
        """Return ``static_ok`` with POWER-6 also judged on the held span (`held_span_end`).

        The pointing held inside a blackout's 8 h guard window must be Regime 1 too.
        """
        if getattr(self, '_held_static_ok', None) is None:
            n, total = self.n_cells, self.n_cells + self.pad + 1
            starts = np.arange(n)
            out = self.static_ok.copy()
            for b in np.flatnonzero(~self.is_earth_target):
                bad = self._guard_outside_r1(self.target_index[b])
                a = np.minimum(starts + self.end[b] + self.tail, total - 1)
                e = np.minimum(self.held_span_end(starts, b), total - 1)
                out[:, b] &= bad[e] == bad[a]
            self._held_static_ok = out
        return self._held_static_ok

    def span_regime_starts(self, b: int) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return block ``b``'s static starts by the worst regime of its span.

        Three boolean arrays over start cells: statically possible with the span (first image
        to end) in Regime 1 throughout, at most Regime 2, and any. A span in Regime 2 takes
        POWER-3's daily budget, one in Regime 3 POWER-4's 4-week budget: the budgets bound how
        many distinct stars a schedule holds.
        """
        n2, n3 = self.span_cells_in(b, 2), self.span_cells_in(b, 3)
        ok = self.static_ok[:, b]
        return ok & (n2 == 0) & (n3 == 0), ok & (n3 == 0), ok

    def span_cells_in(self, b: int, k: int) -> np.ndarray:
        """Return, per start cell, how many cells of block ``b``'s span lie in Regime ``k``."""
        target = self.target_index[b]
        starts = np.arange(self.n_cells)
        a, e = starts + self.first[b], starts + self.end[b]
        return (self.cum[k][target][e].astype(np.int32) - self.cum[k][target][a]) & 0xFFFF

    def regime3_rationed(self, slack_s: float) -> np.ndarray:
        """Return the (start cell, block) starts left when Regime 3 is rationed.

        POWER-4 allows 12 h of Regime-3 imaging per 4-week block, enough for a dozen of the
        stars that can only be had in Regime 3, if nothing else spends it. A star with a
        static start whose span stays out of Regime 3 keeps only such starts; a star without
        one keeps the starts whose span holds at most ``slack`` cells of Regime 3 more than its
        cheapest, ``slack_s`` seconds in cells (rounded down). Other blocks keep every start.
        A policy choice, not a constraint: the validator does not check it.
        """
        slack = int(round(float(slack_s))) // self.step
        out = self.static_ok.copy()
        for b in np.flatnonzero(np.array(self.kind) == STAR):
            ok = self.static_ok[:, b]
            if not ok.any():
                continue
            n3 = self.span_cells_in(b, 3)
            outside = ok & (n3 == 0)
            out[:, b] = outside if outside.any() else ok & (n3 <= n3[ok].min() + slack)
        return out


class ScheduleBuilder:
    """The chronological planning state: clock, executed blocks, power bookkeeping."""

    def __init__(self, scenario: Scenario, tables: Optional[MaskTables] = None,
                 kept: Optional[KeptPlan] = None, hold_to_next_event: bool = False):
        self.scenario = scenario
        self.tables = tables or MaskTables(scenario)
        self.kept = kept
        # The paper's reading of the held pointing in the mask too (module docstring).
        self.hold_to_next_event = bool(hold_to_next_event)
        limits = scenario.rules.limits
        step = scenario.step
        self.r2_max = limits.regime2_per_day // step
        self.r3_max = limits.regime3_per_period // step
        self.chain_max = limits.power_negative_max // step
        self.recovery = limits.recovery_min // step
        self.reset()

    # ----------------------------------------------------------------- state
    def reset(self) -> None:
        t = self.tables
        self.cell = 0
        self.placements: List[Placement] = []
        self.executed = np.zeros(t.n_blocks, dtype=np.int64)
        start = self.scenario.rules.start
        self.used2 = np.zeros(t.n_day_slots, dtype=np.int64)
        self.used3 = np.zeros((t.n_cells + t.period_offset) // t.period + 2, dtype=np.int64)
        # What t0's day and 4-week block already used before t0 (the largest of either
        # channel and reading: the mask's one span serves both), in cells, rounded up.
        self.used2[0] = -(-start.regime2_used_most() // t.step)
        self.used3[0] = -(-start.regime3_used_most() // t.step)
        self.chain_start: Optional[int] = None     # first image cell of an open POWER-2 chain
        self.run_start = 0                         # Regime-1 pointing since (Earth from t0)
        # Where the mask keeps the mission reading (a replan, a rolled week: `_held` below),
        # POWER-5 still takes the paper's: a non-Regime-1 event's span lasts until the next
        # event, so Regime-1 time starts again only at the next event's start, not in the
        # idle time after it (the validator's paper reading, whole event spans). True while
        # such an event is the last one.
        self.r1_pending = False
        # The same for POWER-3/4/6 (the paper's held pointing): the last block's target and
        # the cell its charged span ends; the idle after it until the next event is charged
        # to it when that event comes (`_settle_paper_hold`).
        self.paper_hold: Optional[Tuple[int, int]] = None
        self.paper_checked_until = 0        # where the mask judged that hold to end at most
        self.last_qual_end = self.recovery         # see _power5_ok: a virtual stretch before t0
        self.next_blackout = 0
        self.pointing_end = 0                      # end of the last block's pointing span
        # hold_to_next_event: the star the channels hold since the last block (its regime
        # row, None: Earth or a blackout since), where its tail ends, and the cell up to which
        # its held pointing is charged.
        self.hold_row: Optional[int] = None
        self.hold_tail_end = 0
        self.charged_until = 0
        # Not in a replan: there the mask keeps the mission reading. Measured on the readiness
        # test's repair (shipped one-month policy): with the held pointing every rollout broke
        # SCI-5, the freed maneuver time filled with Earth imaging before a kept calibration.
        # With a history too (its blocks were placed by a mask of the mission reading).
        self._held = (self.hold_to_next_event and self.kept is None
                      and not self.scenario.history and t.plan_cell == 0)
        self._paper_holds = (not self._held and (self.kept is not None
                                                  or bool(self.scenario.history)
                                                  or t.plan_cell > 0))
        self.last_r1_image_end = 0                 # for the observation's recovery metric
        # SCI-5: cumulative Earth imaging per channel since the last calibration sequence.
        # At t0 it is what the mission's history carried (rules.HorizonStart).
        self.earth_closed = {c: int(start.earth_since_calibration(c)) for c in CHANNELS}
        self.earth_open: Dict[str, Optional[int]] = {c: None for c in CHANNELS}
        self.earth_days = {0} if start.earth_sequence_today else set()
        self.earth_starts: List[int] = []           # storm campaigns: where each one started
        self.cal_count = 0
        self._pins_from(self.kept)
        self._process_blackouts()
        self._run_history()

    def _run_history(self) -> None:
        """Execute the scenario's history and move the clock to the planned horizon's start.

        The history is what the spacecraft did: each block runs at its executed start
        whatever the mask says now (a mask stricter than the validator may refuse what
        was executed), and its bookkeeping counts for everything after it.
        """
        t = self.tables
        for b, start in sorted(self.scenario.history, key=lambda p: p[1]):
            cell = int(start) // t.step
            if start % t.step or not 0 <= b < t.n_blocks or cell < self.cell:
                raise ValueError(f'history block {b} at {start} s is not a block on the '
                                 f'{t.step} s grid of this scenario after the one before it')
            self._move_to(cell)
            self._apply(int(b))
        self._move_to(max(self.cell, t.plan_cell))

    def _move_to(self, cell: int) -> None:
        if cell > self.cell:
            self.cell = cell
            self._process_blackouts()
            self._extend_hold(self.cell)

    def keep(self, kept: Optional[KeptPlan]) -> None:
        """Start over with ``kept``'s blocks pinned at their approved starts (None: none)."""
        self.kept = kept
        self.reset()

    def _pins_from(self, kept: Optional[KeptPlan]) -> None:
        t = self.tables
        # A replan's copies of the history blocks are the history (executed in `reset`).
        history = set(self.scenario.history)
        pins = sorted((p for p in (kept.pins if kept else ()) if tuple(p) not in history),
                      key=lambda p: p[1])
        self.kept_pins = pins
        for b, start in pins:
            if start % t.step or not 0 <= b < t.n_blocks:
                raise ValueError(f'kept block {b} at {start} s is not a block on the '
                                 f'{t.step} s grid of this scenario')
        self.freeze_cell = max(-(-int(kept.freeze_s) // t.step), t.plan_cell) if kept else 0
        self.now_cell = max(-(-max(0, int(kept.now_s)) // t.step), t.plan_cell) if kept else 0
        self.dropped: List[DroppedBlock] = []
        self.frozen_dropped = False
        # The required sequences dropped from the frozen window: with the operator's consent
        # the only blocks that may start there again (`mask`).
        self.frozen_dropped_blocks = np.zeros(t.n_blocks, dtype=bool)
        # Kept blocks the new blackouts rule out wherever the clock gets to are dropped now,
        # not when it reaches them: a day whose kept Earth sequence is gone must know it
        # from its start (required_due), while there is still room for another.
        possible = []
        for b, start in pins:
            cell = start // t.step
            if cell < t.plan_cell:
                # Before the planned horizon only the executed history ran.
                self.dropped.append(DroppedBlock(b, start, True, 'it lies before the planned '
                                                 'horizon, where the executed history is'))
                continue
            if cell < t.n_cells and t.static_ok[cell, b]:
                possible.append((b, start))
                continue
            frozen = cell < self.freeze_cell
            self.dropped.append(DroppedBlock(b, start, frozen, self._why_static(b, cell)))
            self.frozen_dropped |= frozen
            self.frozen_dropped_blocks[b] |= frozen
        self.pin_cells = np.array([s // t.step for _, s in possible], dtype=np.int64)
        self.pin_blocks = np.array([b for b, _ in possible], dtype=np.int64)
        self.next_pin = 0                       # index of the next pin not yet passed
        # The pointing spans of the kept blocks with non-Regime-1 time: POWER-5's look-ahead
        # (`_power5_ok`) must know that a new 8 h stretch cannot start across one of them.
        a = self.pin_cells + t.first[self.pin_blocks]
        b = self.pin_cells + t.end[self.pin_blocks] + t.tail
        rows = t.target_index[self.pin_blocks]
        non_r1 = (_diff(t.cum[1], rows, a, b) < (b - a)) if len(a) else np.zeros(0, bool)
        self.pin_non_r1 = non_r1
        self.pin_span = (a, b)
        self.pin_rows = rows

    # ------------------------------------------------------------ kept blocks
    def _next_pin_cell(self) -> int:
        return (int(self.pin_cells[self.next_pin]) if self.next_pin < len(self.pin_cells)
                else self.tables.n_cells + self.tables.pad)

    def due_pin(self) -> Optional[int]:
        """Return the kept block to execute now, if one starts at this cell and may run.

        Kept blocks the clock has passed, or that the mask forbids at their start, are
        dropped (``self.dropped`` says why), so a planner calls this at every decision.
        """
        while self.next_pin < len(self.pin_cells):
            cell, b = int(self.pin_cells[self.next_pin]), int(self.pin_blocks[self.next_pin])
            if cell > self.cell:
                return None
            if cell == self.cell:
                if not self._base_mask()[b]:
                    reason = self._why_masked(b)
                elif (b == self.tables.cal_block and min(self.earth_imaging(
                        self.time + self.scenario.blocks[b].first_image_offset).values())
                      < self.scenario.rules.limits.earth_cal_min):
                    reason = 'SCI-5: it would now follow less than 21 h of Earth imaging'
                else:
                    return b
            else:
                reason = 'an earlier block now runs into its start'
            self._drop(b, cell, reason)
        return None

    def yield_pins(self, until_cell: int, reason: str, frozen_ok: bool = False) -> bool:
        """Drop the kept blocks starting before ``until_cell``.

        To make room for a required sequence. Refused (False, nothing dropped) when one of them is
        itself a required sequence, or is frozen (unless ``frozen_ok``: the operator consented
        to change the frozen window, for a required sequence it lost).
        """
        k = self.next_pin
        while k < len(self.pin_cells) and self.pin_cells[k] < until_cell:
            if ((self.pin_cells[k] < self.freeze_cell and not frozen_ok)
                    or self.tables.is_required[self.pin_blocks[k]]):
                return False
            k += 1
        while self.next_pin < k:
            self.drop_pin(reason)
        return True

    def required_due(self, mask: np.ndarray) -> List[int]:
        """Return the required sequences due now that ``mask`` allows and no kept block will serve.

        The calibration (SCI-5: 21 h of Earth imaging, no kept one before 24 h), the day's Earth
        sequence (SCI-3: none done or kept today, or a storm campaign's slot that has none
        done or kept: rules.Campaign), a SCI-4 target not done nor kept.
        """
        t = self.tables
        c = self.cell
        limits = self.scenario.rules.limits
        ahead_cells = self.pin_cells[self.next_pin:]
        ahead_blocks = self.pin_blocks[self.next_pin:]
        due: List[int] = []
        if mask[t.cal_block]:
            imaging = self.earth_imaging()
            if min(imaging.values()) >= limits.earth_cal_min:
                slack = (limits.earth_cal_max - max(imaging.values())
                         - self.scenario.blocks[t.cal_block].first_image_offset) // t.step
                if not np.any((ahead_blocks == t.cal_block) & (ahead_cells <= c + slack)):
                    due.append(t.cal_block)
        e = t.earth_block
        day = t.day_of(c)
        if (mask[e] and day not in self.earth_days
                and not np.any((ahead_blocks == e) & (t.day_of(ahead_cells + t.first[e])
                                                      == day))):
            due.append(e)
        elif mask[e] and self.campaign_slot_open(c, ahead_cells[ahead_blocks == e]):
            due.append(e)
        for b in np.flatnonzero(t.is_sci4 & mask):
            if self.executed[b] == 0 and not np.any(ahead_blocks == b):
                due.append(int(b))
        return due

    def campaign_slot_open(self, cell: int, kept_earth_cells: np.ndarray) -> bool:
        """Whether ``cell`` lies in a storm campaign slot no Earth sequence starts in yet."""
        campaigns = self.scenario.rules.campaigns
        if not campaigns:
            return False
        s = int(cell) * self.tables.step
        for campaign in campaigns:
            if not campaign.start_s <= s < campaign.end_s:
                continue
            a = campaign.start_s + (s - campaign.start_s) // campaign.every_s * campaign.every_s
            b = min(a + campaign.every_s, campaign.end_s)
            starts = list(self.earth_starts) + [int(k) * self.tables.step
                                                for k in kept_earth_cells]
            return not any(a <= x < b for x in starts)
        return False

    def make_room(self, candidates: Sequence[int], before_cell: Optional[int] = None
                  ) -> Optional[int]:
        """Return the first of ``candidates`` that only kept stars are in the way of.

        ``candidates`` are required sequences due now. Those stars are dropped and the sequence
        returned, to run now. Never drops another required sequence, nor a frozen block but
        with the operator's consent for a required sequence the frozen window lost (a safe mode
        that removed the day's Earth sequence: frozen stars after mission time make room for
        it there); None when none can run.
        """
        t = self.tables
        for r in candidates:
            end = self.cell + int(t.end[r])
            if before_cell is not None and end > before_cell:
                continue
            frozen_ok = bool(self.kept is not None and self.kept.change_frozen
                             and self.frozen_dropped_blocks[r] and self.cell >= self.now_cell)
            if not self._base_mask()[r]:
                continue                        # no room would make it allowed here
            if (self.yield_pins(end, f'makes room for {self.scenario.blocks[r].block_id}',
                                frozen_ok) and self.mask()[r]):
                return int(r)
        return None

    def paper_mask(self) -> np.ndarray:
        """Return the paper's dynamic mask now, without the kept blocks' restrictions."""
        return self._base_mask()

    def drop_pin(self, reason: str) -> None:
        """Give up the kept block due now (a planner's own check refused it)."""
        self._drop(int(self.pin_blocks[self.next_pin]), int(self.pin_cells[self.next_pin]),
                   reason)

    def _drop(self, b: int, cell: int, reason: str) -> None:
        frozen = cell < self.freeze_cell
        self.dropped.append(DroppedBlock(b, cell * self.tables.step, frozen, reason))
        self.frozen_dropped |= frozen
        self.frozen_dropped_blocks[b] |= frozen
        self.next_pin += 1

    def _why_static(self, b: int, cell: int) -> str:
        """Why the static tables rule block b out at ``cell``."""
        t = self.tables
        if cell >= t.n_cells:
            return 'outside the horizon'
        guard = self.scenario.rules.limits.blackout_guard
        start = (cell + t.first[b]) * t.step
        end = (cell + t.end[b] + t.tail) * t.step
        inside = [w for w in t.blackouts if w.start < end and w.end > start]
        near = [w for w in t.blackouts if w.end > start - guard and w.start < end + (
            0 if is_unplanned_blackout(w.reason) else guard)]
        if inside or near:
            w = (inside or near)[0]
            where = 'overlaps it' if inside else f'has its {guard / 3600:g} h guard window over it'
            return (f'blackout {w.window_id or "(no id)"} ({w.reason}, {w.start} s + '
                    f'{w.duration} s) now {where}')
        return 'no longer possible at its start (power regime or horizon)'

    def _why_masked(self, b: int) -> str:
        t = self.tables
        if not t.static_ok[self.cell, b]:
            return self._why_static(b, self.cell)
        if t.is_sci4[b] and self.executed[b] > 0:
            return 'its SCI-4 target is already done'
        return 'the power budget left by the blocks before it no longer allows it'

    @property
    def time(self) -> int:
        return self.cell * self.tables.step

    @property
    def done(self) -> bool:
        return self.cell >= self.tables.n_cells

    def _process_blackouts(self) -> None:
        """Apply every blackout that has started by now: it is an Earth-pointed event."""
        t = self.tables
        while (self.next_blackout < len(t.blackouts)
               and t.blackouts[self.next_blackout].start < self.time):
            w = t.blackouts[self.next_blackout]
            self._extend_hold(w.start // t.step)        # a blackout ends the hold
            self.hold_row = None
            self.chain_start = None                     # a Regime-1 event (POWER-2)
            self._settle_paper_hold(w.start // t.step)   # a blackout ends the hold
            if self.r1_pending:                         # POWER-5: Regime 1 from its start
                self.run_start = max(self.run_start, w.start // t.step)
                self.r1_pending = False
            for c in CHANNELS:
                self._close_earth(c, w.start)
            self.next_blackout += 1

    def _close_earth(self, channel: str, at: int) -> None:
        if self.earth_open[channel] is not None:
            self.earth_closed[channel] += max(0, at - self.earth_open[channel])
            self.earth_open[channel] = None

    def earth_imaging(self, at: Optional[int] = None) -> Dict[str, int]:
        """Seconds of Earth imaging per channel since the last SCI-5 sequence, up to now.

        Or up to ``at`` s, with nothing executed in between.
        """
        at = self.time if at is None else at
        return {c: self.earth_closed[c] + (max(0, at - self.earth_open[c])
                                           if self.earth_open[c] is not None else 0)
                for c in CHANNELS}

    # ------------------------------------------------------------------ mask
    def mask(self) -> np.ndarray:
        """Blocks a planner may start now (the do-nothing action is always allowed).

        With kept blocks: nothing new may run into the next kept block's start, and before
        the freeze nothing new starts at all; with the operator's consent
        (``KeptPlan.change_frozen``) a required sequence dropped from the frozen window may
        start again there, after mission time.
        A kept block due now is executed through `due_pin`, not chosen from the mask.
        """
        ok = self._base_mask()
        t = self.tables
        if self._paper_holds and self.cell < t.n_cells:
            ok &= t.held_static_ok()[self.cell]     # POWER-6 on the paper's held span
        if self.kept is None:
            return ok
        ok = ok & (self.cell + t.end <= self._next_pin_cell())
        if self.cell < self.freeze_cell:
            ok &= (self.frozen_dropped_blocks & t.is_required
                   & bool(self.kept.change_frozen) & (self.cell >= self.now_cell))
        return ok

    def _base_mask(self) -> np.ndarray:
        """Return the paper's dynamic mask at the current cell."""
        t = self.tables
        c = self.cell
        if c >= t.n_cells:
            return np.zeros(t.n_blocks, dtype=bool)
        held = self._held
        ok = (t.held_static_ok() if held else t.static_ok)[c].copy()
        ok &= ~(t.is_sci4 & (self.executed > 0))                        # SCI-4: exactly once
        rows = t.target_index
        span_s = c + t.first
        span_e = t.held_span_end(c) if held else c + t.end + t.tail
        paper = self._paper_holds
        if paper:
            # The paper's reading holds the block's target until the next event: a kept
            # block's first image, at the latest where the hold surely ends.
            span_e = self._paper_span_end(c)
        # POWER-3 and POWER-4: the part of the span in the current day / 4-week block, and
        # with hold_to_next_event what the held star's charge changes by when the block's
        # first image ends the hold (`_hold_change`).
        day, period = t.day_of(c), t.period_of(c)
        day_end = t.day_start(day + 1)
        period_end = t.period_start(period + 1)
        hold = self._hold_change(span_s, day_end, period_end) if held else None
        # A block that adds nothing to a budget is not refused by it (an idle hold charged
        # as it passed may have overspent one; Earth must still be able to end the hold).
        a = np.minimum(span_s, day_end)
        b = np.minimum(span_e, day_end)
        add = _diff(t.cum[2], rows, a, b)
        more = add + (hold[0] if hold else 0)
        # The kept blocks ahead in this day and 4-week block will spend their share too,
        # and (paper) the last block's hold until this block's first image.
        ahead2, ahead3 = self._pins_ahead_charge(day_end, period_end)
        settle2, settle3 = (self._paper_hold_charge(span_s, t.day_start(day), day_end,
                                                    t.period_start(period), period_end)
                            if paper else (0, 0))
        ok &= (add == 0) | (self.used2[day] + more + ahead2 + settle2 <= self.r2_max)
        a = np.minimum(span_s, period_end)
        b = np.minimum(span_e, period_end)
        add = _diff(t.cum[3], rows, a, b)
        more = add + (hold[1] if hold else 0)
        ok &= (add == 0) | (self.used3[period] + more + ahead3 + settle3 <= self.r3_max)
        if hold:
            ok &= hold[2]                              # POWER-6 on the held star's extension
            span_s = np.where(hold[3], self.charged_until, span_s)
        # POWER-5: non-Regime-1 pointing only while a new 8 h stretch can still start in time.
        non_r1 = _diff(t.cum[1], rows, span_s, span_e) < (span_e - span_s)
        if hold:
            non_r1 |= hold[3]
        ok &= ~non_r1 | self._power5_ok(span_s, span_e)
        # POWER-2: a chain of events with no Regime-1 time spans at most 8 h.
        chain = np.full(t.n_blocks, self.chain_start) if self.chain_start is not None else span_s
        ok &= t.all_r1[c] | (c + t.end - chain <= self.chain_max)
        return ok

    def _power5_ok(self, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
        """Non-Regime-1 pointing over [x1, x2) keeps every 24 h window's 8 h stretch possible.

        Qualifying stretches (>= 8 h of Regime 1) ending at E and then starting at r2
        cover every window between them iff r2 <= E + 8 h; near the horizon end the
        last stretch suffices once E >= t_f - 16 h. x1 >= the end of the last span.
        """
        t = self.tables
        run = (x1 - self.run_start) if not self.r1_pending else np.zeros_like(x1)
        current = np.where(run >= self.recovery, x1, self.last_qual_end)
        r2 = self._next_stretch_start(np.asarray(x2))
        in_time = (r2 <= current + self.recovery) & (r2 + self.recovery <= t.n_cells)
        return in_time | (current >= t.n_cells - 2 * self.recovery)

    def _paper_span_end(self, c: int) -> np.ndarray:
        """Per block started at ``c``: where the paper's held pointing surely ends.

        The held span of the tables (an Earth sequence can start, a blackout, the horizon's
        end), but no later than the next kept block's first image, and never before the
        600 s tail.
        """
        t = self.tables
        end = t.held_span_end(c)
        k = self._first_pin_after(c)
        if k < len(self.pin_cells):
            end = np.minimum(end, np.maximum(c + t.end + t.tail, self.pin_span[0][k]))
        return end

    def _paper_hold_charge(self, first: np.ndarray, day_start: int, day_end: int,
                           period_start: int, period_end: int) -> Tuple[np.ndarray, np.ndarray]:
        """Return the charge of the last block's hold until each block's first image.

        Its Regime-2 cells in this day and Regime-3 cells in this 4-week block, up to
        ``first``: charged when that block starts.
        """
        if self.paper_hold is None:
            return 0, 0
        row, since = self.paper_hold
        t = self.tables
        rows = np.full(len(first), row)
        out = []
        for cum, lo, hi in ((t.cum[2], day_start, day_end), (t.cum[3], period_start,
                                                              period_end)):
            a = np.full(len(first), max(since, lo))
            b = np.maximum(np.minimum(first, hi), a)
            out.append(_diff(cum, rows, a, b))
        return out[0], out[1]

    def _settle_paper_hold(self, first: int) -> None:
        """Charge the last block's hold up to cell ``first``, where the next event begins."""
        if self.paper_hold is None:
            return
        row, since = self.paper_hold
        if first > since:
            self._charge(row, since, first)
        self.paper_hold = None

    def _first_pin_after(self, cell: int) -> int:
        """Index of the first kept block starting after ``cell`` (not the one due now)."""
        k = self.next_pin
        while k < len(self.pin_cells) and self.pin_cells[k] <= cell:
            k += 1
        return k

    def _pins_ahead_charge(self, day_end: int, period_end: int) -> Tuple[int, int]:
        """Return the budgets the kept blocks ahead spend (POWER-3, POWER-4).

        Their Regime-2 cells before ``day_end`` and Regime-3 cells before ``period_end``: a
        new block must leave them their share.
        """
        k = self._first_pin_after(self.cell)
        if k >= len(self.pin_cells):
            return 0, 0
        a, b = self.pin_span[0][k:], self.pin_span[1][k:]
        rows = self.pin_rows[k:]
        out = []
        for cum, end in ((self.tables.cum[2], day_end), (self.tables.cum[3], period_end)):
            sel = a < end
            out.append(int(_diff(cum, rows[sel], a[sel], np.minimum(b[sel], end)).sum())
                       if sel.any() else 0)
        return out[0], out[1]

    def _next_stretch_start(self, x2: np.ndarray) -> np.ndarray:
        """Return the earliest cell at which a Regime-1 stretch of 8 h can start after ``x2``.

        ``x2`` itself, but for the kept blocks ahead: one with non-Regime-1 pointing that
        starts before the stretch could end pushes the stretch past its span (a repair keeps
        them, so a new block before them must leave room for the recovery after them).
        """
        k = self._first_pin_after(self.cell)
        if k >= len(self.pin_cells) or not self.pin_non_r1[k:].any():
            return x2
        r2 = np.array(x2, dtype=np.int64, copy=True)
        a, b = self.pin_span
        for n in np.flatnonzero(self.pin_non_r1[k:]) + k:
            if a[n] >= int(r2.max()) + self.recovery:
                break
            hit = (b[n] > r2) & (a[n] < r2 + self.recovery)
            r2 = np.where(hit, np.maximum(r2, b[n]), r2)
        return r2

    # --------------------------------------------------------------- actions
    def execute(self, b: int) -> Placement:
        """Run block b now; the clock moves to the block's end."""
        c = self.cell
        pinned = (self.next_pin < len(self.pin_cells) and self.pin_cells[self.next_pin] == c
                  and self.pin_blocks[self.next_pin] == b)
        if not (self._base_mask()[b] if pinned else self.mask()[b]):
            raise ValueError(f'block {self.scenario.blocks[b].block_id} is masked at '
                             f't = {self.time} s')
        if pinned:
            self.next_pin += 1
        return self._apply(b)

    def _apply(self, b: int) -> Placement:
        """Run block b now (the mask's verdict already taken), with all its bookkeeping."""
        t = self.tables
        c = self.cell
        block = self.scenario.blocks[b]
        row = t.target_index[b]
        span_s = c + t.first[b]
        if self._held:
            self._settle_hold(span_s)
            span_e = int(t.held_span_end(c, b))
        else:
            span_e = c + t.end[b] + t.tail
        self._charge(row, span_s, span_e)
        r1 = int(_diff(t.cum[1], np.array([row]), np.array([span_s]), np.array([span_e]))[0])
        self._settle_paper_hold(span_s)
        if self.r1_pending and span_s > self.run_start:     # the paper's POWER-5 (above)
            self.run_start = span_s
        self.r1_pending = False
        if r1 < span_e - span_s:                                            # POWER-5 state
            if span_s - self.run_start >= self.recovery:
                self.last_qual_end = span_s
            self.run_start = span_e
            self.r1_pending = self._paper_holds
        if not t.all_r1[c, b]:                                              # POWER-2 state
            if self.chain_start is None:
                self.chain_start = span_s
            if t.last_r1[c, b]:
                self.chain_start = None
        else:
            self.chain_start = None
            self.last_r1_image_end = (c + t.end[b]) * t.step
        start = int(c) * t.step
        for channel in CHANNELS:
            images = block.images_on(channel)
            self._close_earth(channel, start + images[0].offset)
            if block.target == EARTH:
                self.earth_open[channel] = start + images[-1].offset + images[-1].duration
                # The sequence's own images count from their start (s_i to s_c(i)).
                self.earth_closed[channel] += (images[-1].offset + images[-1].duration
                                               - images[0].offset)
        if block.kind == CALIBRATION_SEQUENCE:
            # SCI-5 counts from the event after the sequence: nothing of it is carried.
            self.earth_closed = {ch: 0 for ch in CHANNELS}
            self.earth_open = {ch: None for ch in CHANNELS}
            self.cal_count += 1
        if block.kind == EARTH_KIND:
            self.earth_days.add(int(t.day_of(c + t.first[b])))
            self.earth_starts.append(int(start))
        self.executed[b] += 1
        placement = Placement(int(b), int(start))
        self.placements.append(placement)
        self.pointing_end = span_e
        if self._paper_holds and block.target != EARTH:
            self.paper_hold = (int(row), int(span_e))
            self.paper_checked_until = int(self._paper_span_end(c)[b])
        if self._held:
            self.hold_row = None if block.target == EARTH else int(row)
            self.hold_tail_end = c + t.end[b] + t.tail
            self.charged_until = span_e
        self.cell = c + t.end[b]
        self._process_blackouts()
        return placement

    # ------------------------------------------------------ the held pointing
    def _charge(self, row: int, a: int, e: int, sign: int = 1) -> None:
        """Add (or, with sign -1, take back) target ``row``'s Regime-2/3 cells in [a, e)."""
        t = self.tables
        for cum, used, size, off in ((t.cum[2], self.used2, t.day, t.day_offset),
                                     (t.cum[3], self.used3, t.period, t.period_offset)):
            k = (a + off) // size
            while k * size - off < e:
                x, y = max(a, k * size - off), min(e, (k + 1) * size - off)
                used[k] += sign * int(_diff(cum, np.array([row]), np.array([x]),
                                            np.array([y]))[0])
                k += 1

    def _hold_change(self, first: np.ndarray, day_end: int, period_end: int
                     ) -> Optional[Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
        """Return what starting each block now does to the held star's charge (paper reading).

        The hold ends at the block's first image (cells ``first``): before the charged span's
        end, the charge for the time cut off is handed back; after it, the time in between is
        charged too. Returns, per block, the Regime-2 cells in the current day and the
        Regime-3 cells in the current 4-week block the charge changes by, whether that
        extension keeps POWER-6 (Regime 1 inside a blackout's guard window), and whether it
        points outside Regime 1 (POWER-5); None when nothing changes (no star held, or the
        tail charged covers the hold to every block's first image).
        """
        if self.hold_row is None:
            return None
        t, cu, te = self.tables, self.charged_until, self.hold_tail_end
        rows = np.full(len(first), self.hold_row)
        upto = np.maximum(first, cu)                   # extension [cu, upto)
        cut = np.minimum(np.maximum(first, te), cu)    # hand-back [cut, cu)
        if (upto == cu).all() and (cut == cu).all():
            return None                                # the usual case: the tail covers it
        change = []
        for cum, end in ((t.cum[2], day_end), (t.cum[3], period_end)):
            ext = _diff(cum, rows, np.minimum(cu, end), np.minimum(upto, end))
            back = _diff(cum, rows, np.minimum(cut, end), min(cu, end))
            change.append(ext.astype(np.int64) - back)
        keeps6 = self._held_guard_cells(cu, upto) == 0
        off_r1 = _diff(t.cum[1], rows, np.full(len(first), cu), upto) < (upto - cu)
        return change[0], change[1], keeps6, off_r1

    def _held_guard_cells(self, a: int, upto: np.ndarray) -> np.ndarray:
        """Return, per block, the held star's cells outside Regime 1 in guard windows in [a, upto).

        Past the horizon counts as outside Regime 1, as in the static POWER-6 table.
        """
        t = self.tables
        hi = int(upto.max())
        if hi <= a:
            return np.zeros(len(upto), dtype=np.int64)
        n = t.n_cells
        bad = t._guard_cells[a:hi].copy()
        inside = min(hi, n) - a
        if inside > 0:
            bad[:inside] &= self.scenario.regimes.regime[self.hold_row, a:a + inside] != 1
        cum = np.concatenate(([0], np.cumsum(bad)))
        return cum[upto - a]

    def _settle_hold(self, first: int) -> None:
        """End the hold at an image at cell ``first``: charge up to it, or hand back past it."""
        if self.hold_row is None:
            return
        if first >= self.charged_until:
            self._extend_hold(first)
            return
        cut = max(first, self.hold_tail_end)
        if cut < self.charged_until:
            self._charge(self.hold_row, cut, self.charged_until, -1)
            if self.run_start == self.charged_until:        # POWER-5: Regime 1 from the cut
                self.run_start = cut
            self.charged_until = cut

    def _extend_hold(self, to: int) -> None:
        """Charge the held star's pointing up to cell ``to`` (idle past its charged span)."""
        if not self._held or self.hold_row is None or to <= self.charged_until:
            return
        t, row = self.tables, np.array([self.hold_row])
        a = self.charged_until
        self._charge(self.hold_row, a, to)
        if int(_diff(t.cum[1], row, np.array([a]), np.array([to]))[0]) < to - a:
            if a - self.run_start >= self.recovery:                  # POWER-5 state
                self.last_qual_end = a
            self.run_start = to
        self.charged_until = to

    def idle_holds_star(self) -> bool:
        """Whether waiting a cell now holds a star outside Regime 1 past what is charged for it.

        With ``hold_to_next_event``, or in a repair's mask (`_paper_holds`): the paper's
        reading counts that time (POWER-3..6) where the mask's span did not, so a planner
        should end the hold with a block instead.
        """
        t = self.tables
        if self._paper_holds and self.paper_hold is not None and self.cell < t.n_cells:
            # A repair's mask judged the hold up to where it surely ends: idling on past it
            # outside Regime 1 would spend what no check saw.
            row, _ = self.paper_hold
            cu, upto = self.paper_checked_until, self.cell + 1 + int(t.first.min())
            return upto > cu and int(_diff(t.cum[1], np.array([row]), np.array([cu]),
                                           np.array([upto]))[0]) < upto - cu
        if not self._held or self.hold_row is None or self.cell >= t.n_cells:
            return False
        # A block started after the wait has its first image `first` cells later still.
        cu = self.charged_until
        upto = self.cell + 1 + int(t.first.min())
        if upto <= cu:
            return False
        row = np.array([self.hold_row])
        return int(_diff(t.cum[1], row, np.array([cu]), np.array([upto]))[0]) < upto - cu

    def wait(self, cells: int = 1) -> None:
        """Take the do-nothing action: hold for `cells` grid steps (never past a kept block)."""
        target = min(self.cell + max(1, cells), self.tables.n_cells)
        if self.cell < self._next_pin_cell() < target:
            target = self._next_pin_cell()
        self.cell = target
        self._process_blackouts()
        self._extend_hold(self.cell)

    def skip_to_opportunity(self) -> int:
        """Fast-forward over cells where no block is possible at all; returns cells skipped."""
        t = self.tables
        if self.cell >= t.n_cells:
            return 0
        target = int(t.next_opportunity[self.cell])
        if self.cell <= self._next_pin_cell() < target:
            target = self._next_pin_cell()
        skipped = target - self.cell
        if skipped:
            self.cell = target
            self._process_blackouts()
            self._extend_hold(self.cell)
        return skipped

    # --------------------------------------------------------------- results
    def schedule(self) -> Schedule:
        return schedule_of(self.scenario, [(p.block, p.start) for p in self.placements])

    def block_sequence(self) -> List[Tuple[ActivityBlock, int]]:
        return [(self.scenario.blocks[p.block], p.start) for p in self.placements]


__all__ = ['DroppedBlock', 'KeptPlan', 'MaskTables', 'Placement', 'ScheduleBuilder',
           'TAIL']
