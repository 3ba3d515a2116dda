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
"""The release authority: two-team sign-off of the approved schedule, then the uplink product.

Follows the approved schedule (latched) and takes it only once it has verified the approval it
carries (`Schedule.approval`: signed by a member of the key file's approvers team, newer than
the approval it holds); it follows the blackout set and the constraint set (latched) for the
revisions in force, and refuses sign-offs of a plan approved for other ones. Every refused
approval and its reason goes on the status topic and in the log. Operators sign its content
hash through the
`/carruthers/release/sign` service (`signoff` command); each sign-off is judged by
`interfaces.release.ReleaseBook` and its verdict (accepted, refused with the reason, or void
once a newer plan is approved) goes on `/carruthers/signoff` for the audit trail. When one
operator of each required team has signed, the schedule is published, latched, on
`/carruthers/schedule/released` and written under `uplink_dir` as the uplink product: JSON
and the serialized ReleasedSchedule message, with the content hash and both signatures.
`/carruthers/release/status` (latched) says where the newest approved schedule stands, the
revisions it was approved for and those in force. Each sign-off judged is also recorded as an
OperatorRequest (who, every field, the signature, the verdict) on `/carruthers/operator_request`.
"""

import json
import os
from datetime import datetime, timezone
from pathlib import Path
from typing import Dict

from rclpy.node import Node
from rclpy.serialization import serialize_message

from carruthers_interfaces.msg import (BlackoutSet, ConstraintSet, OperatorRequest,
                                       PlanningCycle, ReleasedSchedule, ReleaseStatus, Schedule,
                                       SignOff, SignOffDecision)
from carruthers_interfaces.srv import SignSchedule

from carruthers_ros.interfaces.auth import APPROVER_TEAM, load_key_file
from carruthers_ros.interfaces.content_hash import schedule_content, schedule_content_hash
from carruthers_ros.interfaces.msg_json import dict_to_message, message_to_dict
from carruthers_ros.interfaces.qos import EVENTS, LATCHED
from carruthers_ros.interfaces.release import REQUIRED_TEAMS, ApprovedPlan, ReleaseBook, Verdict
from carruthers_ros.interfaces.topics import (APPROVED_SCHEDULE, BLACKOUT_SET, CONSTRAINT_SET,
                                              OPERATOR_REQUEST, PLANNING_CYCLE, RELEASE_STATUS,
                                              RELEASED_SCHEDULE, SIGN_SCHEDULE, SIGNOFF)
from carruthers_ros.nodes import read_only, spin_nodes


