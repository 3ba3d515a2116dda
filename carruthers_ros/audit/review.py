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
    ros2 run carruthers_ros review PATH 3 --png t.png --html report.html
    ros2 run carruthers_ros review --recover FILE [-o OUT]

PATH is a recording (a bag directory the audit recorder wrote), one of its MCAP
files, or the directory above recordings (out/audit: the newest one is used).
Messages are decoded with the definitions stored in the recording itself, so an old
recording reads even after the message definitions changed. Truncated or damaged
files are reported as such and what is intact of them is used.
"""

from __future__ import annotations

import argparse
import base64
import html
import json
import math
import sys
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

from carruthers_ros.audit import bag_format, bag_reader
from carruthers_ros.audit.plots import schedule_timeline
from carruthers_ros.interfaces.topics import (APPROVAL_DECISION, APPROVED_SCHEDULE, BLACKOUT_SET,
                                              BLACKOUT_UPDATE, BLACKOUT_UPDATE_RESULT,
                                              CANDIDATE_SCHEDULE, CONSTRAINT_SET, PLANNING_CYCLE,
                                              PLANNING_STATUS, VALIDATION_REPORT)


def _t(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def _iso(stamp_or_s) -> str:
    s = stamp_or_s if isinstance(stamp_or_s, (int, float)) else _t(stamp_or_s)
    return datetime.fromtimestamp(s, timezone.utc).strftime('%Y-%m-%d %H:%M:%S')


@dataclass
class Recorded:
    """One message of a file: topic, times, decoded value, and whether it is a
    restatement of the latched state at the cycle's start."""

    topic: str
    log_time: int
    publish_time: int
    msg: Any
    restated: bool = False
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
    in_progress: bool = False      # metadata.yaml names it as the file being written

    @property
    def meta(self) -> Dict[str, str]:
        return self.scan.meta(bag_format.CYCLE_METADATA)

    @property
    def end(self) -> Dict[str, str]:
        return self.scan.meta(bag_format.END_METADATA)

    @property
    def kind(self) -> str:
        return self.meta.get('kind') or ('cycle' if 'cycle' in self.path.name else 'idle')

    @property
    def cycle_id(self) -> Optional[int]:
        value = self.meta.get('planning_cycle_id')
        if value:
            return int(value)
        ids = [m.msg.planning_cycle_id for m in self.on(PLANNING_CYCLE, PLANNING_STATUS)]
        return ids[0] if ids and self.kind == 'cycle' else None

    def on(self, *topics: str, live: Optional[bool] = None) -> List[Recorded]:
        return [m for m in self.messages if m.topic in topics
                and (live is None or live != m.restated)]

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
    def plan_in_force(self):
        """The approved schedule in force when the cycle started (restated at its start)."""
        found = [m for m in self.on(APPROVED_SCHEDULE)
                 if m.restated or getattr(m.msg, 'planning_cycle_id', None) != self.cycle_id]
        return found[0].msg if found else None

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

    @property
    def blackout_set(self):
        found = [m.msg for m in self.on(BLACKOUT_SET)]
        rev = self.revision
        match = [b for b in found if b.revision == rev]
        return (match or found or [None])[-1]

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


# ------------------------------------------------------------------ reading

def recording_files(path: Path) -> List[Path]:
    """The MCAP files of a recording path (file, bag directory, or directory of bags)."""
    path = Path(path)
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise FileNotFoundError(f'{path}: no such file or directory')
    files = sorted(p for p in path.glob('*.mcap') if not p.name.endswith('.recovered.mcap'))
    if files:
        return files
    bags = sorted(p for p in path.iterdir() if p.is_dir() and any(p.glob('*.mcap')))
    if bags:
        print(f'{path} holds {len(bags)} recording(s); using the newest, {bags[-1].name} '
              f'(others: {", ".join(b.name for b in bags[:-1]) or "none"})', file=sys.stderr)
        return recording_files(bags[-1])
    raise FileNotFoundError(f'{path}: no MCAP files (is it an audit recording?)')


