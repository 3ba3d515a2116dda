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
"""The audit trail's writing side: one ROS 2 MCAP file per planning cycle, in a rosbag2 directory.

No ROS import: the recorder node hands this module the serialized bytes it received
and a small routing summary of each message (its planning cycle id, what it means for
the cycle); this module decides which file each message belongs to, writes it
unchanged with the mcap library, rotates files as cycles end and keeps the bag
directory's metadata.yaml current. The file format is in `bag_format`, the reading
side in `bag_reader`.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence

import yaml

from carruthers_ros.audit.bag_format import (CARRIED_FROM, CYCLE_METADATA, END_METADATA,
                                             LIBRARY, MESSAGE_ENCODING, METADATA_VERSION,
                                             PROFILE, SCHEMA_ENCODING, carried_topic,
                                             message_definition, qos_yaml, storage_file_name,
                                             utc)


# ------------------------------------------------------------------ writing

@dataclass
class Topic:
    """What a file needs to know of a topic: its type, QoS and hash."""

    name: str
    type: str
    qos: List[Dict[str, Any]]
    hash: str = ''


@dataclass
class Segment:
    """One MCAP file of the recording: a planning cycle's or the time between cycles."""

    path: Path
    kind: str                                   # 'cycle' or 'idle'
    sequence: int
    cycle_id: Optional[int]
    meta: Dict[str, str]
    writer: Any = None
    opened_ns: int = 0
    first_ns: Optional[int] = None
    last_ns: Optional[int] = None
    count: int = 0
    topic_counts: Dict[str, int] = field(default_factory=dict)
    channels: Dict[str, int] = field(default_factory=dict)
    dirty: bool = False
    close_at: Optional[int] = None              # ns: close then (the cycle has ended)
    no_decision_at: Optional[int] = None        # ns: close then if no decision came
    outcome: str = ''
    reason: str = ''
    stream: Any = None
    schema_ids: Dict[str, int] = field(default_factory=dict)
    # What the cycle's own end record adds to its metadata (the policy a DRL cycle chose is
    # known only when it finishes): written in the segment_end record.
    end_meta: Dict[str, str] = field(default_factory=dict)


