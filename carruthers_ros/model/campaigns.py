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
"""Storm campaigns in a plan: how much of each a schedule covers, and room for them.

A campaign (rules.Campaign) asks for the Earth sequence once in every slot of its span. It
is a science goal, not a constraint: `campaign_coverage` counts the slots a plan covers (from
its placements, apart from the mask that placed them), and a replan makes room for a new
campaign with `campaign_room`, which stops keeping the approved star blocks in the way of an Earth
sequence in each open slot.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import List, Sequence, Tuple

from .blocks import EARTH_KIND, STAR


#: How far before an open slot a block is in the way of its Earth sequence.
REACH_S = 1800
#: What a repair may move for a campaign: star blocks. Not the required sequences: the
#: day's Earth sequence, SCI-5, nor SCI-4's (each due once, often in a short visible stretch:
#: a freed one may find no room again before it sets).
MOVABLE = (STAR,)


@dataclass(frozen=True)
class CampaignCoverage:
    """How many of a campaign's slots hold an Earth sequence start."""

    campaign_id: str
    slots: int
    covered: int

    @property
    def share(self) -> float:
        return self.covered / self.slots if self.slots else 1.0

    def line(self) -> str:
        return (f'storm campaign {self.campaign_id}: {self.covered}/{self.slots} slots '
                f'covered ({100 * self.share:.0f} %)')


def campaign_coverage(scenario, placements: Sequence[Tuple[int, int]],
                      after_s: int = 0) -> List[CampaignCoverage]:
    """Return each campaign's coverage by ``placements`` (block index, start s from t0).

    Only the slots that start at or after ``after_s`` count (the freeze: the near term
    cannot be changed for a campaign).
    """
    starts = sorted(s for b, s in placements if scenario.blocks[b].kind == EARTH_KIND)
    out = []
    for campaign in scenario.rules.campaigns:
        slots = [(a, b) for a, b in campaign.slots() if a >= after_s]
        covered = sum(1 for a, b in slots if any(a <= s < b for s in starts))
        out.append(CampaignCoverage(campaign.campaign_id, len(slots), covered))
    return out


def campaign_room(scenario, approved: Sequence[Tuple[str, int]], freeze_s: int
                  ) -> Tuple[List[Tuple[str, int]], List[str]]:
    """Return the approved blocks a replan keeps with the campaigns in force, and those freed.

    For each campaign slot without an Earth sequence (after the freeze), the approved blocks
    in the way of one are not kept: those overlapping the stretch of the slot, as long as an
    Earth sequence and ``REACH_S`` either side (the slews), with the fewest star blocks to
    clear; a stretch with a required sequence (``MOVABLE``) is not cleared.
    The repair then places the campaign's sequence there, and what was freed where it fits;
    the cost in J is the repair's to report. Blocks before the freeze are kept: uplinked.
    """
    if not scenario.rules.campaigns:
        return list(approved), []
    index = {b.block_id: b for b in scenario.blocks}
    earth_s = scenario.rules.earth_sequence.duration + REACH_S
    placed = [(i, s, index[i]) for i, s in approved if i in index]
    earth = [s for _, s, block in placed if block.kind == EARTH_KIND]
    freed_at = set()
    for campaign in scenario.rules.campaigns:
        for a, b in campaign.slots():
            if b <= freeze_s or any(a <= s < b for s in earth):
                continue
            lo = max(a, freeze_s)
            starts = sorted({lo} | {s + blk.duration for _, s, blk in placed
                                    if lo <= s + blk.duration < b})
            best = None
            for x in starts:
                if x + earth_s > b + REACH_S:
                    break
                cost, hit = 0, []
                for i, s, blk in placed:
                    if s < x + earth_s and x - REACH_S < s + blk.duration:
                        if blk.kind not in MOVABLE or s < freeze_s:
                            cost = None
                            break
                        cost += 1
                        hit.append((i, s))
                if cost is not None and (best is None or cost < best[0]):
                    best = (cost, hit)
            if best is not None:
                freed_at.update(best[1])
    kept = [(i, s) for i, s in approved if (i, s) not in freed_at]
    return kept, [i for i, s in approved if (i, s) in freed_at]


__all__ = ['CampaignCoverage', 'campaign_coverage', 'campaign_room']
