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
"""Release for uplink: the approval, then two-team sign-off of the approved schedule, without ROS.

The paper's schedule goes to the spacecraft only once the mission operations team and the
science operations team have each validated it. Here the validators approve, and the
approving validator signs its approval (`auth.ApprovalVerifier`: a member of the key file's
approvers team, a strictly increasing sequence number). Then one operator of each required
team signs the approved schedule's content hash (`content_hash.schedule_content_hash`) with the
HMAC scheme of blackout updates (`auth.sign`). `ReleaseBook` judges each approval and each
sign-off and says when the schedule is released:

- an approval is refused, with the reason, when it is unsigned, forged, from an unknown
  approver or one not in the approvers team, replayed or older than the approval held, names
  another schedule or content than the one it came with, or is for an older blackout or
  constraint revision than the one in force; the plan held stays;
- a newer approval of another plan makes every sign-off of the older one void;
- the plan held is stale once a newer blackout or constraint revision is in force and no plan
  for it is approved yet; then, and while the revisions in force are not known, sign-offs are
  refused with that reason;
- a sign-off is refused, with the reason, for a bad or missing signature, an unknown
  operator, a stale or replayed sign-off (`auth.UpdateVerifier`), an operator signing for a
  team it is not in, a sign-off of another schedule or another content hash, a second one for
  a team that signed. The same sign-off sent again changes nothing and is marked a duplicate.

The node (`nodes/release_node.py`) is a thin adapter: messages in, this book's verdicts out.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, field
import hashlib
from typing import Any, Dict, List, Mapping, Optional, Sequence, Set, Tuple

from carruthers_ros.interfaces.auth import (ApprovalVerifier, AuthError, canonical_content,
                                            UpdateVerifier)

REQUIRED_TEAMS = ('mission_ops', 'science_ops')
KEEP_JUDGED = 256          # sign-offs remembered to recognise one sent again


@dataclass(frozen=True)
class ApprovedPlan:
    """The schedule an approval names: id, content hash, blackout revision, and its summary."""

    schedule_id: str              # "<planning cycle>/<blackout revision>"
    content_sha256: str
    cost: float
    n_blocks: int
    method: str
    plan_changes: str = ''
    blackout_revision: int = 0    # the revision the schedule honours (Schedule.blackout_revision)


@dataclass(frozen=True)
class Approval:
    """What a checked approval says (the fields of ScheduleApproval)."""

    approver_id: str
    schedule_id: str
    content_sha256: str
    blackout_revision: int
    constraint_revision: int
    constraint_sha256: str
    sequence: int
    stamp_s: float                # when it was approved (s since the epoch)
    validators: Tuple[str, ...] = ()

    @classmethod
    def from_fields(cls, fields: Mapping[str, Any]) -> 'Approval':
        """Read a ScheduleApproval's fields (a dict, `msg_json.message_to_dict`)."""
        try:
            stamp = fields.get('header', {}).get('stamp', {})
            return cls(approver_id=str(fields['approver_id']),
                       schedule_id=str(fields['schedule_id']),
                       content_sha256=str(fields['content_sha256']),
                       blackout_revision=int(fields['blackout_revision']),
                       constraint_revision=int(fields['constraint_revision']),
                       constraint_sha256=str(fields['constraint_sha256']),
                       sequence=int(fields['sequence']),
                       stamp_s=int(stamp.get('sec', 0)) + int(stamp.get('nanosec', 0)) * 1e-9,
                       validators=tuple(str(v) for v in fields.get('validators', ())))
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise AuthError(f'malformed approval: {exc!r}') from None


@dataclass(frozen=True)
class InForce:
    """The revisions in force: the newest blackout set and constraint set received (0: none)."""

    blackout_revision: int = 0
    constraint_revision: int = 0
    constraint_sha256: str = ''


@dataclass(frozen=True)
class Verdict:
    """One sign-off's judgement, and whether the schedule is released after it."""

    accepted: bool
    reason: str
    released: bool = False
    duplicate: bool = False       # the same sign-off was judged before


@dataclass(frozen=True)
class ApprovalVerdict:
    """One approval's judgement: taken (the plan held now) or refused, and the sign-offs voided."""

    accepted: bool
    reason: str
    voided: Tuple[Mapping[str, Any], ...] = ()


