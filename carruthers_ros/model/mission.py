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
"""The mission's state across horizons: what the executed history leaves for the next plan.

A horizon is never planned from a blank spacecraft. ``MissionState`` holds, at the end of
the executed timeline (``at``):

- the last days of that timeline (``executed`` and ``blackouts`` from ``history_start``),
  which the next scenario replays as frozen blocks before its planned horizon: every rule
  that looks back at most a day (POWER-2's chain, POWER-3's day, POWER-5's window, POWER-6's
  guard, SCI-1, SCI-3, the INST gaps) is then judged across the boundary by the mask and the
  validator exactly as inside a horizon;
- what reaches further back, at ``history_start`` (rules.HorizonStart): SCI-5's Earth-imaging
  clock, POWER-4's 4-week block and its regime-3 use, the SCI-4 targets done;
- the star data gathered before ``history_start``, so J is the retrieval over the mission's
  data and a planner optimises the marginal gain.

``advance`` computes the next state from a planned scenario and the blocks executed in it;
``horizon_scenario`` builds the scenario of the next horizon from a state. The clocks are
computed here from the timeline itself, not by the mask or the validator, so each of those
stays independent; the validator's verdict on the stitched timeline (``stitched``) is the
check that the carried numbers are right.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from datetime import datetime, timedelta, timezone
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from .blackouts import BlackoutSet, parse_utc
from .blocks import CALIBRATION_SEQUENCE, CALIBRATION_TARGET, EARTH_KIND
from .rules import DAY, HorizonStart
from .scenario import Scenario, ScenarioError, load_config, load_scenario
from .schedule import CHANNELS, EARTH, Blackout, Image, Schedule, schedule_of
from .stars import load_stars

READINGS = ('mission', 'paper')   # the validator's two readings of the held pointing


class MissionStateError(ValueError):
    """A mission history that contradicts the scenario, or a date outside the mission."""


@dataclass(frozen=True)
class MissionDates:
    """The mission's calendar (config/scenario.yaml ``mission``)."""

    launch: datetime            # the first instant a horizon may start
    epoch: datetime             # day 0 of POWER-4's 4-week blocks and the blackout cadences
    end: datetime               # the last instant a horizon may end
    month_days: int = 30        # a rolling chain's horizon: the paper's month
    history_days: int = 2       # executed history replayed before each horizon
    lookahead_days: int = 1     # a chain plans each month this far past its end (not executed)

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> 'MissionDates':
        spec = cfg.get('mission')
        if not isinstance(spec, Mapping):
            raise ScenarioError('scenario config: missing section mission '
                                '(launch_utc, epoch_utc, end_utc)')
        try:
            dates = cls(parse_utc(str(spec['launch_utc'])), parse_utc(str(spec['epoch_utc'])),
                        parse_utc(str(spec['end_utc'])), int(spec.get('month_days', 30)),
                        int(spec.get('history_days', 2)), int(spec.get('lookahead_days', 1)))
        except (KeyError, ValueError, TypeError) as exc:
            raise ScenarioError(f'scenario config mission: {exc}') from None
        if not dates.launch <= dates.epoch < dates.end:
            raise ScenarioError('scenario config mission: need launch <= epoch < end')
        if dates.month_days < 1 or dates.history_days < 1 or dates.lookahead_days < 0:
            raise ScenarioError('scenario config mission: month_days and history_days >= 1, '
                                'lookahead_days >= 0')
        for name, t in (('launch_utc', dates.launch), ('epoch_utc', dates.epoch)):
            if t.hour or t.minute or t.second or t.microsecond:
                raise ScenarioError(f'scenario config mission.{name}: must be 00:00 UTC')
        return dates

    def check_horizon(self, start: datetime, end: datetime) -> None:
        """Refuse a horizon the mission cannot plan (outside its dates, off 00:00 UTC, < a day)."""
        if start < self.launch or end > self.end:
            raise MissionStateError(
                f'horizon {_iso(start)}..{_iso(end)} is outside the mission '
                f'({_iso(self.launch)} to {_iso(self.end)})')
        if end - start < timedelta(days=1):
            raise MissionStateError(f'horizon {_iso(start)}..{_iso(end)} is shorter than a day '
                                    '(SCI-3 and SCI-5 are judged per day)')
        if start.hour or start.minute or start.second or start.microsecond:
            raise MissionStateError(f'horizon start {_iso(start)}: a horizon starts at 00:00 UTC '
                                    '(the mission day SCI-3 and POWER-3 count)')

    def regime3_block_offset(self, t: datetime) -> int:
        """Seconds into its POWER-4 block (counted from the epoch) that ``t`` lies."""
        period = 28 * DAY
        return int((t - self.epoch).total_seconds()) % period


