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
"""What a replan keeps of the approved plan, and what it changed, in operators' terms.

An approved plan is a list of (block id, start s from t0). A replan starts from it:
`kept_plan_of` turns it into the builder's `KeptPlan` (the blocks to keep and the
freeze: mission time + the uplink lead), and `compare_plans` says what the new plan
did to it: blocks kept at the same second, moved, added and removed, each split into
*frozen* (approved to start before the freeze), *near a change* (within ±12 h of a
blackout window that was added, removed or changed, or of where the approved plan breaks the
constraint set in force: a tightened limit, a new storm campaign, `broken_spans`) and
*elsewhere*. `frozen_changes`
names every change inside the frozen (already uplinked) window with its reason, one line
each, for the operators: the replan's result, its status and the cycle record carry them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from datetime import timedelta
from typing import Dict, List, Optional, Sequence, Tuple

from .builder import DroppedBlock, KeptPlan
from .campaigns import campaign_coverage
from .rules import HOUR
from .schedule import Blackout, schedule_of
from .validator import validate_readings

NEAR_CHANGE_S = 12 * HOUR
MOVE_MAX_S = 12 * HOUR         # farther than this, a block is removed and another added
REGIONS = ('frozen', 'near_change', 'elsewhere')
KINDS = ('kept', 'moved', 'added', 'removed')

ApprovedBlock = Tuple[str, int]      # (block id, start s from t0)


def kept_plan_of(scenario, approved: Sequence[ApprovedBlock], freeze_s: int,
                 change_frozen: bool = False, now_s: int = 0) -> Tuple[KeptPlan, List[str]]:
    """Return the builder's KeptPlan of an approved plan.

    Also the ids the scenario does not know.

    An id missing from the scenario's block library (a library change) cannot be kept.
    ``change_frozen``: the operator's consent to change the frozen window, ``now_s`` mission
    time (`KeptPlan`).
    """
    index = {b.block_id: n for n, b in enumerate(scenario.blocks)}
    pins, unknown = [], []
    for block_id, start in approved:
        if str(block_id) in index:
            pins.append((index[str(block_id)], int(start)))
        else:
            unknown.append(str(block_id))
    return KeptPlan(tuple(sorted(pins, key=lambda p: p[1])), int(freeze_s),
                    bool(change_frozen), max(0, int(now_s))), unknown


def changed_windows(before: Sequence[Blackout], after: Sequence[Blackout]
                    ) -> List[Tuple[int, int]]:
    """(start, end) of every blackout window added, removed or changed between two sets.

    Windows are matched by id (by extent when they have none); a moved window contributes
    both its old and its new extent.
    """
    def key(w: Blackout):
        return w.window_id or f'@{w.start}+{w.duration}'
    old = {key(w): w for w in before}
    new = {key(w): w for w in after}
    out = []
    for k in sorted(set(old) | set(new)):
        a, b = old.get(k), new.get(k)
        if a is not None and b is not None and (a.start, a.duration) == (b.start, b.duration):
            continue
        out += [(w.start, w.end) for w in (a, b) if w is not None]
    return sorted(out)


def broken_spans(scenario, approved: Sequence[ApprovedBlock], after_s: int = 0
                 ) -> List[Tuple[int, int]]:
    """Where the approved plan breaks the scenario's constraint set: (start, end) s from t0.

    A changed constraint (a tightened POWER limit, a storm campaign) is a change as a moved
    blackout is, and the blocks near where the plan in force breaks it are near the change:
    each violation of the plan (with the executed history before it) from its time to its
    time plus its amount, and a storm campaign's whole span when the plan leaves one of its
    slots after ``after_s`` (the freeze) without an Earth sequence. Empty when the plan holds.
    """
    index = {b.block_id: n for n, b in enumerate(scenario.blocks)}
    placements = list(scenario.history) + [(index[str(b)], int(t)) for b, t in approved
                                           if str(b) in index]
    report = validate_readings(schedule_of(scenario, placements), scenario.rules)
    spans = [(int(v.time), int(v.time) + max(1, int(v.amount))) for v in report.violations]
    open_ = {c.campaign_id for c in campaign_coverage(scenario, placements, after_s)
             if c.covered < c.slots}
    spans += [(c.start_s, c.end_s) for c in scenario.rules.campaigns if c.campaign_id in open_]
    return sorted(spans)


@dataclass(frozen=True)
class BlockChange:
    """One approved or new block's fate in a replan.

    :param region: frozen, near_change or elsewhere (`REGIONS`).
    :param kind: kept, moved, added or removed (`KINDS`).
    :param block_id: the block's id.
    :param start: its approved start (s from t0; added: its new start).
    :param new_start: its start in the new plan (removed: None).
    """

    region: str
    kind: str
    block_id: str
    start: int
    new_start: Optional[int] = None


@dataclass
class PlanChanges:
    """What a replan did to the approved plan.

    :param counts: region -> kind -> number of blocks (regions: frozen, near_change,
        elsewhere; kinds: kept, moved, added, removed). A moved block is counted where
        it was approved; an added one where it now starts.
    :param blocks: region -> kind -> 'block id @ start s' of each (moved: old -> new).
    :param changed: (start, end) of the blackout windows that changed.
    :param freeze_s: the freeze the replan honoured (seconds from t0).
    :param cost_before: J of the approved plan; cost_after: J of the new one.
    :param entries: every block's `BlockChange`, in the order of ``blocks``.
    """

    counts: Dict[str, Dict[str, int]]
    blocks: Dict[str, Dict[str, List[str]]]
    changed: List[Tuple[int, int]] = field(default_factory=list)
    freeze_s: int = 0
    cost_before: float = float('nan')
    cost_after: float = float('nan')
    entries: List[BlockChange] = field(default_factory=list)

    def total(self, kind: str) -> int:
        return sum(self.counts[r][kind] for r in REGIONS)

    def kept_share(self, region: str) -> float:
        """Share of the region's approved blocks kept at the same second (1.0 if none)."""
        c = self.counts[region]
        approved = c['kept'] + c['moved'] + c['removed']
        return c['kept'] / approved if approved else 1.0

    def summary(self) -> str:
        parts = []
        for region in REGIONS:
            c = self.counts[region]
            approved = c['kept'] + c['moved'] + c['removed']
            parts.append(f'{region.replace("_", " ")}: {c["kept"]}/{approved} kept, '
                         f'{c["moved"]} moved, {c["removed"]} removed, {c["added"]} added')
        return (f'{"; ".join(parts)}; J {self.cost_before:.4f} -> {self.cost_after:.4f}')

    def as_dict(self) -> Dict[str, object]:
        return {'counts': self.counts, 'blocks': self.blocks,
                'changed': [list(w) for w in self.changed], 'freeze_s': self.freeze_s,
                'cost_before': self.cost_before, 'cost_after': self.cost_after}


