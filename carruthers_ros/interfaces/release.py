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
"""Release for uplink: two-team sign-off of the approved schedule, without ROS.

The paper's schedule goes to the spacecraft only once the mission operations team and the
science operations team have each validated it. Here the validators approve, and then one
operator of each required team signs the approved schedule's content hash
(`content_hash.schedule_content_hash`) with the HMAC scheme of blackout updates
(`auth.sign`). `ReleaseBook` judges each sign-off and says when the schedule is released:

- refused, with the reason: a bad or missing signature, an unknown operator, a stale or
  replayed sign-off (`auth.UpdateVerifier`), an operator signing for a team it is not in, a
  sign-off of another schedule or another content hash, a second one for a team that signed;
- a newer approved schedule makes every sign-off of the older one void.

The node (`nodes/release_node.py`) is a thin adapter: messages in, this book's verdicts out.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Dict, List, Mapping, Optional, Sequence, Set, Tuple

from carruthers_ros.interfaces.auth import AuthError, UpdateVerifier

REQUIRED_TEAMS = ('mission_ops', 'science_ops')


@dataclass(frozen=True)
class ApprovedPlan:
    """The approved schedule a sign-off must name: id, content hash, and its summary."""

    schedule_id: str              # "<planning cycle>/<blackout revision>"
    content_sha256: str
    cost: float
    n_blocks: int
    method: str
    plan_changes: str = ''


@dataclass(frozen=True)
class Verdict:
    """One sign-off's judgement, and whether the schedule is released after it."""

    accepted: bool
    reason: str
    released: bool = False


@dataclass
class ReleaseBook:
    """The newest approved plan and its accepted sign-offs, one per required team."""

    keys: Mapping[str, bytes]
    teams: Mapping[str, Set[str]]            # team -> operator ids (the key file's teams)
    required_teams: Sequence[str] = REQUIRED_TEAMS
    max_age_s: float = 600.0
    state_path: Optional[str] = None
    check_teams: bool = True                 # False: no key file; the node refuses everything
    plan: Optional[ApprovedPlan] = None
    signed: Dict[str, Mapping[str, Any]] = field(default_factory=dict)   # team -> sign-off

    def __post_init__(self):
        missing = [t for t in self.required_teams if not self.teams.get(t)]
        if missing and self.check_teams:
            raise ValueError(f'the operator key file names no operator of team(s) '
                             f'{", ".join(missing)}: a release needs one of each of '
                             f'{", ".join(self.required_teams)} (keygen --team)')
        unknown = sorted(o for t in self.teams.values() for o in t if o not in self.keys)
        if unknown:
            raise ValueError(f'team members without a key: {", ".join(unknown)}')
        # Its own sequence record: a sign-off never replays as an update, or the reverse.
        self.verifier = UpdateVerifier(self.keys, max_age_s=self.max_age_s,
                                       state_path=self.state_path, what='sign-off')

    @property
    def released(self) -> bool:
        return self.plan is not None and all(t in self.signed for t in self.required_teams)

    def approve(self, plan: ApprovedPlan) -> List[Mapping[str, Any]]:
        """Take a newly approved schedule; return the earlier sign-offs it makes void."""
        if self.plan is not None and plan.schedule_id == self.plan.schedule_id \
                and plan.content_sha256 == self.plan.content_sha256:
            return []                     # the same approval again (a latched re-delivery)
        voided = list(self.signed.values())
        self.plan, self.signed = plan, {}
        return voided

    def judge(self, signoff: Mapping[str, Any], now: float) -> Verdict:
        """Accept or refuse one sign-off (a dict of SignOff's fields) at time `now` (s)."""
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
            return 'no approved schedule to sign yet'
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
        return ''

    def status(self) -> Tuple[List[str], List[str], str]:
        """(teams signed, their operators, the state in words)."""
        teams = [t for t in self.required_teams if t in self.signed]
        operators = [str(self.signed[t].get('operator_id', '')) for t in teams]
        if self.plan is None:
            return teams, operators, 'no approved schedule yet'
        if self.released:
            return teams, operators, f'{self.plan.schedule_id} released for uplink'
        waiting = [t for t in self.required_teams if t not in self.signed]
        return teams, operators, (f'{self.plan.schedule_id} approved, waiting for the sign-off '
                                  f'of {", ".join(waiting)}')


__all__ = ['REQUIRED_TEAMS', 'ApprovedPlan', 'ReleaseBook', 'Verdict']
