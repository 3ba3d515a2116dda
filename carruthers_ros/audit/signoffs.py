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
"""Who approved and who asked: a schedule's sign-offs by content hash, the operator requests."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Sequence, Tuple

from carruthers_ros.audit import bag_format
from carruthers_ros.audit.cycle_record import Cycle
from carruthers_ros.audit.plan_diff import PlanDiff
from carruthers_ros.interfaces.topics import OPERATOR_REQUEST, RELEASED_SCHEDULE, SIGNOFF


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


__all__ = ['Request', 'SignOff', 'operator_requests', 'released_with', 'request_lines',
           'signoff_state', 'signoffs', 'who_asked']
