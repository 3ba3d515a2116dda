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
"""An audit recording read as planning cycles: `Cycle`, `read_recording`, and its integrity.

The messages of one cycle (its record, the plan it made, what it planned against, the
validation and the decision) are grouped by cycle id; damaged or foreign files are counted
and said (`integrity`, `damage`). `carruthers_ros.audit.review` is the command line.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

from carruthers_ros.audit import bag_format, bag_reader
from carruthers_ros.interfaces.topics import (APPROVAL_DECISION, APPROVED_SCHEDULE, BLACKOUT_SET,
                                              CANDIDATE_SCHEDULE, CONSTRAINT_SET, PLANNING_CYCLE,
                                              PLANNING_STATUS, VALIDATION_REPORT)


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


__all__ = ['Cycle', 'Recorded', 'damage', 'integrity', 'read_cycle', 'read_recording',
           'recording_files']
