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
"""A validator: judges each candidate schedule with the independent validator.

Several may run, each named by a parameter with its own set of checks (the paper's
mission-operations and science-operations teams). Each publishes a ValidationReport.
The one marked `approver` also collects the reports of the validators it requires
and republishes a candidate as the approved schedule (latched, so a late-joining
display gets the current plan) only when every one of them passed it and it honours
the current blackout revision and constraint set. The approved schedule carries the
approver's signed approval (`Schedule.approval`: schedule id, content hash, blackout and
constraint revisions, a strictly increasing sequence number, HMAC-SHA256 with the approver's
key from the operator key file, `interfaces/auth.py`); the release node releases nothing
else. Without a key the approver still approves, unsigned, and the release node refuses it.
"""

import json
import threading
import time
from typing import Dict, Optional, Tuple

from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
import yaml

from carruthers_interfaces.msg import (ApprovalDecision, BlackoutSet, ConstraintSet, Schedule,
                                       ScheduleApproval, ValidationReport)

from carruthers_ros.audit.bag_reader import latest_message
from carruthers_ros.cycle.horizon import DAY_S, windows_in
from carruthers_ros.interfaces.auth import AuthError, load_keys, sign
from carruthers_ros.interfaces.content_hash import schedule_content_hash
from carruthers_ros.interfaces.convert import (blackout_set_from_msg, images_from_msg, iso_utc,
                                               report_to_msg)
from carruthers_ros.interfaces.msg_json import message_to_dict
from carruthers_ros.nodes import read_only, spin_nodes
from carruthers_ros.interfaces.qos import EVENTS, LATCHED, STATE
from carruthers_ros.interfaces.topics import (APPROVAL_DECISION, APPROVED_SCHEDULE, BLACKOUT_SET,
                                              CANDIDATE_SCHEDULE, CONSTRAINT_SET,
                                              VALIDATION_REPORT)
from carruthers_ros.model.blackouts import BlackoutSet as ModelBlackoutSet
from carruthers_ros.model.schedule import Blackout as ModelBlackout
from carruthers_ros.model.schedule import Schedule as ModelSchedule
from carruthers_ros.model.validator import CHECK_IDS, READINGS, ScheduleError, validate


