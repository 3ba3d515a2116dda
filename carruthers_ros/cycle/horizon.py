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
"""The node set's horizon on the ROS clock, and the span a first plan may cover.

Two rules, pure functions of times (no ROS), shared by the constraint input node (which
defines the horizon), the scheduler (which plans it) and the validators (which judge a
schedule on the span it covers):

- ``clock_horizon``: the horizon that follows the clock starts at 00:00 UTC of the day that
  contains now and lasts the configured number of days (cut at the mission's end); a now
  outside the mission's dates is a ``MissionStateError`` (model/mission.py
  ``MissionDates.check_horizon``).
- ``first_plan_start``: a first plan (no approved plan of this horizon yet) puts nothing
  before mission time + the uplink lead, the rule a replan's freeze applies. It starts at the
  first 00:00 UTC at or after that instant: a planned horizon starts at 00:00 UTC (SCI-3's
  Earth sequence and POWER-3's regime-2 budget count UTC days), and a first plan knows
  nothing of what the spacecraft did earlier in the day. Its schedule covers
  [that day boundary, horizon end); a replan repairs the same span.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime, timedelta, timezone
from typing import Optional, Sequence, Tuple

from carruthers_ros.model.mission import MissionDates, MissionStateError

DAY_S = 86400
# A blackout window relative to a span's start: (start s, duration s, reason, window id).
Window = Tuple[int, int, str, str]


@dataclass(frozen=True)
class Span:
    """A stretch of the horizon a schedule covers: [start, end), both aware UTC datetimes."""

    start: datetime
    end: datetime

    @property
    def start_utc(self) -> str:
        return _iso(self.start)

    @property
    def end_utc(self) -> str:
        return _iso(self.end)


def day_start(t: datetime) -> datetime:
    """00:00 UTC of the day that contains ``t`` (an aware datetime)."""
    u = t.astimezone(timezone.utc)
    return u.replace(hour=0, minute=0, second=0, microsecond=0)


def clock_horizon(now: datetime, days: int, dates: MissionDates) -> Span:
    """Return the horizon that contains ``now``: from 00:00 UTC of its day, ``days`` long.

    Cut at the mission's end. ``MissionStateError`` (a ValueError) when ``now`` lies outside
    the mission's dates, or what is left of it is shorter than a day.
    """
    if int(days) < 1:
        raise MissionStateError(f'horizon length {days} days: a horizon lasts at least a day')
    start = day_start(now)
    end = min(start + timedelta(days=int(days)), dates.end)
    if not dates.launch <= now.astimezone(timezone.utc) < dates.end:
        raise MissionStateError(
            f'now ({_iso(now)}) is outside the mission ({_iso(dates.launch)} to '
            f'{_iso(dates.end)}): no horizon contains it')
    dates.check_horizon(start, end)
    return Span(start, end)


def first_plan_start(horizon: Span, now: Optional[datetime], uplink_lead_s: int) -> Span:
    """Return the span of a first plan of ``horizon``: nothing before ``now`` + the lead.

    It starts at the horizon start, or at the first 00:00 UTC at or after now + lead when that
    is later. ``now`` None (unknown: a simulated clock not started yet) is no constraint, and
    neither is a now at or past the horizon's end: a horizon wholly in the past (the paper's
    month on today's wall clock) is a reproduction, planned whole as before.
    ValueError when that day boundary is at or past the end of a horizon that contains now:
    nothing is left to plan.
    """
    if now is None or now >= horizon.end:
        return horizon
    earliest = now.astimezone(timezone.utc) + timedelta(seconds=int(uplink_lead_s))
    boundary = day_start(earliest)
    if boundary < earliest:
        boundary += timedelta(days=1)
    start = max(horizon.start, boundary)
    if start >= horizon.end:
        raise ValueError(
            f'mission time {_iso(now)} + uplink lead {int(uplink_lead_s)} s leaves nothing of '
            f'the horizon {_iso(horizon.start)}..{_iso(horizon.end)} to plan (a first plan '
            f'starts at the first 00:00 UTC at or after it, {_iso(start)})')
    return Span(start, horizon.end)


def windows_in(length_s: float,
               windows: Sequence[Tuple[float, int, str, str]]) -> Tuple[Window, ...]:
    """Blackout windows (start s from a span's start, duration s, reason, id) inside the span.

    ``length_s`` is the span's length. Windows that end before the span are left out, one
    under way at its start is cut to begin there, one running past its end is cut there: the
    scenario of the span holds each part that lies inside it. Starts are rounded to the second.
    """
    out = []
    length = int(round(float(length_s)))
    for start, duration, reason, window_id in windows:
        a = int(round(float(start)))
        a, b = max(a, 0), min(a + int(duration), length)
        if b > a:
            out.append((a, b - a, str(reason), str(window_id)))
    return tuple(out)


def _iso(t: datetime) -> str:
    return t.astimezone(timezone.utc).strftime('%Y-%m-%dT%H:%M:%SZ')


__all__ = ['DAY_S', 'Span', 'clock_horizon', 'day_start', 'first_plan_start', 'windows_in']