def read_cycle(path: Path, index: int = 1) -> Cycle:
    """Scan one file (recovering what is intact) and decode its messages with the message
    definitions stored in it."""
    from mcap_ros2.decoder import DecoderFactory
    found = bag_reader.scan(path)
    cycle = Cycle(index, Path(path), found)
    factory = DecoderFactory()
    try:
        restated = json.loads(found.meta(bag_format.CYCLE_METADATA).get('restated') or '[]')
        restated_topics = [str(r['topic']) for r in restated]
    except (ValueError, TypeError, KeyError) as exc:
        # A damaged metadata record (outside the CRC'd chunks): the messages still decode.
        cycle.decode_errors.append(f'cycle metadata: unreadable list of restated topics ({exc})')
        restated_topics = []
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
        is_restated = k < len(restated_topics) and restated_topics[k] == channel.topic
        cycle.messages.append(Recorded(channel.topic, record.log_time, record.publish_time, value,
                                       is_restated, record.data, channel, schema))
    return cycle


def read_recording(path) -> List[Cycle]:
    cycles = [read_cycle(p, k + 1) for k, p in enumerate(recording_files(Path(path)))]
    for c in cycles:
        c.in_progress = c.path.name == _in_progress(c.path.parent)
    return cycles


def _in_progress(directory: Path) -> str:
    import yaml
    try:
        info = yaml.safe_load((directory / 'metadata.yaml').read_text())
        return (info['rosbag2_bagfile_information'].get('custom_data') or {}).get(
            'carruthers_ros.in_progress', '')
    except (OSError, KeyError, TypeError, AttributeError, yaml.YAMLError):
        return ''


def previous_cycle(cycles: Sequence[Cycle], cycle: Cycle) -> Optional[Cycle]:
    earlier = [c for c in cycles if c.index < cycle.index and c.kind == 'cycle'
               and c.candidate is not None]
    return earlier[-1] if earlier else None


# ------------------------------------------------------------------ what changed

def blackout_changes(before, after) -> Dict[str, List[str]]:
    """Blackout windows added, removed and moved (start or length changed), by id."""
    a = {w.id: w for w in (before.windows if before is not None else [])}
    b = {w.id: w for w in (after.windows if after is not None else [])}

    def show(w):
        return f'{w.id} ({w.reason}) {_iso(w.start)} UTC for {w.duration_s / 3600:.1f} h'
    moved = [f'{show(a[k])} -> {_iso(b[k].start)} UTC for {b[k].duration_s / 3600:.1f} h'
             for k in sorted(set(a) & set(b))
             if (_t(a[k].start), a[k].duration_s) != (_t(b[k].start), b[k].duration_s)]
    return {'added': [show(b[k]) for k in sorted(set(b) - set(a))],
            'removed': [show(a[k]) for k in sorted(set(a) - set(b))], 'moved': moved}


def block_changes(before, after) -> Dict[str, List[str]]:
    """Activity blocks added, removed and moved between two schedules (by block id)."""
    def starts(s):
        out: Dict[str, List[float]] = {}
        for blk in (s.blocks if s is not None else []):
            out.setdefault(blk.id, []).append(_t(blk.start))
        return {k: sorted(v) for k, v in out.items()}
    a, b = starts(before), starts(after)
    added, removed, moved = [], [], []
    for bid in sorted(set(a) | set(b)):
        old, new = a.get(bid, []), b.get(bid, [])
        same = sorted(set(old) & set(new))
        old_left = [t for t in old if t not in same]
        new_left = [t for t in new if t not in same]
        for o, n in zip(old_left, new_left):
            moved.append(f'{bid}: {_iso(o)} -> {_iso(n)} UTC')
        added += [f'{bid} at {_iso(n)} UTC' for n in new_left[len(old_left):]]
        removed += [f'{bid} at {_iso(o)} UTC' for o in old_left[len(new_left):]]
    return {'added': added, 'removed': removed, 'moved': moved}