@dataclass(frozen=True)
class ExecutedBlock:
    """An activity block the spacecraft executed (or will: it is uplinked and frozen)."""

    block_id: str
    start: datetime


@dataclass(frozen=True)
class RecordedBlackout:
    """A blackout window as it was in force, in UTC."""

    start: datetime
    duration_s: int
    reason: str = ''
    window_id: str = ''


@dataclass(frozen=True)
class StarData:
    """Integration gathered on one star through one open filter."""

    target: str
    channel: str
    filter: str
    seconds: int


@dataclass(frozen=True)
class MissionState:
    """What the executed timeline up to ``at`` leaves for the next horizon (module doc)."""

    at: datetime
    history_start: datetime
    executed: Tuple[ExecutedBlock, ...] = ()
    blackouts: Tuple[RecordedBlackout, ...] = ()
    start: HorizonStart = HorizonStart()
    star_data: Tuple[StarData, ...] = ()
    horizons_planned: int = 0

    @classmethod
    def mission_start(cls, at: Union[str, datetime]) -> 'MissionState':
        """Nothing executed yet: the first horizon starts from a fresh spacecraft at ``at``."""
        t = parse_utc(at) if isinstance(at, str) else at
        return cls(at=t, history_start=t)

    @property
    def sci4_done(self) -> Tuple[str, ...]:
        """Every SCI-4 sequence executed up to ``at`` (before the history and inside it)."""
        inside = tuple(b.block_id for b in self.executed if b.block_id.startswith('cal:'))
        return tuple(sorted(set(self.start.calibrations_done) | set(inside)))

    def star_observations(self) -> Dict[Tuple[str, str], List[Tuple[str, float]]]:
        """Return the star data before the history as J's input (combo: [(star, s)])."""
        out: Dict[Tuple[str, str], List[Tuple[str, float]]] = {}
        for d in self.star_data:
            out.setdefault((d.channel, d.filter), []).append((d.target, float(d.seconds)))
        return out

    # -- persistence (JSON, for the node set and the command line) ---------------------------

    def to_json(self) -> Dict[str, Any]:
        return {
            'at': _iso(self.at), 'history_start': _iso(self.history_start),
            'executed': [{'block_id': b.block_id, 'start': _iso(b.start)} for b in self.executed],
            'blackouts': [{'start': _iso(w.start), 'duration_s': w.duration_s,
                           'reason': w.reason, 'window_id': w.window_id}
                          for w in self.blackouts],
            'start': {'earth_since_calibration_s': [list(x) for x in
                                                    self.start.earth_since_calibration_s],
                      'day_offset_s': self.start.day_offset_s,
                      'regime2_used_s': [list(x) for x in self.start.regime2_used_s],
                      'earth_sequence_today': self.start.earth_sequence_today,
                      'regime3_block_offset_s': self.start.regime3_block_offset_s,
                      'regime3_used_s': [list(x) for x in self.start.regime3_used_s],
                      'calibrations_done': list(self.start.calibrations_done)},
            'star_data': [[d.target, d.channel, d.filter, d.seconds] for d in self.star_data],
            'horizons_planned': self.horizons_planned,
        }

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> 'MissionState':
        try:
            s = data['start']
            start = HorizonStart(
                tuple((str(c), int(v)) for c, v in s['earth_since_calibration_s']),
                int(s['day_offset_s']),
                tuple((str(r), str(c), int(v)) for r, c, v in s['regime2_used_s']),
                bool(s['earth_sequence_today']),
                int(s['regime3_block_offset_s']),
                tuple((str(r), str(c), int(v)) for r, c, v in s['regime3_used_s']),
                tuple(str(n) for n in s['calibrations_done']))
            state = cls(
                at=parse_utc(str(data['at'])), history_start=parse_utc(str(data['history_start'])),
                executed=tuple(ExecutedBlock(str(b['block_id']), parse_utc(str(b['start'])))
                               for b in data['executed']),
                blackouts=tuple(RecordedBlackout(parse_utc(str(w['start'])), int(w['duration_s']),
                                                 str(w.get('reason', '')),
                                                 str(w.get('window_id', '')))
                                for w in data['blackouts']),
                start=start,
                star_data=tuple(StarData(str(t), str(c), str(f), int(v))
                                for t, c, f, v in data['star_data']),
                horizons_planned=int(data.get('horizons_planned', 0)))
        except (KeyError, TypeError, ValueError) as exc:
            raise MissionStateError(f'mission state: malformed ({exc!r})') from None
        state.check()
        return state

    def check(self) -> None:
        """Refuse a state that contradicts itself (times out of order, negative amounts)."""
        if self.history_start > self.at:
            raise MissionStateError('mission state: history_start is after at')
        for b in self.executed:
            if not self.history_start <= b.start < self.at:
                raise MissionStateError(f'mission state: executed block {b.block_id} at '
                                        f'{_iso(b.start)} is outside its history '
                                        f'{_iso(self.history_start)}..{_iso(self.at)}')
        if any(v < 0 for _, v in self.start.earth_since_calibration_s) or any(
                v < 0 for *_, v in self.start.regime3_used_s) or any(
                d.seconds <= 0 for d in self.star_data):
            raise MissionStateError('mission state: negative or zero amounts')


