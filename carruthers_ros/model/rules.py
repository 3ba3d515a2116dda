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

from dataclasses import dataclass, field
from typing import Dict, Mapping, Tuple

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
