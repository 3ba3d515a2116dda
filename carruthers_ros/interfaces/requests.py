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
"""Operator requests have an id: a request sent again is answered, not applied again.

A blackout update names itself (operator id and update id). `RequestBook` remembers the
verdict on each authenticated request under that name, with a fingerprint of what it asks
for: every field but how and when it was sent (header stamp, sequence number, signature), so
a retry re-signed a moment later is the same request. Then:

- the same request again (by topic, service or a retried Replan goal) is answered with its
  first verdict and changes nothing: the revision moves once;
- the same id with other content is refused, with the reason: an id names one request.

Only requests whose signature verified are remembered: a forger cannot take an operator's id
in advance. The book is plain data (`to_state`/`from_state`), so a node that keeps its state
across restarts keeps the book with it. The node (`nodes/constraint_input_node.py`) is a thin
adapter: messages in, this book's answers out.
"""

from __future__ import annotations

import hashlib
import json
from collections import OrderedDict
from dataclasses import asdict, dataclass
from datetime import datetime, timezone
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple

# How and when a request was sent, not what it asks for: a retry may differ in these only.
TRANSPORT_FIELDS = ('header', 'sequence', 'signature')
CAPACITY = 4096          # requests remembered (the oldest are forgotten first)


def content_sha256(fields: Mapping[str, Any]) -> str:
    """Return the fingerprint of what a request asks for (sorted JSON of its content)."""
    content = {k: v for k, v in fields.items() if k not in TRANSPORT_FIELDS}
    text = json.dumps(content, sort_keys=True, separators=(',', ':'), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def fields_json(fields: Mapping[str, Any]) -> str:
    """Return every field of a request as received, as sorted JSON (the audit record's form)."""
    return json.dumps(dict(fields), sort_keys=True, separators=(',', ':'), default=str)


@dataclass(frozen=True)
class RequestVerdict:
    """The first verdict on one request: what it asked (fingerprint) and what was decided."""

    operator_id: str
    request_id: str
    content_sha256: str
    accepted: bool
    reason: str
    revision: int
    judged_s: float            # seconds since the epoch

    @property
    def judged_utc(self) -> str:
        return datetime.fromtimestamp(self.judged_s, timezone.utc).strftime('%Y-%m-%dT%H:%M:%SZ')


@dataclass(frozen=True)
class Repeat:
    """A request whose id was seen before: the same request again, or another under its id."""

    first: RequestVerdict
    same_content: bool

    @property
    def reason(self) -> str:
        f = self.first
        if not self.same_content:
            return (f'update id {f.request_id!r} of {f.operator_id!r} was used at {f.judged_utc} '
                    'for a different update: an id names one request (send a new update with a '
                    'new id)')
        verdict = (f'accepted, blackout revision {f.revision}' if f.accepted
                   else f'rejected: {f.reason}')
        return (f'repeat of update {f.request_id!r} (first judged at {f.judged_utc}, nothing '
                f'changed now): {verdict}')


class RequestBook:
    """The verdicts of the requests judged so far, by (operator id, request id)."""

    def __init__(self, capacity: int = CAPACITY,
                 verdicts: Sequence[RequestVerdict] = ()):
        if capacity < 1:
            raise ValueError(f'capacity must be at least 1, got {capacity}')
        self.capacity = int(capacity)
        self.verdicts: 'OrderedDict[Tuple[str, str], RequestVerdict]' = OrderedDict()
        for v in verdicts:
            self._put(v)

    def __len__(self) -> int:
        return len(self.verdicts)

    @staticmethod
    def name_of(fields: Mapping[str, Any]) -> Tuple[str, str]:
        return str(fields.get('operator_id', '')), str(fields.get('update_id', ''))

    def lookup(self, fields: Mapping[str, Any]) -> Optional[Repeat]:
        """Return the earlier request of this name, if any (None: a new request).

        A request without an id is always new: it cannot be told from another.
        """
        name = self.name_of(fields)
        if not name[1]:
            return None
        first = self.verdicts.get(name)
        if first is None:
            return None
        return Repeat(first, first.content_sha256 == content_sha256(fields))

    def remember(self, fields: Mapping[str, Any], accepted: bool, reason: str, revision: int,
                 judged_s: float) -> Optional[RequestVerdict]:
        """Keep the first verdict on an authenticated request; return it (None: no id)."""
        operator, request = self.name_of(fields)
        if not request:
            return None
        if (operator, request) in self.verdicts:
            return self.verdicts[(operator, request)]   # the first verdict stands
        verdict = RequestVerdict(operator, request, content_sha256(fields), bool(accepted),
                                 str(reason), int(revision), float(judged_s))
        self._put(verdict)
        return verdict

    def _put(self, verdict: RequestVerdict) -> None:
        self.verdicts[(verdict.operator_id, verdict.request_id)] = verdict
        while len(self.verdicts) > self.capacity:
            self.verdicts.popitem(last=False)

    def to_state(self) -> List[Dict[str, Any]]:
        """Return the book as JSON-ready data, oldest first."""
        return [asdict(v) for v in self.verdicts.values()]

    @classmethod
    def from_state(cls, state: Sequence[Mapping[str, Any]],
                   capacity: int = CAPACITY) -> 'RequestBook':
        """Rebuild a book from `to_state` data; raise ValueError if it is malformed."""
        try:
            verdicts = [RequestVerdict(str(v['operator_id']), str(v['request_id']),
                                       str(v['content_sha256']), bool(v['accepted']),
                                       str(v['reason']), int(v['revision']),
                                       float(v['judged_s'])) for v in state]
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f'malformed request record: {exc}') from None
        return cls(capacity, verdicts)


__all__ = ['RequestBook', 'RequestVerdict', 'Repeat', 'content_sha256', 'fields_json']