def load_dates(config: Union[str, Path, Mapping[str, Any], None] = None) -> MissionDates:
    cfg = dict(config) if isinstance(config, Mapping) else load_config(config)
    return MissionDates.from_config(cfg)


# --------------------------------------------------------------------------------------------
# The next horizon's scenario


def horizon_scenario(state: MissionState, end: Union[str, datetime],
                     config: Union[str, Path, Mapping[str, Any], None] = None,
                     cache_dir: Union[str, Path, None] = 'default',
                     max_stars: Optional[int] = None) -> Scenario:
    """Build the scenario of the horizon [state.at, end), with the history replayed before it.

    Its t0 is ``state.history_start``; the executed blocks are frozen history
    (``Scenario.history``), no new block starts before ``state.at`` (``plan_start_s``); the
    blackouts before ``state.at`` are the recorded ones.
    """
    cfg = dict(config) if isinstance(config, Mapping) else load_config(config)
    dates = MissionDates.from_config(cfg)
    end_t = parse_utc(end) if isinstance(end, str) else end
    dates.check_horizon(state.at, end_t)
    state.check()
    stars = sorted({b.block_id for b in state.executed if b.block_id.startswith('star:')})
    start = dataclasses.replace(
        state.start, regime3_block_offset_s=dates.regime3_block_offset(state.history_start),
        day_offset_s=_day_offset(state.history_start))
    try:
        scenario = load_scenario(config=cfg, start_utc=_iso(state.history_start) + 'Z',
                                 end_utc=_iso(end_t) + 'Z', cache_dir=cache_dir,
                                 max_stars=max_stars, include_stars=stars, start=start,
                                 plan_from_s=int((state.at - state.history_start)
                                                 .total_seconds()))
    except ScenarioError as exc:
        if 'history names' in str(exc):
            raise MissionStateError(f'mission history: {exc} (not an activity block of any '
                                    'scenario)') from None
        raise
    plan_start = int((state.at - state.history_start).total_seconds())
    if plan_start == 0 and not state.executed:
        return scenario
    index = {b.block_id: n for n, b in enumerate(scenario.blocks)}
    pins = []
    for b in state.executed:
        if b.block_id not in index:
            raise MissionStateError(f'mission history: block {b.block_id} is not an activity '
                                    f'block of the scenario {scenario.name}')
        s = int((b.start - state.history_start).total_seconds())
        if s % scenario.step:
            raise MissionStateError(f'mission history: {b.block_id} at {_iso(b.start)} is off '
                                    f'the {scenario.step} s grid')
        pins.append((index[b.block_id], s))
    pins.sort(key=lambda p: p[1])
    _check_apart(scenario, pins, 'mission history')
    # The blackouts in force before `at` are the recorded ones; the configured cadence
    # takes over from there (a configured window already under way at `at` is recorded).
    recorded = [Blackout(int((w.start - state.history_start).total_seconds()), w.duration_s,
                         w.reason, w.window_id) for w in state.blackouts]
    ahead = [w for w in scenario.blackouts.windows if w.start >= plan_start
             and not any(r.window_id and r.window_id == w.window_id for r in recorded)
             and not any(r.start < w.end and w.start < r.end for r in recorded)]
    windows = tuple(sorted(recorded + ahead, key=lambda w: w.start))
    try:
        scenario = scenario.with_blackouts(BlackoutSet(scenario.blackouts.revision, windows,
                                                       scenario.blackouts.reason))
    except ValueError as exc:
        raise MissionStateError(f'mission history: its blackouts do not fit the scenario: '
                                f'{exc}') from None
    return dataclasses.replace(scenario, history=tuple(pins), plan_start_s=plan_start,
                               name=f'{_iso(state.at)}..{_iso(end_t)}')


