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
campaign with `campaign_room`, which stops keeping the approved star blocks inside it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import List, Sequence, Tuple

from .blocks import EARTH_KIND, STAR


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

    A star block after the freeze that overlaps a campaign slot without an Earth sequence is
    not kept: its time is where the campaign's Earth sequence can go (the cost in J is the
    repair's to report). Blocks before the freeze are kept: uplinked, never moved.
    """
    if not scenario.rules.campaigns:
        return list(approved), []
    index = {b.block_id: b for b in scenario.blocks}
    earth = [s for i, s in approved if i in index and index[i].kind == EARTH_KIND]
    open_slots = [(a, b) for c in scenario.rules.campaigns for a, b in c.slots()
                  if b > freeze_s and not any(a <= s < b for s in earth)]
    kept, freed = [], []
    for block_id, start in approved:
        block = index.get(block_id)
        if (block is not None and block.kind == STAR and start >= freeze_s
                and any(start < b and a < start + block.duration for a, b in open_slots)):
            freed.append(block_id)
        else:
            kept.append((block_id, start))
    return kept, freed


__all__ = ['CampaignCoverage', 'campaign_coverage', 'campaign_room']
