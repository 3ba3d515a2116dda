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
"""The validator against a brute-force, second-by-second reading of the same equations.

Random small schedules (messy on purpose: overlaps, off-grid seconds, images past t_f) on a 2 h
horizon, with every limit scaled down so each constraint binds often. The reference expands the
regime table to one value per second and the pointing to one owner and one target per second
(held pointing: after an image its target until min(s_c(i), e_i + slew_gap), then Earth until
the next event), and evaluates each equation over all pairs / all seconds / all window starts.
The calibration sequence is on a calibration target or, half the time, Earth-pointed (SCI-5
then has to leave the sequence's own images out). The two must agree on what is violated,
where, and by how much.

The paper's reading (readings='paper') is checked the same way: the reference then holds an
image's target until the next event with no cap, and POWER-5 counts only seconds of events
whose whole span is in regime 1. SCI-1 is checked over all image pairs (wall-clock spans).
"""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, HealthCheck, settings, strategies as st

from carruthers_ros.model.regimes import PowerRegimeTable
from carruthers_ros.model.rules import (HorizonStart, ImageTemplate, Limits, MissionRules,
                                        StaticSequence)
from carruthers_ros.model.schedule import Blackout, Image, Schedule
from carruthers_ros.model.validator import validate, validate_readings

pytestmark = pytest.mark.unit

STEP = 30
T = 7200
TARGETS = ('earth', 'star:A', 'star:B', 'cal:lamp')
CHANNELS = ('NFI', 'WFI')
FILTERS = {'NFI': ('open', 'lya', 'blocked'), 'WFI': ('open', 'lya', 'blocked')}
LIM = Limits(max_image=600, filter_gap=30, slew_gap=120, min_block_span=300,
             power_negative_max=1500, regime2_per_day=900, regime3_per_period=300,
             regime3_period=1800, recovery_window=1800, recovery_min=600, blackout_guard=900,
             dark_every=1200, dark_min=60, earth_cal_min=1200, earth_cal_max=1800)
CAL_TARGETS = ('cal:lamp', 'earth')
EARTH_SEQ = StaticSequence('earth', 'earth', (ImageTemplate(0, 60, 'NFI', 'open'),))