@dataclass
class ReleaseBook:
    """The newest verified approved plan and its accepted sign-offs, one per required team."""

    keys: Mapping[str, bytes]
    teams: Mapping[str, Set[str]]            # team -> operator ids (the key file's teams)
    required_teams: Sequence[str] = REQUIRED_TEAMS
    max_age_s: float = 600.0
    state_path: Optional[str] = None
    check_teams: bool = True                 # False: no key file; the node refuses everything
    approvers: Set[str] = field(default_factory=set)     # the approving validators' key ids
    approval_state_path: Optional[str] = None
    plan: Optional[ApprovedPlan] = None
    approval: Optional[Approval] = None
    in_force: InForce = InForce()
    refused: Tuple[str, str] = ('', '')      # the newest approval refused: (schedule id, why)
    signed: Dict[str, Mapping[str, Any]] = field(default_factory=dict)   # team -> sign-off

    def __post_init__(self):
        missing = [t for t in self.required_teams if not self.teams.get(t)]
        if missing and self.check_teams:
            raise ValueError(f'the operator key file names no operator of team(s) '
                             f'{", ".join(missing)}: a release needs one of each of '
                             f'{", ".join(self.required_teams)} (keygen --team)')
        unknown = sorted(o for t in self.teams.values() for o in t if o not in self.keys)
        unknown += sorted(a for a in self.approvers if a not in self.keys)
        if unknown:
            raise ValueError(f'team members without a key: {", ".join(unknown)}')
        # Its own sequence record: a sign-off never replays as an update, or the reverse.
        self.verifier = UpdateVerifier(self.keys, max_age_s=self.max_age_s,
                                       state_path=self.state_path, what='sign-off')
        self.approvals = ApprovalVerifier(self.keys, self.approvers,
                                          state_path=self.approval_state_path)
        self.judged: 'OrderedDict[str, Verdict]' = OrderedDict()

    @property
    def released(self) -> bool:
        return self.plan is not None and all(t in self.signed for t in self.required_teams)

    # -- approvals and the revisions in force ----------------------------------------------

    def approve(self, plan: ApprovedPlan, approval: Mapping[str, Any]) -> ApprovalVerdict:
        """Judge the approval (ScheduleApproval's fields) that came with `plan`.

        Taken: the plan is held from now on (the sign-offs of an earlier, different plan are
        void and returned). Refused: the plan held stays, and `refused` says why.
        """
        try:
            again = self.approvals.check(approval)
            claim = Approval.from_fields(approval)
        except AuthError as exc:
            return self.refuse(plan, str(exc))
        reason = self._approval_mismatch(plan, claim)
        if reason:
            return self.refuse(plan, reason)
        self.refused = ('', '')
        if again and self.approval == claim:
            return ApprovalVerdict(True, f'{plan.schedule_id}: the approval held, again')
        self.approvals.record(approval)
        same = (self.plan is not None and self.approval is not None
                and (plan.schedule_id, plan.content_sha256) == (self.plan.schedule_id,
                                                                self.plan.content_sha256)
                and self._revisions(claim) == self._revisions(self.approval))
        voided: Tuple[Mapping[str, Any], ...] = () if same else tuple(self.signed.values())
        if not same:
            self.signed = {}
        self.plan, self.approval = plan, claim
        return ApprovalVerdict(True, f'{plan.schedule_id} approved by {claim.approver_id} '
                               f'(sequence {claim.sequence}): signature verified', voided)

    def refuse(self, plan: ApprovedPlan, reason: str) -> ApprovalVerdict:
        """Refuse the approval that came with `plan` (also for a reason found by the caller)."""
        self.refused = (plan.schedule_id, reason)
        return ApprovalVerdict(False, reason)

    @staticmethod
    def _revisions(a: Approval) -> Tuple[int, int, str]:
        return a.blackout_revision, a.constraint_revision, a.constraint_sha256

    def _approval_mismatch(self, plan: ApprovedPlan, a: Approval) -> str:
        """Why an authentic approval is not taken ('' when it is)."""
        if a.schedule_id != plan.schedule_id:
            return (f'an approval of schedule {a.schedule_id!r} came with schedule '
                    f'{plan.schedule_id}')
        if a.content_sha256 != plan.content_sha256:
            return (f'approval of content {a.content_sha256[:16]}..., but schedule '
                    f'{plan.schedule_id} has content {plan.content_sha256[:16]}...: not the '
                    'plan that was approved')
        if a.blackout_revision != plan.blackout_revision:
            return (f'approval for blackout revision {a.blackout_revision}, but schedule '
                    f'{plan.schedule_id} honours revision {plan.blackout_revision}')
        f = self.in_force
        if f.blackout_revision and a.blackout_revision < f.blackout_revision:
            return (f'an old approval: {plan.schedule_id} was approved for blackout revision '
                    f'{a.blackout_revision}, but revision {f.blackout_revision} is in force')
        if f.constraint_revision and a.constraint_revision < f.constraint_revision:
            return (f'an old approval: {plan.schedule_id} was approved for constraint set '
                    f'revision {a.constraint_revision}, but revision {f.constraint_revision} '
                    'is in force')
        if (f.constraint_revision == a.constraint_revision
                and f.constraint_sha256 != a.constraint_sha256):
            return (f'{plan.schedule_id} was approved for constraint set revision '
                    f'{a.constraint_revision} with configuration {a.constraint_sha256[:12]}, '
                    f'but the one in force has configuration {f.constraint_sha256[:12]}')
        held = self.approval
        if held is not None and a.blackout_revision < held.blackout_revision:
            return (f'an old approval: {plan.schedule_id} is for blackout revision '
                    f'{a.blackout_revision}, the plan held ({self.plan.schedule_id}) for '
                    f'revision {held.blackout_revision}')
        return ''

    def blackouts_in_force(self, revision: int) -> None:
        """Take a received blackout set's revision: the newest one is in force."""
        if revision > self.in_force.blackout_revision:
            self.in_force = InForce(int(revision), self.in_force.constraint_revision,
                                    self.in_force.constraint_sha256)

    def constraints_in_force(self, revision: int, config_sha256: str) -> None:
        """Take a received constraint set's revision and hash: the newest one is in force."""
        if revision >= self.in_force.constraint_revision:
            self.in_force = InForce(self.in_force.blackout_revision, int(revision),
                                    str(config_sha256))

    @property
    def stale(self) -> bool:
        """A newer revision is in force than the plan held was approved for."""
        a, f = self.approval, self.in_force
        return a is not None and (
            a.blackout_revision < f.blackout_revision
            or a.constraint_revision < f.constraint_revision
            or (a.constraint_revision == f.constraint_revision
                and a.constraint_sha256 != f.constraint_sha256))

    def unsignable(self) -> str:
        """Why the plan held cannot be signed now ('' when it can)."""
        a, f = self.approval, self.in_force
        if self.plan is None or a is None:
            return 'no approved schedule to sign yet'
        name = self.plan.schedule_id
        if not f.blackout_revision or not f.constraint_revision:
            return (f'the revisions in force are not known yet (no '
                    f'{"blackout set" if not f.blackout_revision else "constraint set"} '
                    f'received): {name} cannot be checked against them')
        if a.blackout_revision < f.blackout_revision:
            return (f'stale: {name} was approved for blackout revision {a.blackout_revision}, '
                    f'but revision {f.blackout_revision} is in force and no plan for it is '
                    'approved yet')
        if a.blackout_revision > f.blackout_revision:
            return (f'{name} was approved for blackout revision {a.blackout_revision}, but '
                    f'revision {f.blackout_revision} is in force: waiting for it')
        if a.constraint_revision < f.constraint_revision or (
                a.constraint_revision == f.constraint_revision
                and a.constraint_sha256 != f.constraint_sha256):
            return (f'stale: {name} was approved for constraint set revision '
                    f'{a.constraint_revision} ({a.constraint_sha256[:12]}), but revision '
                    f'{f.constraint_revision} ({f.constraint_sha256[:12]}) is in force and no '
                    'plan for it is approved yet')
        if a.constraint_revision > f.constraint_revision:
            return (f'{name} was approved for constraint set revision {a.constraint_revision}, '
                    f'but revision {f.constraint_revision} is in force: waiting for it')
        return ''

    # -- sign-offs ----------------------------------------------------------------------------

    def judge(self, signoff: Mapping[str, Any], now: float) -> Verdict:
        """Accept or refuse one sign-off (a dict of SignOff's fields) at time `now` (s)."""
        key = hashlib.sha256(_request_bytes(signoff)).hexdigest()
        first = self.judged.get(key)
        verdict = self._judge(signoff, now)
        if first is not None:
            verdict = Verdict(verdict.accepted, f'{verdict.reason} (the same sign-off as one '
                              f'judged before: {"accepted" if first.accepted else "refused"}, '
                              f'{first.reason})', verdict.released, duplicate=True)
        else:
            self.judged[key] = verdict
            while len(self.judged) > KEEP_JUDGED:
                self.judged.popitem(last=False)
        return verdict

    def _judge(self, signoff: Mapping[str, Any], now: float) -> Verdict:
        operator, team = str(signoff.get('operator_id', '')), str(signoff.get('team', ''))
        try:
            self.verifier.verify(signoff, now)
        except AuthError as exc:
            return Verdict(False, str(exc), self.released)
        reason = self._mismatch(signoff, operator, team)
        if reason:
            return Verdict(False, reason, self.released)
        self.signed[team] = dict(signoff)
        waiting = [t for t in self.required_teams if t not in self.signed]
        return Verdict(True, f'{operator} signed {self.plan.schedule_id} for {team}'
                       + (f'; waiting for {", ".join(waiting)}' if waiting
                          else '; released'), self.released)

    def _mismatch(self, signoff: Mapping[str, Any], operator: str, team: str) -> str:
        """Why an authentic sign-off does not count ('' when it does)."""
        if team not in self.required_teams:
            return (f'unknown team {team!r}: a release is signed by '
                    f'{", ".join(self.required_teams)}')
        if operator not in self.teams.get(team, ()):
            member_of = [t for t, ops in self.teams.items() if operator in ops]
            return (f'wrong team: {operator!r} is not in {team}'
                    + (f' (it is in {", ".join(member_of)})' if member_of else ''))
        if self.plan is None:
            return 'no approved schedule to sign yet' + (
                f' (refused an approval of {self.refused[0]}: {self.refused[1]})'
                if self.refused[1] else '')
        if str(signoff.get('schedule_id', '')) != self.plan.schedule_id:
            return (f'sign-off of schedule {signoff.get("schedule_id")!r}, but the approved '
                    f'schedule is {self.plan.schedule_id} (a newer approval voids older '
                    'sign-offs: review the new plan and sign it)')
        if str(signoff.get('content_sha256', '')) != self.plan.content_sha256:
            return (f'sign-off of content {str(signoff.get("content_sha256"))[:16]}..., but '
                    f'schedule {self.plan.schedule_id} has content '
                    f'{self.plan.content_sha256[:16]}...: not the plan that would be uplinked')
        if team in self.signed:
            return (f'{team} already signed {self.plan.schedule_id} '
                    f'({self.signed[team].get("operator_id")})')
        return self.unsignable()

    def status(self) -> Tuple[List[str], List[str], str]:
        """(teams signed, their operators, the state in words)."""
        teams = [t for t in self.required_teams if t in self.signed]
        operators = [str(self.signed[t].get('operator_id', '')) for t in teams]
        refused = (f'; refused an approval of {self.refused[0]}: {self.refused[1]}'
                   if self.refused[1] else '')
        if self.plan is None:
            return teams, operators, 'no approved schedule yet' + refused
        unsignable = self.unsignable()
        if self.released:
            return teams, operators, (f'{self.plan.schedule_id} released for uplink'
                                      + (f'; now {unsignable}' if self.stale else '')
                                      + refused)
        if unsignable:
            return teams, operators, (f'{self.plan.schedule_id} approved; sign-offs refused: '
                                      f'{unsignable}{refused}')
        waiting = [t for t in self.required_teams if t not in self.signed]
        return teams, operators, (f'{self.plan.schedule_id} approved, waiting for the sign-off '
                                  f'of {", ".join(waiting)}{refused}')


def _request_bytes(fields: Mapping[str, Any]) -> bytes:
    """Return a request as received: its canonical content and its signature."""
    try:
        content = canonical_content(fields)
    except AuthError:
        content = repr(sorted(fields.items())).encode()
    return content + b'|' + str(fields.get('signature', '')).encode()


__all__ = ['REQUIRED_TEAMS', 'Approval', 'ApprovalVerdict', 'ApprovedPlan', 'InForce',
           'ReleaseBook', 'Verdict']
