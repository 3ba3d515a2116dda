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
"""Blackout windows: the scenario's cadence, revisions, and checked updates.

A blackout set is immutable and numbered; an update names the revision it was made
against and is applied whole or not at all, so a rejected update leaves the current
revision exactly as it was.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import datetime, timedelta, timezone
from typing import Iterable, List, Mapping, Optional, Sequence, Tuple

from .schedule import Blackout


class BlackoutUpdateError(ValueError):
    """An update that cannot be applied; the message says why, for the operator."""


@dataclass(frozen=True)
class BlackoutSet:
    """One revision of the blackout windows, sorted by start, non-overlapping."""

    revision: int
    windows: Tuple[Blackout, ...]
    reason: str = 'scenario configuration'
    # The consent of the update that made this revision to change the frozen window (a replan
    # may then move or add blocks there; False: it only removes what the windows rule out).
    change_frozen: bool = False

    def by_id(self) -> Mapping[str, Blackout]:
        return {w.window_id: w for w in self.windows}


@dataclass(frozen=True)
class BlackoutChange:
    """An update in the model's terms (times in seconds from t0)."""

    base_revision: int
    add: Tuple[Blackout, ...] = ()
    remove: Tuple[str, ...] = ()
    shift: Tuple[Tuple[str, int], ...] = ()   # (window id, signed seconds)
    reason: str = ''
    operator_id: str = ''
    change_frozen: bool = False      # the operator's consent to change the frozen window


@dataclass(frozen=True)
class BlackoutRules:
    """What a blackout set must satisfy (config: constraints.blackouts)."""

    horizon: int
    step: int = 30
    allow_overlap: bool = False


def check_windows(windows: Sequence[Blackout], rules: BlackoutRules) -> None:
    """Raise BlackoutUpdateError naming the first bad window; return if all are good."""
    seen = set()
    for w in windows:
        label = w.window_id or '<unnamed>'
        if not w.window_id:
            raise BlackoutUpdateError('every blackout window needs an id')
        if w.window_id in seen:
            raise BlackoutUpdateError(f'duplicate blackout id {label!r}')
        seen.add(w.window_id)
        for name, value in (('start', w.start), ('duration', w.duration)):
            if isinstance(value, float) and (math.isnan(value) or math.isinf(value)):
                raise BlackoutUpdateError(f'window {label}: {name} is not a finite number')
            if int(value) != value:
                raise BlackoutUpdateError(f'window {label}: {name} {value} is not whole seconds')
        if w.duration <= 0:
            raise BlackoutUpdateError(
                f'window {label}: end is not after start (duration {w.duration} s)')
        if w.start % rules.step or w.duration % rules.step:
            raise BlackoutUpdateError(
                f'window {label}: start and duration must be multiples of {rules.step} s '
                f'(the planning grid), got start {w.start} s, duration {w.duration} s')
        if w.start < 0 or w.end > rules.horizon:
            raise BlackoutUpdateError(
                f'window {label}: [{w.start}, {w.end}] s lies outside the horizon '
                f'[0, {rules.horizon}] s')
    if not rules.allow_overlap:
        ordered = sorted(windows, key=lambda w: w.start)
        for a, b in zip(ordered, ordered[1:]):
            if b.start < a.end:
                raise BlackoutUpdateError(
                    f'windows {a.window_id} and {b.window_id} overlap by {a.end - b.start} s '
                    '(the configuration forbids overlapping blackouts)')


def check_ranges(change: BlackoutChange, rules: BlackoutRules) -> None:
    """Raise BlackoutUpdateError for a length no window of the horizon can have.

    A duration, or a shift, longer than the whole horizon. Checked before the signature: such
    a value is what a field too narrow for it leaves (a message's uint32 duration keeps only
    the low 32 bits), and reporting it as out of range says what is wrong where a failed
    signature would say "forged". Everything else is `check_windows`' and `apply_change`'s.
    """
    for w in change.add:
        if w.duration > rules.horizon:
            raise BlackoutUpdateError(
                f'window {w.window_id or "<unnamed>"}: duration {w.duration} s is out of range '
                f'(at most the horizon, {rules.horizon} s)')
    for window_id, by in change.shift:
        if isinstance(by, float) and not math.isfinite(by):
            raise BlackoutUpdateError(f'shift of {window_id!r} is not a finite number')
        if abs(by) > rules.horizon:
            raise BlackoutUpdateError(
                f'shift of {window_id!r} by {by} s is out of range (at most the horizon, '
                f'{rules.horizon} s, either way)')


