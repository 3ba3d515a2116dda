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
"""The image-level schedule, in the paper's own terms (no ROS import).

Times are integer seconds from the horizon start t0. The paper's grid is 30 s,
but the validator must judge any second (a 29 s filter gap is a violation), so
nothing here assumes the grid.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import List, Sequence, Tuple

# The two co-aligned GCI channels: narrow-field and wide-field imager.
CHANNELS: Tuple[str, str] = ('NFI', 'WFI')

# Target naming: 'earth', 'star:HIP<n>' for calibration stars, 'cal:<name>' for
# the SCI-4 non-stellar calibration targets.
EARTH = 'earth'


@dataclass(frozen=True)
class Image:
    """One exposure i = (s_i, d_i, f_i, c_i, tau_i)."""

    start: int
    duration: int
    channel: str
    filter: str
    target: str
    # Which activity block placed it (-1: none); lets reports name the block.
    block_id: int = -1

    @property
    def end(self) -> int:
        return self.start + self.duration


@dataclass(frozen=True)
class Blackout:
    """A blackout window b = (s_b, d_b); its target is always Earth."""

    start: int
    duration: int
    reason: str = ''
    window_id: str = ''

    @property
    def end(self) -> int:
        return self.start + self.duration


@dataclass
class Schedule:
    """Images on both channels plus the blackout windows they must honour."""

    images: List[Image] = field(default_factory=list)
    blackouts: List[Blackout] = field(default_factory=list)

    def on_channel(self, channel: str) -> List[Image]:
        return sorted((i for i in self.images if i.channel == channel),
                      key=lambda i: (i.start, i.end))


def schedule_of(scenario, placements: Sequence[Tuple[int, int]]) -> Schedule:
    """Return the image-level schedule of (block index, start s) placements in a scenario.

    Each block's images, tagged with the block, and the scenario's blackout windows: what the
    validator judges and J scores, whichever planner placed the blocks.
    """
    images: List[Image] = []
    for b, start in placements:
        images += [Image(i.start, i.duration, i.channel, i.filter, i.target, b)
                   for i in scenario.blocks[b].place(start)]
    return Schedule(images, list(scenario.blackouts.windows))


def overlap(sx: int, ex: int, sy: int, ey: int) -> int:
    """Omega: the overlap duration of [sx, ex] and [sy, ey]."""
    return max(0, min(ex, ey) - max(sx, sy))