def changes(cycles: Sequence[Cycle], cycle: Cycle) -> Dict[str, Any]:
    """What changed against the previous cycle of the recording (or, for the first one,
    against the approved plan in force when it started)."""
    prev = previous_cycle(cycles, cycle)
    if prev is not None:
        base_name = f'cycle #{prev.index} (planning cycle {prev.cycle_id})'
        base_schedule, base_blackouts, base_cs = prev.candidate, prev.blackout_set, \
            prev.constraint_set
    elif cycle.plan_in_force is not None:
        base_name = (f'the approved plan in force at its start (planning cycle '
                     f'{cycle.plan_in_force.planning_cycle_id})')
        base_schedule, base_blackouts, base_cs = cycle.plan_in_force, None, None
    else:
        return {'against': None}
    cs = cycle.constraint_set
    out = {'against': base_name,
           'blocks': block_changes(base_schedule, cycle.candidate),
           'blackouts': blackout_changes(base_blackouts, cycle.blackout_set)
           if base_blackouts is not None else None,
           'cost': (getattr(base_schedule, 'cost', math.nan),
                    getattr(cycle.candidate, 'cost', math.nan)),
           'config_changed': (base_cs is not None and cs is not None
                              and base_cs.config_sha256 != cs.config_sha256)}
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
    rows = [('#', 'file', 'cycle', 'rev', 'method', 'J', 'feasible', 'validation', 'decision',
             'file status')]
    for c in cycles:
        cand = c.candidate
        rows.append((str(c.index), c.path.name,
                     str(c.cycle_id) if c.cycle_id is not None else '-',
                     str(c.revision) if c.revision is not None else '-',
                     cand.method if cand is not None else (c.meta.get('planner') or '-'),
                     _j(cand.cost) if cand is not None else '-',
                     ('yes' if cand.feasibility == 1 else 'NO') if cand is not None else '-',
                     _validation(c), c.outcome if c.kind == 'cycle' else c.kind,
                     'ok' if c.scan.intact else c.scan.status.upper()))
    widths = [max(len(r[k]) for r in rows) for k in range(len(rows[0]))]
    lines = ['  '.join(v.ljust(w) for v, w in zip(r, widths)).rstrip() for r in rows]
    for c in cycles:
        if not c.scan.intact:
            lines.append(f'#{c.index} {c.path.name}: {c.scan.summary_line()}')
            if c.in_progress and c.scan.status == 'truncated':
                lines.append(f'#{c.index} {c.path.name}: metadata.yaml names it as the file '
                             'being written: the recorder is still writing it, or it stopped')
        for err in c.decode_errors[:5]:
            lines.append(f'#{c.index} {c.path.name}: cannot decode {err}')
    return lines


def _plan_changes_lines(fin) -> List[str]:
    """The replan's change report: per region, blocks kept, moved, removed and added."""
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
            if listed and region != 'elsewhere' or listed and len(listed) <= 12:
                out.append(f'    {kind}: ' + ', '.join(listed))
    return out


