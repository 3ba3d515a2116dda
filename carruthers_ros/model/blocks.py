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
"""Activity blocks: mission-validated image sequences placed as one decision.

Every block, whatever made it, has the same shape: a target, image templates on
both channels relative to the block start, and a footprint [start, start+duration)
that it owns on both channels. Each block starts with a 600 s idle lead-in (the
INST-6 slew and settle, which also covers INST-5's wheel move) and each channel's
images start with a >= 5 min dark image (SCI-1), with another before the wall-clock
span since the last one reaches 3 h, so a schedule of blocks that do not overlap
satisfies INST-1..7 and SCI-1 by construction: a span reaching into the next block
overlaps that block's opening dark. `certify` checks that
claim for each block once, with the independent validator (tier-1 certification).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Dict, Iterable, List, Mapping, Sequence, Tuple

from .rules import ImageTemplate, Limits, StaticSequence
from .schedule import CHANNELS, Image

STAR = 'star'
EARTH_KIND = 'earth'
CALIBRATION_TARGET = 'calibration_target'
CALIBRATION_SEQUENCE = 'calibration_sequence'

# Shortest exposure a generated block uses. Bright stars reach SNR 40 in seconds, but
# INST-7 needs consecutive images (with idle) to span >= 10 min: two 300 s exposures
# and a 30 s wheel move do, so no pair inside a block can break it.
MIN_EXPOSURE = 300


@dataclass(frozen=True)
class ActivityBlock:
    """A macro-action: images on both channels on one target, from one start time."""

    block_id: str
    kind: str
    target: str
    images: Tuple[ImageTemplate, ...]   # offsets from the block start, lead-in included

    @property
    def duration(self) -> int:
        """Footprint length: block start to the end of its last image."""
        return max(i.offset + i.duration for i in self.images)

    @property
    def first_image_offset(self) -> int:
        return min(i.offset for i in self.images)

    def place(self, start: int) -> List[Image]:
        """Return the block's images when it starts at `start` (seconds from t0)."""
        return [Image(start + t.offset, t.duration, t.channel, t.filter, self.target)
                for t in self.images]

    def images_on(self, channel: str) -> Tuple[ImageTemplate, ...]:
        return tuple(sorted((i for i in self.images if i.channel == channel),
                            key=lambda i: i.offset))

    def integration(self) -> Dict[Tuple[str, str], int]:
        """Seconds of exposure per (channel, filter)."""
        out: Dict[Tuple[str, str], int] = {}
        for i in self.images:
            out[(i.channel, i.filter)] = out.get((i.channel, i.filter), 0) + i.duration
        return out

    def sequence(self) -> StaticSequence:
        """Return the block's images as a static sequence, offsets from its first image."""
        first = self.first_image_offset
        return StaticSequence(self.block_id, self.target, tuple(
            ImageTemplate(i.offset - first, i.duration, i.channel, i.filter)
            for i in sorted(self.images, key=lambda i: (i.offset, i.channel))))


def channel_run(steps: Sequence[Tuple[str, int]], channel: str, start: int,
                limits: Limits) -> List[ImageTemplate]:
    """Lay (filter, seconds) steps back to back on one channel, 30 s between filters."""
    out: List[ImageTemplate] = []
    t = start
    previous = None
    for filter_name, seconds in steps:
        if previous is not None and filter_name != previous:
            t += limits.filter_gap
        out.append(ImageTemplate(t, int(seconds), channel, filter_name))
        t += int(seconds)
        previous = filter_name
    return out


def split_exposure(required: int, limits: Limits) -> List[int]:
    """Exposures covering `required` s: each <= 60 min (INST-3), >= MIN_EXPOSURE, on the grid."""
    n = max(1, math.ceil(required / limits.max_image))
    each = max(MIN_EXPOSURE, math.ceil(required / n / limits.step) * limits.step)
    return [each] * n


def wheel_order(positions: Mapping[str, int], start: str, needed: Iterable[str],
                n_positions: int = 6) -> List[str]:
    """Visit `needed` filters from `start` in the wheel direction with fewer moves."""
    needed = [f for f in needed if f != start]
    if not needed:
        return []
    origin = positions[start]

    def ahead(f: str, direction: int) -> int:
        return (direction * (positions[f] - origin)) % n_positions

    best = None
    for direction in (1, -1):
        order = sorted(needed, key=lambda f: ahead(f, direction))
        moves = ahead(order[-1], direction)
        if best is None or moves < best[0]:
            best = (moves, order)
    return best[1]