def with_planned_blackouts(scenario: Scenario, windows: Sequence[Blackout], revision: int,
                          reason: str = '', change_frozen: bool = False) -> Scenario:
    """Return ``scenario`` planned against ``windows`` (seconds from its planned start).

    The recorded windows before the planned start stay (what was in force then); ``windows``
    (a blackout revision of the planned horizon) replace everything from it. Without a history
    this is ``Scenario.with_blackouts`` of ``windows``.
    """
    p = scenario.plan_start_s
    recorded = [w for w in scenario.blackouts.windows if w.start < p] if p else []
    ahead = [Blackout(w.start + p, w.duration, w.reason, w.window_id) for w in windows]
    # A window under way at the planned start is recorded: the revision's copy (cut to
    # start there) is the same window.
    ids = {w.window_id for w in recorded if w.window_id and w.end > p}
    ahead = [w for w in ahead if not (w.window_id in ids and w.start == p)]
    return scenario.with_blackouts(BlackoutSet(int(revision), tuple(
        sorted(recorded + ahead, key=lambda w: w.start)), reason, bool(change_frozen)))


def executed_state(state: MissionState, released: Sequence[Tuple[str, datetime]],
                   windows: Sequence[RecordedBlackout], until: Union[str, datetime],
                   config: Union[str, Path, Mapping[str, Any], None] = None,
                   cache_dir: Union[str, Path, None] = 'default') -> MissionState:
    """Return the state at ``until`` after executing the released blocks from ``state.at``.

    ``released`` is the released plan in force, (block id, UTC start); its blocks that start
    in [state.at, until) are what the spacecraft executed (or will: uplinked, frozen).
    ``windows`` are the blackouts as they were in force (UTC). What a weekly cycle calls
    before it plans the next week. MissionStateError when a released block is not an activity
    block of the mission, or the blocks overlap.
    """
    cfg = dict(config) if isinstance(config, Mapping) else load_config(config)
    dates = MissionDates.from_config(cfg)
    until_t = parse_utc(until) if isinstance(until, str) else until
    if until_t <= state.at:
        raise MissionStateError(f'executed up to {_iso(until_t)}: not after the state\'s '
                                f'{_iso(state.at)}')
    # A block under way at `until` is placed whole: the scenario reaches a day past it.
    end = min(until_t + timedelta(days=1), dates.end)
    scenario = horizon_scenario(state, max(end, state.at + timedelta(days=1)), cfg,
                                cache_dir=cache_dir)
    t0, p = scenario.t0, scenario.plan_start_s
    ahead = []
    for w in windows:          # each part inside [state.at, the scenario's end)
        a = max(int((w.start - t0).total_seconds()), p)
        b = min(int((w.start - t0).total_seconds()) + w.duration_s, scenario.horizon)
        if b > a:
            ahead.append(Blackout(a - p, b - a, w.reason, w.window_id))
    scenario = with_planned_blackouts(scenario, ahead, 0, 'as in force')
    index = {b.block_id: n for n, b in enumerate(scenario.blocks)}
    placements = list(scenario.history)
    for block_id, start in released:
        if not state.at <= start < until_t:
            continue
        if block_id not in index:
            raise MissionStateError(f'released block {block_id} at {_iso(start)} is not an '
                                    f'activity block of the horizon {scenario.name}')
        placements.append((index[block_id], int((start - t0).total_seconds())))
    placements.sort(key=lambda q: q[1])
    _check_apart(scenario, placements, 'released plan')
    return advance(state, scenario, placements, until_t, cfg)


