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
"""What every planner hands back: one schedule with its verdict and score.

The heuristics and CP-SAT (`CpsatResult` extends it) return a `PlanResult`; the
command-line tools write tables, reports and timelines from it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import List, Tuple

from carruthers_ros.model.builder import DroppedBlock
from carruthers_ros.model.schedule import Schedule
from carruthers_ros.model.validator import ValidationReport


@dataclass
class PlanResult:
    """One planned schedule with its verdict and score."""

    method: str
    schedule: Schedule
    placements: List[Tuple[int, int]]          # (block index, start s)
    report: ValidationReport
    cost: float
    wall_s: float
    variant: int = 0
    repairs: int = 0
    notes: List[str] = field(default_factory=list)
    # A repair: the kept blocks it had to drop, and why (empty for a plan from scratch).
    dropped: List[DroppedBlock] = field(default_factory=list)
    # A repair: every change inside the frozen window, one line each with its reason
    # (model.plan_changes.frozen_changes; filled by whoever compares it with the approved plan).
    frozen_changes: List[str] = field(default_factory=list)
    # A planner that fell back to another (CP-SAT to the heuristic repair), in words; '': none.
    fallback: str = ''

    @property
    def feasible(self) -> bool:
        return self.report.ok


__all__ = ['PlanResult']