def with_darks(steps: List[Tuple[str, int]], dark: str, limits: Limits) -> List[Tuple[str, int]]:
    """Start with a dark image, and insert another before SCI-1's 3 h span would be reached.

    SCI-1 is judged on wall clock: from the start of the first image after a dark to the end
    of the last image before the next one, filter-wheel gaps included, the span stays below
    `dark_every`. The gaps counted here are the ones `channel_run` lays: one filter_gap
    wherever the filter changes. The next block opens with its own dark, so the span never
    reaches across a block boundary.
    """
    out = [(dark, limits.dark_min)]
    span = 0              # seconds from the first open-filter image after the last dark
    previous = dark
    for filter_name, seconds in steps:
        gap = limits.filter_gap if span and filter_name != previous else 0
        if span + gap + seconds >= limits.dark_every:
            out.append((dark, limits.dark_min))
            span, gap = 0, 0
        out.append((filter_name, seconds))
        span += gap + seconds
        previous = filter_name
    return out


def star_block(target: str, required: Mapping[Tuple[str, str], int],
               wheel: Mapping[str, Mapping[str, int]], blocked: Mapping[str, str],
               limits: Limits = Limits()) -> ActivityBlock:
    """Build the stellar block of one star from its SCI-2 integration times.

    required: (channel, filter) -> seconds for SNR 40; wheel: channel -> {filter: position}.
    Exposures are split to <= 60 min, filters visited in wheel order from the dark
    position (fewest wheel moves), and both channels start together after the lead-in.
    """
    images: List[ImageTemplate] = []
    for channel in CHANNELS:
        needed = {f: t for (c, f), t in required.items() if c == channel and t > 0}
        order = wheel_order(wheel[channel], blocked[channel], needed)
        steps = [(f, t) for f in order for t in split_exposure(needed[f], limits)]
        images += channel_run(with_darks(steps, blocked[channel], limits), channel,
                              limits.slew_gap, limits)
    return ActivityBlock(target, STAR, target, tuple(images))


def static_block(block_id: str, kind: str, sequence: StaticSequence,
                 limits: Limits = Limits()) -> ActivityBlock:
    """Build a block around a mission-defined sequence (SCI-3/4/5): lead-in, then the sequence."""
    return ActivityBlock(block_id, kind, sequence.target, tuple(
        ImageTemplate(limits.slew_gap + i.offset, i.duration, i.channel, i.filter)
        for i in sequence.images))


def sequence_from_steps(name: str, target: str, steps: Mapping[str, Sequence],
                        limits: Limits = Limits()) -> StaticSequence:
    """Build a static sequence from config steps: {channel: [[filter, seconds], ...]}.

    'both' applies one list to each channel. Filter changes get INST-5's 30 s gap,
    which is then part of the sequence (SCI-3/4 contiguity is judged on the offsets).
    """
    if not isinstance(steps, Mapping):
        raise ValueError(f'sequence {name}: steps must map channels to [filter, seconds] lists')
    per_channel: Dict[str, Sequence] = {}
    for key, value in steps.items():
        for channel in (CHANNELS if key == 'both' else (key,)):
            if channel not in CHANNELS:
                raise ValueError(f'sequence {name}: unknown channel {channel!r}')
            per_channel[channel] = value
    images: List[ImageTemplate] = []
    for channel, run in per_channel.items():
        try:
            pairs = [(str(f), int(s)) for f, s in run]
        except (TypeError, ValueError, OverflowError):
            raise ValueError(f'sequence {name}: steps must be [filter, seconds] pairs') from None
        for f, seconds in pairs:
            if seconds <= 0 or seconds > limits.max_image or seconds % limits.step:
                raise ValueError(f'sequence {name}: {channel} {f} image of {seconds} s must be '
                                 f'positive, at most {limits.max_image} s (INST-3) and a '
                                 f'multiple of {limits.step} s')
        images += channel_run(pairs, channel, 0, limits)
    if not images:
        raise ValueError(f'sequence {name}: no images')
    return StaticSequence(name, target, tuple(images))
