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
"""Review an audit recording: which cycles ran, what each planned against and decided.

    ros2 run carruthers_ros review PATH                  # list the cycles
    ros2 run carruthers_ros review PATH 3                # cycle #3 of the list ('last' works)
    ros2 run carruthers_ros review PATH 3 --png t.png --html report.html --diff diff.json
    ros2 run carruthers_ros review PATH 3 --full         # every change, not the first 12
    ros2 run carruthers_ros review --recover FILE [-o OUT]

PATH is a recording (a bag directory the audit recorder wrote), one of its MCAP
files, or the directory above recordings (out/audit: the newest one is used).
Messages are decoded with the definitions stored in the recording itself, so an old
recording reads even after the message definitions changed. Truncated or damaged
files are reported as such and what is intact of them is used.

A bag directory is also held against its metadata.yaml: a file it lists that is missing,
or one it does not list (or that the audit recorder did not write), is reported. Recovery
writes a new file and never over the damaged one, nor over any existing file without
--force.

Exit status: 0 every file read is intact; 1 part of the recording is damaged (a file
truncated or corrupt, a listed file missing, metadata.yaml unreadable: what is intact is
still shown; stderr says what is wrong); 2 a file is not an MCAP file, or not one of this
recording, or PATH is no recording, or bad usage (--recover refused); 3 an output file
(--png, --timeline, --html, --diff) could not be written.
"""

from __future__ import annotations

import argparse
import base64
import html
import json
import math
import os
import sys
from dataclasses import asdict, dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

from carruthers_ros.audit import bag_format, bag_reader
from carruthers_ros.audit.plots import (PlotBlock, PlotMove, PlotWindow, plan_overlay,
                                        schedule_timeline)
from carruthers_ros.interfaces.content_hash import schedule_content_hash
from carruthers_ros.interfaces.topics import (APPROVAL_DECISION, APPROVED_SCHEDULE, BLACKOUT_SET,
                                              BLACKOUT_UPDATE, BLACKOUT_UPDATE_RESULT,
                                              CANDIDATE_SCHEDULE, CONSTRAINT_SET,
                                              OPERATOR_REQUEST, PLANNING_CYCLE, PLANNING_STATUS,
                                              RELEASED_SCHEDULE, SIGNOFF, VALIDATION_REPORT)

NEAR_TERM_DEFAULT_H = 48.0     # the near term when the cycle recorded no freeze
LISTED = 12                    # changes listed per kind without --full
# A block starting again within this of its old start is the same block moved; farther, one
# removed and another added: the scheduler's rule (model.plan_changes.MOVE_MAX_S, not
# imported: that module loads the scenario model, which reading a recording does not need).
MOVE_MAX_S = 12 * 3600
# Record keys that only a cycle's end record knows (the policy a DRL cycle chose).
_RESULT_KEYS = ('policy_path', 'policy_sha256', 'training_config_sha256', 'method',
                'scenario_fingerprint')


