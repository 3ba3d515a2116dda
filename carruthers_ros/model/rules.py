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
"""The mission rules a schedule is judged by.

The paper's constants and the statically defined image sequences (SCI-3 Earth, SCI-4
calibration targets, SCI-5 calibration). Pure data; every planner, mask and validator reads it.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Dict, List, Mapping, Tuple

from .regimes import PowerRegimeTable

HOUR = 3600
DAY = 24 * HOUR


@dataclass(frozen=True)
class Limits:
    """Every number the paper's INST/POWER/SCI equations use, in seconds."""

    step: int = 30                      # planning grid (DRL section)
    max_image: int = HOUR               # INST-3: d_i <= 60 min
    filter_gap: int = 30                # INST-5: wheel rotation
    slew_gap: int = 600                 # INST-6: slew and settle
    min_block_span: int = 600           # INST-7: combined block >= 10 min
    power_negative_max: int = 8 * HOUR  # POWER-2
    regime2_per_day: int = 8 * HOUR     # POWER-3, per 24 h block
    regime3_per_period: int = 12 * HOUR  # POWER-4, per 4-week block
    regime3_period: int = 28 * DAY      # POWER-4 block length (t_4wk)
    recovery_window: int = DAY          # POWER-5 sliding window
    recovery_min: int = 8 * HOUR        # POWER-5 continuous regime-1 stretch
    blackout_guard: int = 8 * HOUR      # POWER-6, before and after
    dark_every: int = 3 * HOUR          # SCI-1
    dark_min: int = 5 * 60              # SCI-1 dark image length
    earth_cal_min: int = 21 * HOUR      # SCI-5 lower bound
    earth_cal_max: int = 24 * HOUR      # SCI-5 upper bound

    def with_changes(self, changes: Mapping[str, Any]) -> 'Limits':
        """Return these limits with ``changes`` (name: seconds) of ``ADJUSTABLE_LIMITS``.

        ValueError names each change refused: a limit that may not change, a value that is not
        whole seconds on the planning grid, or one outside its physical range.
        """
        bad, values = [], {}
        for name, value in dict(changes).items():
            if name not in ADJUSTABLE_LIMITS:
                bad.append(f'{name}: not a limit that may change (one of '
                           f'{", ".join(sorted(ADJUSTABLE_LIMITS))})')
                continue
            rule, low, high = ADJUSTABLE_LIMITS[name]
            if isinstance(value, bool) or not isinstance(value, int):
                bad.append(f'{name} ({rule}): {value!r} is not whole seconds')
            elif not low <= value <= high:
                bad.append(f'{name} ({rule}): {value} s is outside its physical range '
                           f'[{low}, {high}] s')
            elif value % self.step:
                bad.append(f'{name} ({rule}): {value} s is off the {self.step} s grid')
            else:
                values[name] = value
        if bad:
            raise ValueError('; '.join(bad))
        return replace(self, **values)


#: The limits a signed constraint update (or the scenario config's ``limits``) may change,
#: name: (the paper's constraint, the lowest and highest value accepted, s). The physical
#: ranges: POWER-2 a battery discharge of 1-12 h (the paper: 8 h); POWER-3 up to the whole day;
#: POWER-4 up to 3 days of a 4-week block (12 h); POWER-5 a recovery of 1 h up to its 24 h
#: window (8 h); POWER-6 a guard up to a day (8 h). Those that shape the activity blocks
#: (INST-3's image length, SCI-1's dark cadence) are not among them: a change would replace
#: the block library the approved plan is made of.
ADJUSTABLE_LIMITS: Dict[str, Tuple[str, int, int]] = {
    'power_negative_max': ('POWER-2', HOUR, 12 * HOUR),
    'regime2_per_day': ('POWER-3', 0, DAY),
    'regime3_per_period': ('POWER-4', 0, 3 * DAY),
    'recovery_min': ('POWER-5', HOUR, DAY),
    'blackout_guard': ('POWER-6', 0, DAY),
}


@dataclass(frozen=True)
class ImageTemplate:
    """One image of a static sequence, relative to the sequence start."""

    offset: int
    duration: int
    channel: str
    filter: str


@dataclass(frozen=True)
class StaticSequence:
    """A mission-defined image sequence on one target (SCI-3/4/5)."""

    name: str
    target: str
    images: Tuple[ImageTemplate, ...]

    @property
    def duration(self) -> int:
        return max(i.offset + i.duration for i in self.images)