def _check_apart(scenario: Scenario, placements: Sequence[Tuple[int, int]], what: str) -> None:
    """Refuse time-ordered placements of which one starts inside the one before."""
    for (b0, s0), (b1, s1) in zip(placements, placements[1:]):
        if s1 < s0 + scenario.blocks[b0].duration:
            raise MissionStateError(
                f'{what}: {scenario.blocks[b1].block_id} at {s1} s starts inside '
                f'{scenario.blocks[b0].block_id} at {s0} s')


def mission_cost(scenario: Scenario, state: MissionState, seed: int = 0):
    """Return the science cost over the scenario's and the earlier data's stars, with that data."""
    # lazy: the cost model (scipy, the filter curves) is not needed to build a scenario
    from .cost import ScienceCost
    have = {s.target for s in scenario.stars}
    wanted = {d.target for d in state.star_data} - have
    extra = [s for s in load_stars() if s.target in wanted]
    cost = ScienceCost(scenario.instrument, list(scenario.stars) + extra, seed=seed)
    return cost.with_prior(state.star_observations()) if state.star_data else cost


# --------------------------------------------------------------------------------------------
# Advancing the state over an executed timeline


def advance(state: MissionState, scenario: Scenario, placements: Sequence[Tuple[int, int]],
            until: Union[str, datetime],
            config: Union[str, Path, Mapping[str, Any], None] = None) -> MissionState:
    """Return the state after executing ``placements`` of ``scenario`` up to ``until``.

    ``scenario`` was planned from ``state``.

    Blocks that start before ``until`` are executed (the history replayed in the scenario is
    among them). The new history starts ``history_days`` before ``until``, or at the start of
    the executed block under way then (a block is replayed whole), so it need not be 00:00:
    the clocks say how far into its UTC day and 4-week block it lies.
    """
    cfg = dict(config) if isinstance(config, Mapping) else load_config(config)
    dates = MissionDates.from_config(cfg)
    until_t = parse_utc(until) if isinstance(until, str) else until
    u = int((until_t - scenario.t0).total_seconds())
    if not scenario.plan_start_s <= u <= scenario.horizon:
        raise MissionStateError(f'advance: {_iso(until_t)} is outside the planned horizon '
                                f'{_iso(scenario.plan_start)}..{_iso(scenario.t_end)}')
    blocks = scenario.blocks
    done = sorted(((b, s) for b, s in placements if s < u), key=lambda p: p[1])
    h = _history_start(scenario, done, u, dates.history_days)
    hs = scenario.t0 + timedelta(seconds=h)
    schedule = schedule_of(scenario, done)
    day_offset, block_offset = _day_offset(hs), dates.regime3_block_offset(hs)
    start = HorizonStart(
        earth_since_calibration_s=tuple(
            (c, _earth_since_calibration(scenario, schedule, done, c, h)) for c in CHANNELS),
        day_offset_s=day_offset,
        regime2_used_s=tuple((r, c, _regime_used(scenario, schedule, c, h, r, 2, day_offset))
                             for r in READINGS for c in CHANNELS),
        earth_sequence_today=_earth_sequence_today(scenario, done, h, day_offset),
        regime3_block_offset_s=block_offset,
        regime3_used_s=tuple((r, c, _regime_used(scenario, schedule, c, h, r, 3, block_offset))
                             for r in READINGS for c in CHANNELS),
        calibrations_done=tuple(sorted(set(scenario.rules.start.calibrations_done) | {
            blocks[b].block_id for b, s in done if s < h
            and blocks[b].kind == CALIBRATION_TARGET})))
    star_data = _star_data(state, scenario, schedule, h)
    executed = tuple(ExecutedBlock(blocks[b].block_id, scenario.t0 + timedelta(seconds=s))
                     for b, s in done if s >= h)
    recorded = tuple(RecordedBlackout(scenario.t0 + timedelta(seconds=w.start), w.duration,
                                      w.reason, w.window_id)
                     for w in scenario.blackouts.windows if w.start < u and w.end > h)
    new = MissionState(until_t, hs, executed, recorded, start, star_data,
                       state.horizons_planned + 1)
    new.check()
    return new