def compare_plans(scenario, approved: Sequence[ApprovedBlock],
                  new: Sequence[ApprovedBlock], changed: Sequence[Tuple[int, int]],
                  freeze_s: int, near_s: int = NEAR_CHANGE_S,
                  cost_before: float = float('nan'), cost_after: float = float('nan')
                  ) -> PlanChanges:
    """Kept, moved, added and removed blocks of ``new`` against ``approved``, by region.

    Per block id, starts present in both are kept; the rest are paired in time order as
    moved when within ``MOVE_MAX_S`` of each other, and what is left over is removed
    (approved only) or added (new only).
    """
    duration = {b.block_id: b.duration for b in scenario.blocks}

    def region(block_id: str, start: int) -> str:
        if start < freeze_s:
            return 'frozen'
        end = start + duration.get(block_id, 0)
        if any(start < e + near_s and s - near_s < end for s, e in changed):
            return 'near_change'
        return 'elsewhere'

    counts = {r: {k: 0 for k in KINDS} for r in REGIONS}
    blocks: Dict[str, Dict[str, List[str]]] = {r: {k: [] for k in KINDS} for r in REGIONS}
    old_by: Dict[str, List[int]] = {}
    new_by: Dict[str, List[int]] = {}
    for block_id, start in approved:
        old_by.setdefault(str(block_id), []).append(int(start))
    for block_id, start in new:
        new_by.setdefault(str(block_id), []).append(int(start))

    entries: List[BlockChange] = []

    def note(r: str, kind: str, text: str, block_id: str, start: int,
             new_start: Optional[int]) -> None:
        counts[r][kind] += 1
        blocks[r][kind].append(text)
        entries.append(BlockChange(r, kind, block_id, int(start),
                                   None if new_start is None else int(new_start)))

    for block_id in sorted(set(old_by) | set(new_by)):
        old = sorted(old_by.get(block_id, ()))
        fresh = sorted(new_by.get(block_id, ()))
        same = sorted(set(old) & set(fresh))
        for s in same:
            old.remove(s)
            fresh.remove(s)
            note(region(block_id, s), 'kept', f'{block_id} @ {s}', block_id, s, s)
        # A block that starts again within MOVE_MAX_S is the same block moved; farther away,
        # (the daily Earth sequence of another day, a star observed again a week later) it
        # is one removed and another added. Pairs are taken in time order.
        i = j = 0
        while i < len(old) and j < len(fresh):
            if abs(old[i] - fresh[j]) <= MOVE_MAX_S:
                note(region(block_id, old[i]), 'moved', f'{block_id} @ {old[i]} -> {fresh[j]}',
                     block_id, old[i], fresh[j])
                old.pop(i)
                fresh.pop(j)
            elif old[i] < fresh[j]:
                i += 1
            else:
                j += 1
        for a in old:
            note(region(block_id, a), 'removed', f'{block_id} @ {a}', block_id, a, None)
        for b in fresh:
            note(region(block_id, b), 'added', f'{block_id} @ {b}', block_id, b, b)
    return PlanChanges(counts, blocks, list(changed), int(freeze_s), cost_before, cost_after,
                       entries)