@dataclass(frozen=True)
class HorizonStart:
    """What the mission's history leaves at a scenario's t0.

    For the rules that reach further back than the history replayed inside the scenario
    (model/mission.py).

    The replayed history (the last days before the planned horizon, frozen blocks inside the
    scenario) carries every rule that looks back at most a day; these carry the rest. All
    zero / empty: the start of the mission (and the paper's months).

    :param earth_since_calibration_s: SCI-5, (channel, seconds): Earth imaging on the channel
        since its last calibration sequence ended, up to t0, including the held Earth pointing
        of an Earth image before t0 up to the first event after t0 (the scenario does not see
        that image). A channel not named: 0.
    :param day_offset_s: t0 lies this far into its UTC day. SCI-3's and POWER-3's days are
        UTC days: day k of the scenario is [k*24 h - offset, (k+1)*24 h - offset), so with an
        offset the first day is partial.
    :param regime2_used_s: POWER-3, (reading, channel, seconds): regime-2 time already used in
        t0's day before t0 on the held pointing of that reading, including a star held across
        t0 up to the first event after it.
    :param earth_sequence_today: SCI-3: t0's day already holds its Earth sequence (before t0),
        so its partial first day needs none.
    :param regime3_block_offset_s: POWER-4: t0 lies this far into its 4-week block (blocks are
        counted from the mission epoch, not from each horizon).
    :param regime3_used_s: POWER-4, (reading, channel, seconds): regime-3 time already used in
        that block before t0 on the held pointing of that reading ('mission' or 'paper'),
        including a star held across t0 up to the first event after it.
    :param calibrations_done: SCI-4: sequence names (``cal:<target>``) executed earlier in
        the mission. "Exactly once" is over the mission: they are never due again, and one
        more occurrence is a violation.
    """

    earth_since_calibration_s: Tuple[Tuple[str, int], ...] = ()
    day_offset_s: int = 0
    regime2_used_s: Tuple[Tuple[str, str, int], ...] = ()
    earth_sequence_today: bool = False
    regime3_block_offset_s: int = 0
    regime3_used_s: Tuple[Tuple[str, str, int], ...] = ()
    calibrations_done: Tuple[str, ...] = ()

    def earth_since_calibration(self, channel: str) -> int:
        return next((s for c, s in self.earth_since_calibration_s if c == channel), 0)

    def regime3_used(self, reading: str, channel: str) -> int:
        return next((s for r, c, s in self.regime3_used_s if r == reading and c == channel), 0)

    def regime3_used_most(self) -> int:
        """Return the largest carried regime-3 use (the mask reads one span for both)."""
        return max((s for _, _, s in self.regime3_used_s), default=0)

    def regime2_used(self, reading: str, channel: str) -> int:
        return next((s for r, c, s in self.regime2_used_s if r == reading and c == channel), 0)

    def regime2_used_most(self) -> int:
        """Return the largest carried regime-2 use of t0's day."""
        return max((s for _, _, s in self.regime2_used_s), default=0)

    @property
    def is_mission_start(self) -> bool:
        return self == HorizonStart()


@dataclass(frozen=True)
class Campaign:
    """A storm campaign, a science Target of Opportunity: Earth imaging at a raised cadence.

    The Earth sequence (SCI-3's) once in every ``every_s`` slot of [start_s, end_s), seconds
    from t0: how the exosphere responds to space weather. A science goal the planners meet
    where they can (`campaign_coverage` measures it), not a constraint the validator
    enforces: a slot that cannot hold one (a blackout, the power rules) is uncovered.
    """

    campaign_id: str
    start_s: int
    end_s: int
    every_s: int

    def slots(self) -> List[Tuple[int, int]]:
        """Return the campaign's slots [a, b), each to hold one Earth sequence start."""
        return [(a, min(a + self.every_s, self.end_s))
                for a in range(self.start_s, self.end_s, self.every_s)]


#: A campaign's cadence: the Earth sequence at most every 3 h (it lasts about 2 h), at
#: least daily (SCI-3's own cadence).
CAMPAIGN_EVERY_RANGE_S = (3 * HOUR, DAY)

#: Blackout reasons of an unplanned outage: the spacecraft safed itself. POWER-6 keeps power
#: for a planned high-draw event, so the guard before such a window, which no plan could
#: know of (and which has passed by the time it is reported), does not apply; the guard
#: after it, the recovery, does.
UNPLANNED_BLACKOUT_REASONS: Tuple[str, ...] = ('safe mode',)


def is_unplanned_blackout(reason: str) -> bool:
    """Whether a blackout's reason names an unplanned outage (`UNPLANNED_BLACKOUT_REASONS`)."""
    return ' '.join(str(reason).replace('_', ' ').lower().split()) in UNPLANNED_BLACKOUT_REASONS



@dataclass
class MissionRules:
    """What a validator needs to judge a schedule, beyond the schedule itself."""

    horizon: int                                  # t_f - t_0, seconds
    regimes: PowerRegimeTable                     # p_k(tau, s, e) source
    filters: Mapping[str, Tuple[str, ...]]        # channel -> wheel positions
    blocked_filter: Mapping[str, str]             # channel -> dark position
    earth_sequence: StaticSequence                # SCI-3, daily
    calibration_sequences: Tuple[StaticSequence, ...]  # SCI-4, exactly once each
    cal_sequence: StaticSequence                  # SCI-5
    # SCI-2: (star target, channel, filter) -> required integration seconds.
    star_required: Dict[Tuple[str, str, str], int] = field(default_factory=dict)
    limits: Limits = field(default_factory=Limits)
    # The state the mission's history leaves at t0 (SCI-5, POWER-3/4, SCI-3/4 over the mission).
    start: HorizonStart = field(default_factory=HorizonStart)
    # SCI-4 sequences done earlier in the mission (start.calibrations_done): one more
    # occurrence of any of them is a violation.
    calibration_done_sequences: Tuple[StaticSequence, ...] = ()
    # Storm campaigns in force (Campaign): the Earth sequence at a raised cadence.
    campaigns: Tuple[Campaign, ...] = ()