def _history_start(scenario: Scenario, done: Sequence[Tuple[int, int]], u: int,
                   history_days: int) -> int:
    """``history_days`` before u, moved back to the start of what is under way then.

    An executed block or a blackout window under way at the history's start is replayed
    whole, so the history starts with it (and again with whatever is under way then).
    """
    spans = [(s, s + scenario.blocks[b].duration) for b, s in done]
    spans += [(w.start, w.end) for w in scenario.blackouts.windows]
    h = max(0, u - history_days * DAY)
    moved = True
    while moved and h > 0:
        moved = False
        for a, b in spans:
            if a < h < b:
                h, moved = max(0, a), True
    return h


def _events(scenario: Scenario, schedule: Schedule, channel: str
            ) -> Tuple[np.ndarray, np.ndarray, np.ndarray, List[Optional[Image]]]:
    """(start, end, next event start, image or None for a blackout) per event on a channel."""
    rows: List[Tuple[int, int, Optional[Image]]] = [
        (i.start, i.end, i) for i in schedule.images if i.channel == channel]
    rows += [(w.start, w.end, None) for w in schedule.blackouts]
    rows.sort(key=lambda r: (r[0], r[1]))
    s = np.array([r[0] for r in rows], np.int64)
    e = np.array([r[1] for r in rows], np.int64)
    nxt = np.maximum(np.append(s[1:], scenario.horizon), s)
    return s, e, nxt, [r[2] for r in rows]


def _earth_since_calibration(scenario: Scenario, schedule: Schedule,
                             done: Sequence[Tuple[int, int]], channel: str, h: int) -> int:
    """SCI-5's clock at h: Earth imaging (image to the next event) since the last calibration.

    An Earth image before h counts to the next event even past h: the next scenario does
    not see the image, so its held Earth pointing is carried here.
    """
    blocks = scenario.blocks
    cal_ends = [s + blocks[b].duration for b, s in done
                if blocks[b].kind == CALIBRATION_SEQUENCE and s + blocks[b].duration <= h]
    since = max(cal_ends) if cal_ends else None
    cal_images = {(i.start, i.channel) for b, s in done if blocks[b].kind == CALIBRATION_SEQUENCE
                  for i in blocks[b].place(s)}
    s, _, nxt, images = _events(scenario, schedule, channel)
    total = 0
    for a, b, im in zip(s.tolist(), nxt.tolist(), images):
        if im is None or im.target != EARTH or a >= h or (a, channel) in cal_images:
            continue
        lo = since if since is not None else 0
        total += max(0, b - max(a, lo))
    if since is None:
        total += scenario.rules.start.earth_since_calibration(channel)
    return int(total)