def _at(scenario, seconds: int) -> str:
    """'<UTC time> (<s> s)' of a time in seconds from t0."""
    t0 = getattr(scenario, 't0', None)
    if t0 is None:
        return f'{int(seconds)} s'
    return f'{(t0 + timedelta(seconds=int(seconds))):%Y-%m-%dT%H:%M:%SZ} ({int(seconds)} s)'


@dataclass(frozen=True)
class FrozenChange:
    """One change inside the frozen (already uplinked) window, with its reason.

    :param kind: removed, moved or added.
    :param block_id: the block's id.
    :param start: its approved start (s from t0; added: its new start).
    :param new_start: its start in the new plan (removed: None).
    :param reason: why (the blackout that rules it out, named; or the consent it was made with).
    :param line: the whole change in one line, for the operators.
    """

    kind: str
    block_id: str
    start: int
    new_start: Optional[int]
    reason: str
    line: str

    def as_dict(self) -> Dict[str, object]:
        return {'kind': self.kind, 'block_id': self.block_id, 'start_s': self.start,
                'new_start_s': self.new_start, 'reason': self.reason, 'line': self.line}


def frozen_changes(scenario, changes: PlanChanges, dropped: Sequence[DroppedBlock] = (),
                   change_frozen: bool = False) -> List[FrozenChange]:
    """Every change inside the frozen window, each with its reason.

    Every approved frozen block removed or moved, and every block added (or moved) to start
    before the freeze. The reason of a removed or moved block is why the builder or the repair
    dropped it at its approved start (`DroppedBlock.reason`: the blackout that rules it out,
    named); an added or moved block also says whether the operator consented
    (``change_frozen``).
    """
    why = {(scenario.blocks[d.block].block_id, int(d.start)): d.reason for d in dropped}
    gone = [f'{scenario.blocks[d.block].block_id} @ {_at(scenario, d.start)}'
            for d in dropped if d.start < changes.freeze_s]
    consent = ('with the operator\'s consent to change the frozen day' if change_frozen else
               'WITHOUT the operator\'s consent to change the frozen day')
    out: List[FrozenChange] = []
    for e in changes.entries:
        if e.kind == 'removed' and e.region == 'frozen':
            reason = why.get((e.block_id, e.start), 'not in the new plan')
            line = f'removed frozen block {e.block_id} @ {_at(scenario, e.start)}: {reason}'
        elif e.kind == 'moved' and e.region == 'frozen':
            reason = why.get((e.block_id, e.start), 'not kept at its approved start')
            where = (f', {consent}' if e.new_start < changes.freeze_s else
                     ', out of the frozen window')
            line = (f'moved frozen block {e.block_id} @ {_at(scenario, e.start)} by '
                    f'{(e.new_start - e.start) / 3600:+.1f} h to {_at(scenario, e.new_start)}'
                    f'{where}: {reason}')
        elif e.kind in ('added', 'moved') and e.new_start < changes.freeze_s:
            reason = consent + (f', in place of {", ".join(gone[:3])}' if gone else '')
            if e.kind == 'moved':        # approved after the freeze, now starting before it
                line = (f'moved block {e.block_id} @ {_at(scenario, e.start)} into the frozen '
                        f'window, to {_at(scenario, e.new_start)}, {reason}')
            else:
                line = (f'added block {e.block_id} @ {_at(scenario, e.new_start)} inside the '
                        f'frozen window, {reason}')
        else:
            continue
        out.append(FrozenChange(e.kind, e.block_id, e.start, e.new_start, reason, line))
    return out


__all__ = ['ApprovedBlock', 'BlockChange', 'FrozenChange', 'KINDS', 'NEAR_CHANGE_S',
           'PlanChanges', 'REGIONS', 'changed_windows', 'compare_plans', 'frozen_changes',
           'kept_plan_of']