@st.composite
def scenarios(draw):
    n_cells = T // STEP
    regime = np.zeros((len(TARGETS), n_cells), dtype=np.int8)
    for n in range(len(TARGETS)):
        # piecewise-constant rows with a few runs; Earth mostly regime 1
        cuts = sorted(draw(st.lists(st.integers(1, n_cells - 1), max_size=5, unique=True)))
        edges = [0] + cuts + [n_cells]
        for a, b in zip(edges, edges[1:]):
            w = [0.05, 0.7, 0.15, 0.1] if n == 0 else [0.15, 0.35, 0.3, 0.2]
            regime[n, a:b] = draw(st.sampled_from(
                sum(([k] * int(100 * p) for k, p in enumerate(w)), [])))
    images = []
    for _ in range(draw(st.integers(0, 14))):
        start = draw(st.integers(-2, T // 60)) * 60 + draw(st.sampled_from([0, 0, 0, 1, -1, 29]))
        dur = draw(st.sampled_from([30, 60, 119, 120, 300, 599, 600, 601]))
        images.append(Image(start, dur, draw(st.sampled_from(CHANNELS)),
                            draw(st.sampled_from(FILTERS['NFI'])),
                            draw(st.sampled_from(TARGETS))))
    cal_target = draw(st.sampled_from(CAL_TARGETS))
    for _ in range(draw(st.integers(0, 2))):
        t0 = draw(st.integers(0, T // 60)) * 60
        images.append(Image(t0, 120, 'NFI', 'blocked', cal_target))
    blackouts = []
    t = draw(st.integers(0, 3000))
    for _ in range(draw(st.integers(0, 3))):
        d = draw(st.sampled_from([60, 300, 301]))
        blackouts.append(Blackout(t, d))
        t += d + draw(st.integers(0, 3000))
    rules = MissionRules(horizon=T, regimes=PowerRegimeTable(TARGETS, regime, STEP),
                         filters=FILTERS, blocked_filter={'NFI': 'blocked', 'WFI': 'blocked'},
                         earth_sequence=EARTH_SEQ, calibration_sequences=(),
                         cal_sequence=StaticSequence('cal', cal_target, (
                             ImageTemplate(0, 120, 'NFI', 'blocked'),)),
                         limits=LIM)
    return Schedule(images=images, blackouts=blackouts), rules


class Reference:
    """Each equation evaluated the slow way."""

    def __init__(self, schedule, rules, paper=False):
        self.sch, self.rules = schedule, rules
        self.paper = paper
        self.hold = T + 10 ** 6 if paper else LIM.slew_gap
        self.tix = rules.regimes.index
        per_sec = np.repeat(rules.regimes.regime, STEP, axis=1)
        self.reg = per_sec                                    # [target, second]
        self.imgs = schedule.images
        self.bos = schedule.blackouts

    def events(self, c):
        ev = [(im.start, im.end, 0, n, self.tix[im.target]) for n, im in enumerate(self.imgs)
              if im.channel == c]
        ev += [(b.start, b.end, 1, n, self.tix['earth']) for n, b in enumerate(self.bos)]
        return sorted(ev)

    def s_c(self, ev, p):
        return ev[p + 1][0] if p + 1 < len(ev) else max(T, ev[p][0])

    def owner(self, c):
        """Event position owning each second of [0, T) (-1: Earth before the first event) and
        the target pointed at in it: the owner's own target while held (a blackout to its
        s_c, an image to e_i + slew_gap), Earth after that and before the first event."""
        ev = self.events(c)
        earth = self.tix['earth']
        sec = np.arange(T)
        starts = np.array([e[0] for e in ev], dtype=np.int64)
        own = np.searchsorted(starts, sec, side='right') - 1
        tgt = np.full(T, earth)
        for p, (_, end, kind, _, tid) in enumerate(ev):
            mine = own == p
            if kind == 0:
                mine &= sec < end + self.hold
            tgt[mine] = tid
        return ev, own, tgt

    def regime_of(self, tgt):
        return self.reg[tgt, np.arange(T)]

    # -- checks -----------------------------------------------------------------------------

    def inst(self):
        out = {k: set() for k in ('INST-1', 'INST-4', 'INST-5', 'INST-6', 'INST-8')}
        ims = self.imgs
        for i, a in enumerate(ims):
            for j, b in enumerate(ims):
                if i >= j:
                    continue
                ov = max(0, min(a.end, b.end) - max(a.start, b.start))
                gap = max(b.start - a.end, a.start - b.end)
                if a.channel == b.channel:
                    if ov > 0:
                        out['INST-1'].add((i, j, ov))
                    if a.filter != b.filter and gap < LIM.filter_gap:
                        out['INST-5'].add((i, j, LIM.filter_gap - gap))
                    if a.target != b.target and gap < LIM.slew_gap:
                        out['INST-6'].add((i, j, LIM.slew_gap - gap))
                elif ov > 0 and a.target != b.target:
                    out['INST-4'].add((i, j, ov))
            for k, b in enumerate(self.bos):
                ov = max(0, min(a.end, b.end) - max(a.start, b.start))
                if ov > 0:
                    out['INST-8'].add((i, k, ov))
        return out

    def inst7_any(self, c):
        ev = self.events(c)
        pos = [p for p, e in enumerate(ev) if e[2] == 0]
        for x in pos:
            for y in pos:
                if x == y:
                    continue
                a, b = ev[x], ev[y]
                if not (self.s_c(ev, x) - b[0] >= LIM.min_block_span
                        or self.s_c(ev, y) - a[0] >= LIM.min_block_span):
                    return True
        return False

    def power1(self):
        out = set()
        for i, im in enumerate(self.imgs):
            a, b = max(im.start, 0), min(im.end, T)
            if b > a:
                r = self.reg[self.tix[im.target], a:b]
                bad = int(np.sum((r < 1) | (r > 3)))
                if bad:
                    out.add((i, bad))
        return out

    def power2_max(self, c):
        ev = self.events(c)
        clip = [(max(e[0], 0), min(e[1], T), e[4]) for e in ev]
        clip = [x for x in clip if x[1] > x[0]]
        p1 = [int(np.sum(self.reg[t, a:b] == 1)) > 0 for a, b, t in clip]
        worst = 0
        for i, (si, _, _) in enumerate(clip):
            for j, (_, ej, _) in enumerate(clip):
                if ej - si <= LIM.power_negative_max:
                    continue
                if not any(p1[m] and min(ej, em) - max(si, sm) > 0
                           for m, (sm, em, _) in enumerate(clip)):
                    worst = max(worst, ej - si - LIM.power_negative_max)
        return worst

    def budget(self, c, k, block, limit, offset=0, carried=0):
        """Blocks [n*block - offset, (n+1)*block - offset) clipped to [0, T], the first one
        starting with ``carried`` seconds used."""
        _, own, tgt = self.owner(c)
        hit = (self.regime_of(tgt) == k) & (own >= 0)
        out = set()
        for n in range(-(-(T + offset) // block)):
            a, b = max(n * block - offset, 0), min((n + 1) * block - offset, T)
            tot = int(hit[a:b].sum()) + (carried if n == 0 else 0)
            if tot > limit:
                out.add((a, tot - limit))
        return out

    def power5(self, c):
        _, own, tgt = self.owner(c)
        r1 = (self.regime_of(tgt) == 1).astype(np.int64)
        if self.paper:
            # a second counts only if its event's whole span [s_m, s_c(m)) is regime 1
            whole = {p: bool(r1[own == p].all()) for p in np.unique(own[own >= 0]).tolist()}
            r1 = np.array([whole.get(p, False) for p in own.tolist()], dtype=np.int64)
        D, L = LIM.recovery_window, LIM.recovery_min
        # Maximal runs [a, b) of regime-1 seconds; for every window start t (seconds
        # [t, t + D)) best[t] is the longest piece of a run inside the window.
        edge = np.diff(np.concatenate(([0], r1, [0])))
        a, b = np.flatnonzero(edge == 1), np.flatnonzero(edge == -1)
        t = np.arange(T - D + 1)
        ov = np.minimum(b[:, None], t[None, :] + D) - np.maximum(a[:, None], t[None, :])
        best = np.maximum(ov, 0).max(axis=0, initial=0)
        fail = best < L
        out = set()
        t = 0
        while t < len(fail):
            if fail[t]:
                u = t
                while t < len(fail) and fail[t]:
                    t += 1
                out.add((u, int(L - best[u:t].min())))
            t += 1
        return out

    def power6(self, c):
        ev, own, tgt = self.owner(c)
        r1 = self.regime_of(tgt) == 1
        out = set()
        G = LIM.blackout_guard
        for k, b in enumerate(self.bos):
            for wa, wb in ((b.start - G, b.start), (b.end, b.end + G)):
                wa, wb = max(wa, 0), min(wb, T)
                for p, e in enumerate(ev):
                    if e[2] != 0:
                        continue
                    sel = np.zeros(T, bool)
                    sel[wa:max(wa, wb)] = True
                    sel &= own == p
                    bad = int(np.sum(sel & ~r1))
                    if bad:
                        out.add((e[3], k, bad))
        return out

    def sci1(self, c):
        """Every violating pair (i, j) and the largest span excess, over all image pairs."""
        ims = [(n, im) for n, im in enumerate(self.imgs) if im.channel == c]
        darks = [im for _, im in ims if im.filter == 'blocked' and im.duration >= LIM.dark_min]
        pairs, worst = set(), 0
        for i, a in ims:
            for j, b in ims:
                if not (a.start < b.end and b.end - a.start >= LIM.dark_every):
                    continue
                if any(min(b.end, m.end) - max(a.start, m.start) > 0 for m in darks):
                    continue
                pairs.add((i, j))
                worst = max(worst, b.end - a.start - LIM.dark_every + 1)
        return pairs, worst

    def sci5(self, c, occ, cal_imgs, carried=0):
        """Seconds owned by Earth images other than the calibration sequences' own images
        (the first gap starting with ``carried``)."""
        ev, own, _ = self.owner(c)
        earth_img = np.array([ev[p][2] == 0 and ev[p][4] == self.tix['earth']
                              and ev[p][3] not in cal_imgs if p >= 0
                              else False for p in own.tolist()])
        edges = [0] + [x for o in occ for x in o] + [T]
        out = set()
        for k in range(len(occ) + 1):
            a, b = edges[2 * k], edges[2 * k + 1]
            got = int(earth_img[a:max(a, b)].sum()) + (carried if k == 0 else 0)
            if got > LIM.earth_cal_max:
                out.add((a, got - LIM.earth_cal_max))
            if k < len(occ) and got < LIM.earth_cal_min:
                out.add((a, LIM.earth_cal_min - got))
        return out


def _by(report, cid):
    return [v for v in report.violations if v.constraint == cid]


def _chan(v):
    return v.message.split(':')[0]


def _agree(schedule, rules, readings):
    rep = validate(schedule, rules, readings=readings)
    ref = Reference(schedule, rules, paper=readings == 'paper')
    inst = ref.inst()
    for cid in ('INST-1', 'INST-4', 'INST-5', 'INST-6'):
        assert {(v.images[0], v.images[1], v.amount) for v in _by(rep, cid)} == inst[cid], cid
    assert {(v.images[0], v.windows[0], v.amount) for v in _by(rep, 'INST-8')} == \
        inst['INST-8']
    assert {(v.images[0], v.amount) for v in _by(rep, 'POWER-1')} == ref.power1()
    for c in CHANNELS:
        assert bool([v for v in _by(rep, 'INST-7') if v.images[0] in
                     [n for n, im in enumerate(ref.imgs) if im.channel == c]]) == \
            ref.inst7_any(c), c
        got2 = [v.amount for v in _by(rep, 'POWER-2') if _chan(v) == c]
        assert max(got2, default=0) == ref.power2_max(c), c
        start = rules.start
        for cid, k, block, limit, off, used in (
                ('POWER-3', 2, 86400, LIM.regime2_per_day, start.day_offset_s,
                 start.regime2_used(readings, c)),
                ('POWER-4', 3, LIM.regime3_period, LIM.regime3_per_period,
                 start.regime3_block_offset_s, start.regime3_used(readings, c))):
            got = {(v.time, v.amount) for v in _by(rep, cid) if _chan(v) == c}
            assert got == ref.budget(c, k, block, limit, off, used), (cid, c)
        assert {(v.time, v.amount) for v in _by(rep, 'POWER-5') if _chan(v) == c} == \
            ref.power5(c), c
        assert {(v.images[0], v.windows[0], v.amount) for v in _by(rep, 'POWER-6')
                if _chan(v) == c} == ref.power6(c), c
        # a one-template sequence: every matching image is an occurrence (of identical
        # images, the first one in the schedule is the sequence's image)
        cal = {}
        for n, im in enumerate(ref.imgs):
            if (im.target == rules.cal_sequence.target and im.channel == 'NFI'
                    and im.duration == 120 and im.filter == 'blocked'
                    and im.start >= 0 and im.end <= T):
                cal.setdefault((im.start, im.end), n)
        assert {(v.time, v.amount) for v in _by(rep, 'SCI-5') if _chan(v) == c} == \
            ref.sci5(c, sorted(cal), set(cal.values()), start.earth_since_calibration(c)), c

        rows = [v for v in _by(rep, 'SCI-1') if _chan(v) == c]
        pairs, worst = ref.sci1(c)
        assert max((v.amount for v in rows), default=0) == worst, c
        assert all(any(i in v.images and j in v.images for v in rows) for i, j in pairs), c
        assert bool(rows) == bool(pairs), c
    return rep


@pytest.mark.slow
@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenarios())
def test_validator_matches_brute_force(scenario):
    _agree(*scenario, 'mission')


@pytest.mark.slow
@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenarios())
def test_paper_reading_matches_brute_force(scenario):
    paper = _agree(*scenario, 'paper')
    both = validate_readings(*scenario)
    assert both.ok == (validate(*scenario).ok and paper.ok)
    assert ('paper' in both.passed) == paper.ok


@st.composite
def starts(draw):
    """What a history leaves at t0: offsets that put block edges inside the 2 h horizon (or
    not), and carried use around each limit."""
    day = draw(st.one_of(st.just(0), st.integers(86400 - T, 86399), st.integers(0, 86399)))
    used = st.integers(0, 1000)
    return HorizonStart(
        earth_since_calibration_s=tuple((c, draw(st.integers(0, 2000))) for c in CHANNELS),
        day_offset_s=day,
        regime2_used_s=tuple((r, c, draw(used)) for r in ('mission', 'paper')
                             for c in CHANNELS),
        regime3_block_offset_s=draw(st.integers(0, LIM.regime3_period - 1)),
        regime3_used_s=tuple((r, c, draw(st.integers(0, 400))) for r in ('mission', 'paper')
                             for c in CHANNELS))


@pytest.mark.slow
@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenarios(), starts(), st.sampled_from(['mission', 'paper']))
def test_validator_matches_brute_force_from_a_history(scenario, start, readings):
    schedule, rules = scenario
    _agree(schedule, dataclasses.replace(rules, start=start), readings)