class ValidatorNode(Node):
    """One named validator; optionally the approver of the node set."""

    def __init__(self, name: str = 'validator_node', **kwargs):
        super().__init__(name, **kwargs)
        self.validator_name = self.declare_parameter('validator_name', 'mission_ops',
                                                     read_only(
            description='name on the reports (e.g. mission_ops, science_ops)')).value
        checks = self.declare_parameter('checks', [''], read_only(
            description='paper constraint ids to check; empty: all 19')).value
        self.checks = [c for c in checks if c] or None
        self.readings = self.declare_parameter('readings', 'mission', read_only(
            description="which reading of the paper's text to judge by: mission (the "
                        "documented mission-planner reading) or paper (the text wherever the "
                        "two differ; docs/validator.md)")).value
        self.approver = self.declare_parameter('approver', False, read_only(
            description='collect the required reports and publish the approved schedule')).value
        required = self.declare_parameter('required_validators', [''], read_only(
            description='validators whose clean reports approval needs (approver only)')).value
        self.required = {r for r in required if r} or {self.validator_name}
        restore_from = self.declare_parameter('restore_from', '', read_only(
            description='approver: audit recording directory to restore the last approved '
                        'schedule from at start (a restart keeps the plan available)')).value
        keys_path = self.declare_parameter('approver_keys', '', read_only(
            description='approver: YAML key file (mode 0600) holding its signing key, the '
                        'operator key file (keygen --operator ID --team approvers); empty: '
                        'approvals are unsigned, and the release node refuses them')).value
        self.approver_id = self.declare_parameter('approver_id', '', read_only(
            description='approver: the id of its key in approver_keys, a member of team '
                        'approvers there (empty: this node\'s name)')).value or self.get_name()

        unknown = sorted(set(self.checks or ()) - set(CHECK_IDS))
        if unknown:
            raise ValueError(f'unknown check ids {unknown}; known: {", ".join(CHECK_IDS)}')
        if self.readings not in READINGS:
            raise ValueError(f'unknown readings {self.readings!r}; known: {", ".join(READINGS)}')
        self.constraint_set: Optional[ConstraintSet] = None
        self.blackout_sets: Dict[int, BlackoutSet] = {}
        self.current_revision = 0
        self._scenarios: Dict[Tuple[str, str, str], object] = {}
        self.candidates: Dict[Tuple[int, int], Schedule] = {}
        self.reports: Dict[Tuple[int, int], Dict[str, bool]] = {}
        self.approved: Optional[Schedule] = None
        self.validated_with: Dict[Tuple[int, int], Tuple[int, str]] = {}
        self.approval_sequence = 0
        self.approver_key = self.load_approver_key(keys_path) if self.approver else None
        self.lock = threading.Lock()
        # Validation builds a scenario (seconds): its own callback group, off the latched inputs'.
        work = MutuallyExclusiveCallbackGroup()
        # Latched (newest only, per validator): a late display gets each one's last verdict.
        self.report_publisher = self.create_publisher(ValidationReport, VALIDATION_REPORT, STATE)
        self.approved_publisher = (self.create_publisher(Schedule, APPROVED_SCHEDULE, LATCHED)
                                   if self.approver else None)
        # The audit trail's record of every decision, approved or not (approver only).
        self.decision_publisher = (self.create_publisher(ApprovalDecision, APPROVAL_DECISION,
                                                         EVENTS) if self.approver else None)
        self.decided: Dict[Tuple[int, int], bool] = {}
        self.create_subscription(ConstraintSet, CONSTRAINT_SET, self.on_constraints, LATCHED)
        self.create_subscription(BlackoutSet, BLACKOUT_SET, self.on_blackouts, LATCHED)
        self.create_subscription(Schedule, CANDIDATE_SCHEDULE, self.on_candidate, LATCHED,
                                 callback_group=work)
        if self.approver:
            self.create_subscription(ValidationReport, VALIDATION_REPORT, self.on_report, EVENTS)
            if restore_from:
                self.restore(restore_from)

    def load_approver_key(self, path: str) -> Optional[bytes]:
        """Return the approver's signing key, or None (unsigned approvals), the reason logged."""
        if not path:
            self.get_logger().warning(
                'no approver key (parameter approver_keys): approvals are UNSIGNED, and the '
                'release node refuses every one of them')
            return None
        try:
            key = load_keys(path).get(self.approver_id)
        except AuthError as exc:
            self.get_logger().error(f'approvals are UNSIGNED, so none can be released: {exc}')
            return None
        if key is None:
            self.get_logger().error(
                f'approvals are UNSIGNED, so none can be released: no key for approver '
                f'{self.approver_id!r} in {path} (keygen --operator {self.approver_id} '
                '--team approvers)')
            return None
        self.get_logger().info(f'approvals are signed as {self.approver_id!r}')
        return key

    def restore(self, directory: str):
        """Republish (latched) the last approved schedule the audit trail holds."""
        from rclpy.serialization import deserialize_message
        data = latest_message(directory, APPROVED_SCHEDULE)
        if data is None:
            self.get_logger().info(f'no approved schedule recorded under {directory} yet')
            return
        try:
            self.approved = deserialize_message(data, Schedule)
        except Exception as exc:  # a damaged record must not keep the validator down
            self.get_logger().error(f'cannot restore the approved schedule: {exc}')
            return
        # The next approval's sequence number must be above the restored one's.
        self.approval_sequence = int(self.approved.approval.sequence)
        self.approved_publisher.publish(self.approved)
        self.get_logger().info(
            f'restored approved schedule of cycle {self.approved.planning_cycle_id} (blackout '
            f'revision {self.approved.blackout_revision}) from the audit trail')

    def on_constraints(self, msg: ConstraintSet):
        with self.lock:
            self.constraint_set = msg

    def on_blackouts(self, msg: BlackoutSet):
        with self.lock:
            self.blackout_sets[msg.revision] = msg
            self.current_revision = max(self.current_revision, msg.revision)
            # Keep the few most recent revisions: enough for a candidate in flight.
            for old in sorted(self.blackout_sets)[:-8]:
                del self.blackout_sets[old]

    def scenario_for(self, revision: int, candidate: Optional[Schedule] = None):
        """Return the scenario a candidate is judged on: the span of the horizon it covers.

        A first plan made after the horizon start covers its tail from a later 00:00 UTC
        (cycle/horizon.py); any other span is malformed (ValueError).
        """
        # lazy: loads astropy; the node needs it only once it builds a scenario
        from carruthers_ros.model.mission import (MissionState, horizon_scenario,
                                                  with_planned_blackouts)
        # lazy: as above
        from carruthers_ros.model.scenario import load_scenario
        cs = self.constraint_set
        start = cs.horizon_start if candidate is None else candidate.horizon_start
        if candidate is not None and (
                candidate.horizon_end.sec != cs.horizon_end.sec
                or not cs.horizon_start.sec <= start.sec < cs.horizon_end.sec
                or (start.sec - cs.horizon_start.sec) % DAY_S or start.nanosec):
            raise ValueError(f'the schedule covers {iso_utc(start)}..'
                             f'{iso_utc(candidate.horizon_end)}, not a span of the horizon '
                             f'{iso_utc(cs.horizon_start)}..{iso_utc(cs.horizon_end)} from one '
                             'of its 00:00 UTC to its end')
        key = (cs.config_sha256, cs.mission_state_sha256, iso_utc(start),
               iso_utc(cs.horizon_end))
        if cs.mission_state_json:
            # A week of the mission: judged with the executed history before it, as planned.
            if start.sec != cs.horizon_start.sec:
                raise ValueError(f'the schedule starts {iso_utc(start)}, not where the mission '
                                 f'state leaves off ({iso_utc(cs.horizon_start)})')
            if key not in self._scenarios:
                state = MissionState.from_json(json.loads(cs.mission_state_json))
                self._scenarios = {key: horizon_scenario(
                    state, key[3], config=yaml.safe_load(cs.config_yaml))}
            base = self._scenarios[key]
            windows = blackout_set_from_msg(base, self.blackout_sets[revision])
            p = base.plan_start_s
            return with_planned_blackouts(base, [ModelBlackout(w.start - p, w.duration,
                                                               w.reason, w.window_id)
                                                 for w in windows.windows],
                                          windows.revision, windows.reason,
                                          windows.change_frozen)
        if key not in self._scenarios:
            self._scenarios = {key: load_scenario(cs.scenario_name,
                                                  config=yaml.safe_load(cs.config_yaml),
                                                  start_utc=key[2], end_utc=key[3])}
        base = self._scenarios[key]
        blackouts = blackout_set_from_msg(base, self.blackout_sets[revision])
        if start.sec != cs.horizon_start.sec:      # the part of each window inside the span
            blackouts = ModelBlackoutSet(blackouts.revision, tuple(
                ModelBlackout(*w) for w in windows_in(base.horizon, [
                    (w.start, w.duration, w.reason, w.window_id) for w in blackouts.windows])),
                blackouts.reason, blackouts.change_frozen)
        return base.with_blackouts(blackouts)

    def on_candidate(self, msg: Schedule):
        key = (msg.planning_cycle_id, msg.blackout_revision)
        for _ in range(50):                        # the latched inputs may still be arriving
            with self.lock:
                ready = (self.constraint_set is not None
                         and msg.blackout_revision in self.blackout_sets)
            if ready:
                break
            time.sleep(0.1)
        else:
            self.get_logger().error(f'cannot validate cycle {key[0]}: no blackout revision '
                                    f'{msg.blackout_revision} or constraint set received')
            return
        started = time.perf_counter()
        try:
            scenario = self.scenario_for(msg.blackout_revision, msg)
            schedule = ModelSchedule(images_from_msg(scenario, msg),
                                     list(scenario.blackouts.windows))
            report = validate(schedule, scenario.rules, checks=self.checks,
                              readings=self.readings)
        except (ScheduleError, ValueError, KeyError) as exc:
            self.get_logger().error(f'cycle {key[0]}: malformed schedule: {exc}')
            out = ValidationReport(validator=self.validator_name, planning_cycle_id=key[0],
                                   blackout_revision=key[1], ok=False, readings=self.readings)
            out.violations.append(_malformed(str(exc)))
        else:
            out = report_to_msg(scenario, report, self.validator_name, key[0], key[1],
                                time.perf_counter() - started, schedule.blackouts)
        out.header.stamp = self.get_clock().now().to_msg()
        with self.lock:
            self.candidates[key] = msg
            self.validated_with[key] = (int(self.constraint_set.revision),
                                        str(self.constraint_set.config_sha256))
            for old in sorted(self.candidates)[:-4]:
                del self.candidates[old]
                self.validated_with.pop(old, None)
        self.report_publisher.publish(out)
        self.get_logger().info(
            f'cycle {key[0]} (revision {key[1]}): {"clean" if out.ok else "REJECTED"}, '
            f'{len(out.violations)} violations, {len(out.checks_run)} checks, '
            f'{self.readings} readings')

    def on_report(self, msg: ValidationReport):
        key = (msg.planning_cycle_id, msg.blackout_revision)
        with self.lock:
            self.reports.setdefault(key, {})[msg.validator] = msg.ok
            for old in sorted(self.reports)[:-8]:
                del self.reports[old]
            verdicts = self.reports[key]
            candidate = self.candidates.get(key)
            current = self.current_revision
            validated_with = self.validated_with.get(key)
            cs = self.constraint_set
        if not self.required.issubset(verdicts) or candidate is None:
            return
        if not all(verdicts[r] for r in self.required):
            failed = sorted(r for r in self.required if not verdicts[r])
            self.get_logger().warning(f'cycle {key[0]} not approved: rejected by {failed}; '
                                      'the previous approved schedule stays')
            self.decide(key, candidate, verdicts, False, f'rejected by {failed}')
            return
        if key[1] != current:
            self.get_logger().warning(f'cycle {key[0]} honours revision {key[1]}, current is '
                                      f'{current}: not approved')
            self.decide(key, candidate, verdicts, False,
                        f'honours blackout revision {key[1]}, current is {current}')
            return
        in_force = (int(cs.revision), str(cs.config_sha256))
        if validated_with != in_force:
            self.get_logger().warning(f'cycle {key[0]} was validated against constraint set '
                                      f'{validated_with}, the one in force is {in_force}: '
                                      'not approved')
            self.decide(key, candidate, verdicts, False,
                        f'validated against constraint revision {validated_with[0]}, current '
                        f'is {in_force[0]}')
            return
        if candidate.feasibility != Schedule.FEASIBILITY_FEASIBLE:
            self.get_logger().warning(f'cycle {key[0]}: the scheduler marked it infeasible')
            self.decide(key, candidate, verdicts, False, 'the scheduler marked it infeasible')
            return
        if self.approved is not None and (self.approved.planning_cycle_id,
                                          self.approved.blackout_revision) == key:
            return
        candidate.approval = self.make_approval(key, candidate, in_force)
        self.approved = candidate
        # The decision first: whoever reacts to the approved schedule finds it recorded.
        self.decide(key, candidate, verdicts, True, 'approved')
        self.approved_publisher.publish(candidate)
        approval = candidate.approval
        self.get_logger().info(
            f'approved cycle {key[0]} (blackout revision {key[1]}, constraint revision '
            f'{approval.constraint_revision}, J = {candidate.cost:.3f}, '
            f'{len(candidate.blocks)} blocks): '
            + (f'signed by {approval.approver_id}, sequence {approval.sequence}'
               if approval.signature else 'UNSIGNED (no approver key): it cannot be released'))

    def make_approval(self, key, candidate: Schedule, constraints: Tuple[int, str]):
        """Make the approval of a candidate: what it is, what it was validated against, signed."""
        now = time.time_ns()              # wall clock, as the sequence: not mission time
        self.approval_sequence = max(now // 1000, self.approval_sequence + 1)
        approval = ScheduleApproval(
            approver_id=self.approver_id, schedule_id=f'{key[0]}/{key[1]}',
            content_sha256=schedule_content_hash(candidate), blackout_revision=int(key[1]),
            constraint_revision=constraints[0], constraint_sha256=constraints[1],
            validators=sorted(self.required), sequence=self.approval_sequence)
        approval.header.stamp.sec, approval.header.stamp.nanosec = now // 10**9, now % 10**9
        if self.approver_key is not None:
            approval.signature = sign(message_to_dict(approval), self.approver_key)
        return approval

    def decide(self, key, candidate, verdicts, approved: bool, reason: str):
        """Publish the decision on a candidate, once per (cycle, revision)."""
        with self.lock:
            if key in self.decided:
                return
            self.decided[key] = approved
            for old in sorted(self.decided)[:-16]:
                del self.decided[old]
        names = sorted(self.required)
        msg = ApprovalDecision(planning_cycle_id=int(key[0]), blackout_revision=int(key[1]),
                               approved=approved, reason=reason, validators=names,
                               verdicts=[bool(verdicts[n]) for n in names],
                               cost=float(candidate.cost), n_blocks=len(candidate.blocks))
        if approved:
            msg.approval = candidate.approval
        msg.header.stamp = self.get_clock().now().to_msg()
        self.decision_publisher.publish(msg)


def _malformed(reason: str):
    from carruthers_interfaces.msg import ConstraintViolation
    return ConstraintViolation(constraint='MALFORMED', message=reason, amount=1.0)


def main(args=None):
    # Two threads: validation (seconds) beside the latched inputs and the reports.
    spin_nodes('validator_node', lambda: [ValidatorNode()], args, threads=2)


if __name__ == '__main__':
    main()