class ReleaseNode(Node):
    """Judges sign-offs of the approved schedule and releases it for uplink."""

    def __init__(self, **kwargs):
        super().__init__('release_node', **kwargs)
        keys_path = self.declare_parameter('operator_keys', '', read_only(
            'YAML key file (mode 0600): operators\' keys and the teams they sign for')).value
        required = self.declare_parameter('required_teams', list(REQUIRED_TEAMS), read_only(
            'teams of which one operator each must sign before a release')).value
        max_age = self.declare_parameter('max_signoff_age_s', 600.0, read_only(
            'refuse sign-offs signed longer ago than this (replay window)')).value
        state_path = self.declare_parameter('replay_state', '', read_only(
            'file keeping each operator\'s last sign-off sequence number across restarts'
        )).value
        self.uplink_dir = Path(self.declare_parameter('uplink_dir', 'out/uplink', read_only(
            'where each released schedule is written as the uplink product')).value)
        approver_team = self.declare_parameter('approver_team', APPROVER_TEAM, read_only(
            'team of the key file whose members\' approvals are trusted (the approving '
            'validators; keygen --team approvers)')).value
        approval_state = self.declare_parameter('approval_state', '', read_only(
            'file keeping each approver\'s newest approval across restarts, so an older one '
            'cannot be replayed after a restart')).value
        # No key file (a demo configuration): the node runs, and refuses every approval and
        # sign-off with that reason, so nothing is ever released unsigned.
        keys, teams = load_key_file(keys_path) if keys_path else ({}, {})
        self.unkeyed = '' if keys_path else ('no operator key file (parameter operator_keys): '
                                             'approvals and sign-offs cannot be checked, so '
                                             'none is accepted')
        required = [t for t in required if t]
        approvers = set(teams.get(approver_team, ()))
        self.book = ReleaseBook(keys, teams if keys_path else {t: set() for t in required},
                                required, max_age_s=max_age, state_path=state_path or None,
                                check_teams=bool(keys_path), approvers=approvers,
                                approval_state_path=approval_state or None)
        self.changes: Dict[int, str] = {}               # planning cycle -> its change report
        self.approved_msg = None
        self.decision_publisher = self.create_publisher(SignOffDecision, SIGNOFF, EVENTS)
        self.status_publisher = self.create_publisher(ReleaseStatus, RELEASE_STATUS, LATCHED)
        self.released_publisher = self.create_publisher(ReleasedSchedule, RELEASED_SCHEDULE,
                                                        LATCHED)
        self.create_subscription(PlanningCycle, PLANNING_CYCLE, self.on_cycle, EVENTS)
        self.request_publisher = self.create_publisher(OperatorRequest, OPERATOR_REQUEST, EVENTS)
        self.create_subscription(BlackoutSet, BLACKOUT_SET, self.on_blackouts, LATCHED)
        self.create_subscription(ConstraintSet, CONSTRAINT_SET, self.on_constraints, LATCHED)
        self.create_subscription(Schedule, APPROVED_SCHEDULE, self.on_approved, LATCHED)
        self.create_service(SignSchedule, SIGN_SCHEDULE, self.on_sign)
        self.publish_status()
        if self.unkeyed:
            self.get_logger().warning(self.unkeyed)
        else:
            needs = f'release needs one sign-off of each of {", ".join(required)}'
            if approvers:
                self.get_logger().info(f'{needs}, of a schedule approved by '
                                       f'{", ".join(sorted(approvers))}')
            else:
                self.get_logger().error(
                    f'the operator key file names no approver (team {approver_team}): every '
                    'approval is refused, so nothing can be released (keygen --operator '
                    f'mission_ops_validator --team {approver_team})')

    def on_cycle(self, msg: PlanningCycle):
        if msg.event == PlanningCycle.EVENT_FINISHED:
            self.changes[int(msg.planning_cycle_id)] = str(msg.plan_changes)
            for old in sorted(self.changes)[:-16]:
                del self.changes[old]

    def on_blackouts(self, msg: BlackoutSet):
        self.book.blackouts_in_force(int(msg.revision))
        self.on_in_force()

    def on_constraints(self, msg: ConstraintSet):
        self.book.constraints_in_force(int(msg.revision), str(msg.config_sha256))
        self.on_in_force()

    def on_in_force(self):
        if self.book.stale:
            self.get_logger().warning(self.book.unsignable())
        self.publish_status()

    def on_approved(self, msg: Schedule):
        plan = ApprovedPlan(schedule_id=f'{msg.planning_cycle_id}/{msg.blackout_revision}',
                            content_sha256=schedule_content_hash(msg), cost=float(msg.cost),
                            n_blocks=len(msg.blocks), method=str(msg.method),
                            plan_changes=self.changes.get(int(msg.planning_cycle_id), ''),
                            blackout_revision=int(msg.blackout_revision))
        verdict = (self.book.approve(plan, message_to_dict(msg.approval)) if not self.unkeyed
                   else self.book.refuse(plan, self.unkeyed))
        if not verdict.accepted:          # one severity per call site: rclpy's logger insists
            self.get_logger().warning(f'REFUSED the approval of {plan.schedule_id}: '
                                      f'{verdict.reason}; the plan held stays')
        else:
            self.get_logger().info(verdict.reason)
            self.approved_msg = msg
        for old in verdict.voided:
            self.decide(old, SignOffDecision.VERDICT_VOID, False,
                        f'void: schedule {plan.schedule_id} was approved after it')
        self.publish_status()

    def on_sign(self, request, response):
        signoff = message_to_dict(request.signoff)
        now = self.get_clock().now().nanoseconds * 1e-9
        verdict = (self.book.judge(signoff, now) if not self.unkeyed
                   else Verdict(False, self.unkeyed))
        self.decide(signoff, SignOffDecision.VERDICT_ACCEPTED if verdict.accepted
                    else SignOffDecision.VERDICT_REFUSED, verdict.accepted, verdict.reason)
        self.record_request(signoff, verdict)
        said = f'sign-off by {signoff["operator_id"]!r} ({signoff["team"]}): '
        if verdict.accepted:      # one severity per call site: rclpy's logger insists
            self.get_logger().info(said + f'accepted: {verdict.reason}')
        else:
            self.get_logger().warning(said + f'REFUSED: {verdict.reason}')
        if verdict.accepted and verdict.released:
            self.release()
        response.accepted, response.reason = verdict.accepted, verdict.reason
        response.status = self.publish_status()
        return response

    def decide(self, signoff, verdict: str, accepted: bool, reason: str):
        """Publish the audit trail's record of a sign-off's judgement."""
        msg = SignOffDecision(verdict=verdict, accepted=accepted, reason=reason, **{
            k: signoff[k] for k in ('operator_id', 'team', 'schedule_id', 'content_sha256',
                                    'sequence', 'signature')})
        msg.header.stamp = self.get_clock().now().to_msg()
        self.decision_publisher.publish(msg)

    def record_request(self, signoff, verdict: Verdict):
        """Publish the audit trail's record of the sign-off request as received."""
        msg = OperatorRequest(kind=OperatorRequest.KIND_SIGNOFF,
                              request_id=str(signoff.get('schedule_id', '')),
                              operator_id=str(signoff.get('operator_id', '')),
                              signature=str(signoff.get('signature', '')),
                              fields_json=json.dumps(signoff, sort_keys=True),
                              accepted=verdict.accepted, duplicate=verdict.duplicate,
                              reason=verdict.reason)
        msg.header.stamp = self.get_clock().now().to_msg()
        self.request_publisher.publish(msg)

    def release(self):
        plan = self.book.plan
        signoffs = [dict_to_message(self.book.signed[t], SignOff)
                    for t in self.book.required_teams]
        msg = ReleasedSchedule(schedule_id=plan.schedule_id, content_sha256=plan.content_sha256,
                               schedule=self.approved_msg, signoffs=signoffs)
        msg.header.stamp = self.get_clock().now().to_msg()
        path = self.write_product(msg)
        self.released_publisher.publish(msg)
        self.get_logger().info(f'released {plan.schedule_id} for uplink: {path}')

    def write_product(self, msg: ReleasedSchedule) -> Path:
        """Write the uplink product: <cycle>_<revision>_<hash12>.json and .cdr, written whole."""
        self.uplink_dir.mkdir(parents=True, exist_ok=True)
        stem = self.uplink_dir / (f'{msg.schedule_id.replace("/", "_")}_'
                                  f'{msg.content_sha256[:12]}')
        product = {
            'format': 'carruthers_ros/uplink-product/1',
            'schedule_id': msg.schedule_id, 'content_sha256': msg.content_sha256,
            'released_utc': datetime.now(timezone.utc).isoformat(timespec='seconds'),
            'signoffs': [message_to_dict(s) for s in msg.signoffs],
            # What the hash is over, so a reader can check it without this package.
            'content': schedule_content(msg.schedule),
            'schedule': message_to_dict(msg.schedule)}
        for suffix, data in (('.json', json.dumps(product, indent=1).encode()),
                             ('.cdr', serialize_message(msg))):
            tmp = stem.with_suffix(suffix + '.tmp')
            tmp.write_bytes(data)
            os.replace(tmp, stem.with_suffix(suffix))
        return stem.with_suffix('.json')

    def publish_status(self) -> ReleaseStatus:
        teams, operators, message = self.book.status()
        message = self.unkeyed or message
        plan, approval, in_force = self.book.plan, self.book.approval, self.book.in_force
        msg = ReleaseStatus(required_teams=list(self.book.required_teams), signed_teams=teams,
                            signed_operators=operators, released=self.book.released,
                            message=message, cost=float('nan'), stale=self.book.stale,
                            blackout_revision_in_force=in_force.blackout_revision,
                            constraint_revision_in_force=in_force.constraint_revision,
                            constraint_sha256_in_force=in_force.constraint_sha256,
                            refused_schedule_id=self.book.refused[0],
                            refused_reason=self.book.refused[1])
        if plan is not None:
            msg.schedule_id, msg.content_sha256 = plan.schedule_id, plan.content_sha256
            msg.cost, msg.n_blocks, msg.method = plan.cost, plan.n_blocks, plan.method
            msg.plan_changes = plan.plan_changes
        if approval is not None:
            msg.approver_id, msg.approval_sequence = approval.approver_id, approval.sequence
            msg.approved_at = self.approved_msg.approval.header.stamp
            msg.blackout_revision = approval.blackout_revision
            msg.constraint_revision = approval.constraint_revision
            msg.constraint_sha256 = approval.constraint_sha256
        msg.header.stamp = self.get_clock().now().to_msg()
        self.status_publisher.publish(msg)
        return msg


def main(args=None):
    spin_nodes('release_node', lambda: [ReleaseNode()], args)


if __name__ == '__main__':
    main()