def _day_offset(t: datetime) -> int:
    return t.hour * 3600 + t.minute * 60 + t.second


def _earth_sequence_today(scenario: Scenario, done: Sequence[Tuple[int, int]], h: int,
                          offset: int) -> bool:
    """SCI-3: h's UTC day holds an Earth sequence before h."""
    day_start = h - offset
    if day_start < 0 and scenario.rules.start.earth_sequence_today:
        return True
    return any(scenario.blocks[b].kind == EARTH_KIND
               and day_start <= s + scenario.blocks[b].first_image_offset < h for b, s in done)


def _regime_used(scenario: Scenario, schedule: Schedule, channel: str, h: int, reading: str,
                 k: int, offset: int) -> int:
    """POWER-3 (k=2, h's UTC day) or POWER-4 (k=3, h's 4-week block) use before h.

    On the held pointing of ``reading``, from the start of the day or block (``offset``
    before h). A star held across h counts up to the first event after it (the next
    scenario does not see the image that points there).
    """
    step = scenario.step
    block_start = h - offset
    carried = 0
    if block_start < 0:
        # The day or block began before this scenario: what the state carried at t0 is in it.
        carried = (scenario.rules.start.regime2_used(reading, channel) if k == 2 else
                   scenario.rules.start.regime3_used(reading, channel))
        block_start = 0
    table = scenario.regimes
    earth_row = table.index[EARTH]
    s, e, nxt, images = _events(scenario, schedule, channel)
    total = carried
    slew = scenario.rules.limits.slew_gap
    for a, end, b, im in zip(s.tolist(), e.tolist(), nxt.tolist(), images):
        if a >= h:
            break
        if im is None:
            pieces = [(earth_row, a, b)]
        else:
            hold = b if reading == 'paper' else max(min(b, end + slew), a)
            pieces = [(table.index[im.target], a, hold), (earth_row, hold, b)]
        for row, x, y in pieces:
            x = max(x, block_start)
            if y > x:
                total += int(np.count_nonzero(table.regime[row, x // step:-(-y // step)] == k)
                             * step)
    return total


def _star_data(state: MissionState, scenario: Scenario, schedule: Schedule, h: int
               ) -> Tuple[StarData, ...]:
    """Return the state's star data plus the open-filter star images that start before h."""
    blocked = {(c.name, c.blocked_filter.name) for c in scenario.instrument.channels}
    acc: Dict[Tuple[str, str, str], int] = {}
    for d in state.star_data:
        acc[(d.target, d.channel, d.filter)] = acc.get((d.target, d.channel, d.filter), 0) + \
            d.seconds
    for im in schedule.images:
        if (im.start < h and im.target.startswith('star:')
                and (im.channel, im.filter) not in blocked):
            key = (im.target, im.channel, im.filter)
            acc[key] = acc.get(key, 0) + im.duration
    return tuple(StarData(t, c, f, v) for (t, c, f), v in sorted(acc.items()))


def _iso(t: datetime) -> str:
    return t.astimezone(timezone.utc).strftime('%Y-%m-%dT%H:%M:%S')


__all__ = ['MissionDates', 'MissionState', 'MissionStateError', 'ExecutedBlock',
           'RecordedBlackout', 'StarData', 'advance', 'horizon_scenario', 'load_dates',
           'executed_state', 'mission_cost', 'with_planned_blackouts']