def _t(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def _iso(stamp_or_s) -> str:
    s = stamp_or_s if isinstance(stamp_or_s, (int, float)) else _t(stamp_or_s)
    return datetime.fromtimestamp(s, timezone.utc).strftime('%Y-%m-%d %H:%M:%S')


@dataclass
class Recorded:
    """One message of a file.

    Its topic (the one it was received on), times, decoded value, and whether it was carried
    from before the file opened (a latched value the cycle started from, on a carried topic)
    rather than received live into it.
    """

    topic: str
    log_time: int
    publish_time: int
    msg: Any
    carried: bool = False
    data: bytes = b''
    channel: Any = None
    schema: Any = None


@dataclass
class Cycle:
    """One file of a recording, read back: a planning cycle (or the time between cycles)."""

    index: int
    path: Path
    scan: bag_reader.Scan
    messages: List[Recorded] = field(default_factory=list)
    decode_errors: List[str] = field(default_factory=list)
    in_progress: bool = False      # metadata.yaml names it as a file being written
    carried: List[Dict[str, Any]] = field(default_factory=list)   # the metadata's list

    @property
    def meta(self) -> Dict[str, str]:
        return self.scan.meta(bag_format.CYCLE_METADATA)

    @property
    def end(self) -> Dict[str, str]:
        return self.scan.meta(bag_format.END_METADATA)

    @property
    def record(self) -> Dict[str, str]:
        """The cycle's metadata as the review shows it.

        The record written when the file opened, completed by what only the end of the cycle knows
        (the policy a DRL cycle used: from the file's end record, else from the recorded 'finished'
        message).
        """
        out = dict(self.meta)
        end, fin = self.end, self.finished
        for key in _RESULT_KEYS:
            if out.get(key):
                continue
            value = end.get(key) or (str(getattr(fin, key, '') or '') if fin is not None else '')
            if value:
                out[key] = value
        return out

    @property
    def kind(self) -> str:
        """'cycle', 'idle', 'foreign' (not an MCAP file) or 'unknown' (no metadata left)."""
        if self.meta.get('kind'):
            return self.meta['kind']
        if self.scan.status == 'foreign':
            return 'foreign'
        return 'cycle' if self.on(PLANNING_CYCLE, PLANNING_STATUS) else 'unknown'

    @property
    def cycle_id(self) -> Optional[int]:
        value = self.meta.get('planning_cycle_id')
        if value:
            return int(value)
        ids = [m.msg.planning_cycle_id for m in self.on(PLANNING_CYCLE, PLANNING_STATUS)]
        return ids[0] if ids and self.kind == 'cycle' else None

    def on(self, *topics: str, live: Optional[bool] = None) -> List[Recorded]:
        return [m for m in self.messages if m.topic in topics
                and (live is None or live != m.carried)]

    def mine(self, *topics: str) -> List[Recorded]:
        """Messages of this cycle (by planning_cycle_id) on these topics."""
        cid = self.cycle_id
        return [m for m in self.on(*topics, live=True)
                if getattr(m.msg, 'planning_cycle_id', None) == cid]

    @property
    def revision(self) -> Optional[int]:
        value = self.meta.get('blackout_revision')
        if value:
            return int(value)
        cand = self.candidate
        return cand.blackout_revision if cand is not None else None

    @property
    def started(self):
        return next((m.msg for m in self.mine(PLANNING_CYCLE) if m.msg.event == 'started'), None)

    @property
    def finished(self):
        return next((m.msg for m in reversed(self.mine(PLANNING_CYCLE))
                     if m.msg.event != 'started'), None)

    @property
    def candidate(self):
        found = self.mine(CANDIDATE_SCHEDULE)
        return found[-1].msg if found else None

    @property
    def approved(self):
        found = self.mine(APPROVED_SCHEDULE)
        return found[-1].msg if found else None

    @property
    def new_plan(self):
        """The cycle's plan: the approved schedule if it was approved, else its candidate.

        None: the cycle produced none in this file.
        """
        return self.approved if self.approved is not None else self.candidate

    @property
    def plan_in_force(self):
        """The approved schedule in force when the cycle started, if this file holds it.

        Carried at its start, or another cycle's approval received into it.
        """
        found = [m for m in self.on(APPROVED_SCHEDULE)
                 if m.carried or getattr(m.msg, 'planning_cycle_id', None) != self.cycle_id]
        return found[-1].msg if found else None

    @property
    def reports(self) -> Dict[str, Any]:
        out: Dict[str, Any] = {}
        for m in self.mine(VALIDATION_REPORT):
            out[m.msg.validator] = m.msg
        return out

    @property
    def decision(self):
        found = self.mine(APPROVAL_DECISION)
        return found[-1].msg if found else None

    @property
    def constraint_set(self):
        found = self.on(CONSTRAINT_SET)
        return found[-1].msg if found else None

    def blackouts_of(self, revision: Optional[int]):
        found = [m.msg for m in self.on(BLACKOUT_SET)]
        match = [b for b in found if b.revision == revision]
        return match[-1] if match else None

    @property
    def blackout_set(self):
        found = [m.msg for m in self.on(BLACKOUT_SET)]
        return self.blackouts_of(self.revision) or (found or [None])[-1]

    @property
    def statuses(self):
        return [m for m in self.mine(PLANNING_STATUS)]

    @property
    def outcome(self) -> str:
        if self.end:
            return self.end.get('outcome', '')
        decision = self.decision
        if decision is not None:
            return 'approved' if decision.approved else 'not approved'
        return 'unfinished'

    @property
    def unfinished(self) -> bool:
        """A planning cycle whose file holds no plan of it: it did not finish.

        Still running when the file ended, failed, cancelled, superseded.
        """
        return self.kind == 'cycle' and self.candidate is None


# ------------------------------------------------------------------ reading

def recording_files(path: Path) -> List[Path]:
    """Return the MCAP files of a recording path (file, bag directory, or directory of bags).

    In the recording's order (rosbag2's file index; other names after, by name).
    """
    path = Path(path)
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise FileNotFoundError(f'{path}: no such file or directory')
    files = sorted((p for p in path.glob('*.mcap') if not p.name.endswith('.recovered.mcap')),
                   key=_file_order)
    if files:
        return files
    bags = sorted(p for p in path.iterdir() if p.is_dir() and any(p.glob('*.mcap')))
    if bags:
        print(f'{path} holds {len(bags)} recording(s); using the newest, {bags[-1].name} '
              f'(others: {", ".join(b.name for b in bags[:-1]) or "none"})', file=sys.stderr)
        return recording_files(bags[-1])
    raise FileNotFoundError(f'{path}: no MCAP files (is it an audit recording?)')


def _file_order(path: Path):
    match = bag_format.ROSBAG2_FILE_PATTERN.fullmatch(path.name)
    return (0, int(match.group(1)), path.name) if match else (1, 0, path.name)


def read_cycle(path: Path, index: int = 1) -> Cycle:
    """Scan one file (recovering what is intact) and decode its messages.

    It decodes them with the message definitions stored in the file.
    """
    from mcap_ros2.decoder import DecoderFactory
    found = bag_reader.scan(path)
    cycle = Cycle(index, Path(path), found)
    factory = DecoderFactory()
    meta = found.meta(bag_format.CYCLE_METADATA)
    try:
        cycle.carried = [dict(r) for r in json.loads(meta.get('carried') or '[]')]
        # Recordings from before carried topics restated the latched state on its own
        # topics, first in the file, and listed it in 'restated'.
        restated_topics = [str(r['topic']) for r in json.loads(meta.get('restated') or '[]')]
    except (ValueError, TypeError, KeyError) as exc:
        # A damaged metadata record (outside the CRC'd chunks): the messages still decode.
        cycle.decode_errors.append(f'cycle metadata: unreadable list of carried topics ({exc})')
        cycle.carried, restated_topics = [], []
    for k, record in enumerate(found.messages):
        channel = found.channels.get(record.channel_id)
        if channel is None:
            cycle.decode_errors.append(f'message at {bag_format.utc(record.log_time)}: its '
                                       'channel definition was lost')
            continue
        schema = found.schemas.get(channel.schema_id)
        try:
            decoder = factory.decoder_for(channel.message_encoding, schema)
            value = decoder(record.data) if decoder else None
        except Exception as exc:
            cycle.decode_errors.append(
                f'{channel.topic} at {bag_format.utc(record.log_time)}: {exc}')
            continue
        topic = bag_format.source_topic(channel.topic, channel.metadata)
        carried = topic != channel.topic or (k < len(restated_topics)
                                             and restated_topics[k] == channel.topic)
        cycle.messages.append(Recorded(topic, record.log_time, record.publish_time, value,
                                       carried, record.data, channel, schema))
    return cycle


def read_recording(path) -> List[Cycle]:
    cycles = [read_cycle(p, k + 1) for k, p in enumerate(recording_files(Path(path)))]
    for c in cycles:
        c.in_progress = c.path.name in _in_progress(c.path.parent)
    return cycles


def _in_progress(directory: Path) -> List[str]:
    import yaml
    try:
        info = yaml.safe_load((directory / 'metadata.yaml').read_text())
        names = (info['rosbag2_bagfile_information'].get('custom_data') or {}).get(
            'carruthers_ros.in_progress', '')
        return [n for n in str(names or '').split(',') if n]
    except (OSError, ValueError, KeyError, TypeError, AttributeError, yaml.YAMLError):
        return []     # check_bag reports an unreadable metadata.yaml


def integrity(path, cycles: Sequence[Cycle]) -> Tuple[int, List[str]]:
    """Return the exit status the recording calls for, and one line per problem.

    The files' own damage (see `damage`), then, for a bag directory, its files held against
    its metadata.yaml (bag_reader.check_bag); for one file, whether the recorder wrote it.
    """
    status, lines = damage(cycles)
    if not cycles:
        return status, lines
    if Path(path).is_file():
        found = cycles[0].scan
        if found.status != 'foreign' and found.header is not None \
                and not bag_reader.written_by_recorder(found):
            status = 2
            lines.append(f'{cycles[0].path}: not written by the audit recorder (its MCAP '
                         f'header names {found.header.library!r})')
        return status, lines
    directory = cycles[0].path.parent
    for problem in bag_reader.check_bag(directory, {c.path.name: c.scan for c in cycles}):
        status = max(status, 2 if problem.severity == 'foreign' else 1)
        lines.append(problem.text)
    return status, lines


def damage(cycles: Sequence[Cycle]) -> Tuple[int, List[str]]:
    """Return the exit status the files call for (0 intact, 1 truncated or corrupt, 2 not MCAP).

    And one line for each damaged file saying what is wrong.
    """
    status, lines = 0, []
    for c in cycles:
        if c.scan.intact:
            continue
        status = max(status, 2 if c.scan.status == 'foreign' else 1)
        line = f'{c.path}: {c.scan.summary_line()}'
        if c.in_progress and c.scan.status == 'truncated':
            line += ' (metadata.yaml names it as a file being written: the recorder is ' \
                    'still writing it, or it stopped)'
        lines.append(line)
    return status, lines


# ------------------------------------------------------------------ what changed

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


# ------------------------------------------------------------------ release: hash and sign-off

@dataclass
class SignOff:
    """One message on the sign-off topic, as far as the review can read it."""

    file: str
    log_time: int
    fields: Dict[str, Any]
    for_this_plan: bool


def _plain(value) -> Any:
    """Return a decoded message (mcap_ros2: __slots__; rclpy) as plain values."""
    slots = getattr(type(value), '__slots__', None)
    if slots and not isinstance(value, (str, bytes)):
        names = [s.lstrip('_') for s in slots if s != '_check_fields']
        return {n: _plain(getattr(value, n)) for n in names if hasattr(value, n)}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def signoffs(cycles: Sequence[Cycle], content_sha256: str) -> List[SignOff]:
    """Every recorded sign-off verdict, marked whether it names this plan's content hash.

    Any file: operators sign after the cycle's file closed.
    """
    out = []
    for c in cycles:
        for m in c.on(SIGNOFF, live=True):
            values = _plain(m.msg)
            values = values if isinstance(values, dict) else {'value': values}
            out.append(SignOff(c.path.name, m.log_time, values, bool(content_sha256) and
                               values.get('content_sha256') == content_sha256))
    return out


def released_with(cycles: Sequence[Cycle], content_sha256: str) -> Optional[Dict[str, Any]]:
    """Find the recorded release of this content hash (the ReleasedSchedule, as plain values)."""
    for c in cycles:
        for m in c.on(RELEASED_SCHEDULE, live=True):
            values = _plain(m.msg)
            if isinstance(values, dict) and values.get('content_sha256') == content_sha256:
                return values
    return None


def signoff_state(cycles: Sequence[Cycle], content_sha256: str) -> List[str]:
    """Return the sign-off state of a plan, in lines.

    Released (and by whom), the accepted sign-offs so far, or 'not signed'; then every verdict on
    a sign-off of its content hash.
    """
    found = signoffs(cycles, content_sha256)
    mine = [s for s in found if s.for_this_plan]
    released = released_with(cycles, content_sha256)
    if released is not None:
        who = ', '.join(f'{s.get("operator_id")} for {s.get("team")}'
                        for s in released.get('signoffs', []))
        out = [f'sign-off: RELEASED for uplink as {released.get("schedule_id")} ({who})']
    elif not mine:
        other = f' ({len(found)} sign-off verdict(s) for other hashes)' if found else ''
        return [f'sign-off: not signed{other}']
    else:
        accepted = [s.fields for s in mine if s.fields.get('verdict') == 'accepted']
        out = ['sign-off: NOT RELEASED; accepted so far: '
               + (', '.join(f'{f.get("operator_id")} for {f.get("team")}' for f in accepted)
                  or 'none')]
    for s in mine:
        f = s.fields
        out.append(f'  {bag_format.utc(s.log_time)} {f.get("verdict", "?"):>8} '
                   f'{f.get("operator_id")} ({f.get("team")}): {f.get("reason", "")}'
                   f'  [{s.file}]')
    return out


# ------------------------------------------------------------------ who asked: operator requests

# How each kind of request reached the node set, in words.
_VIA = {'blackout_update': 'update topic', 'apply_update': 'apply service',
        'replan_goal': 'replan action', 'replan_cancel': 'replan cancel', 'signoff': 'sign-off'}


@dataclass
class Request:
    """One operator request as recorded (OperatorRequest), with its repeats and its routes.

    A Replan goal is recorded twice (the goal, and the apply call it makes): one request, two
    routes; a request sent again is one request, with `repeats`.
    """

    operator_id: str
    request_id: str
    fields: Dict[str, Any]           # every field as received
    signature: str
    accepted: bool
    verdict: str                     # the refusal's reason (or the repeat's answer)
    revision: int
    log_time: int
    file: str
    via: List[str] = field(default_factory=list)
    repeats: int = 0
    cancelled: bool = False

    @property
    def reason(self) -> str:
        """The operator's own reason for the request (its `reason` field)."""
        return str(self.fields.get('reason', '') or '')

    @property
    def signature_state(self) -> str:
        """Whether the constraint node verified its signature, in words."""
        if not self.accepted:
            return f'refused: {self.verdict}'
        if self.signature:
            return f'verified (HMAC-SHA256 {self.signature[:12]}..., key of {self.operator_id})'
        return 'unsigned: accepted with authentication off (demo configuration)'

    def change(self) -> str:
        """Return what the request asked for, in a few words (from its fields)."""
        f, out = self.fields, []
        out += [f'add {w.get("id")}' for w in f.get('add') or [] if isinstance(w, dict)]
        out += [f'remove {w}' for w in f.get('remove') or []]
        shifts = zip(f.get('shift_ids') or [], f.get('shift_by_s') or [])
        out += [f'shift {w} {int(by):+d} s' for w, by in shifts]
        if f.get('change_frozen'):
            out.append('consents to change the frozen day')
        return ', '.join(out) or '-'


def operator_requests(cycles: Sequence[Cycle]) -> List[Request]:
    """Every recorded request but sign-offs, one per operator and request id, in order.

    Any file: a request is recorded where it arrived, which may be before its cycle opened.
    """
    out: Dict[Tuple[str, str], Request] = {}
    cancels = []
    for c in cycles:
        for m in c.on(OPERATOR_REQUEST, live=True):
            r = m.msg
            kind = str(getattr(r, 'kind', ''))
            if kind == 'signoff':
                continue
            key = (str(r.operator_id), str(r.request_id))
            if kind == 'replan_cancel':
                cancels.append(key)
                continue
            try:
                fields = json.loads(r.fields_json or '{}')
            except ValueError:
                fields = {}
            req = out.get(key)
            if req is None:
                req = out[key] = Request(key[0], key[1], fields if isinstance(fields, dict)
                                         else {}, str(r.signature), bool(r.accepted),
                                         str(r.reason), int(r.revision), m.log_time,
                                         c.path.name)
            elif r.duplicate:
                req.repeats += 1
            via = _VIA.get(kind, kind)
            if via not in req.via:
                req.via.append(via)
    for key in cancels:
        if key in out:
            out[key].cancelled = True
    return sorted(out.values(), key=lambda q: q.log_time)


def who_asked(cycles: Sequence[Cycle], c: Cycle,
              diff: Optional[PlanDiff] = None) -> Tuple[List[Request], List[Request]]:
    """Return the requests that made the revisions the cycle planned, and those refused.

    The revisions after the plan in force's up to the cycle's own (only its own when there is no
    plan in force to compare with).
    """
    mine = c.revision
    if mine is None:
        return [], []
    low = diff.base_revision if diff is not None and diff.base_revision is not None else mine - 1
    found = operator_requests(cycles)
    asked = [q for q in found if q.accepted and low < q.revision <= mine]
    if not asked:
        return [], []
    # Refused from the first of them until the cycle's file ends.
    first = asked[0].log_time
    last = max([m.log_time for m in c.messages] + [asked[-1].log_time])
    refused = [q for q in found if not q.accepted and first <= q.log_time <= last]
    return asked, refused


def request_lines(cycles: Sequence[Cycle], c: Cycle,
                  diff: Optional[PlanDiff] = None) -> List[str]:
    """Return who asked for the revision the cycle planned: operator, id, reason, signature."""
    if c.revision is None:
        return []
    asked, refused = who_asked(cycles, c, diff)
    if not asked:
        return [f'asked by: no recorded operator request made blackout revision {c.revision} '
                '(the configured blackouts, or a recording made before requests were recorded)']
    out = ['asked by:']
    for q in asked:
        out.append(f'  {q.operator_id}: request {q.request_id} ({", ".join(q.via)}) at '
                   f'{bag_format.utc(q.log_time)} -> blackout revision {q.revision}; '
                   f'{q.change()}; reason: {q.reason or "-"}')
        out.append(f'    signature {q.signature_state}'
                   + (f'; sent {q.repeats} more time(s), answered with its first verdict'
                      if q.repeats else '')
                   + ('; its replan goal was cancelled' if q.cancelled else ''))
    for q in refused:
        out.append(f'  refused meanwhile: {q.operator_id} request {q.request_id} '
                   f'({", ".join(q.via)}): {q.verdict}')
    return out


# ------------------------------------------------------------------ text

def _j(value) -> str:
    return 'n/a' if value is None or (isinstance(value, float) and math.isnan(value)) \
        else f'{value:.3f}'


def _validation(c: Cycle) -> str:
    reports = c.reports
    if not reports:
        return '-'
    return ', '.join(f'{name} {"ok" if r.ok else f"{len(r.violations)} violations"}'
                     for name, r in sorted(reports.items()))


def list_lines(cycles: Sequence[Cycle]) -> List[str]:
    rows = [('#', 'file', 'kind', 'cycle', 'rev', 'method', 'J', 'feasible', 'validation',
             'outcome', 'plan sha256', 'file status')]
    for c in cycles:
        cand = c.candidate
        plan = c.new_plan
        rows.append((str(c.index), c.path.name, c.kind,
                     str(c.cycle_id) if c.cycle_id is not None else '-',
                     str(c.revision) if c.revision is not None else '-',
                     cand.method if cand is not None else (c.meta.get('planner') or '-'),
                     _j(cand.cost) if cand is not None else '-',
                     ('yes' if cand.feasibility == 1 else 'NO') if cand is not None else '-',
                     _validation(c),
                     (c.outcome + (', no plan' if c.unfinished else '')) if c.kind == 'cycle'
                     else '-',
                     schedule_content_hash(plan)[:12] if plan is not None else '-',
                     'ok' if c.scan.intact else c.scan.status.upper()))
    widths = [max(len(r[k]) for r in rows) for k in range(len(rows[0]))]
    lines = ['  '.join(v.ljust(w) for v, w in zip(r, widths)).rstrip() for r in rows]
    for c in cycles:
        if not c.scan.intact:
            lines.append(f'#{c.index} {c.path.name}: {c.scan.summary_line()}')
            if c.in_progress and c.scan.status == 'truncated':
                lines.append(f'#{c.index} {c.path.name}: metadata.yaml names it as a file '
                             'being written: the recorder is still writing it, or it stopped')
        for err in c.decode_errors[:5]:
            lines.append(f'#{c.index} {c.path.name}: cannot decode {err}')
    return lines


def _plan_changes_lines(fin) -> List[str]:
    """Return the replan's change report: per region, blocks kept, moved, removed and added."""
    try:
        changes = json.loads(fin.plan_changes_json)
        counts = changes['counts']
    except (ValueError, KeyError, TypeError) as exc:
        return [f'replan: unreadable change report ({exc})']
    out = [f'replan: mission time {_iso(fin.mission_time)} UTC, uplink lead '
           f'{fin.uplink_lead_s / 3600:g} h (blocks before {changes.get("freeze_s", 0)} s '
           f'from t0 frozen); J {changes.get("cost_before", float("nan")):.4f} -> '
           f'{changes.get("cost_after", float("nan")):.4f}']
    for region in ('frozen', 'near_change', 'elsewhere'):
        c = counts.get(region, {})
        approved = c.get('kept', 0) + c.get('moved', 0) + c.get('removed', 0)
        out.append(f'  {region.replace("_", " "):<12} {c.get("kept", 0):4d} of {approved:4d} '
                   f'approved blocks kept, {c.get("moved", 0)} moved, '
                   f'{c.get("removed", 0)} removed, {c.get("added", 0)} added')
        for kind in ('moved', 'removed', 'added'):
            listed = changes.get('blocks', {}).get(region, {}).get(kind, [])
            if listed and region != 'elsewhere' or listed and len(listed) <= LISTED:
                out.append(f'    {kind}: ' + ', '.join(listed))
    return out


def release_lines(cycles: Sequence[Cycle], c: Cycle) -> List[str]:
    """Return the content hash of the cycle's plan and its sign-off state.

    The hash is what a sign-off signs.
    """
    plan = c.new_plan
    if plan is None:
        return ['release: no plan in this file, nothing to sign']
    what = ('the approved schedule' if c.approved is not None
            else 'the candidate, NOT approved: not for sign-off')
    digest = schedule_content_hash(plan)
    return ([f'release: content sha256 {digest} ({what} of planning cycle '
             f'{plan.planning_cycle_id}, {len(plan.blocks)} blocks)']
            + ['  ' + line for line in signoff_state(cycles, digest)])


def change_lines(diff: PlanDiff, full: bool = False) -> List[str]:
    """Return the diff as text: near-term changes first, flagged; then the rest by kind.

    The first LISTED of each unless `full`.
    """
    if diff.against is None:
        return ['changes: nothing earlier to compare with (no approved plan in force)']
    out = [f'changes against {diff.against}:']
    if not diff.new_plan:
        out.append(f'  NO NEW PLAN: the cycle is {diff.outcome or "unfinished"} and this file '
                   f'holds no schedule of it; the plan in force stays planning cycle '
                   f'{diff.base_cycle_id} (J {_j(diff.cost_before)}). Only its inputs changed:')
    if diff.config_changed:
        out.append('  the constraint configuration changed')
    nt = diff.near_term
    if nt is not None:
        near = diff.near
        out.append(f'  NEAR TERM {_iso(nt.start)} .. {_iso(nt.end)} UTC ({nt.source}): '
                   + (f'{len(near)} change(s), listed first' if near else 'no change'))
        for w in near:
            if isinstance(w, WindowChange):
                out.append(f'  ! blackout {w.change}: {w.line()}')
            else:
                out.append(f'  ! {w.change}: {w.line()}')
    if diff.blackouts is None:
        out.append('  blackouts: the revision of the plan in force is not in this recording')
    else:
        for w in diff.blackouts:
            if not w.near_term:
                out.append(f'  blackout {w.change}: {w.line()}')
    if not diff.new_plan:
        return out
    moved_ids = {b.block_id for b in diff.of('moved')}
    out.append(f'  blocks: {len(diff.of("added"))} added, {len(diff.of("removed"))} removed, '
               f'{len(diff.of("moved"))} moved ({len(moved_ids)} distinct activity blocks), '
               f'{diff.kept} kept; J {_j(diff.cost_before)} -> {_j(diff.cost_after)}')
    for kind in ('removed', 'moved', 'added'):
        rest = [b for b in diff.of(kind) if not b.near_term]
        shown = rest if full else rest[:LISTED]
        for b in shown:
            out.append(f'    {kind}: {b.line()}')
        if len(rest) > len(shown):
            out.append(f'    {kind}: ... {len(rest) - len(shown)} more (--full lists them, '
                       '--diff FILE writes every change as JSON)')
    return out


def _file_lines(c: Cycle) -> List[str]:
    """Return the cycle's file, its kind and whether the file is intact."""
    out = [f'#{c.index} {c.path}  ({c.kind}; file {"ok" if c.scan.intact else c.scan.status})']
    if not c.scan.intact:
        out.append(f'  WARNING: {c.scan.summary_line()}')
    return out


def _record_lines(c: Cycle) -> List[str]:
    """Return the cycle's ids, when it was recorded, its outcome and the files before it."""
    meta = c.record
    out = [f'  planning cycle {c.cycle_id}, scheduler run '
           f'{meta.get("scheduler_run_id") or "?"}'
           f'; recorded {meta.get("opened_utc", "?")} .. {c.end.get("closed_utc", "(open)")};'
           f' outcome: {c.outcome}'
           + (f': {c.end["reason"]}' if c.end.get('reason') else '')
           + (' — UNFINISHED: no plan of this cycle in the file' if c.unfinished else '')]
    if meta.get('previous_file') or meta.get('previous_cycle_file'):
        out.append(f'  previous file {meta.get("previous_file") or "-"}'
                   + (f', previous cycle {meta.get("previous_cycle_id")} in '
                      f'{meta["previous_cycle_file"]}' if meta.get('previous_cycle_file') else ''))
    if c.carried:
        out.append('  carried from before the file opened: ' + ', '.join(
            f'{x.get("topic")} (received {bag_format.utc(int(x.get("received_ns") or 0))})'
            for x in c.carried))
    return out


def _inputs_lines(c: Cycle) -> List[str]:
    """Return the constraint set and blackout revision planned on, and the blackout updates."""
    cs, bs = c.constraint_set, c.blackout_set
    out = ['inputs:']
    if cs is not None:
        out.append(f'  constraint set revision {cs.revision}: {cs.scenario_name}, '
                   f'{_iso(cs.horizon_start)} .. {_iso(cs.horizon_end)} UTC, '
                   f'config sha256 {cs.config_sha256[:16]}')
    else:
        out.append('  constraint set: not in this file')
    if bs is not None:
        out.append(f'  blackout revision {bs.revision} ({bs.reason}): {len(bs.windows)} windows')
        for w in bs.windows:
            out.append(f'    {w.id:<28} {w.reason:<14} {_iso(w.start)} UTC  '
                       f'{w.duration_s / 3600:5.1f} h')
    for m in c.on(BLACKOUT_UPDATE):
        u = m.msg
        out.append(f'  blackout update {u.update_id} by {u.operator_id} against revision '
                   f'{u.base_revision}: {u.reason}')
    for m in c.on(BLACKOUT_UPDATE_RESULT):
        r = m.msg
        out.append(f'    -> {"accepted" if r.accepted else "REJECTED"}, revision {r.revision}'
                   f'{": " + r.reason if r.reason else ""}')
    return out


def _planner_lines(c: Cycle) -> List[str]:
    """Return the planner and its settings, the policy and training config it used."""
    meta = c.record
    st = c.started or c.finished
    out = ['planner:']
    if st is not None:
        out.append(f'  {st.planner} (heuristic {st.heuristic}, variants {st.variants}, '
                   f'rollouts {st.rollouts}, seed {st.seed}, '
                   f'warm-start steps {st.warm_start_steps})')
    else:
        out.append(f'  {meta.get("planner", "?")} (no PlanningCycle record in this file)')
    if meta.get('policy_path') or meta.get('policy_sha256'):
        out.append(f'  policy {meta.get("policy_path") or "(shipped)"} '
                   f'sha256 {meta.get("policy_sha256") or "?"}')
    if meta.get('training_config_sha256'):
        out.append(f'  training config sha256 {meta["training_config_sha256"]}')
    return out


def _progress_lines(c: Cycle) -> List[str]:
    """Return the planner's status messages in order, or nothing when it sent none."""
    phases = [m.msg for m in c.statuses]
    if not phases:
        return []
    out = ['progress:']
    for s in phases:
        out.append(f'  {_iso(s.header.stamp)}  {s.phase:<10} {100 * s.progress:3.0f}%  '
                   f'{s.message}')
    return out


def _result_lines(c: Cycle) -> List[str]:
    """Return what the planner finished with: plan changes, notes, and its candidates."""
    fin = c.finished
    if fin is None:
        return []
    out = []
    if fin.plan_changes_json:
        out += _plan_changes_lines(fin)
    if list(fin.notes):
        out.append('planner notes:')               # warm start, fallback, plan stability
        out += [f'  {n}' for n in fin.notes]
    if fin.candidates:
        out.append(f'candidates ({len(fin.candidates)}; chosen: '
                   f'{fin.chosen_candidate if fin.chosen_candidate >= 0 else "none"}):')
        for k, cand in enumerate(fin.candidates):
            mark = '*' if k == fin.chosen_candidate else ' '
            out.append(f' {mark} {cand.index:>3}  seed {cand.seed:<6} '
                       f'{_method_of(fin, cand, c.record):<22} '
                       f'J {_j(cand.cost):>8}  {"feasible" if cand.feasible else "infeasible"}'
                       + (f' ({cand.n_violations}: {", ".join(cand.violated_constraints)})'
                          if cand.n_violations else '') + f'  {cand.n_blocks} blocks')
    else:
        out.append(f'cycle {fin.event}: {fin.message}')
    return out


def _schedule_lines(c: Cycle) -> List[str]:
    """Return the chosen schedule in one line, or why the file has none."""
    cand = c.candidate
    if cand is not None:
        images = sum(len(b.nfi_images) + len(b.wfi_images) for b in cand.blocks)
        return [f'schedule: {cand.method}, J = {_j(cand.cost)}, {len(cand.blocks)} blocks, '
                f'{images} images, scheduler check: '
                f'{"feasible" if cand.feasibility == 1 else "INFEASIBLE"}']
    return ['schedule: none in this file'
            + (f' (the cycle is {c.outcome})' if c.kind == 'cycle' else '')]


def _validation_lines(c: Cycle) -> List[str]:
    """Return each validator's verdict with its first violations."""
    out = ['validation:']
    for name, r in sorted(c.reports.items()):
        out.append(f'  {name}: {"ok" if r.ok else "REJECTED"}, {len(r.checks_run)} checks, '
                   f'{len(r.violations)} violations ({r.elapsed_s:.1f} s)')
        for v in r.violations[:10]:
            out.append(f'    {v.constraint}: {v.message}')
        if len(r.violations) > 10:
            out.append(f'    ... {len(r.violations) - 10} more')
    if not c.reports:
        out.append('  no report in this file')
    return out


def _approval_lines(c: Cycle) -> List[str]:
    """Return the approval decision and each validator's verdict in it."""
    d = c.decision
    return ['approval: ' + (f'{"APPROVED" if d.approved else "not approved"} ({d.reason}); '
                            + ', '.join(f'{n} {"ok" if v else "rejected"}'
                                        for n, v in zip(d.validators, d.verdicts))
                            if d is not None else 'no decision in this file')]


def show_lines(cycles: Sequence[Cycle], c: Cycle, full: bool = False,
               near_term_h: Optional[float] = None) -> List[str]:
    """Return the review of one cycle: its record, inputs, planner, schedule and verdicts."""
    out = _file_lines(c)
    if c.kind == 'foreign':
        return out
    diff = changes(cycles, c, near_term_h) if c.kind == 'cycle' else None
    out += (_record_lines(c) + (request_lines(cycles, c, diff) if diff is not None else [])
            + _inputs_lines(c) + _planner_lines(c) + _progress_lines(c)
            + _result_lines(c) + _schedule_lines(c) + _validation_lines(c)
            + _approval_lines(c))
    if diff is not None:
        out += release_lines(cycles, c)
        out += change_lines(diff, full)
    return out


# ------------------------------------------------------------------ pictures and HTML

def timeline(c: Cycle, path: Path, schedule=None) -> Path:
    """Draw the cycle's schedule alone against time (plots.schedule_timeline).

    With the power regime of the pointed target, rebuilt from the constraint set and blackout
    revision recorded with it.
    """
    import yaml
    # lazy: convert needs the ROS message packages, which reading a recording does not
    from carruthers_ros.interfaces.convert import blackout_set_from_msg, placements_from_msg
    # lazy: loads astropy, which listing and reading cycles does not need
    from carruthers_ros.model.scenario import load_scenario
    cs, bs = c.constraint_set, c.blackout_set
    schedule = schedule if schedule is not None else c.candidate
    if cs is None or schedule is None:
        raise ValueError(f'#{c.index}: the file holds no '
                         f'{"constraint set" if cs is None else "schedule"} to draw')
    iso = '%Y-%m-%dT%H:%M:%SZ'
    scenario = load_scenario(cs.scenario_name or None, config=yaml.safe_load(cs.config_yaml),
                             start_utc=datetime.fromtimestamp(_t(cs.horizon_start),
                                                              timezone.utc).strftime(iso),
                             end_utc=datetime.fromtimestamp(_t(cs.horizon_end),
                                                            timezone.utc).strftime(iso))
    if bs is not None:
        scenario = scenario.with_blackouts(blackout_set_from_msg(scenario, bs))
    return schedule_timeline(scenario, placements_from_msg(scenario, schedule), Path(path),
                             f'planning cycle {c.cycle_id}, blackout revision '
                             f'{schedule.blackout_revision}: {schedule.method}, '
                             f'J = {_j(schedule.cost)}, {len(schedule.blocks)} activity blocks')


def _plot_blocks(schedule, changed: Dict[Tuple[str, float], str]) -> List[PlotBlock]:
    out = []
    for blk in (schedule.blocks if schedule is not None else []):
        images: Dict[str, List[Tuple[float, float]]] = {}
        for img in list(blk.nfi_images) + list(blk.wfi_images):
            images.setdefault(img.channel, []).append((_t(img.start),
                                                       _t(img.start) + img.duration_s))
        out.append(PlotBlock(blk.id, blk.kind, images,
                             changed.get((blk.id, _t(blk.start)), 'kept')))
    return out


def overlay(cycles: Sequence[Cycle], c: Cycle, path: Path,
            diff: Optional[PlanDiff] = None) -> Path:
    """Draw the plan in force and the cycle's new plan on one timeline (plots.plan_overlay).

    Drawn from the recorded messages alone, with the changed blackout windows and the near term
    marked.
    """
    diff = diff if diff is not None else changes(cycles, c)
    base, found_in = plan_in_force(cycles, c)
    new = c.new_plan
    if base is None and new is None:
        raise ValueError(f'#{c.index}: no plan in force and no new plan to draw')
    old_changed = {(b.block_id, b.old_start): b.change for b in diff.blocks
                   if b.old_start is not None}
    new_changed = {(b.block_id, b.new_start): b.change for b in diff.blocks
                   if b.new_start is not None}
    ref = new if new is not None else base
    horizon = (_t(ref.horizon_start), _t(ref.horizon_end))
    windows: List[PlotWindow] = []
    changed = {w.window_id: w for w in diff.blackouts or []}
    for w in (c.blackout_set.windows if c.blackout_set is not None else []):
        kind = changed[w.id].change if w.id in changed else 'same'
        windows.append(PlotWindow(w.id, w.reason, _t(w.start), _t(w.start) + w.duration_s,
                                  {'same': 'same', 'added': 'added', 'moved': 'moved_to'}[kind]))
    for w in changed.values():
        if w.change in ('moved', 'removed'):
            windows.append(PlotWindow(w.window_id, w.reason, w.old_start,
                                      w.old_start + w.old_duration_s,
                                      'moved_from' if w.change == 'moved' else 'removed'))
    moves = [PlotMove(b.block_id, b.old_start, b.new_start, b.near_term) for b in diff.blocks]
    nt = diff.near_term
    counts = ', '.join(f'{len(diff.of(k))} {k}' for k in ('added', 'removed', 'moved'))
    if new is None:
        title = (f'planning cycle {c.cycle_id} is {c.outcome} (no new plan): the plan in force, '
                 f'planning cycle {base.planning_cycle_id}, J = {_j(base.cost)}')
    elif base is None:
        title = (f'planning cycle {c.cycle_id}: {new.method}, J = {_j(new.cost)}, '
                 f'{len(new.blocks)} blocks (no plan in force to compare with)')
    else:
        title = (f'planning cycle {base.planning_cycle_id} (revision {base.blackout_revision}, '
                 f'J = {_j(base.cost)}) -> planning cycle {c.cycle_id} (revision '
                 f'{new.blackout_revision}, J = {_j(new.cost)}): {counts}, {diff.kept} kept; '
                 f'sha256 {diff.content_sha256[:12]}')
    return plan_overlay(horizon, _plot_blocks(base, old_changed), _plot_blocks(new, new_changed),
                        windows, moves, Path(path), title,
                        (nt.start, nt.end) if nt is not None else None,
                        labels=(f'plan in force (cycle {base.planning_cycle_id})'
                                if base is not None else 'no plan in force',
                                f'cycle {c.cycle_id}' if new is not None else 'no new plan'))


_CSS = """body{font-family:system-ui,sans-serif;margin:1.2em 2em;max-width:1200px;color:#222}
h1{font-size:1.3em;margin:.2em 0 .5em}h2{font-size:1.1em;margin-top:1.6em;
border-bottom:1px solid #ccc}table{border-collapse:collapse;font-size:.9em}
td,th{border:1px solid #ddd;padding:2px 8px;text-align:left}th{background:#f3f3f3}
.bad{color:#b00020;font-weight:bold}.ok{color:#1b5e20}.near{background:#fff3e0}
pre{background:#f7f7f7;padding:.6em;overflow-x:auto}img{max-width:100%}
.summary{display:grid;grid-template-columns:1fr 1fr;gap:.4em 1.6em;font-size:.92em}
.summary h2{margin:.4em 0 .3em;font-size:1em}.summary p{margin:.2em 0}
.summary ul{margin:.2em 0;padding-left:1.2em}.summary .wide{grid-column:1 / 3}"""


def _table(head: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    e = html.escape
    return ('<table><tr>' + ''.join(f'<th>{e(str(h))}</th>' for h in head) + '</tr>'
            + ''.join('<tr>' + ''.join(f'<td>{e(str(v))}</td>' for v in r) + '</tr>'
                      for r in rows) + '</table>')


def _method_of(fin, cand, record: Dict[str, str]) -> str:
    """Return a candidate's method: its own, else the cycle's (rollout episodes name none)."""
    return (str(getattr(cand, 'method', '') or '') or str(getattr(fin, 'method', '') or '')
            or record.get('method') or record.get('planner') or '?')


def change_counts(c: Cycle, diff: PlanDiff) -> List[Tuple[str, int, int, int, int]]:
    """(region, kept, moved, removed, added) per region of the replan, the frozen day first.

    From the cycle's own change report; without one, the diff against the plan in force.
    """
    fin = c.finished
    try:
        counts = json.loads(getattr(fin, 'plan_changes_json', '') or '{}')['counts']
        rows = [(region.replace('_', ' '), *(int(counts.get(region, {}).get(k, 0))
                                             for k in ('kept', 'moved', 'removed', 'added')))
                for region in ('frozen', 'near_change', 'elsewhere')]
        return rows
    except (ValueError, KeyError, TypeError, AttributeError):
        pass
    if diff.against is None or not diff.new_plan:
        return []
    near = [b for b in diff.blocks if b.near_term]
    far = [b for b in diff.blocks if not b.near_term]

    def row(name, items, kept):
        return (name, kept, *(sum(b.change == k for b in items)
                              for k in ('moved', 'removed', 'added')))
    return [row('near term', near, 0), row('all', far + near, diff.kept)]


def _summary_html(cycles: Sequence[Cycle], c: Cycle, diff: PlanDiff) -> str:
    """Return the first screen: what changed, who asked, approved and signed, the near term."""
    e = html.escape
    out = ['<div class="summary">']
    # What changed.
    out.append('<div><h2>What changed</h2>')
    if diff.against is None:
        out.append('<p>Nothing earlier to compare with: no approved plan in force.</p>')
    else:
        out.append(f'<p>Against {e(diff.against)}; J {_j(diff.cost_before)} &rarr; '
                   f'{_j(diff.cost_after)}.'
                   + ('' if diff.new_plan else ' <span class="bad">No new plan: the plan in '
                      'force stays.</span>') + '</p>')
        rows = change_counts(c, diff)
        if rows:
            out.append(_table(('region', 'kept', 'moved', 'removed', 'added'), rows))
        windows = diff.blackouts or []
        if windows:
            out.append('<p>Blackouts: ' + '; '.join(
                e(f'{w.change} {w.window_id} ({w.reason})') for w in windows[:6])
                + (f'; {len(windows) - 6} more' if len(windows) > 6 else '') + '</p>')
    out.append('</div>')
    # Who asked.
    asked, refused = who_asked(cycles, c, diff)
    out.append('<div><h2>Who asked</h2>')
    if not asked:
        out.append(f'<p>No recorded operator request made blackout revision '
                   f'{e(str(c.revision))}: the configured blackouts.</p>')
    else:
        out.append(_table(('operator', 'request id', 'via', 'asked for', 'reason', 'verdict',
                           'signature'),
                          [(q.operator_id, q.request_id, ', '.join(q.via)
                            + (f' (+{q.repeats} repeat)' if q.repeats else ''), q.change(),
                            q.reason or '-', f'accepted: revision {q.revision}'
                            + ('; goal cancelled' if q.cancelled else ''), q.signature_state)
                           for q in asked]))
        for q in refused:
            out.append(f'<p class="bad">Refused meanwhile: {e(q.operator_id)} request '
                       f'{e(q.request_id)}: {e(q.verdict)}</p>')
    out.append('</div>')
    # Who approved.
    d = c.decision
    out.append('<div><h2>Who approved</h2>')
    if d is None:
        out.append('<p class="bad">No approval decision in this file.</p>')
    else:
        out.append(f'<p class="{"ok" if d.approved else "bad"}">'
                   f'{"APPROVED" if d.approved else "NOT APPROVED"}: {e(str(d.reason))}</p>')
        approval = getattr(d, 'approval', None)
        signer = str(getattr(approval, 'approver_id', '') or '')
        if signer:
            sig = str(getattr(approval, 'signature', '') or '')
            out.append(f'<p>Signed by the approver {e(signer)}'
                       + (f' (HMAC-SHA256 {e(sig[:12])}...)' if sig else ' (unsigned)')
                       + f' for content sha256 {e(str(approval.content_sha256)[:12])}, blackout '
                       f'revision {e(str(approval.blackout_revision))}.</p>')
        reports = c.reports
        out.append(_table(('validator', 'verdict', 'violations'), [
            (n, 'ok' if v else 'rejected',
             len(reports[n].violations) if n in reports else '-')
            for n, v in zip(d.validators, d.verdicts)]))
    out.append('</div>')
    # Who signed.
    out.append('<div><h2>Who signed</h2>')
    if c.approved is None:
        out.append('<p>Nothing to sign: the cycle has no approved schedule.</p>')
    else:
        found = [x for x in signoffs(cycles, diff.content_sha256) if x.for_this_plan]
        state = signoff_state(cycles, diff.content_sha256)
        out.append(f'<p>{e(state[0].replace("sign-off: ", ""))}</p>')
        if found:
            out.append(_table(('operator', 'team', 'verdict', 'reason'), [
                (x.fields.get('operator_id', ''), x.fields.get('team', ''),
                 x.fields.get('verdict', ''), x.fields.get('reason', '')) for x in found]))
    out.append('</div>')
    # The near term.
    nt = diff.near_term
    out.append('<div class="wide"><h2>Near term (frozen)</h2>')
    if nt is None:
        out.append('<p>No near term to flag (no plan in force, or no mission time).</p>')
    else:
        near = diff.near
        out.append(f'<p>{e(_iso(nt.start))} .. {e(_iso(nt.end))} UTC ({e(nt.source)}): '
                   + (f'<span class="bad">{len(near)} change(s)</span>' if near
                      else '<span class="ok">no change</span>') + '</p>')
        if near:
            out.append('<ul>' + ''.join(
                f'<li class="near">{"blackout " if isinstance(x, WindowChange) else ""}'
                f'{e(x.change)}: {e(x.line())}</li>' for x in near[:LISTED]) + '</ul>'
                + (f'<p>{len(near) - LISTED} more in the table below.</p>'
                   if len(near) > LISTED else ''))
    out.append('</div></div>')
    return '\n'.join(out)


def html_report(cycles: Sequence[Cycle], c: Cycle, path: Path, png: Optional[Path] = None,
                diff: Optional[PlanDiff] = None) -> Path:
    """Write a self-contained HTML page of one cycle.

    The text review, tables (every change, the near term first), and the overlay picture embedded
    as data.
    """
    e = html.escape
    diff = diff if diff is not None else changes(cycles, c)
    parts = [f'<!DOCTYPE html><html><head><meta charset="utf-8"><title>Planning cycle '
             f'{c.cycle_id} — audit review</title><style>{_CSS}</style></head><body>',
             f'<h1>Planning cycle {c.cycle_id} (#{c.index}, {e(c.path.name)}): '
             f'{e(c.outcome)}{" — unfinished, no plan" if c.unfinished else ""}</h1>']
    if not c.scan.intact:
        parts.append(f'<p class="bad">File {e(c.scan.status)}: {e(c.scan.summary_line())}</p>')
    if c.kind == 'cycle':
        parts.append(_summary_html(cycles, c, diff))
    parts.append('<h2>Release</h2><pre>' + e('\n'.join(release_lines(cycles, c))) + '</pre>')
    if png is not None and Path(png).is_file():
        data = base64.b64encode(Path(png).read_bytes()).decode()
        parts.append(f'<h2>Old and new plan</h2><img alt="old and new plan on one timeline" '
                     f'src="data:image/png;base64,{data}">')
    if diff.against is not None:
        nt = diff.near_term
        parts.append(f'<h2>Changes against {e(diff.against)}</h2>')
        if nt is not None:
            parts.append(f'<p>Near term: {e(_iso(nt.start))} .. {e(_iso(nt.end))} UTC '
                         f'({e(nt.source)}); near-term changes first, marked.</p>')
        rows = [('NEAR' if w.near_term else '', 'blackout ' + w.change, w.window_id, w.reason,
                 _iso(w.old_start) if w.old_start is not None else '',
                 _iso(w.new_start) if w.new_start is not None else '')
                for w in diff.blackouts or []]
        rows += [('NEAR' if b.near_term else '', b.change, b.block_id, b.kind,
                  _iso(b.old_start) if b.old_start is not None else '',
                  _iso(b.new_start) if b.new_start is not None else '')
                 for b in diff.blocks]
        parts.append(_table(('', 'change', 'id', 'kind / reason', 'old start UTC',
                             'new start UTC'), rows))
    fin = c.finished
    if fin is not None and fin.candidates:
        record = c.record
        parts.append('<h2>Candidates</h2>' + _table(
            ('', 'index', 'seed', 'method', 'J', 'feasible', 'violations', 'blocks', 'wall s'),
            [('chosen' if k == fin.chosen_candidate else '', x.index, x.seed,
              _method_of(fin, x, record), _j(x.cost),
              'yes' if x.feasible else 'no',
              f'{x.n_violations} {", ".join(x.violated_constraints)}'.strip(), x.n_blocks,
              f'{x.wall_s:.1f}') for k, x in enumerate(fin.candidates)]))
    reports = c.reports
    if reports:
        rows = []
        for name, r in sorted(reports.items()):
            rows += [(name, v.constraint, v.message, _iso(v.time), f'{v.amount:g}')
                     for v in r.violations] or [(name, '-', 'no violation', '', '')]
        parts.append('<h2>Validation</h2>' + _table(('validator', 'constraint', 'message',
                                                      'time UTC', 'amount'), rows))
    bs = c.blackout_set
    if bs is not None:
        parts.append(f'<h2>Blackout revision {bs.revision}</h2>' + _table(
            ('id', 'reason', 'start UTC', 'hours'),
            [(w.id, w.reason, _iso(w.start), f'{w.duration_s / 3600:.1f}') for w in bs.windows]))
    parts.append('<h2>Record</h2>' + _table(('key', 'value'), sorted(c.record.items())))
    parts.append('<h2>Review</h2><pre>' + e('\n'.join(show_lines(cycles, c, full=True)))
                 + '</pre>')
    parts.append('</body></html>')
    path = Path(path)
    path.write_text('\n'.join(parts))
    return path


# ------------------------------------------------------------------ command line

def pick(cycles: Sequence[Cycle], which: str) -> Cycle:
    if which == 'last':
        found = [c for c in cycles if c.kind == 'cycle']
        if not found:
            raise SystemExit('review: no planning cycle in this recording')
        return found[-1]
    try:
        k = int(which)
    except ValueError:
        raise SystemExit(f'review: cycle {which!r}: give its # from the list, or "last"')
    if not 1 <= k <= len(cycles):
        raise SystemExit(f'review: no #{k}: the recording has {len(cycles)} files')
    return cycles[k - 1]


EXIT_OK, EXIT_DAMAGED, EXIT_FOREIGN, EXIT_OUTPUT = 0, 1, 2, 3


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='review', description=__doc__.splitlines()[0],
                                     epilog='exit status: 0 intact; 1 part of the recording is '
                                     'damaged or missing; 2 a file is not MCAP or not this '
                                     'recording\'s, PATH is no recording, or bad usage; 3 an '
                                     'output could not be written')
    parser.add_argument('path', help='a recording (bag directory), one of its files, or out/audit')
    parser.add_argument('cycle', nargs='?', help='# of the cycle in the list, or "last"')
    parser.add_argument('--png', help='write the old and the new plan, overlaid on one '
                        'timeline, here')
    parser.add_argument('--timeline', help='write the cycle\'s plan alone (with the power '
                        'regime strip) here')
    parser.add_argument('--html', help='write a self-contained HTML report of the cycle here')
    parser.add_argument('--diff', help='write every change against the plan in force here, '
                        'as JSON')
    parser.add_argument('--full', action='store_true',
                        help='list every change (default: the near term, then '
                        f'{LISTED} of each kind)')
    parser.add_argument('--near-term-h', type=float, default=None,
                        help='the near term, hours from mission time (default: until the '
                        f'freeze the cycle recorded, else {NEAR_TERM_DEFAULT_H:g} h)')
    parser.add_argument('--recover', action='store_true',
                        help='write what is intact of PATH (an MCAP file) to a new file')
    parser.add_argument('-o', '--output', help='--recover: output file '
                        '(default: <name>.recovered.mcap beside it; never PATH itself)')
    parser.add_argument('--force', action='store_true',
                        help='--recover: replace the output file if it exists')
    options = parser.parse_args(argv)
    if options.recover:
        return _recover(options)
    outputs = [p for p in (options.png, options.timeline, options.html, options.diff) if p]
    if options.cycle is None and outputs:
        parser.error('--png/--html/--diff/--timeline need a cycle (its # from the '
                     'list, or "last")')
    for out in outputs:
        why = _unwritable(Path(out))
        if why:
            print(f'review: cannot write {out}: {why}; nothing written', file=sys.stderr)
            return EXIT_OUTPUT
    try:
        cycles = read_recording(options.path)
    except FileNotFoundError as exc:
        print(f'review: {exc}', file=sys.stderr)
        return EXIT_FOREIGN
    status, problems = integrity(options.path, cycles)
    try:
        if options.cycle is None:
            print('\n'.join(list_lines(cycles)))
            return status
        c = pick(cycles, options.cycle)
        print('\n'.join(show_lines(cycles, c, options.full, options.near_term_h)))
        if c.kind == 'foreign':
            return status
        return max(status, _write_outputs(options, cycles, c))
    finally:
        # After the listing, so the reason is the last thing an operator sees.
        for line in problems:
            print(f'review: {line}', file=sys.stderr)


def _recover(options) -> int:
    """--recover: write what is intact of PATH to a new file; refuse what would lose data."""
    try:
        out, found = bag_reader.recover(options.path, options.output, overwrite=options.force)
    except bag_reader.RecoveryRefused as exc:
        print(f'review: not recovered: {exc}', file=sys.stderr)
        return EXIT_FOREIGN
    except OSError as exc:
        print(f'review: not recovered: cannot write {exc.filename or options.output}: '
              f'{exc.strerror or exc}; nothing written', file=sys.stderr)
        return EXIT_OUTPUT
    print(f'{options.path}: {found.summary_line()}')
    print(f'wrote {out}: {len(found.messages)} messages')
    return EXIT_OK if found.messages or found.intact else EXIT_DAMAGED


def _unwritable(path: Path) -> str:
    """Why a file cannot be written at `path` ('' if it can), found before writing anything."""
    if path.is_dir():
        return 'it is a directory'
    parent = path.parent if str(path.parent) else Path('.')
    if not parent.exists():
        return f'no such directory {parent}'
    if not parent.is_dir():
        return f'{parent} is not a directory'
    if path.exists() and not os.access(path, os.W_OK):
        return 'permission denied'
    if not path.exists() and not os.access(parent, os.W_OK | os.X_OK):
        return f'permission denied in {parent}'
    return ''


def _write_outputs(options, cycles: Sequence[Cycle], c: Cycle) -> int:
    """Write the files asked for; return 1 where a picture could not be drawn, 3 not written."""
    status = EXIT_OK
    diff = changes(cycles, c, options.near_term_h)

    def failed(what: str, path, exc: OSError) -> None:
        nonlocal status
        print(f'review: cannot write {path} ({what}): {exc.strerror or exc}', file=sys.stderr)
        status = max(status, EXIT_OUTPUT)

    if options.diff:
        try:
            Path(options.diff).write_text(json.dumps(diff.as_dict(), indent=1) + '\n')
            print(f'diff: {options.diff} ({len(diff.blocks)} block and '
                  f'{len(diff.blackouts or [])} blackout changes)')
        except OSError as exc:
            failed('the diff', options.diff, exc)
    png = Path(options.png) if options.png else None
    if options.html and png is None:
        png = Path(options.html).with_suffix('.png')
    if png is not None:
        try:
            overlay(cycles, c, png, diff)
            print(f'overlay: {png}')
        except (ValueError, KeyError) as exc:
            print(f'review: no overlay picture: {exc}', file=sys.stderr)
            status = max(status, EXIT_DAMAGED)
            png = None
        except OSError as exc:
            failed('the overlay picture', png, exc)
            png = None
    if options.timeline:
        try:
            timeline(c, Path(options.timeline))
            print(f'timeline: {options.timeline}')
        except (ValueError, KeyError) as exc:
            print(f'review: no timeline: {exc}', file=sys.stderr)
            status = max(status, EXIT_DAMAGED)
        except OSError as exc:
            failed('the timeline', options.timeline, exc)
    if options.html:
        try:
            print(f'report: {html_report(cycles, c, Path(options.html), png, diff)}')
        except OSError as exc:
            failed('the report', options.html, exc)
    return status


if __name__ == '__main__':
    sys.exit(main())