class BagDirectory:
    """A rosbag2 directory of MCAP files, one per segment; metadata.yaml lists closed ones."""

    def __init__(self, path: Path, topics: Callable[[str], Topic], *,
                 chunk_size: int = 256 * 1024, fsync: bool = True):
        self.path = Path(path)
        self.path.mkdir(parents=True, exist_ok=True)
        self.topic_info = topics
        self.chunk_size = int(chunk_size)
        self.fsync = bool(fsync)
        self.files: List[Dict[str, Any]] = []           # closed files, in order
        self.topics: Dict[str, Topic] = {}
        self.topic_counts: Dict[str, int] = {}
        self.sequence = 0
        self.open_files: List[str] = []                 # being written, in opening order
        self.last_opened: Optional[Segment] = None
        self.last_cycle: Optional[Segment] = None
        self.cycles: List[Dict[str, Any]] = []          # file -> cycle summary, custom_data
        self._schemas: Dict[str, bytes] = {}

    @property
    def in_progress(self) -> Optional[str]:
        """The newest file being written (None: all closed)."""
        return self.open_files[-1] if self.open_files else None

    def open(self, kind: str, cycle_id: Optional[int], meta: Dict[str, Any],
             now_ns: int, topics: Sequence[str] = ()) -> Segment:
        from mcap.writer import CompressionType, Writer
        self.sequence += 1
        # rosbag2's split-file name (index from 0); the kind and cycle are in the metadata.
        name = storage_file_name(self.path.name, self.sequence - 1)
        seg = Segment(self.path / name, kind, self.sequence, cycle_id, {}, opened_ns=now_ns)
        seg.stream = open(seg.path, 'xb')
        seg.writer = Writer(seg.stream, chunk_size=self.chunk_size,
                            compression=CompressionType.ZSTD, enable_crcs=True,
                            enable_data_crcs=True)
        seg.writer.start(profile=PROFILE, library=f'{LIBRARY}; {_mcap_library()}')
        seg.meta = {k: _text(v) for k, v in dict(meta, kind=kind, sequence=self.sequence,
                                                 index=self.sequence - 1, file=name,
                                                 opened_utc=utc(now_ns),
                                                 opened_ns=now_ns).items()}
        # The file opened just before this one (it may still be open: a cycle's file
        # lingers after its end while the next cycle starts), and for a cycle the previous
        # cycle's file.
        if self.last_opened is not None:
            seg.meta.setdefault('previous_file', self.last_opened.path.name)
        if kind == 'cycle' and self.last_cycle is not None:
            seg.meta.setdefault('previous_cycle_file', self.last_cycle.path.name)
            seg.meta.setdefault('previous_cycle_id', _text(self.last_cycle.cycle_id))
        self.last_opened = seg
        if kind == 'cycle':
            self.last_cycle = seg
        # The cycle's identifying metadata comes first in its file, right after the header.
        seg.writer.add_metadata(CYCLE_METADATA, seg.meta)
        for topic in topics:
            self.channel(seg, topic)
        self._sync(seg)
        self.open_files.append(name)
        self.write_metadata()
        return seg

    def _info(self, topic: str) -> Topic:
        info = self.topics.get(topic)
        if info is None:
            info = self.topics[topic] = self.topic_info(topic)
        return info

    def channel(self, seg: Segment, topic: str, carried: bool = False) -> int:
        """Return the file's channel for a topic.

        `carried`: for values restated from before the file opened, on the carried topic
        (bag_format.carried_topic).
        """
        name = carried_topic(topic) if carried else topic
        if name in seg.channels:
            return seg.channels[name]
        # One QoS and hash per topic for the whole recording: readers (rosbags) match a
        # file's channels against metadata.yaml's topics by them. A carried topic keeps
        # its source's type, offered QoS (replay restores it with them) and hash.
        info = self._info(topic)
        if carried:
            source = info
            info = self.topics.get(name)
            if info is None:
                info = self.topics[name] = Topic(name, source.type, source.qos, source.hash)
        schema = self._schemas.get(info.type)
        if schema is None:
            schema = self._schemas[info.type] = message_definition(info.type).encode()
        ids = seg.schema_ids
        if info.type not in ids:
            ids[info.type] = seg.writer.register_schema(info.type, SCHEMA_ENCODING, schema)
        metadata = {'offered_qos_profiles': qos_yaml(info.qos)}
        if info.hash:
            metadata['topic_type_hash'] = info.hash
        if carried:
            metadata[CARRIED_FROM] = topic
        seg.channels[name] = seg.writer.register_channel(name, MESSAGE_ENCODING, ids[info.type],
                                                         metadata)
        return seg.channels[name]

    def write(self, seg: Segment, topic: str, data: bytes, log_ns: int, publish_ns: int,
              sequence: int = 0, carried: bool = False) -> None:
        channel = self.channel(seg, topic, carried)
        seg.writer.add_message(channel, log_time=int(log_ns), data=bytes(data),
                               publish_time=int(publish_ns), sequence=int(sequence) & 0xFFFFFFFF)
        seg.count += 1
        name = carried_topic(topic) if carried else topic
        seg.topic_counts[name] = seg.topic_counts.get(name, 0) + 1
        seg.first_ns = log_ns if seg.first_ns is None else min(seg.first_ns, log_ns)
        seg.last_ns = log_ns if seg.last_ns is None else max(seg.last_ns, log_ns)
        seg.dirty = True

    def flush(self, seg: Segment) -> None:
        """Write the chunk in progress to disk: what a crash can lose ends here."""
        if seg.dirty:
            self._sync(seg)
            seg.dirty = False

    def _sync(self, seg: Segment) -> None:
        seg.writer.flush()
        if self.fsync:
            os.fsync(seg.stream.fileno())

    def close(self, seg: Segment, outcome: str, reason: str, now_ns: int) -> Dict[str, Any]:
        end = dict(seg.end_meta)
        end.update({'outcome': outcome, 'reason': reason, 'closed_utc': utc(now_ns),
                    'message_count': seg.count,
                    'topic_counts': json.dumps(seg.topic_counts, sort_keys=True)})
        seg.writer.add_metadata(END_METADATA, {k: _text(v) for k, v in end.items()})
        info = {'path': seg.path.name,
                'starting_time': {'nanoseconds_since_epoch': int(seg.first_ns or seg.opened_ns)},
                'duration': {'nanoseconds': int((seg.last_ns or seg.opened_ns)
                                                - (seg.first_ns or seg.opened_ns))},
                'message_count': seg.count}
        # rosbag2 stores its per-file bag metadata in each file too.
        seg.writer.add_metadata('rosbag2', {'serialized_metadata': yaml.safe_dump(
            self._bag_info([info], seg.topic_counts, self._topic_subset(seg)), sort_keys=False)})
        seg.writer.finish()
        seg.stream.flush()
        if self.fsync:
            os.fsync(seg.stream.fileno())
        seg.stream.close()
        seg.outcome, seg.reason = outcome, reason
        self.files.append(info)
        # metadata.yaml lists the files in rosbag2's order, by index (a file that lingered
        # can close after the next one opened).
        self.files.sort(key=lambda f: _file_index(f['path']))
        for topic, n in seg.topic_counts.items():
            self.topic_counts[topic] = self.topic_counts.get(topic, 0) + n
        self.cycles.append({'file': seg.path.name, 'kind': seg.kind, 'cycle': seg.cycle_id,
                            'blackout_revision': seg.meta.get('blackout_revision', ''),
                            'outcome': outcome})
        if seg.path.name in self.open_files:
            self.open_files.remove(seg.path.name)
        self.write_metadata()
        return info

    def _topic_subset(self, seg: Segment) -> Dict[str, Topic]:
        return {t: self.topics[t] for t in seg.channels if t in self.topics}

    def _bag_info(self, files: List[Dict[str, Any]], counts: Dict[str, int],
                  topics: Dict[str, Topic]) -> Dict[str, Any]:
        start = min((f['starting_time']['nanoseconds_since_epoch'] for f in files), default=0)
        end = max((f['starting_time']['nanoseconds_since_epoch'] + f['duration']['nanoseconds']
                   for f in files), default=0)
        return {
            'version': METADATA_VERSION,
            'storage_identifier': 'mcap',
            'relative_file_paths': [f['path'] for f in files],
            'duration': {'nanoseconds': max(0, end - start)},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': sum(f['message_count'] for f in files),
            'topics_with_message_count': [
                {'topic_metadata': {'name': t.name, 'type': t.type,
                                    'serialization_format': MESSAGE_ENCODING,
                                    'offered_qos_profiles': t.qos,
                                    'type_description_hash': t.hash},
                 'message_count': int(counts.get(t.name, 0))}
                for t in topics.values()],
            # Chunk compression is inside the MCAP files (storage level): rosbag2 writes ''.
            'compression_format': '',
            'compression_mode': '',
            'files': files,
            'custom_data': None,
            'ros_distro': 'jazzy',
        }

    def write_metadata(self) -> None:
        """metadata.yaml beside the files: the closed ones, replaced atomically."""
        info = self._bag_info(self.files, self.topic_counts, self.topics)
        info['custom_data'] = {
            'carruthers_ros.recorder': LIBRARY,
            'carruthers_ros.segments': json.dumps(self.cycles),
            'carruthers_ros.in_progress': ','.join(self.open_files)}
        text = yaml.safe_dump({'rosbag2_bagfile_information': info}, sort_keys=False)
        tmp = self.path / 'metadata.yaml.tmp'
        with open(tmp, 'w') as f:
            f.write(text)
            f.flush()
            if self.fsync:
                os.fsync(f.fileno())
        os.replace(tmp, self.path / 'metadata.yaml')