def show_lines(cycles: Sequence[Cycle], c: Cycle) -> List[str]:
    out = [f'#{c.index} {c.path}  ({c.kind}; file {"ok" if c.scan.intact else c.scan.status})']
    if not c.scan.intact:
        out.append(f'  WARNING: {c.scan.summary_line()}')
    meta = c.meta
    out.append(f'  planning cycle {c.cycle_id}, scheduler run '
               f'{meta.get("scheduler_run_id") or "?"}'
               f'; recorded {meta.get("opened_utc", "?")} .. {c.end.get("closed_utc", "(open)")};'
               f' outcome: {c.outcome}'
               + (f': {c.end["reason"]}' if c.end.get('reason') else ''))
    cs, bs = c.constraint_set, c.blackout_set
    out.append('inputs:')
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
    st = c.started or c.finished
    out.append('planner:')
    if st is not None:
        out.append(f'  {st.planner} (heuristic {st.heuristic}, variants {st.variants}, '
                   f'rollouts {st.rollouts}, seed {st.seed}, '
                   f'warm-start steps {st.warm_start_steps})')
        if st.policy_path or st.policy_sha256:
            out.append(f'  policy {st.policy_path or "(shipped)"} '
                       f'sha256 {st.policy_sha256 or "?"}')
        if st.training_config_sha256:
            out.append(f'  training config sha256 {st.training_config_sha256}')
    else:
        out.append(f'  {meta.get("planner", "?")} (no PlanningCycle record in this file)')
    phases = [m.msg for m in c.statuses]
    if phases:
        out.append('progress:')
        for s in phases:
            out.append(f'  {_iso(s.header.stamp)}  {s.phase:<10} {100 * s.progress:3.0f}%  '
                       f'{s.message}')
    fin = c.finished
    if fin is not None and fin.plan_changes_json:
        out += _plan_changes_lines(fin)
    if fin is not None and list(fin.notes):
        out.append('planner notes:')               # warm start, fallback, plan stability
        out += [f'  {n}' for n in fin.notes]
    if fin is not None and fin.candidates:
        out.append(f'candidates ({len(fin.candidates)}; chosen: '
                   f'{fin.chosen_candidate if fin.chosen_candidate >= 0 else "none"}):')
        for k, cand in enumerate(fin.candidates):
            mark = '*' if k == fin.chosen_candidate else ' '
            out.append(f' {mark} {cand.index:>3}  seed {cand.seed:<6} {cand.method:<22} '
                       f'J {_j(cand.cost):>8}  {"feasible" if cand.feasible else "infeasible"}'
                       + (f' ({cand.n_violations}: {", ".join(cand.violated_constraints)})'
                          if cand.n_violations else '') + f'  {cand.n_blocks} blocks')
    elif fin is not None:
        out.append(f'cycle {fin.event}: {fin.message}')
    cand = c.candidate
    if cand is not None:
        images = sum(len(b.nfi_images) + len(b.wfi_images) for b in cand.blocks)
        out.append(f'schedule: {cand.method}, J = {_j(cand.cost)}, {len(cand.blocks)} blocks, '
                   f'{images} images, scheduler check: '
                   f'{"feasible" if cand.feasibility == 1 else "INFEASIBLE"}')
    else:
        out.append('schedule: none in this file')
    out.append('validation:')
    for name, r in sorted(c.reports.items()):
        out.append(f'  {name}: {"ok" if r.ok else "REJECTED"}, {len(r.checks_run)} checks, '
                   f'{len(r.violations)} violations ({r.elapsed_s:.1f} s)')
        for v in r.violations[:10]:
            out.append(f'    {v.constraint}: {v.message}')
        if len(r.violations) > 10:
            out.append(f'    ... {len(r.violations) - 10} more')
    if not c.reports:
        out.append('  no report in this file')
    d = c.decision
    out.append('approval: ' + (f'{"APPROVED" if d.approved else "not approved"} ({d.reason}); '
                               + ', '.join(f'{n} {"ok" if v else "rejected"}'
                                           for n, v in zip(d.validators, d.verdicts))
                               if d is not None else 'no decision in this file'))
    ch = changes(cycles, c)
    if ch['against'] is None:
        out.append('changes: nothing earlier to compare with')
    else:
        out.append(f'changes against {ch["against"]}:')
        if ch['config_changed']:
            out.append('  the constraint configuration changed')
        if ch['blackouts'] is not None:
            for kind in ('added', 'removed', 'moved'):
                for line in ch['blackouts'][kind]:
                    out.append(f'  blackout {kind}: {line}')
        blocks = ch['blocks']
        ids = {line.split(': ', 1)[0] for line in blocks['moved']}
        out.append(f'  blocks: {len(blocks["added"])} added, {len(blocks["removed"])} removed, '
                   f'{len(blocks["moved"])} moved ({len(ids)} distinct activity blocks); '
                   f'J {_j(ch["cost"][0])} -> {_j(ch["cost"][1])}')
        for kind in ('added', 'removed', 'moved'):
            for line in blocks[kind][:12]:
                out.append(f'    {kind}: {line}')
            if len(blocks[kind]) > 12:
                out.append(f'    {kind}: ... {len(blocks[kind]) - 12} more')
    return out


# ------------------------------------------------------------------ pictures and HTML

def timeline(c: Cycle, path: Path, schedule=None) -> Path:
    """The cycle's schedule against time (plots.schedule_timeline), rebuilt from the
    constraint set and blackout revision recorded with it."""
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