def apply_change(current: BlackoutSet, change: BlackoutChange,
                 rules: BlackoutRules) -> BlackoutSet:
    """Return the next revision, or raise BlackoutUpdateError; `current` is never modified."""
    if change.base_revision != current.revision:
        raise BlackoutUpdateError(
            f'stale update: made against revision {change.base_revision}, '
            f'current revision is {current.revision}')
    if not (change.add or change.remove or change.shift):
        raise BlackoutUpdateError('empty update: nothing to add, remove or shift')
    windows = dict(current.by_id())
    for window_id in change.remove:
        if window_id not in windows:
            raise BlackoutUpdateError(f'cannot remove unknown window {window_id!r}')
        del windows[window_id]
    for window_id, by in change.shift:
        if window_id not in windows:
            raise BlackoutUpdateError(f'cannot shift unknown window {window_id!r}')
        if isinstance(by, float) and not math.isfinite(by):
            raise BlackoutUpdateError(f'shift of {window_id!r} is not a finite number')
        w = windows[window_id]
        windows[window_id] = Blackout(w.start + int(by), w.duration, w.reason, w.window_id)
        if int(by) != by or by % rules.step:
            raise BlackoutUpdateError(
                f'shift of {window_id!r} by {by} s is not a multiple of {rules.step} s')
    for w in change.add:
        if w.window_id in windows or w.window_id in change.remove:
            raise BlackoutUpdateError(f'cannot add window {w.window_id!r}: the id is taken')
        windows[w.window_id] = w
    new = sorted(windows.values(), key=lambda w: (w.start, w.window_id))
    check_windows(new, rules)
    return BlackoutSet(current.revision + 1, tuple(new), change.reason or 'operator update',
                       bool(change.change_frozen))


def parse_utc(text: str) -> datetime:
    """ISO-8601 UTC time ('2025-11-10T00:00:00Z' or '2025-11-10') as an aware datetime."""
    try:
        value = datetime.fromisoformat(str(text).replace('Z', '+00:00'))
    except ValueError:
        raise ValueError(f'not an ISO-8601 UTC time: {text!r}') from None
    if value.tzinfo is None:
        value = value.replace(tzinfo=timezone.utc)
    return value.astimezone(timezone.utc)


def cadence_windows(t0: datetime, horizon: int, cadence: Iterable[Mapping],
                    step: int = 30, epoch: Optional[datetime] = None) -> List[Blackout]:
    """Expand the configured cadence (config: scenario blackouts) into windows.

    Each entry: {reason, duration_h, every_h, first_h} for a repeating window, or
    {reason, id, start_utc, duration_h} for a single dated one (e.g. a maneuver).
    A repeating window's occurrences are at epoch + first_h + n * every_h for every
    integer n (epoch: the mission's, config mission.epoch_utc; None: t0), so every
    horizon of the mission sees the same windows under the same ids.
    Dated windows are placed first; a repeating occurrence that would overlap a window
    already placed is skipped (operations would not book a pass during a maneuver).
    Only windows wholly inside [t0, t0 + horizon) are kept: one that the horizon's start
    or end cuts is dropped, not truncated, since a truncated maneuver is not the maneuver
    (the history before a horizon records the window that was under way).
    """
    entries = list(cadence)
    out: List[Blackout] = []
    offset = 0 if epoch is None else _grid((epoch - t0).total_seconds(), step)

    def free(start: int, duration: int) -> bool:
        return all(start + duration <= w.start or w.end <= start for w in out)

    for entry in (e for e in entries if 'start_utc' in e):
        duration = _grid(float(entry['duration_h']) * 3600, step)
        start = _grid((parse_utc(entry['start_utc']) - t0).total_seconds(), step)
        if duration <= 0:
            raise ValueError(f'blackout {entry["id"]}: duration_h must be positive')
        if 0 <= start and start + duration <= horizon and free(start, duration):
            out.append(Blackout(start, duration, str(entry['reason']), str(entry['id'])))
    for entry in (e for e in entries if 'start_utc' not in e):
        reason = str(entry['reason'])
        duration = _grid(float(entry['duration_h']) * 3600, step)
        every = _grid(float(entry['every_h']) * 3600, step)
        if every <= 0:
            raise ValueError(f'blackout cadence {reason}: every_h must be positive')
        if duration <= 0:
            raise ValueError(f'blackout cadence {reason}: duration_h must be positive')
        start = offset + _grid(float(entry.get('first_h', 0)) * 3600, step)
        if start < 0 or epoch is not None:
            # The first occurrence at or after t0, found at once (walking there one period
            # at a time can take minutes for a far-off phase or epoch). Without an epoch a
            # phase after t0 is the first occurrence, as configured.
            start %= every
        while start + duration <= horizon:
            if free(start, duration):
                day = (t0 + timedelta(seconds=start)).strftime('%Y%m%dT%H%M')
                out.append(Blackout(start, duration, reason,
                                    f'{entry.get("prefix", reason)}-{day}'))
            start += every
    return sorted(out, key=lambda w: w.start)


def _grid(seconds: float, step: int) -> int:
    if not math.isfinite(seconds):
        raise ValueError(f'blackout times must be finite, got {seconds} s')
    return int(round(seconds / step)) * step
