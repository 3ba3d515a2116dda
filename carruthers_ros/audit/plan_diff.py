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
"""What a cycle changed: blocks added, removed or moved, blackout windows, the near term.

`changes` holds a cycle's new plan against the plan in force before it (`PlanDiff`).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from typing import Any, Dict, List, Optional, Sequence, Tuple

from carruthers_ros.audit.cycle_record import _iso, _t, Cycle
from carruthers_ros.interfaces.content_hash import schedule_content_hash
from carruthers_ros.interfaces.topics import APPROVED_SCHEDULE


NEAR_TERM_DEFAULT_H = 48.0     # the near term when the cycle recorded no freeze
# A block starting again within this of its old start is the same block moved; farther, one
# removed and another added: the scheduler's rule (model.plan_changes.MOVE_MAX_S, not
# imported: that module loads the scenario model, which reading a recording does not need).
MOVE_MAX_S = 12 * 3600


@dataclass
class BlockChange:
    """One activity block the new plan added, removed or moved (times: epoch seconds)."""

    change: str                      # 'added', 'removed', 'moved'
    block_id: str
    kind: str
    target: str
    old_start: Optional[float]
    new_start: Optional[float]
    duration_s: int
    near_term: bool = False
    # Why the scheduler changed it inside the frozen window (its cycle record's reason: the
    # blackout that rules it out, or the operator's consent); '' where it recorded none.
    reason: str = ''

    @property
    def time(self) -> float:
        """When the change first matters: the earlier of the old and the new start."""
        return min(t for t in (self.old_start, self.new_start) if t is not None)

    def line(self) -> str:
        why = f': {self.reason}' if self.reason else ''
        if self.change == 'moved':
            shift = (self.new_start - self.old_start) / 3600
            return (f'{self.block_id}: {_iso(self.old_start)} -> {_iso(self.new_start)} UTC '
                    f'({shift:+.2f} h){why}')
        at = self.new_start if self.change == 'added' else self.old_start
        return f'{self.block_id} at {_iso(at)} UTC ({self.duration_s / 60:.0f} min){why}'


@dataclass
class WindowChange:
    """One blackout window added, removed or moved (start or length changed)."""

    change: str                      # 'added', 'removed', 'moved'
    window_id: str
    reason: str
    old_start: Optional[float]
    old_duration_s: Optional[int]
    new_start: Optional[float]
    new_duration_s: Optional[int]
    near_term: bool = False

    @property
    def time(self) -> float:
        return min(t for t in (self.old_start, self.new_start) if t is not None)

    def line(self) -> str:
        def where(start, duration):
            return f'{_iso(start)} UTC for {duration / 3600:.1f} h'
        head = f'{self.window_id} ({self.reason})'
        if self.change == 'moved':
            return (f'{head} {where(self.old_start, self.old_duration_s)} -> '
                    f'{where(self.new_start, self.new_duration_s)}')
        if self.change == 'added':
            return f'{head} {where(self.new_start, self.new_duration_s)}'
        return f'{head} {where(self.old_start, self.old_duration_s)}'


@dataclass
class NearTerm:
    """The stretch of time whose changes an operator must see first (epoch seconds)."""

    start: float
    end: float
    source: str                      # how the end was chosen, in words


@dataclass
class PlanDiff:
    """What a cycle's plan changes against the approved plan in force when it started.

    `blocks` and `blackouts` are sorted near term first, then by time; `blackouts` is
    None when the recording does not hold the blackout revision of the plan in force.
    """

    cycle_index: int
    planning_cycle_id: Optional[int]
    against: Optional[str]           # the plan in force, in words; None: nothing to compare
    base_cycle_id: Optional[int] = None
    base_revision: Optional[int] = None
    new_revision: Optional[int] = None
    new_plan: bool = False           # False: the cycle produced no plan (unfinished)
    new_plan_approved: bool = False
    outcome: str = ''
    cost_before: float = math.nan
    cost_after: float = math.nan
    kept: int = 0
    config_changed: bool = False
    near_term: Optional[NearTerm] = None
    blocks: List[BlockChange] = field(default_factory=list)
    blackouts: Optional[List[WindowChange]] = None
    content_sha256: str = ''         # of the new plan (interfaces.content_hash)
    base_content_sha256: str = ''

    def of(self, change: str) -> List[BlockChange]:
        return [b for b in self.blocks if b.change == change]

    @property
    def near(self) -> List[Any]:
        """Every near-term change, blackout windows first, each in time order."""
        return ([w for w in self.blackouts or [] if w.near_term]
                + [b for b in self.blocks if b.near_term])

    def as_dict(self) -> Dict[str, Any]:
        """Return the whole diff as plain values (what --diff writes as JSON).

        Every change, with its times as epoch seconds and as UTC text.
        """
        def stamp(out, key, value):
            out[key] = value
            out[key.replace('_start', '_start_utc')] = _iso(value) if value is not None else None
        out = {k: v for k, v in asdict(self).items() if k not in ('blocks', 'blackouts',
                                                                  'near_term')}
        for key in ('cost_before', 'cost_after'):
            out[key] = None if math.isnan(out[key]) else out[key]
        out['format'] = 'carruthers_ros/plan-diff/1'
        out['near_term'] = (None if self.near_term is None else
                            {'start': self.near_term.start, 'end': self.near_term.end,
                             'start_utc': _iso(self.near_term.start),
                             'end_utc': _iso(self.near_term.end),
                             'source': self.near_term.source})
        out['counts'] = {k: len(self.of(k)) for k in ('added', 'removed', 'moved')}
        out['counts']['kept'] = self.kept
        out['counts']['near_term'] = len(self.near)
        out['blocks'] = []
        for b in self.blocks:
            row = {'change': b.change, 'block_id': b.block_id, 'kind': b.kind,
                   'target': b.target, 'duration_s': b.duration_s, 'near_term': b.near_term,
                   'reason': b.reason}
            stamp(row, 'old_start', b.old_start)
            stamp(row, 'new_start', b.new_start)
            out['blocks'].append(row)
        if self.blackouts is None:
            out['blackouts'] = None
        else:
            out['blackouts'] = []
            for w in self.blackouts:
                row = {'change': w.change, 'window_id': w.window_id, 'reason': w.reason,
                       'old_duration_s': w.old_duration_s, 'new_duration_s': w.new_duration_s,
                       'near_term': w.near_term}
                stamp(row, 'old_start', w.old_start)
                stamp(row, 'new_start', w.new_start)
                out['blackouts'].append(row)
        return out


def blackout_changes(before, after) -> List[WindowChange]:
    """Blackout windows added, removed and moved (start or length changed), by id."""
    a = {w.id: w for w in (before.windows if before is not None else [])}
    b = {w.id: w for w in (after.windows if after is not None else [])}
    out = []
    for k in sorted(set(a) | set(b)):
        old, new = a.get(k), b.get(k)
        if old is not None and new is not None:
            if (_t(old.start), old.duration_s) == (_t(new.start), new.duration_s):
                continue
            change = 'moved'
        else:
            change = 'added' if old is None else 'removed'
        w = new if new is not None else old
        out.append(WindowChange(change, k, w.reason,
                                _t(old.start) if old is not None else None,
                                int(old.duration_s) if old is not None else None,
                                _t(new.start) if new is not None else None,
                                int(new.duration_s) if new is not None else None))
    return out


def block_changes(before, after) -> Tuple[List[BlockChange], int]:
    """Activity blocks added, removed and moved between two schedules.

    And how many stayed at their second. The scheduler's rule (model.plan_changes.compare_plans):
    per block id, starts in both are kept; the rest are paired in time order as moved when within
    MOVE_MAX_S of each other; what is left is removed (old only) or added (new only).
    """
    def starts(s):
        out: Dict[str, List[Any]] = {}
        for blk in (s.blocks if s is not None else []):
            out.setdefault(blk.id, []).append(blk)
        return {k: sorted(v, key=lambda blk: _t(blk.start)) for k, v in out.items()}
    a, b = starts(before), starts(after)
    changes, kept = [], 0
    for bid in sorted(set(a) | set(b)):
        old, new = a.get(bid, []), b.get(bid, [])
        same = {_t(x.start) for x in old} & {_t(x.start) for x in new}
        kept += len(same)
        old_left = [x for x in old if _t(x.start) not in same]
        new_left = [x for x in new if _t(x.start) not in same]
        i = j = 0
        while i < len(old_left) and j < len(new_left):
            o, n = old_left[i], new_left[j]
            if abs(_t(o.start) - _t(n.start)) <= MOVE_MAX_S:
                changes.append(BlockChange('moved', bid, n.kind, n.target, _t(o.start),
                                           _t(n.start), int(n.duration_s)))
                old_left.pop(i)
                new_left.pop(j)
            elif _t(o.start) < _t(n.start):
                i += 1
            else:
                j += 1
        changes += [BlockChange('added', bid, n.kind, n.target, None, _t(n.start),
                                int(n.duration_s)) for n in new_left]
        changes += [BlockChange('removed', bid, o.kind, o.target, _t(o.start), None,
                                int(o.duration_s)) for o in old_left]
    return changes, kept


def plan_in_force(cycles: Sequence[Cycle], cycle: Cycle) -> Tuple[Any, Optional[Cycle]]:
    """Return the approved schedule in force when a cycle started, and the file it was found in.

    The one carried into the cycle's own file, else the newest approval in an earlier file of the
    recording.
    """
    own = cycle.plan_in_force
    if own is not None:
        return own, cycle
    for earlier in sorted((c for c in cycles if c.index < cycle.index), key=lambda c: -c.index):
        found = [m.msg for m in earlier.on(APPROVED_SCHEDULE)]
        if found:
            return found[-1], earlier
    return None, None


def _blackouts_anywhere(cycles: Sequence[Cycle], prefer: Optional[Cycle], revision):
    for c in ([prefer] if prefer is not None else []) + list(reversed(cycles)):
        found = c.blackouts_of(revision)
        if found is not None:
            return found
    return None


def near_term(cycle: Cycle, plan, hours: Optional[float] = None) -> Optional[NearTerm]:
    """Return the near term: from mission time to the freeze the replan honoured.

    Mission time is the cycle's record, else the horizon start; the freeze is at mission time +
    uplink_lead_s (docs/replanning.md). For a cycle that recorded none, 48 h; `hours` overrides
    the length.
    """
    fin = cycle.finished
    mission = getattr(fin, 'mission_time', None) if fin is not None else None
    cs = cycle.constraint_set
    horizon = plan.horizon_start if plan is not None else (cs.horizon_start if cs else None)
    if mission is not None and mission.sec > 0:
        start, where = _t(mission), 'mission time'
    elif horizon is not None and horizon.sec > 0:
        start, where = _t(horizon), 'the horizon start (no mission time recorded)'
    else:
        return None
    if hours is not None:
        return NearTerm(start, start + hours * 3600, f'{hours:g} h from {where} (--near-term-h)')
    freeze = None
    try:
        changes = json.loads(getattr(fin, 'plan_changes_json', '') or '{}')
        if changes.get('freeze_s') and horizon is not None:
            freeze = _t(horizon) + float(changes['freeze_s'])
    except (ValueError, TypeError, AttributeError):
        freeze = None
    lead = int(getattr(fin, 'uplink_lead_s', 0) or 0) if fin is not None else 0
    if freeze is None and lead and where == 'mission time':
        freeze = start + lead
    if freeze is not None and freeze > start:
        return NearTerm(start, freeze, f'until the freeze: {where} + uplink lead '
                                       f'{(freeze - start) / 3600:g} h')
    return NearTerm(start, start + NEAR_TERM_DEFAULT_H * 3600,
                    f'{NEAR_TERM_DEFAULT_H:g} h from {where} (the cycle recorded no freeze)')


def changes(cycles: Sequence[Cycle], cycle: Cycle,
            near_term_h: Optional[float] = None) -> PlanDiff:
    """Find what the cycle's plan changes against the approved plan in force when it started."""
    new = cycle.new_plan
    diff = PlanDiff(cycle.index, cycle.cycle_id, None, new_plan=new is not None,
                    new_plan_approved=cycle.approved is not None, outcome=cycle.outcome,
                    new_revision=cycle.revision)
    if new is not None:
        diff.content_sha256 = schedule_content_hash(new)
        diff.cost_after = float(new.cost)
    base, found_in = plan_in_force(cycles, cycle)
    if base is None:
        return diff
    diff.against = (f'the approved plan in force at its start (planning cycle '
                    f'{base.planning_cycle_id}, blackout revision {base.blackout_revision})')
    diff.base_cycle_id, diff.base_revision = int(base.planning_cycle_id), \
        int(base.blackout_revision)
    diff.base_content_sha256 = schedule_content_hash(base)
    diff.cost_before = float(base.cost)
    diff.near_term = near_term(cycle, new if new is not None else base, near_term_h)
    base_blackouts = _blackouts_anywhere(cycles, found_in, base.blackout_revision)
    if base_blackouts is not None:
        diff.blackouts = blackout_changes(base_blackouts, cycle.blackout_set)
    base_cs, cs = (found_in.constraint_set if found_in is not None else None), \
        cycle.constraint_set
    diff.config_changed = (base_cs is not None and cs is not None
                           and base_cs.config_sha256 != cs.config_sha256)
    if new is not None:
        diff.blocks, diff.kept = block_changes(base, new)
    nt = diff.near_term
    for item in list(diff.blocks) + list(diff.blackouts or []):
        item.near_term = nt is not None and item.time < nt.end
    _frozen_reasons(cycle, new if new is not None else base, diff.blocks)
    order = {'removed': 0, 'moved': 1, 'added': 2}
    diff.blocks.sort(key=lambda b: (not b.near_term, b.time, order[b.change], b.block_id))
    if diff.blackouts is not None:
        diff.blackouts.sort(key=lambda w: (not w.near_term, w.time, w.window_id))
    return diff


def _frozen_reasons(cycle: Cycle, plan, blocks: Sequence[BlockChange]) -> None:
    """Give each block changed inside the frozen window the reason its cycle record names.

    The record's plan_changes_json lists them (``frozen``: block id, approved and new start
    from the horizon start, reason).
    """
    fin = cycle.finished
    try:
        frozen = json.loads(getattr(fin, 'plan_changes_json', '') or '{}').get('frozen') or []
        t0 = _t(plan.horizon_start)
        why = {}
        for c in frozen:
            for start in (c.get('start_s'), c.get('new_start_s')):
                if start is not None:
                    why.setdefault((str(c['block_id']), round(t0 + float(start))),
                                   str(c.get('reason', '')))
    except (ValueError, TypeError, AttributeError, KeyError):
        return
    for b in blocks:
        at = b.old_start if b.change != 'added' else b.new_start
        b.reason = why.get((b.block_id, round(at)), b.reason) if at is not None else b.reason


__all__ = ['BlockChange', 'MOVE_MAX_S', 'NEAR_TERM_DEFAULT_H', 'NearTerm', 'PlanDiff',
           'WindowChange', 'blackout_changes', 'block_changes', 'changes', 'near_term',
           'plan_in_force']
