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
"""The exact schedule validator: INST-1..8, POWER-1..6 and SCI-1..5, from the paper's equations.

``validate(schedule, rules)`` judges an image-level schedule second by second and returns a
``ValidationReport`` of ``Violation`` rows (paper id, message, images, blackout windows, time,
amount). It shares no code with any action mask or planner: the power regimes are read from the
raw per-cell array ``rules.regimes.regime`` (``PowerRegimeTable.seconds_in`` is deliberately not
used), so a bug in either side shows up as a disagreement.

Conventions used by every check (docs/validator.md gives the reasons):

* Times are integer seconds from t0; the horizon is [0, t_f] with t_f = ``rules.horizon``.
* Each channel's *events* are its images plus every blackout (blackouts are Earth-pointed events
  on both channels), sorted by (start, end). s_c(x) is the start of the event after x on channel
  c, or t_f after the last one. Pointing is sticky: after an event x, channel c stays on x's
  target until s_c(x), but after an image for at most the 600 s slew allowance (INST-6):
  idle longer than that, the spacecraft is back at its Earth-pointed science attitude. The
  paper calls sticky pointing "a conservative approximation for power usage during slews",
  so the slew back to Earth is what it covers; without the cap, holding on a power-negative
  star through a long idle gap would spend budget no planner intends to spend, and no mask
  could keep its "always available" do-nothing action safe. Before the first event the
  channel points at Earth (the nominal science attitude).
* Power checks judge time inside [0, t_f] only; what lies outside is INST-2's violation.
* ``amount`` is always >= 1: the smallest change, in seconds (or occurrences), that would make
  that row legal. For a strict bound ("< 3 h") the bound itself is one second too many.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, field
import numbers
from typing import Callable, Dict, Iterable, Iterator, List, Optional, Sequence, Tuple

import numpy as np

from .rules import DAY, MissionRules, StaticSequence, is_unplanned_blackout
from .schedule import EARTH, Schedule

CHECK_IDS: Tuple[str, ...] = (
    'INST-1', 'INST-2', 'INST-3', 'INST-4', 'INST-5', 'INST-6', 'INST-7', 'INST-8',
    'POWER-1', 'POWER-2', 'POWER-3', 'POWER-4', 'POWER-5', 'POWER-6',
    'SCI-1', 'SCI-2', 'SCI-3', 'SCI-4', 'SCI-5',
)

_IMAGE, _BLACKOUT = 0, 1

# The two readings of the paper's text (docs/validator.md, "Readings"). 'mission' is the
# mission planner's documented reading; 'paper' follows the text wherever the two differ:
# sticky pointing held to the next event with no 600 s cap, and POWER-5 judged on whole
# event spans that are wholly in regime 1.
MISSION, PAPER = 'mission', 'paper'
READINGS: Tuple[str, ...] = (MISSION, PAPER)
BOTH = 'mission+paper'
# The checks whose verdict depends on the reading: they judge the held pointing timeline.
READING_DEPENDENT: Tuple[str, ...] = ('POWER-3', 'POWER-4', 'POWER-5', 'POWER-6')


class ScheduleError(ValueError):
    """The schedule (or the rules it is judged by) is malformed, so it cannot be judged."""


@dataclass(frozen=True)
class Violation:
    """One broken constraint instance.

    :param constraint: paper id, e.g. ``'INST-5'``.
    :param message: what is wrong, in words.
    :param images: indices into ``schedule.images`` of the images involved (ascending).
    :param windows: indices into ``schedule.blackouts`` of the blackouts involved (ascending).
    :param time: seconds from t0 where the violation is (first offending second or block start).
    :param amount: by how much it is violated (seconds, or occurrences for SCI-3/SCI-4); >= 1.
    :param only_in: '' when the report's own reading finds it; PAPER when validate_readings
        found it in the paper's reading only.
    """

    constraint: str
    message: str
    images: Tuple[int, ...] = ()
    windows: Tuple[int, ...] = ()
    time: int = 0
    amount: int = 0
    only_in: str = ''

    def __post_init__(self) -> None:
        object.__setattr__(self, 'images', tuple(sorted({int(i) for i in self.images})))
        object.__setattr__(self, 'windows', tuple(sorted({int(w) for w in self.windows})))
        object.__setattr__(self, 'time', int(self.time))
        object.__setattr__(self, 'amount', int(self.amount))


@dataclass
class ValidationReport:
    """The verdict on one schedule: every violation found, and which checks were run."""

    violations: List[Violation] = field(default_factory=list)
    checks_run: Tuple[str, ...] = CHECK_IDS
    readings: str = MISSION
    # The readings the schedule passes (of those judged): with BOTH, possibly just one.
    passed: Tuple[str, ...] = ()

    @property
    def ok(self) -> bool:
        return not self.violations

    @property
    def constraints(self) -> Tuple[str, ...]:
        """The distinct paper ids that were violated, in CHECK_IDS order."""
        seen = {v.constraint for v in self.violations}
        return tuple(c for c in CHECK_IDS if c in seen)

    def by_constraint(self) -> Dict[str, List[Violation]]:
        out: Dict[str, List[Violation]] = {}
        for v in self.violations:
            out.setdefault(v.constraint, []).append(v)
        return out

    def rows(self) -> List[Dict[str, object]]:
        """Return the report as table rows, for a review tool or a CSV writer."""
        return [dict(constraint=v.constraint, time=v.time, amount=v.amount,
                     images=list(v.images), windows=list(v.windows), message=v.message)
                for v in self.violations]

    def summary(self, limit: int = 25) -> str:
        """Return a readable multi-line summary; at most ``limit`` violation lines."""
        n = len(self.checks_run)
        how = f'{n} checks run, {self.readings} readings'
        if self.ok:
            return f'schedule OK: {how}, no violations'
        counts = ', '.join(f'{c} x{len(vs)}' for c, vs in self.by_constraint().items())
        lines = [f'schedule INVALID: {len(self.violations)} violations '
                 f'({counts}); {how}']
        for v in self.violations[:limit]:
            where = []
            if v.images:
                where.append('images ' + _short_list(v.images))
            if v.windows:
                where.append('blackouts ' + _short_list(v.windows))
            lines.append(f'  [{v.constraint}] t={v.time} ({_hms(v.time)}) '
                         f'amount={v.amount}: {v.message}'
                         + (f' ({"; ".join(where)})' if where else ''))
        if len(self.violations) > limit:
            lines.append(f'  ... and {len(self.violations) - limit} more')
        return '\n'.join(lines)


def validate(schedule: Schedule, rules: MissionRules, *,
             checks: Optional[Iterable[str]] = None,
             readings: str = MISSION) -> ValidationReport:
    """Judge ``schedule`` against every INST/POWER/SCI constraint of the paper.

    :param schedule: the images and blackouts to judge.
    :param rules: constants, power regimes and static sequences.
    :param checks: run only these paper ids (default: all 19, in CHECK_IDS order).
    :param readings: ``'mission'`` (the documented mission-planner reading) or ``'paper'``
        (the paper's text wherever the two differ; see READINGS).
    :return: a ValidationReport; ``report.ok`` is True iff nothing is violated.
    :raises ScheduleError: for malformed input (overlapping blackouts, non-positive durations,
        non-integer times, unknown targets/channels/filters, rules that cannot be applied).
    """
    if checks is None:
        run = CHECK_IDS
    else:
        wanted = set(checks)
        unknown = sorted(wanted - set(CHECK_IDS))
        if unknown:
            raise ValueError(f'unknown check ids {unknown}; known: {", ".join(CHECK_IDS)}')
        run = tuple(c for c in CHECK_IDS if c in wanted)
    if readings not in READINGS:
        raise ValueError(f'unknown readings {readings!r}; known: {", ".join(READINGS)}')
    ctx = _Context(schedule, rules, readings)
    violations: List[Violation] = []
    for cid in run:
        violations.extend(_CHECKS[cid](ctx))
    return ValidationReport(violations=violations, checks_run=run, readings=readings,
                            passed=() if violations else (readings,))


def validate_readings(schedule: Schedule, rules: MissionRules, *,
                      checks: Optional[Iterable[str]] = None) -> ValidationReport:
    """Judge ``schedule`` by both readings: ``ok`` only if it passes each.

    The violations are the mission reading's, plus those of the paper's reading that the
    mission reading does not report (their message says so); ``passed`` names the readings
    the schedule passes. Only READING_DEPENDENT checks are run twice: the others do not
    read the pointing timeline, so their verdict is the same in both readings.
    """
    mission = validate(schedule, rules, checks=checks, readings=MISSION)
    twice = [c for c in mission.checks_run if c in READING_DEPENDENT]
    paper = validate(schedule, rules, checks=twice, readings=PAPER)
    seen = set(mission.violations)
    extra = [Violation(v.constraint, f'{v.message} [paper reading only]', v.images, v.windows,
                       v.time, v.amount, only_in=PAPER) for v in paper.violations
             if v not in seen]
    paper_ok = paper.ok and not any(v.constraint not in READING_DEPENDENT
                                    for v in mission.violations)
    passed = tuple(r for r, ok in ((MISSION, mission.ok), (PAPER, paper_ok)) if ok)
    violations = sorted(mission.violations + extra,
                        key=lambda v: CHECK_IDS.index(v.constraint))
    return ValidationReport(violations=violations, checks_run=mission.checks_run,
                            readings=BOTH, passed=passed)


# --------------------------------------------------------------------------------------------
# Formatting helpers


def _hms(t: int) -> str:
    sign = '-' if t < 0 else ''
    t = abs(int(t))
    d, r = divmod(t, DAY)
    h, r = divmod(r, 3600)
    m, s = divmod(r, 60)
    return f'{sign}{d}d{h:02d}:{m:02d}:{s:02d}' if d else f'{sign}{h:02d}:{m:02d}:{s:02d}'


def _short_list(xs: Sequence[int], n: int = 8) -> str:
    xs = list(xs)
    body = ', '.join(str(x) for x in xs[:n])
    return f'[{body}{", ..." if len(xs) > n else ""}] ({len(xs)})' if len(xs) > n \
        else f'[{body}]'


# --------------------------------------------------------------------------------------------
# Power regimes, read from the raw per-cell array


class _RegimeRuns:
    """Exact p_k(tau, s, e) for any integer seconds, from the raw int8 [targets, cells] array.

    Built here, independently of PowerRegimeTable: each target row used is run-length encoded on
    first use (np.diff on the raw row), with per-regime cumulative seconds at run starts. Cell n
    covers [n*step, (n+1)*step), so a partial cell contributes exactly its covered seconds.
    """

    def __init__(self, regime: np.ndarray, step: int):
        self._raw = regime
        self._step = int(step)
        self.end = int(regime.shape[1]) * self._step
        self._cache: Dict[int, Tuple[np.ndarray, ...]] = {}

    def runs(self, t: int) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Return (start_s, end_s, regime, cum[4, n_runs + 1]) for target row t."""
        got = self._cache.get(t)
        if got is None:
            row = np.asarray(self._raw[t])
            cut = np.flatnonzero(row[1:] != row[:-1]) + 1
            first = np.concatenate(([0], cut)).astype(np.int64)
            last = np.concatenate((cut, [row.shape[0]])).astype(np.int64)
            reg = row[first].astype(np.int64)
            starts, ends = first * self._step, last * self._step
            lengths = ends - starts
            cum = np.zeros((4, len(starts) + 1), dtype=np.int64)
            for k in range(4):
                cum[k, 1:] = np.cumsum(np.where(reg == k, lengths, 0))
            got = (starts, ends, reg, cum)
            self._cache[t] = got
        return got

    def _cum(self, t: int, k: int, x: np.ndarray) -> np.ndarray:
        """Seconds of [0, x) target t spends in regime k (x clipped to the table)."""
        starts, _, reg, cum = self.runs(t)
        x = np.clip(x, 0, self.end)
        r = np.searchsorted(starts, x, side='right') - 1
        r = np.maximum(r, 0)
        return cum[k, r] + np.where(reg[r] == k, x - starts[r], 0)

    def seconds(self, tid: np.ndarray, k: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """p_k(tid, a, b) elementwise (0 where b <= a)."""
        tid = np.asarray(tid, dtype=np.int64)
        a = np.asarray(a, dtype=np.int64)
        b = np.maximum(np.asarray(b, dtype=np.int64), a)
        out = np.zeros(len(tid), dtype=np.int64)
        if not len(tid):
            return out
        order = np.argsort(tid, kind='stable')
        sorted_t = tid[order]
        uniq, first = np.unique(sorted_t, return_index=True)
        bounds = list(first) + [len(tid)]
        for n, t in enumerate(uniq.tolist()):
            sel = order[bounds[n]:bounds[n + 1]]
            out[sel] = self._cum(t, k, b[sel]) - self._cum(t, k, a[sel])
        return out

    def one(self, t: int, k: int, a: int, b: int) -> int:
        return int(self.seconds(np.array([t]), k, np.array([a]), np.array([b]))[0])

    def first_where(self, t: int, ok: Callable[[int], bool], a: int, b: int) -> int:
        """First second in [a, b) whose regime does not satisfy ``ok`` (b if none)."""
        starts, ends, reg, _ = self.runs(t)
        r = max(int(np.searchsorted(starts, a, side='right')) - 1, 0)
        while r < len(starts) and starts[r] < b:
            if ends[r] > a and not ok(int(reg[r])):
                return max(a, int(starts[r]))
            r += 1
        return b

    def runs_in(self, t: int, k: int, a: np.ndarray, b: np.ndarray
                ) -> Tuple[np.ndarray, np.ndarray]:
        """Pieces of regime-k runs of target t inside each [a_n, b_n], flattened."""
        starts, ends, reg, _ = self.runs(t)
        sel = reg == k
        rs, re_ = starts[sel], ends[sel]
        lo = np.searchsorted(re_, a, side='right')
        hi = np.searchsorted(rs, b, side='left')
        cnt = np.maximum(hi - lo, 0)
        if not cnt.sum():
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        seg = np.repeat(np.arange(len(a)), cnt)
        off = np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        run = lo[seg] + off
        ps = np.maximum(rs[run], a[seg])
        pe = np.minimum(re_[run], b[seg])
        keep = pe > ps
        return ps[keep], pe[keep]


# --------------------------------------------------------------------------------------------
# Input normalisation and the per-channel event timeline


def _int(value: object, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ScheduleError(f'{what} must be an integer number of seconds, got {value!r}')
    return int(value)


class _Channel:
    """Events on one channel (its images and all blackouts) sorted by (start, end)."""

    def __init__(self, name: str, img_idx: np.ndarray, ctx: '_Context'):
        self.name = name
        n_b = len(ctx.bo_s)
        s = np.concatenate((ctx.img_s[img_idx], ctx.bo_s))
        e = np.concatenate((ctx.img_e[img_idx], ctx.bo_e))
        kind = np.concatenate((np.full(len(img_idx), _IMAGE), np.full(n_b, _BLACKOUT)))
        ref = np.concatenate((img_idx, ctx.bo_ref)).astype(np.int64)
        tid = np.concatenate((ctx.img_t[img_idx], np.full(n_b, ctx.earth))).astype(np.int64)
        order = np.lexsort((ref, kind, e, s))
        self.s, self.e, self.kind = s[order], e[order], kind[order]
        self.ref, self.tid = ref[order], tid[order]
        # s_c(x): start of the next event; after the last, t_f (never before x's own start).
        nxt = np.append(self.s[1:], ctx.T)
        self.nxt = np.maximum(nxt, self.s)
        # Held pointing: an image's target until min(s_c(i), e_i + 600 s), then Earth; in
        # the paper's reading until s_c(i) ("until the next event begins").
        if ctx.readings == PAPER:
            hold_cap = self.nxt
        else:
            hold_cap = np.where(self.kind == _IMAGE, self.e + ctx.lim.slew_gap, self.nxt)
        self.hold = np.maximum(np.minimum(self.nxt, hold_cap), self.s)
        is_img = self.kind == _IMAGE
        self.img_pos = np.flatnonzero(is_img)             # event positions of images
        self.imgs = self.ref[is_img]                       # image indices, in time order
        self.pos_of = {int(i): int(p) for i, p in zip(self.imgs, self.img_pos)}

    def segments(self, T: int, with_initial_earth: bool, earth: int
                 ) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Held pointing over [s_x, s_c(x)] clipped to [0, T]: (a, b, target, event position).

        With ``with_initial_earth`` the Earth stretch before the first event is included (event
        position -1).
        """
        pos = np.arange(len(self.s))
        # Each event: [s_x, hold_x) on its target, then [hold_x, s_c(x)) back on Earth.
        back = self.hold < self.nxt
        a = np.clip(np.concatenate((self.s, self.hold[back])), 0, T)
        b = np.clip(np.concatenate((self.hold, self.nxt[back])), 0, T)
        tid = np.concatenate((self.tid, np.full(int(back.sum()), earth, dtype=np.int64)))
        pos = np.concatenate((pos, pos[back]))
        order = np.argsort(a, kind='stable')
        a, b, tid, pos = a[order], b[order], tid[order], pos[order]
        if with_initial_earth:
            first = int(self.s[0]) if len(self.s) else T
            a = np.concatenate(([0], a))
            b = np.concatenate(([min(max(first, 0), T)], b))
            tid = np.concatenate(([earth], tid))
            pos = np.concatenate(([-1], pos))
        keep = b > a
        return a[keep], b[keep], tid[keep], pos[keep]


class _Context:
    """Everything the checks share, computed once per validate() call."""

    def __init__(self, schedule: Schedule, rules: MissionRules, readings: str = MISSION):
        self.rules = rules
        self.readings = readings
        self.lim = rules.limits
        self.T = _int(rules.horizon, 'rules.horizon')
        if self.T <= 0:
            raise ScheduleError(f'rules.horizon must be positive, got {self.T}')
        table = rules.regimes
        self.tindex: Dict[str, int] = dict(table.index)
        self.tnames = list(table.targets)
        self.regime = _RegimeRuns(np.asarray(table.regime), table.step)
        if self.regime.end < self.T:
            raise ScheduleError(
                f'the power-regime table covers {self.regime.end} s but the horizon is '
                f'{self.T} s; extend the table to cover the whole horizon')
        if EARTH not in self.tindex:
            raise ScheduleError(f'the power-regime table has no {EARTH!r} row (blackouts and '
                                'idle time before the first event point at Earth)')
        self.earth = self.tindex[EARTH]
        self.channels = tuple(rules.filters)
        self._check_rules()
        self._load_images(schedule)
        self._load_blackouts(schedule)
        self.ch = {c: _Channel(c, np.flatnonzero(self.img_c == n), self)
                   for n, c in enumerate(self.channels)}
        self._occ_cache: Dict[int, List[Tuple[int, int, Tuple[int, ...]]]] = {}
        self._build_lookup()

    # -- input checks ---------------------------------------------------------------------

    def _check_rules(self) -> None:
        r = self.rules
        for c in self.channels:
            if r.blocked_filter.get(c) not in r.filters[c]:
                raise ScheduleError(f'rules: blocked filter of channel {c} '
                                    f'{r.blocked_filter.get(c)!r} is not one of its filters '
                                    f'{tuple(r.filters[c])}')
        seqs = [r.earth_sequence, r.cal_sequence, *r.calibration_sequences]
        # SCI-4 sequences done before t0 may target what the regime table leaves out (no
        # image can point there then); their templates must still be well formed.
        done = list(r.calibration_done_sequences)
        st = r.start
        for what, v, top in (('day_offset_s', st.day_offset_s, DAY),
                             ('regime3_block_offset_s', st.regime3_block_offset_s,
                              self.lim.regime3_period)):
            if not 0 <= _int(v, f'rules.start.{what}') < top:
                raise ScheduleError(f'rules.start.{what} must lie in [0, {top}), got {v}')
        for what, rows in (('earth_since_calibration_s', st.earth_since_calibration_s),
                           ('regime2_used_s', st.regime2_used_s),
                           ('regime3_used_s', st.regime3_used_s)):
            for row in rows:
                if _int(row[-1], f'rules.start.{what}') < 0:
                    raise ScheduleError(f'rules.start.{what}: negative carried time {row}')
        for seq in seqs + done:
            if not seq.images:
                raise ScheduleError(f'rules: static sequence {seq.name!r} has no images')
            if seq.target not in self.tindex and not any(seq is d for d in done):
                raise ScheduleError(f'rules: sequence {seq.name!r} targets unknown '
                                    f'{seq.target!r}')
            for tpl in seq.images:
                _int(tpl.offset, f'rules: sequence {seq.name!r} offset')
                if _int(tpl.duration, f'rules: sequence {seq.name!r} duration') <= 0:
                    raise ScheduleError(f'rules: sequence {seq.name!r} has a template of '
                                        f'non-positive duration {tpl.duration}')
                if tpl.channel not in r.filters or tpl.filter not in r.filters[tpl.channel]:
                    raise ScheduleError(f'rules: sequence {seq.name!r} uses unknown channel/'
                                        f'filter {tpl.channel}/{tpl.filter}')

    def _load_images(self, schedule: Schedule) -> None:
        n = len(schedule.images)
        s = np.zeros(n, np.int64)
        d = np.zeros(n, np.int64)
        c = np.zeros(n, np.int64)
        t = np.zeros(n, np.int64)
        filt: List[str] = []
        cidx = {name: k for k, name in enumerate(self.channels)}
        for i, im in enumerate(schedule.images):
            try:
                start, dur, chan, f, tgt = (im.start, im.duration, im.channel, im.filter,
                                            im.target)
            except AttributeError as exc:
                raise ScheduleError(f'image {i}: not an Image ({exc})') from None
            s[i] = _int(start, f'image {i} start')
            d[i] = _int(dur, f'image {i} duration')
            if d[i] <= 0:
                raise ScheduleError(f'image {i}: duration must be positive, got {d[i]} s')
            if chan not in cidx:
                raise ScheduleError(f'image {i}: unknown channel {chan!r} '
                                    f'(known: {", ".join(self.channels)})')
            if f not in self.rules.filters[chan]:
                raise ScheduleError(f'image {i}: unknown filter {f!r} on {chan} '
                                    f'(known: {", ".join(self.rules.filters[chan])})')
            if tgt not in self.tindex:
                raise ScheduleError(f'image {i}: unknown target {tgt!r} (not in the power-'
                                    'regime table)')
            c[i] = cidx[chan]
            t[i] = self.tindex[tgt]
            filt.append(f)
        self.img_s, self.img_d, self.img_e = s, d, s + d
        self.img_c, self.img_t = c, t
        self.img_f = filt
        self.img_chan = [self.channels[k] for k in c.tolist()]
        self.blocked = [f == self.rules.blocked_filter[ch]
                        for f, ch in zip(filt, self.img_chan)]

    def _load_blackouts(self, schedule: Schedule) -> None:
        rows = []
        for n, b in enumerate(schedule.blackouts):
            try:
                start, dur = b.start, b.duration
            except AttributeError as exc:
                raise ScheduleError(f'blackout {n}: not a Blackout ({exc})') from None
            start = _int(start, f'blackout {n} start')
            dur = _int(dur, f'blackout {n} duration')
            if dur <= 0:
                raise ScheduleError(f'blackout {n}: duration must be positive, got {dur} s')
            rows.append((start, start + dur, n))
        rows.sort()
        for (s0, e0, n0), (s1, e1, n1) in zip(rows, rows[1:]):
            if s1 < e0:
                raise ScheduleError(
                    f'blackouts {n0} [{s0}, {e0}) and {n1} [{s1}, {e1}) overlap by '
                    f'{min(e0, e1) - s1} s; merge them into one window')
        self.bo_s = np.array([r[0] for r in rows], np.int64)
        self.bo_e = np.array([r[1] for r in rows], np.int64)
        self.bo_ref = np.array([r[2] for r in rows], np.int64)
        self.bo_ids = [getattr(schedule.blackouts[r[2]], 'window_id', '') for r in rows]
        self.bo_unplanned = [is_unplanned_blackout(getattr(schedule.blackouts[r[2]], 'reason',
                                                           '')) for r in rows]

    # -- small helpers ----------------------------------------------------------------------

    def desc(self, i: int) -> str:
        return (f'image {i} ({self.img_chan[i]} {self.tnames[self.img_t[i]]} {self.img_f[i]} '
                f'[{self.img_s[i]}, {self.img_e[i]}))')

    def bdesc(self, ref: int) -> str:
        k = int(np.flatnonzero(self.bo_ref == ref)[0])
        wid = self.bo_ids[k]
        return (f'blackout {ref}{" " + repr(wid) if wid else ""} '
                f'[{self.bo_s[k]}, {self.bo_e[k]})')

    def edesc(self, ch: _Channel, p: int) -> str:
        ref = int(ch.ref[p])
        return self.desc(ref) if ch.kind[p] == _IMAGE else self.bdesc(ref)

    @staticmethod
    def refs(ch: _Channel, positions: Iterable[int]) -> Tuple[Tuple[int, ...], Tuple[int, ...]]:
        """(image indices, blackout indices) of the given event positions."""
        imgs, wins = [], []
        for p in positions:
            (imgs if ch.kind[p] == _IMAGE else wins).append(int(ch.ref[p]))
        return tuple(sorted(set(imgs))), tuple(sorted(set(wins)))

    # -- static-sequence matching (SCI-3/4/5) -----------------------------------------------

    def _build_lookup(self) -> None:
        self.exact: Dict[Tuple[str, int, int, str, int], int] = {}
        self.anchor: Dict[Tuple[str, int, str, int], List[int]] = {}
        for i in range(len(self.img_s)):
            key = (self.img_chan[i], int(self.img_s[i]), int(self.img_d[i]), self.img_f[i],
                   int(self.img_t[i]))
            self.exact.setdefault(key, i)
            self.anchor.setdefault((key[0], key[2], key[3], key[4]), []).append(i)

    def match(self, seq: StaticSequence, sigma: int) -> Tuple[Optional[Tuple[int, ...]], str]:
        """Images of ``seq`` started at ``sigma``, or (None, why not).

        Matching (SCI-3/4/5 reading): every template has an image with exactly its start
        (sigma + offset), duration, channel, filter and the sequence's target; and on each
        channel the matched images are consecutive events (no other image or blackout between
        them), which is "strictly contiguous". The templates themselves carry the mandated
        idle gaps (e.g. INST-5's 30 s between filters), so s_c(j_x) = s_{j_{x+1}} is read as
        "nothing else happens between them", not as "zero idle time".
        """
        tgt = self.tindex[seq.target]
        tpls = sorted(seq.images, key=lambda x: (x.offset, x.channel, x.duration))
        got: List[int] = []
        for n, tpl in enumerate(tpls):
            key = (tpl.channel, sigma + tpl.offset, tpl.duration, tpl.filter, tgt)
            i = self.exact.get(key)
            if i is None:
                return None, (f'no image for template {n} ({tpl.channel} {tpl.filter} '
                              f'{tpl.duration} s at {sigma + tpl.offset})')
            got.append(i)
        for c in sorted({t.channel for t in tpls}):
            ch = self.ch[c]
            pos = [ch.pos_of[i] for i, t in zip(got, tpls) if t.channel == c]
            for p0, p1 in zip(pos, pos[1:]):
                if p1 != p0 + 1:
                    between = self.edesc(ch, p0 + 1)
                    return None, (f'not contiguous on {c}: {between} lies between '
                                  f'{self.edesc(ch, p0)} and {self.edesc(ch, p1)}')
        return tuple(got), ''

    def candidates(self, seq: StaticSequence) -> List[int]:
        """Sequence start times sigma suggested by images matching the first template."""
        tgt = self.tindex[seq.target]
        first = min(seq.images, key=lambda x: (x.offset, x.channel, x.duration))
        imgs = self.anchor.get((first.channel, first.duration, first.filter, tgt), [])
        return sorted({int(self.img_s[i]) - first.offset for i in imgs})

    def occurrences(self, seq: StaticSequence) -> List[Tuple[int, int, Tuple[int, ...]]]:
        """Every full contiguous occurrence: (first image start, last image end, images)."""
        key = id(seq)
        if key not in self._occ_cache:
            lo = min(t.offset for t in seq.images)
            hi = max(t.offset + t.duration for t in seq.images)
            occ = []
            for sigma in self.candidates(seq):
                imgs, _ = self.match(seq, sigma)
                if imgs is not None:
                    occ.append((sigma + lo, sigma + hi, imgs))
            self._occ_cache[key] = occ
        return self._occ_cache[key]


# --------------------------------------------------------------------------------------------
# Interval helpers


def _close_pairs(s: Sequence[int], e: Sequence[int], pme: np.ndarray, slack: int
                 ) -> Iterator[Tuple[int, int]]:
    """(q, p), q < p in start order, with s_p - e_q < slack (gap below slack, or overlap).

    ``pme`` is the running maximum of e; all candidates q of p lie in
    [first index with pme > s_p - slack, p), so this is O(n log n + candidates).
    """
    n = len(s)
    if n < 2:
        return
    thr = np.asarray(s) - slack
    lo = np.searchsorted(pme, thr, side='right')
    for p in np.flatnonzero(lo < np.arange(n)).tolist():
        t = int(thr[p])
        first = int(lo[p])
        if p - first <= 16:
            for q in range(first, p):
                if e[q] > t:
                    yield q, p
        else:
            for q in (first + np.flatnonzero(np.asarray(e[first:p]) > t)).tolist():
                yield q, p


def _channel_images(ctx: _Context, c: str) -> Tuple[np.ndarray, List[int], List[int], np.ndarray]:
    idx = ctx.ch[c].imgs
    s = ctx.img_s[idx]
    e = ctx.img_e[idx]
    pme = np.maximum.accumulate(e) if len(e) else e
    return idx, s.tolist(), e.tolist(), pme


# --------------------------------------------------------------------------------------------
# The checks, one per paper id


_CHECKS: Dict[str, Callable[[_Context], Iterator[Violation]]] = {}


def _check(cid: str) -> Callable:
    def register(fn: Callable[[_Context], Iterator[Violation]]) -> Callable:
        _CHECKS[cid] = fn
        return fn
    return register


@_check('INST-1')
def _inst1(ctx: _Context) -> Iterator[Violation]:
    """Images on one channel never overlap: c_i = c_j => Omega(s_i, e_i, s_j, e_j) = 0.

    Every overlapping pair is reported once.
    """
    for c in ctx.channels:
        idx, s, e, pme = _channel_images(ctx, c)
        for q, p in _close_pairs(s, e, pme, 0):
            ov = min(e[q], e[p]) - s[p]
            i, j = int(idx[q]), int(idx[p])
            yield Violation('INST-1', f'{ctx.desc(i)} and {ctx.desc(j)} overlap by {ov} s',
                            images=(i, j), time=s[p], amount=ov)


@_check('INST-2')
def _inst2(ctx: _Context) -> Iterator[Violation]:
    """Images lie wholly inside the horizon: Omega(s_i, e_i, t0, tf) = d_i."""
    s, e, d = ctx.img_s, ctx.img_e, ctx.img_d
    inside = np.maximum(0, np.minimum(e, ctx.T) - np.maximum(s, 0))
    for i in np.flatnonzero(inside != d).tolist():
        out = int(d[i] - inside[i])
        t = int(s[i]) if s[i] < 0 else ctx.T
        yield Violation('INST-2', f'{ctx.desc(i)} has {out} s outside the horizon '
                        f'[0, {ctx.T}]', images=(i,), time=t, amount=out)


@_check('INST-3')
def _inst3(ctx: _Context) -> Iterator[Violation]:
    """Image durations are at most one hour: d_i <= t_1hr (equality allowed, as written)."""
    mx = ctx.lim.max_image
    for i in np.flatnonzero(ctx.img_d > mx).tolist():
        yield Violation('INST-3', f'{ctx.desc(i)} lasts {ctx.img_d[i]} s > {mx} s',
                        images=(i,), time=int(ctx.img_s[i]), amount=int(ctx.img_d[i] - mx))


@_check('INST-4')
def _inst4(ctx: _Context) -> Iterator[Violation]:
    """Concurrent images on different channels share the target (co-aligned channels).

    c_i != c_j and Omega(s_i, e_i, s_j, e_j) > 0 => tau_i = tau_j; each pair reported once.
    """
    chans = ctx.channels
    for na in range(len(chans)):
        ia, sa, ea, _ = _channel_images(ctx, chans[na])
        for nb in range(na + 1, len(chans)):
            ib, sb, eb, pmeb = _channel_images(ctx, chans[nb])
            if not len(ib) or not len(ia):
                continue
            hi = np.searchsorted(np.asarray(sb), np.asarray(ea), side='left')
            lo = np.searchsorted(pmeb, np.asarray(sa), side='right')
            tb = ctx.img_t[ib].tolist()
            ta = ctx.img_t[ia].tolist()
            for p in np.flatnonzero(lo < hi).tolist():
                for q in range(int(lo[p]), int(hi[p])):
                    if eb[q] > sa[p] and tb[q] != ta[p]:
                        ov = min(ea[p], eb[q]) - max(sa[p], sb[q])
                        i, j = int(ia[p]), int(ib[q])
                        yield Violation('INST-4', f'{ctx.desc(i)} and {ctx.desc(j)} are '
                                        f'concurrent for {ov} s on different targets',
                                        images=tuple(sorted((i, j))),
                                        time=max(sa[p], sb[q]), amount=ov)


def _gap_check(ctx: _Context, cid: str, need: int, differs: Callable[[int, int], bool],
               what: str) -> Iterator[Violation]:
    """Pairs on one channel whose attribute differs need max(s_j - e_i, s_i - e_j) >= need.

    Checked over all pairs closer than ``need`` (not only neighbours), so overlapping
    images are judged exactly too.
    """
    for c in ctx.channels:
        idx, s, e, pme = _channel_images(ctx, c)
        for q, p in _close_pairs(s, e, pme, need):
            i, j = int(idx[q]), int(idx[p])
            if not differs(i, j):
                continue
            gap = max(s[p] - e[q], s[q] - e[p])
            yield Violation(cid, f'{ctx.desc(i)} and {ctx.desc(j)} change {what} with '
                            f'{gap} s idle (need {need} s)', images=(i, j), time=e[q],
                            amount=need - gap)


@_check('INST-5')
def _inst5(ctx: _Context) -> Iterator[Violation]:
    """Different filters on one channel: f_i != f_j => max(s_j - e_i, s_i - e_j) >= 30."""
    f = ctx.img_f
    return _gap_check(ctx, 'INST-5', ctx.lim.filter_gap, lambda i, j: f[i] != f[j], 'filter')


@_check('INST-6')
def _inst6(ctx: _Context) -> Iterator[Violation]:
    """Different targets on one channel: tau_i != tau_j => max(...) >= 600 (slew + settle)."""
    t = ctx.img_t
    return _gap_check(ctx, 'INST-6', ctx.lim.slew_gap, lambda i, j: t[i] != t[j], 'target')


@_check('INST-7')
def _inst7(ctx: _Context) -> Iterator[Violation]:
    """Check the combined block: for images j then i on one channel, s_c(i) - s_j >= 600.

    The equation's disjunction reduces to this for j before i (s_c(j) <= s_i, so the other
    term is <= 0). Only consecutive image pairs are checked: for non-consecutive pairs s_j is
    earlier and s_c(i) later, so their span is never shorter. s_c counts blackouts as events.
    """
    need = ctx.lim.min_block_span
    for c in ctx.channels:
        ch = ctx.ch[c]
        for n in range(len(ch.imgs) - 1):
            j, i = int(ch.imgs[n]), int(ch.imgs[n + 1])
            pi = int(ch.img_pos[n + 1])
            span = int(ch.nxt[pi] - ctx.img_s[j])
            if span < need:
                after = (ctx.edesc(ch, pi + 1) if pi + 1 < len(ch.s) else 't_f')
                yield Violation('INST-7', f'{ctx.desc(j)} and {ctx.desc(i)} span only {span} s '
                                f'up to the next event ({after}); need {need} s',
                                images=(j, i), time=int(ctx.img_s[j]), amount=need - span)


@_check('INST-8')
def _inst8(ctx: _Context) -> Iterator[Violation]:
    """No imaging during blackouts: Omega(s_b, e_b, s_i, e_i) = 0 for every b and i."""
    if not len(ctx.bo_s) or not len(ctx.img_s):
        return
    lo = np.searchsorted(ctx.bo_e, ctx.img_s, side='right')
    hi = np.searchsorted(ctx.bo_s, ctx.img_e, side='left')
    for i in np.flatnonzero(lo < hi).tolist():
        for k in range(int(lo[i]), int(hi[i])):
            ov = int(min(ctx.img_e[i], ctx.bo_e[k]) - max(ctx.img_s[i], ctx.bo_s[k]))
            if ov > 0:
                ref = int(ctx.bo_ref[k])
                yield Violation('INST-8', f'{ctx.desc(i)} overlaps {ctx.bdesc(ref)} by {ov} s',
                                images=(i,), windows=(ref,),
                                time=int(max(ctx.img_s[i], ctx.bo_s[k])), amount=ov)


@_check('POWER-1')
def _power1(ctx: _Context) -> Iterator[Violation]:
    """Exposures stay in regimes 1..3: sum_k p_k(tau_i, s_i, e_i) = d_i.

    Judged over the part of the image inside [0, t_f]; the rest is INST-2's violation.
    """
    if not len(ctx.img_s):
        return
    a = np.clip(ctx.img_s, 0, ctx.T)
    b = np.clip(ctx.img_e, 0, ctx.T)
    allowed = sum(ctx.regime.seconds(ctx.img_t, k, a, b) for k in (1, 2, 3))
    bad = (b - a) - allowed
    for i in np.flatnonzero(bad > 0).tolist():
        t0 = ctx.regime.first_where(int(ctx.img_t[i]), lambda r: r in (1, 2, 3), int(a[i]),
                                    int(b[i]))
        yield Violation('POWER-1', f'{ctx.desc(i)} spends {bad[i]} s in a forbidden power '
                        f'regime (first at {t0})', images=(i,), time=t0, amount=int(bad[i]))


@_check('POWER-2')
def _power2(ctx: _Context) -> Iterator[Violation]:
    """At most 8 h of imaging without a power-positive event.

    Exact form of the equation: a violation is a pair of events i, j on one channel (images or
    blackouts) with e_j - s_i > 8 h such that no event m on that channel with
    p_1(tau_m, s_m, e_m) > 0 overlaps [s_i, e_j]. p_1 is judged over each event's own
    [s_m, e_m] (sticky time does not count), as written. Equality at 8 h is allowed ("cannot
    exceed"). Found per gap of the union of power-positive events: the earliest start and the
    latest end of other events lying in one gap.
    """
    limit = ctx.lim.power_negative_max
    for c in ctx.channels:
        ch = ctx.ch[c]
        a = np.clip(ch.s, 0, ctx.T)
        b = np.clip(ch.e, 0, ctx.T)
        pos = np.flatnonzero(b > a)
        if not len(pos):
            continue
        a, b = a[pos], b[pos]
        p1 = ctx.regime.seconds(ch.tid[pos], 1, a, b) > 0
        # Union of the power-positive events (open intervals), as sorted components.
        cs: List[int] = []
        ce: List[int] = []
        for x, y in zip(a[p1].tolist(), b[p1].tolist()):
            if cs and x <= ce[-1]:
                ce[-1] = max(ce[-1], y)
            else:
                cs.append(x)
                ce.append(y)
        cs_a, ce_a = np.array(cs, np.int64), np.array(ce, np.int64)
        neg = np.flatnonzero(~p1)
        if not len(neg):
            continue
        na, nb = a[neg], b[neg]
        # gap k lies between component k-1 and k; a start needs ce[k-1] <= s, an end ce[k-1] < e.
        ks = np.searchsorted(cs_a, na, side='right')
        ok_s = (ks == 0) | (na >= ce_a[np.maximum(ks - 1, 0)] if len(ce_a) else True)
        ke = np.searchsorted(cs_a, nb, side='left')
        ok_e = (ke == 0) | (nb > ce_a[np.maximum(ke - 1, 0)] if len(ce_a) else True)
        first: Dict[int, int] = {}
        last: Dict[int, int] = {}
        for n in np.flatnonzero(ok_s).tolist():
            k = int(ks[n])
            if k not in first or na[n] < na[first[k]]:
                first[k] = n
        for n in np.flatnonzero(ok_e).tolist():
            k = int(ke[n])
            if k not in last or nb[n] > nb[last[k]]:
                last[k] = n
        for k in sorted(first):
            if k not in last:
                continue
            i, j = first[k], last[k]
            span = int(nb[j] - na[i])
            if span > limit:
                pi, pj = int(pos[neg[i]]), int(pos[neg[j]])
                imgs, wins = ctx.refs(ch, (pi, pj))
                yield Violation('POWER-2', f'{c}: {_hms(span)} from {ctx.edesc(ch, pi)} to '
                                f'{ctx.edesc(ch, pj)} with no event in power regime 1 '
                                f'(limit {_hms(limit)})', images=imgs, windows=wins,
                                time=int(na[i]), amount=span - limit)


def _regime_budget(ctx: _Context, cid: str, k: int, block: int, limit: int, what: str,
                   offset: int, carried: Callable[[str], int]) -> Iterator[Violation]:
    """Per channel, the regime-k seconds in each fixed block stay within ``limit``.

    t0 lies ``offset`` s into its block: block n is [n*block - offset, (n+1)*block - offset)
    clipped to [0, t_f] (so with an offset the first block is partial; a partial last block
    is a block too). The sum over events i of p_k(tau_i, max(s_i, block start),
    min(s_c(i), block end)) must be <= limit, and the first block starts with
    ``carried(channel)`` s already used before t0. Held time counts (the sum runs to s_c(i) on
    the held pointing: the image's target for up to 600 s, Earth after that); the Earth
    stretch before the first event is not an event, so it is not counted (the equation sums
    over I u B).
    """
    T = ctx.T
    n_blocks = -(-(T + offset) // block)
    for c in ctx.channels:
        ch = ctx.ch[c]
        sa, sb, tid, pos = ch.segments(T, False, ctx.earth)
        before = int(carried(c))
        total = np.zeros(n_blocks, np.int64)
        total[0] = before
        if len(sa):
            ka, kb = (sa + offset) // block, (sb - 1 + offset) // block
            cnt = kb - ka + 1
            rep = np.repeat(np.arange(len(sa)), cnt)
            kk = ka[rep] + np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt)
            pa = np.maximum(sa[rep], kk * block - offset)
            pb = np.minimum(sb[rep], (kk + 1) * block - offset)
            sec = ctx.regime.seconds(tid[rep], k, pa, pb)
            np.add.at(total, kk, sec)
        else:
            kk = sec = rep = np.zeros(0, np.int64)
        for n in np.flatnonzero(total > limit).tolist():
            contrib = pos[rep[(kk == n) & (sec > 0)]]
            imgs, wins = ctx.refs(ch, contrib.tolist())
            a, b = max(n * block - offset, 0), min((n + 1) * block - offset, T)
            carry = (f', {_hms(before)} of it used before t0' if n == 0 and before else '')
            yield Violation(cid, f'{c}: {_hms(int(total[n]))} pointed in power regime {k} '
                            f'during {what} {n} [{a}, {b}){carry} (limit {_hms(limit)})',
                            images=imgs, windows=wins, time=a, amount=int(total[n] - limit))


@_check('POWER-3')
def _power3(ctx: _Context) -> Iterator[Violation]:
    """Regime 2 at most 8 h per UTC day (held time counts).

    rules.start gives t0's offset into its day and the regime-2 time used that day before t0.
    """
    st = ctx.rules.start
    return _regime_budget(ctx, 'POWER-3', 2, DAY, ctx.lim.regime2_per_day, 'day',
                          st.day_offset_s, lambda c: st.regime2_used(ctx.readings, c))


@_check('POWER-4')
def _power4(ctx: _Context) -> Iterator[Violation]:
    """Regime 3 at most 12 h per 4-week block n_m (the equation's index is read as blocks).

    rules.start gives t0's offset into its block and the regime-3 time it used before t0.
    """
    st = ctx.rules.start
    return _regime_budget(ctx, 'POWER-4', 3, ctx.lim.regime3_period,
                          ctx.lim.regime3_per_period, '4-week block',
                          st.regime3_block_offset_s, lambda c: st.regime3_used(ctx.readings, c))


def _regime1_runs(ctx: _Context, ch: _Channel) -> Tuple[np.ndarray, np.ndarray]:
    """Maximal continuous regime-1 stretches of the channel's pointing timeline in [0, T]."""
    sa, sb, tid, _ = ch.segments(ctx.T, True, ctx.earth)
    ps: List[np.ndarray] = []
    pe: List[np.ndarray] = []
    for t in np.unique(tid).tolist():
        sel = tid == t
        x, y = ctx.regime.runs_in(t, 1, sa[sel], sb[sel])
        ps.append(x)
        pe.append(y)
    if not ps:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    s = np.concatenate(ps)
    e = np.concatenate(pe)
    order = np.argsort(s, kind='stable')
    s, e = s[order], e[order]
    if not len(s):
        return s, e
    new = np.ones(len(s), bool)
    new[1:] = s[1:] > e[:-1]           # touching pieces (segment boundaries) merge
    grp = np.cumsum(new) - 1
    rs = s[new]
    re_ = np.zeros(len(rs), np.int64)
    np.maximum.at(re_, grp, e)
    return rs, re_


def _worst_window(rs: np.ndarray, re_: np.ndarray, u: int, v: int, D: int, L: int
                  ) -> Tuple[int, int]:
    """(window start t in [u, v], longest regime-1 overlap) minimising that overlap.

    The overlap of run r with [t, t + D] is piecewise linear in t; the lower envelope's minimum
    lies at a breakpoint or a crossing of two pieces, all of which are tried (floor and ceil).
    With more than 64 runs nearby only breakpoints are tried (the amount is then a lower bound).
    """
    sel = (re_ > u) & (rs < v + D)
    s, e = rs[sel], re_[sel]
    cand = [u, v]
    cand += np.concatenate((s, e, s - D, e - D)).tolist()
    if 0 < len(s) <= 64:
        lens = np.minimum(e - s, D)
        dec = e[:, None]
        inc = s[None, :] - D
        mid = (dec + inc) / 2.0
        extra = np.concatenate((mid.ravel(), (e[:, None] - lens[None, :]).ravel(),
                                (s[:, None] - D + lens[None, :]).ravel()))
        cand += np.floor(extra).astype(np.int64).tolist() + np.ceil(extra).astype(
            np.int64).tolist()
    t = np.unique(np.clip(np.array(cand, np.int64), u, v))
    if len(s):
        ov = np.minimum(e[:, None], t[None, :] + D) - np.maximum(s[:, None], t[None, :])
        best = np.maximum(ov, 0).max(axis=0)
    else:
        best = np.zeros(len(t), np.int64)
    n = int(np.argmin(best))
    return int(t[n]), int(best[n])


def _regime1_event_runs(ctx: _Context, ch: _Channel) -> Tuple[np.ndarray, np.ndarray]:
    """POWER-5 as written: maximal runs of consecutive events whose whole span is regime 1.

    The equation asks p_1(tau_m, s_m, s_c(m)) = s_c(m) - s_m for every event m in [a, b], so
    an event counts only if all of its span [s_m, s_c(m)] (clipped to the horizon) is regime 1
    on its own target; the idle Earth before the first event is no event and does not count.
    """
    T = ctx.T
    a = np.clip(ch.s, 0, T)
    b = np.clip(ch.nxt, 0, T)
    keep = b > a
    a, b, tid = a[keep], b[keep], ch.tid[keep]
    whole = ctx.regime.seconds(tid, 1, a, b) == b - a
    a, b = a[whole], b[whole]
    if not len(a):
        return a, b
    new = np.ones(len(a), bool)
    new[1:] = a[1:] > b[:-1]           # spans of consecutive events touch
    grp = np.cumsum(new) - 1
    rs = a[new]
    re_ = np.zeros(len(rs), np.int64)
    np.maximum.at(re_, grp, b)
    return rs, re_


@_check('POWER-5')
def _power5(ctx: _Context) -> Iterator[Violation]:
    """Every 24 h window holds a continuous stretch of >= 8 h in regime 1, per channel.

    Reading: windows [t, t + 24 h] lying wholly inside [0, t_f], for every integer t (so a
    horizon shorter than 24 h is vacuous); the held pointing timeline (an image's target for at
    most 600 s after it, Earth otherwise and before the first event) must be in regime 1 for
    >= 8 h without a break inside the window. Regime-1 time counts second by second, also when
    it starts part-way through an event's held span.
    A run [a, b] with b - a >= 8 h serves exactly the window starts t in [a + 8h - 24h, b - 8h];
    the uncovered window starts are reported as one violation per maximal range.
    In the paper's reading the runs are those of whole event spans (_regime1_event_runs).
    """
    D, L, T = ctx.lim.recovery_window, ctx.lim.recovery_min, ctx.T
    if T < D:
        return
    runs = _regime1_event_runs if ctx.readings == PAPER else _regime1_runs
    for c in ctx.channels:
        rs, re_ = runs(ctx, ctx.ch[c])
        long_ = (re_ - rs) >= L
        lo = np.maximum(rs[long_] + L - D, 0)
        hi = np.minimum(re_[long_] - L, T - D)
        ok = hi >= lo
        lo, hi = lo[ok].tolist(), hi[ok].tolist()
        holes = []
        cur = 0                         # first window start not yet known to be served
        for x, y in zip(lo, hi):
            if x > cur:
                holes.append((cur, x - 1))
            cur = max(cur, y + 1)
        if cur <= T - D:
            holes.append((cur, T - D))
        for u, v in holes:
            t, best = _worst_window(rs, re_, u, v, D, L)
            yield Violation('POWER-5', f'{c}: 24 h windows starting in [{u}, {v}] hold no '
                            f'continuous {_hms(L)} in power regime 1; the worst (from {t}) '
                            f'has {_hms(best)}', time=u, amount=L - best)


@_check('POWER-6')
def _power6(ctx: _Context) -> Iterator[Violation]:
    """Imaging within 8 h of a blackout is in regime 1 only.

    Within 8 h before each blackout start and after each blackout end, every second of an
    image's span [s_i, s_c(i)] is regime 1 (p_1 = Omega), judged on the held pointing: the
    image's target for up to 600 s after it, Earth after that. Windows are clipped to
    [0, t_f]; only images are constrained (blackouts and idle Earth pointing are not).
    An unplanned outage (a safe mode, `rules.UNPLANNED_BLACKOUT_REASONS`) has only the 8 h
    after it: the guard keeps power for a planned high-draw event, and no plan can know the
    8 h before a safe mode.
    """
    G, T = ctx.lim.blackout_guard, ctx.T
    if not len(ctx.bo_s):
        return
    wins = []
    for k in range(len(ctx.bo_s)):
        s_b, e_b, ref = int(ctx.bo_s[k]), int(ctx.bo_e[k]), int(ctx.bo_ref[k])
        if not ctx.bo_unplanned[k]:     # a safe mode's 8 h before were never plannable
            wins.append((max(s_b - G, 0), min(s_b, T), ref, 'before'))
        wins.append((max(e_b, 0), min(e_b + G, T), ref, 'after'))
    for c in ctx.channels:
        ch = ctx.ch[c]
        ip = ch.img_pos
        if not len(ip):
            continue
        seg_a, seg_b, seg_t, seg_p = ch.segments(T, False, ctx.earth)
        is_image_piece = ch.kind[seg_p] == _IMAGE
        span_s, span_e = seg_a[is_image_piece], seg_b[is_image_piece]
        piece_tid, piece_pos = seg_t[is_image_piece], seg_p[is_image_piece]
        rows_i, rows_a, rows_b, rows_w = [], [], [], []
        for w, (wa, wb, _, _) in enumerate(wins):
            if wb <= wa:
                continue
            lo = int(np.searchsorted(span_e, wa, side='right'))
            hi = int(np.searchsorted(span_s, wb, side='left'))
            for n in range(lo, hi):
                x, y = max(int(span_s[n]), wa), min(int(span_e[n]), wb)
                if y > x:
                    rows_i.append(n)
                    rows_a.append(x)
                    rows_b.append(y)
                    rows_w.append(w)
        if not rows_i:
            continue
        ni = np.array(rows_i)
        a, b = np.array(rows_a, np.int64), np.array(rows_b, np.int64)
        tid = piece_tid[ni]
        r1 = ctx.regime.seconds(tid, 1, a, b)
        # One row per (image, window): an image's held piece and its Earth piece after the
        # hold are both its span [s_i, s_c(i)], so their bad seconds are summed.
        found: Dict[Tuple[int, int], List[int]] = {}
        for m in np.flatnonzero(r1 < b - a).tolist():
            t0 = ctx.regime.first_where(int(tid[m]), lambda r: r == 1, int(a[m]), int(b[m]))
            bad = int(b[m] - a[m] - r1[m])
            row = found.setdefault((int(piece_pos[ni[m]]), rows_w[m]), [t0, 0])
            row[0], row[1] = min(row[0], t0), row[1] + bad
        for (p, w), (t0, bad) in found.items():
            img = int(ch.ref[p])
            wa, wb, ref, side = wins[w]
            yield Violation('POWER-6', f'{c}: {ctx.desc(img)} points outside power regime 1 '
                            f'for {bad} s within 8 h {side} {ctx.bdesc(ref)}', images=(img,),
                            windows=(ref,), time=t0, amount=bad)


@_check('SCI-1')
def _sci1(ctx: _Context) -> Iterator[Violation]:
    """Check, per channel, that a dark image overlaps every 3 h span of imaging.

    A dark image: blocked filter, d >= 5 min.

    As written: for images i, j on one channel with s_i < e_j and e_j - s_i >= 3 h, some image
    m with f_m = blocked and d_m >= 5 min has Omega(s_i, e_j, s_m, e_m) > 0. The span is wall
    clock (filter-wheel gaps, slews and idle time count); exactly 3 h needs a dark. Idle time
    between blocks is legal because the next block opens with its dark, which overlaps any
    span reaching into that block. Blocked images under 5 min do not count as darks.

    For each image i the earliest qualifying dark ending after s_i starts at S_i; i is in
    violation iff some image ends in [s_i + 3 h, S_i]. Images sharing S_i form one dark-free
    stretch, reported once from its first start to its last end.
    """
    limit, dmin = ctx.lim.dark_every, ctx.lim.dark_min
    for c in ctx.channels:
        idx = ctx.ch[c].imgs
        if not len(idx):
            continue
        s, e = ctx.img_s[idx], ctx.img_e[idx]
        dark = np.array([ctx.blocked[i] for i in idx.tolist()]) & (ctx.img_d[idx] >= dmin)
        by_end = np.argsort(e[dark], kind='stable')
        dark_e, dark_s = e[dark][by_end], s[dark][by_end]
        never = np.iinfo(np.int64).max
        # suffix minimum of dark starts over darks ordered by end: min s_m over e_m > t
        next_dark = np.append(np.minimum.accumulate(dark_s[::-1])[::-1], never)
        S = next_dark[np.searchsorted(dark_e, s, side='right')]
        ends = np.sort(e)
        q = np.searchsorted(ends, S, side='right') - 1
        last_end = np.where(q >= 0, ends[np.maximum(q, 0)], s)    # no end: no span
        bad = np.flatnonzero(last_end - s >= limit)
        first: Dict[int, int] = {}
        for n in bad.tolist():
            key = int(S[n])
            if key not in first or s[n] < s[first[key]]:
                first[key] = n
        for key in sorted(first, key=lambda k: int(s[first[k]])):
            n = first[key]
            a, b = int(s[n]), int(last_end[n])
            inside = [int(i) for i, x, y in zip(idx.tolist(), s.tolist(), e.tolist())
                      if x < b and y > a]
            j = max(inside, key=lambda i: (int(ctx.img_e[i]) == b, -int(ctx.img_s[i])))
            yield Violation('SCI-1', f'{c}: {_hms(b - a)} from the start of '
                            f'{ctx.desc(int(idx[n]))} '
                            f'to the end of {ctx.desc(j)} with no >= {dmin} s dark image '
                            f'overlapping it (limit: below {_hms(limit)})',
                            images=tuple(inside), time=a + limit, amount=b - a - limit + 1)


@_check('SCI-2')
def _sci2(ctx: _Context) -> Iterator[Violation]:
    """Each star that is scheduled reaches its required integration per (channel, filter).

    Stars with no image at all are not required: the catalogue is a candidate list.
    """
    req = ctx.rules.star_required
    if not req:
        return
    total: Dict[Tuple[str, str, str], int] = {}
    who: Dict[Tuple[str, str, str], List[int]] = {}
    present = set()
    for i in range(len(ctx.img_s)):
        key = (ctx.tnames[ctx.img_t[i]], ctx.img_chan[i], ctx.img_f[i])
        total[key] = total.get(key, 0) + int(ctx.img_d[i])
        who.setdefault(key, []).append(i)
        present.add(key[0])
    for key in sorted(req):
        star, chan, filt = key
        need = int(req[key])
        got = total.get(key, 0)
        if star in present and got < need:
            imgs = tuple(who.get(key, ()))
            t = int(ctx.img_s[imgs[0]]) if imgs else 0
            yield Violation('SCI-2', f'{star} has {got} s on {chan}/{filt}, needs {need} s',
                            images=imgs, time=t, amount=need - got)


@_check('SCI-3')
def _sci3(ctx: _Context) -> Iterator[Violation]:
    """Check that the Earth sequence occurs at least once, wholly, inside every UTC day.

    Reading: t0 lies rules.start.day_offset_s into its UTC day, so day k is
    [k*day - offset, (k+1)*day - offset) clipped to [0, t_f]. Every day that ends inside the
    horizon is required: the full days, and a partial first day [0, day - offset) unless
    rules.start.earth_sequence_today (it had its sequence before t0). A partial last day
    cannot be required to hold a sequence it might not fit. Matching as in _Context.match.
    """
    seq = ctx.rules.earth_sequence
    st = ctx.rules.start
    off = st.day_offset_s
    days = (ctx.T + off) // DAY
    first = 1 if off and st.earth_sequence_today else 0
    served = set()
    for a, b, _ in ctx.occurrences(seq):
        k = (a + off) // DAY
        if a >= 0 and b <= (k + 1) * DAY - off:
            served.add(k)
    cands = ctx.candidates(seq)
    for k in range(first, days):
        if k in served:
            continue
        lo, hi = max(k * DAY - off, 0), (k + 1) * DAY - off
        near = cands[bisect.bisect_left(cands, lo):bisect.bisect_left(cands, hi)]
        why = ''
        if near:
            imgs, why = ctx.match(seq, near[0])
            if imgs is not None:
                why = f'the occurrence at {near[0]} does not end inside the day'
            why = f'; {len(near)} partial candidate(s), first at {near[0]}: {why}'
        part = ' (partial: t0 lies inside it)' if k == 0 and off else ''
        yield Violation('SCI-3', f'no complete {seq.name!r} sequence inside day {k} '
                        f'[{lo}, {hi}){part}{why}', time=lo, amount=1)


@_check('SCI-4')
def _sci4(ctx: _Context) -> Iterator[Violation]:
    """Each non-stellar calibration sequence occurs exactly once over the mission.

    Those still due (rules.calibration_sequences) occur exactly once, wholly inside the
    horizon; those done before t0 (rules.calibration_done_sequences) do not occur at all, not
    even partly outside the horizon. A done sequence whose target the regime table leaves out
    cannot occur (an image on an unknown target is a ScheduleError), so it is not matched.
    """
    for seq in ctx.rules.calibration_done_sequences:
        if seq.target not in ctx.tindex:
            continue
        occ = ctx.occurrences(seq)
        if occ:
            imgs = tuple(sorted(i for o in occ for i in o[2]))
            starts = ', '.join(str(o[0]) for o in occ)
            yield Violation('SCI-4', f'calibration sequence {seq.name!r} occurs {len(occ)} '
                            f'time(s) (at {starts}) but was done earlier in the mission '
                            '(before t0); exactly once is required', images=imgs,
                            time=occ[0][0], amount=len(occ))
    for seq in ctx.rules.calibration_sequences:
        occ = [o for o in ctx.occurrences(seq) if o[0] >= 0 and o[1] <= ctx.T]
        if len(occ) == 1:
            continue
        if not occ:
            cands = ctx.candidates(seq)
            why = ''
            if cands:
                _, why = ctx.match(seq, cands[0])
                why = f'; first partial candidate at {cands[0]}: {why or "outside horizon"}'
            yield Violation('SCI-4', f'calibration sequence {seq.name!r} never occurs{why}',
                            time=0, amount=1)
        else:
            imgs = tuple(sorted(i for o in occ for i in o[2]))
            starts = ', '.join(str(o[0]) for o in occ)
            yield Violation('SCI-4', f'calibration sequence {seq.name!r} occurs {len(occ)} '
                            f'times (at {starts}); exactly once is required', images=imgs,
                            time=occ[1][0], amount=len(occ) - 1)


@_check('SCI-5')
def _sci5(ctx: _Context) -> Iterator[Violation]:
    """Calibration after 21 h and before more than 24 h of cumulative Earth imaging.

    Reading: occurrences q_1..q_m of the cal sequence wholly inside the horizon, in time order.
    Per channel, Earth imaging in gap k is the sum over Earth images of their sticky span
    [s_i, s_c(i)] clipped to [end of q_k, start of q_{k+1}] (end of q_0 = t0, start of
    q_{m+1} = t_f). The gap after q_k formally starts at s_c(q_k); the calibration images are
    left out of the sum, which gives the same total, since between q_k's end and s_c(q_k)
    only q_k's own sticky span lies. Every gap <= 24 h; every gap but the last (to t_f) >= 21 h.
    The first gap also holds rules.start.earth_since_calibration(channel): the Earth imaging
    since the last calibration before t0, so both bounds apply to the sum.
    """
    lo_lim, hi_lim = ctx.lim.earth_cal_min, ctx.lim.earth_cal_max
    start = ctx.rules.start
    occ = sorted(o for o in ctx.occurrences(ctx.rules.cal_sequence)
                 if o[0] >= 0 and o[1] <= ctx.T)
    cal_images = {i for o in occ for i in o[2]}
    edges = [0] + [x for o in occ for x in (o[0], o[1])] + [ctx.T]
    gaps = [(edges[2 * k], edges[2 * k + 1]) for k in range(len(occ) + 1)]
    for c in ctx.channels:
        ch = ctx.ch[c]
        # The calibration images themselves are not counted: the gap after q_k runs from
        # s_c(q_k), and the sticky span of q_k's last image ends exactly there (this matters
        # because the sequence is Earth-pointed).
        ip = ch.img_pos[(ch.tid[ch.img_pos] == ctx.earth)
                        & ~np.isin(ch.imgs, list(cal_images))]
        es, ee = ch.s[ip], ch.nxt[ip]
        cum = np.concatenate(([0], np.cumsum(ee - es)))

        def earth_before(t: int) -> int:
            j = int(np.searchsorted(es, t, side='right')) - 1
            if j < 0:
                return 0
            return int(cum[j] + min(max(t - es[j], 0), ee[j] - es[j]))

        carried = start.earth_since_calibration(c)
        for k, (a, b) in enumerate(gaps):
            got = earth_before(b) - earth_before(a) if b > a else 0
            if k == 0:
                got += carried
            last = k == len(gaps) - 1
            to = 't_f' if last else f'calibration {k + 1} at {b}'
            if k:
                span = f'between calibration {k} ending {a} and {to}'
            elif carried:
                span = (f'since the last calibration before t0 ({_hms(carried)} of it before '
                        f't0) up to {to}')
            else:
                span = f'between t0 and {to}'
            if got > hi_lim:
                yield Violation('SCI-5', f'{c}: {_hms(got)} of Earth imaging {span} '
                                f'(limit {_hms(hi_lim)})', time=a, amount=got - hi_lim)
            if not last and got < lo_lim:
                yield Violation('SCI-5', f'{c}: only {_hms(got)} of Earth imaging {span} '
                                f'(need {_hms(lo_lim)})', time=a, amount=lo_lim - got)


assert tuple(_CHECKS) == CHECK_IDS, 'every paper id has exactly one check, in order'