def _file_index(name: str) -> int:
    stem = name.rsplit('.', 1)[0]
    tail = stem.rsplit('_', 1)[-1]
    return int(tail) if tail.isdigit() else 0


def _text(value: Any) -> str:
    if value is None:
        return ''
    if isinstance(value, (dict, list)):
        return json.dumps(value)
    return str(value)


def _mcap_library() -> str:
    from mcap.writer import LIBRARY_IDENTIFIER
    return LIBRARY_IDENTIFIER


# ------------------------------------------------------------------ which file a message goes to

@dataclass
class Pending:
    topic: str
    data: bytes
    log_ns: int
    publish_ns: int
    sequence: int
    route: Dict[str, Any]


class CycleRecorder:
    """Routes each received message to its planning cycle's file and rotates files.

    A cycle's file opens when the scheduler announces the cycle (PlanningCycle
    'started'; or, for a recorder that joins mid-cycle, its first PlanningStatus),
    starts with the cycle's metadata and the latched state it planned against
    (constraint set, its blackout revision, the approved schedule in force) carried from
    before it opened, on carried topics (bag_format.carried_topic), then holds every
    message of the cycle. It closes `linger_s` after the cycle ends: the approver's
    decision, or the cycle failing or being cancelled (or, with no
    decision, `no_decision_s` after the schedule came out; or a newer cycle starting).
    Messages of no cycle (blackout updates and revisions) arriving while a cycle plans
    go to its file; after its schedule is out (or between cycles) they wait up to
    `idle_s` for the next cycle to start, then go to an 'idle' file that closes when
    the next cycle opens. An accepted update's record and result (kinds 'request',
    'update_result') that make a newer revision than the open cycle plans lead to the
    next cycle, the one that plans it, the same way.

    `route` (what the node read of a message): cycle (its planning_cycle_id), kind
    ('cycle_started', 'cycle_ended', 'status', 'candidate', 'approved', 'report',
    'decision', 'blackouts', 'request', 'update_result'),
    phase/event/approved/accepted/reason/revision, meta (for the file).
    """

    TERMINAL_PHASES = ('done', 'failed', 'cancelled')

    def __init__(self, bag: BagDirectory, latched: Sequence[str], topics: Sequence[str], *,
                 linger_s: float = 2.0, idle_s: float = 3.0, flush_s: float = 1.0,
                 no_decision_s: float = 900.0, open_wait_s: float = 0.5,
                 clock: Callable[[], int] = time.time_ns, log: Callable[[str], None] = print):
        self.bag = bag
        self.latched_topics = set(latched)
        self.topics = list(topics)
        self.linger = int(linger_s * 1e9)
        self.idle_wait = int(idle_s * 1e9)
        self.flush_every = int(flush_s * 1e9)
        self.no_decision = int(no_decision_s * 1e9)
        self.open_wait = int(open_wait_s * 1e9)
        self.clock = clock
        self.log = log
        self.segments: Dict[int, Segment] = {}     # open cycle files by cycle id
        self.current: Optional[Segment] = None     # the newest cycle file
        self.idle: Optional[Segment] = None
        self.pending: List[Pending] = []
        self.opening: Optional[Dict[str, Any]] = None   # cycle seen by its status, waiting
        self.latched: Dict[str, Pending] = {}
        self.blackouts: Dict[int, Pending] = {}
        self.closed_ids: List[int] = []
        self.last_flush = 0

    # -------------------------------------------------------------- input

    def on_message(self, topic: str, data: bytes, log_ns: int, publish_ns: int,
                   sequence: int = 0, route: Optional[Dict[str, Any]] = None) -> None:
        route = route or {}
        item = Pending(topic, bytes(data), int(log_ns), int(publish_ns), int(sequence), route)
        kind = route.get('kind')
        cycle = route.get('cycle')
        if topic in self.latched_topics:
            self.latched[topic] = item
            if kind == 'blackouts' and route.get('revision') is not None:
                self.blackouts[int(route['revision'])] = item
                for old in sorted(self.blackouts)[:-8]:
                    del self.blackouts[old]

        if self.opening is not None:
            if kind == 'cycle_started' and cycle == self.opening['cycle']:
                self._open_cycle(cycle, route, self.opening['buffer'] + [item])
                return
            if cycle is None or cycle == self.opening['cycle']:
                self.opening['buffer'].append(item)
                return
            if cycle not in self.segments:      # yet another cycle: open the waiting one
                self._open_cycle(self.opening['cycle'], self.opening['route'],
                                 self.opening['buffer'])

        if cycle is not None and self._starts_cycle(kind, cycle, route):
            if kind == 'cycle_started':
                self._open_cycle(cycle, route, [item])
            else:   # joined mid-cycle, or the status came before the cycle's record
                self.opening = {'cycle': cycle, 'route': route, 'buffer': [item],
                                'deadline': item.log_ns + self.open_wait}
            return

        seg = self._segment_for(cycle, route)
        if seg is None:
            self._outside_cycles(item)
            return
        self.bag.write(seg, topic, item.data, item.log_ns, item.publish_ns, item.sequence)
        self._cycle_events(seg, kind, route, item.log_ns)

    def _starts_cycle(self, kind, cycle, route) -> bool:
        if kind == 'cycle_started':
            return cycle not in self.segments
        if kind == 'status' and route.get('phase') not in self.TERMINAL_PHASES:
            return cycle not in self.segments and cycle not in self.closed_ids
        return False

    def _segment_for(self, cycle, route: Optional[Dict[str, Any]] = None) -> Optional[Segment]:
        if cycle is not None and cycle in self.segments:
            return self.segments[cycle]
        # Messages of no cycle (blackout updates and revisions) belong to the open cycle
        # while it plans; once its schedule is out, they lead to the next one. So does an
        # update accepted while a cycle plans an older revision: the next cycle plans it.
        cur = self.current
        if cur is not None and cur.close_at is None and cur.no_decision_at is None:
            return None if self._makes_later_revision(cur, route or {}) else cur
        return None

    @staticmethod
    def _makes_later_revision(seg: Segment, route: Dict[str, Any]) -> bool:
        if route.get('kind') not in ('request', 'update_result') or not route.get('accepted'):
            return False
        try:
            planned = int(seg.meta.get('blackout_revision') or 0)
        except ValueError:
            return False
        return int(route.get('revision') or 0) > planned

    def _cycle_events(self, seg: Segment, kind, route, now: int) -> None:
        if kind == 'decision' and route.get('cycle') == seg.cycle_id:
            outcome = 'approved' if route.get('approved') else 'not approved'
            self._end(seg, outcome, route.get('reason', ''), now)
        elif kind == 'cycle_ended' and route.get('cycle') == seg.cycle_id:
            # What only the end record knows (the policy a DRL cycle used) completes the
            # file's metadata when it closes.
            seg.end_meta.update({k: _text(v) for k, v in (route.get('meta') or {}).items()
                                 if v not in (None, '')})
            event = route.get('event', '')
            if event in ('failed', 'cancelled'):
                self._end(seg, event, route.get('message', ''), now)
            elif seg.no_decision_at is None:
                seg.no_decision_at = now + self.no_decision
        elif kind == 'status' and route.get('cycle') == seg.cycle_id:
            phase = route.get('phase')
            if phase in ('failed', 'cancelled'):
                self._end(seg, phase, route.get('message', ''), now)
            elif phase == 'done' and seg.no_decision_at is None:
                seg.no_decision_at = now + self.no_decision

    def _end(self, seg: Segment, outcome: str, reason: str, now: int) -> None:
        if seg.close_at is None:
            seg.outcome, seg.reason = outcome, reason
            seg.close_at = now + self.linger
        elif seg.outcome == 'superseded' and outcome != 'superseded':
            seg.outcome, seg.reason = outcome, reason    # its own end, arriving late

    def _outside_cycles(self, item: Pending) -> None:
        if self.idle is not None:
            self.bag.write(self.idle, item.topic, item.data, item.log_ns, item.publish_ns,
                           item.sequence)
        else:
            self.pending.append(item)

    # -------------------------------------------------------------- files

    def _open_cycle(self, cycle: int, route: Dict[str, Any], buffer: List[Pending]) -> None:
        self.opening = None
        now = self.clock()
        if self.idle is not None:
            self.bag.close(self.idle, 'idle', 'a planning cycle started', now)
            self.idle = None
        if self.current is not None and self.current.close_at is None:
            self._end(self.current, 'superseded', f'planning cycle {cycle} started', now)
        meta = dict(route.get('meta') or {})
        meta.setdefault('planning_cycle_id', cycle)
        if route.get('revision') is not None:
            meta.setdefault('blackout_revision', route['revision'])
        meta['opened_by'] = 'planning_cycle' if route.get('kind') == 'cycle_started' else \
            'planning_status (no PlanningCycle record seen first)'
        pending, self.pending = self.pending, []
        live = pending + buffer
        restate = [p for p in self._restatement(route.get('revision'))
                   if not any(p is q for q in live)]   # no second copy of what is recorded live
        first = min([p.log_ns for p in pending + buffer] + [now])
        # Carried on topics of their own (bag_format.carried_topic), stamped with the file's
        # first time (so the file's time range stays its own); when each was received is
        # listed here, its publish time is the original one.
        meta['carried'] = [{'topic': p.topic, 'carried_topic': carried_topic(p.topic),
                            'received_ns': p.log_ns} for p in restate]
        meta['carried_log_time_ns'] = first
        seg = self.bag.open('cycle', cycle, meta, now, self.topics)
        for p in restate:
            self.bag.write(seg, p.topic, p.data, first, p.publish_ns, p.sequence, carried=True)
        self.segments[cycle] = seg
        self.current = seg
        self.log(f'planning cycle {cycle}: recording to {seg.path}')
        for p in pending:
            self.bag.write(seg, p.topic, p.data, p.log_ns, p.publish_ns, p.sequence)
        for p in buffer:
            target = self.segments.get(p.route.get('cycle'), seg)
            self.bag.write(target, p.topic, p.data, p.log_ns, p.publish_ns, p.sequence)
            self._cycle_events(target, p.route.get('kind'), p.route, p.log_ns)
        self.bag.flush(seg)

    def _restatement(self, revision) -> List[Pending]:
        """Return the latched state a cycle starts from: what a late joiner would receive."""
        out = []
        for topic, item in self.latched.items():
            if item.route.get('kind') == 'candidate':
                continue   # the previous cycle's candidate is not this cycle's input
            if item.route.get('kind') == 'blackouts' and revision is not None:
                item = self.blackouts.get(int(revision), item)
            out.append(item)
        return out

    def _close(self, seg: Segment, now: int) -> None:
        self.bag.close(seg, seg.outcome or 'closed', seg.reason, now)
        self.log(f'{seg.path.name}: closed ({seg.outcome}{": " + seg.reason if seg.reason else ""}'
                 f', {seg.count} messages)')
        self.segments.pop(seg.cycle_id, None)
        self.closed_ids = (self.closed_ids + [seg.cycle_id])[-16:]
        if self.current is seg:
            self.current = None

    # -------------------------------------------------------------- time

    def tick(self, now: Optional[int] = None) -> None:
        """Periodic work.

        Open a waiting cycle, close ended ones, move waiting messages to an idle file, flush chunks
        so a crash loses at most `flush_s`.
        """
        now = self.clock() if now is None else now
        if self.opening is not None and now >= self.opening['deadline']:
            self._open_cycle(self.opening['cycle'], self.opening['route'],
                             self.opening['buffer'])
        for seg in list(self.segments.values()):
            overdue = seg.no_decision_at is not None and now >= seg.no_decision_at
            if seg.close_at is None and overdue:
                self._end(seg, 'no decision', 'no approval decision arrived', now)
                seg.close_at = now
            if seg.close_at is not None and now >= seg.close_at:
                self._close(seg, now)
        if self.pending and self.idle is None and now - self.pending[0].log_ns >= self.idle_wait:
            self.idle = self.bag.open('idle', None,
                                      {'reason': 'messages outside a planning cycle'},
                                      now, self.topics)
            pending, self.pending = self.pending, []
            for p in pending:
                self.bag.write(self.idle, p.topic, p.data, p.log_ns, p.publish_ns, p.sequence)
            self.bag.flush(self.idle)
        if now - self.last_flush >= self.flush_every:
            self.last_flush = now
            for seg in list(self.segments.values()) + ([self.idle] if self.idle else []):
                self.bag.flush(seg)

    def close(self, reason: str = 'recorder shutdown') -> None:
        """Close every open file properly (what the recorder does on SIGINT/SIGTERM)."""
        now = self.clock()
        if self.opening is not None:
            self._open_cycle(self.opening['cycle'], self.opening['route'],
                             self.opening['buffer'])
        if self.pending and self.idle is None:
            self.idle = self.bag.open('idle', None,
                                      {'reason': 'messages outside a planning cycle'},
                                      now, self.topics)
            for p in self.pending:
                self.bag.write(self.idle, p.topic, p.data, p.log_ns, p.publish_ns, p.sequence)
            self.pending = []
        for seg in list(self.segments.values()):
            if seg.close_at is None:
                seg.outcome, seg.reason = 'incomplete', reason
            self._close(seg, now)
        if self.idle is not None:
            self.bag.close(self.idle, 'idle', reason, now)
            self.idle = None