_CSS = """body{font-family:system-ui,sans-serif;margin:2em;max-width:1200px;color:#222}
h1{font-size:1.4em}h2{font-size:1.1em;margin-top:1.6em;border-bottom:1px solid #ccc}
table{border-collapse:collapse;font-size:.9em}td,th{border:1px solid #ddd;padding:2px 8px;
text-align:left}th{background:#f3f3f3}.bad{color:#b00020;font-weight:bold}.ok{color:#1b5e20}
pre{background:#f7f7f7;padding:.6em;overflow-x:auto}img{max-width:100%}"""


def _table(head: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    e = html.escape
    return ('<table><tr>' + ''.join(f'<th>{e(str(h))}</th>' for h in head) + '</tr>'
            + ''.join('<tr>' + ''.join(f'<td>{e(str(v))}</td>' for v in r) + '</tr>'
                      for r in rows) + '</table>')


def html_report(cycles: Sequence[Cycle], c: Cycle, path: Path, png: Optional[Path] = None) -> Path:
    """A self-contained HTML page of one cycle: the text review, tables, and the timeline
    picture embedded as data."""
    e = html.escape
    parts = [f'<!DOCTYPE html><html><head><meta charset="utf-8"><title>Planning cycle '
             f'{c.cycle_id} — audit review</title><style>{_CSS}</style></head><body>',
             f'<h1>Planning cycle {c.cycle_id} (#{c.index}, {e(c.path.name)}): '
             f'{e(c.outcome)}</h1>']
    if not c.scan.intact:
        parts.append(f'<p class="bad">File {e(c.scan.status)}: {e(c.scan.summary_line())}</p>')
    meta = c.meta
    parts.append('<h2>Record</h2>' + _table(('key', 'value'), sorted(meta.items())))
    fin = c.finished
    if fin is not None and fin.candidates:
        parts.append('<h2>Candidates</h2>' + _table(
            ('', 'index', 'seed', 'method', 'J', 'feasible', 'violations', 'blocks', 'wall s'),
            [('chosen' if k == fin.chosen_candidate else '', x.index, x.seed, x.method, _j(x.cost),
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
    if png is not None and Path(png).is_file():
        data = base64.b64encode(Path(png).read_bytes()).decode()
        parts.append(f'<h2>Timeline</h2><img alt="schedule timeline" '
                     f'src="data:image/png;base64,{data}">')
    parts.append('<h2>Review</h2><pre>' + e('\n'.join(show_lines(cycles, c))) + '</pre>')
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


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='review', description=__doc__.splitlines()[0])
    parser.add_argument('path', help='a recording (bag directory), one of its files, or out/audit')
    parser.add_argument('cycle', nargs='?', help='# of the cycle in the list, or "last"')
    parser.add_argument('--png', help='write the cycle\'s timeline picture here')
    parser.add_argument('--html', help='write a self-contained HTML report of the cycle here')
    parser.add_argument('--recover', action='store_true',
                        help='write what is intact of PATH (an MCAP file) to a new file')
    parser.add_argument('-o', '--output', help='--recover: output file '
                        '(default: <name>.recovered.mcap beside it)')
    options = parser.parse_args(argv)
    try:
        if options.recover:
            out, found = bag_reader.recover(options.path, options.output)
            print(f'{options.path}: {found.summary_line()}')
            print(f'wrote {out}: {len(found.messages)} messages')
            return 0 if found.messages or found.intact else 1
        cycles = read_recording(options.path)
    except FileNotFoundError as exc:
        print(f'review: {exc}', file=sys.stderr)
        return 2
    if options.cycle is None:
        if options.png or options.html:
            parser.error('--png/--html need a cycle (its # from the list, or "last")')
        print('\n'.join(list_lines(cycles)))
        return 0
    c = pick(cycles, options.cycle)
    print('\n'.join(show_lines(cycles, c)))
    png = Path(options.png) if options.png else None
    if options.html and png is None:
        png = Path(options.html).with_suffix('.png')
    if png is not None:
        try:
            timeline(c, png)
            print(f'timeline: {png}')
        except (ValueError, KeyError) as exc:
            print(f'review: no timeline: {exc}', file=sys.stderr)
            png = None
    if options.html:
        print(f'report: {html_report(cycles, c, Path(options.html), png)}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
