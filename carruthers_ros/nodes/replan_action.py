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
"""The scheduler's Replan action: a blackout change followed to its approval decision.

A goal carries a signed BlackoutUpdate. The server hands it to the constraint input node's
ApplyBlackoutUpdate service; a rejected update ends the goal (aborted, with the reason). An
accepted one makes revision R: the goal then follows the first planning cycle that plans R or
a later revision (a later one holds R's change too), sends that cycle's PlanningStatus as
feedback, and ends with the approver's decision on its candidate: succeeded when approved,
aborted when rejected or when the cycle failed. Cancelling the goal cancels the cycle; the
update stays applied, and the last approved schedule stays published.

Every goal (with its verdict) and every cancel request is recorded as an OperatorRequest.
A goal carrying an update sent before (a retried goal) is answered with that update's first
verdict by the constraint node, and recorded as a duplicate.

The scheduler node owns the planning; this module only reads its `CycleLedger` and asks it
to hold a revision (see SchedulerNode.hold).
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup

from carruthers_interfaces.action import Replan
from carruthers_interfaces.msg import ApprovalDecision, OperatorRequest, PlanningStatus
from carruthers_interfaces.srv import ApplyBlackoutUpdate

from carruthers_ros.interfaces.msg_json import message_to_dict
from carruthers_ros.interfaces.qos import EVENTS
from carruthers_ros.interfaces.requests import RequestBook, fields_json
from carruthers_ros.interfaces.topics import (APPLY_BLACKOUT_UPDATE, OPERATOR_REQUEST,
                                              REPLAN_ACTION)


@dataclass
class CycleOutcome:
    """How a planning cycle ended on the scheduler's side: finished, failed or cancelled."""

    event: str
    message: str = ''
    frozen_changes: List[str] = field(default_factory=list)   # each with its reason
    fallback: str = ''                                        # '': none


@dataclass
class CycleLedger:
    """What the scheduler did, for the goals that follow it: thread-safe, append-only."""

    revisions: Dict[int, int] = field(default_factory=dict)       # cycle -> blackout revision
    outcomes: Dict[int, CycleOutcome] = field(default_factory=dict)
    decisions: Dict[int, ApprovalDecision] = field(default_factory=dict)   # by cycle
    statuses: List[PlanningStatus] = field(default_factory=list)
    cond: threading.Condition = field(default_factory=threading.Condition)

    def started(self, cycle: int, revision: int) -> None:
        with self.cond:
            self.revisions[cycle] = revision
            self.cond.notify_all()

    def ended(self, cycle: int, event: str, message: str = '',
              frozen_changes: Optional[List[str]] = None, fallback: str = '') -> None:
        with self.cond:
            self.outcomes.setdefault(cycle, CycleOutcome(event, message,
                                                         list(frozen_changes or ()), fallback))
            self.cond.notify_all()

    def decided(self, msg: ApprovalDecision) -> None:
        with self.cond:
            self.decisions.setdefault(int(msg.planning_cycle_id), msg)
            self.cond.notify_all()

    def status(self, msg: PlanningStatus) -> None:
        with self.cond:
            self.statuses.append(msg)
            del self.statuses[:-200]          # feedback needs the recent ones only
            self.cond.notify_all()

    def cycle_for(self, revision: int) -> Optional[int]:
        """Return the first cycle that plans `revision` or a later one (None: none started yet)."""
        return min((c for c, r in self.revisions.items() if r >= revision), default=None)


class ReplanServer:
    """The /carruthers/replan action server, hosted by the scheduler node."""

    def __init__(self, node, ledger: CycleLedger, decision_timeout_s: float):
        self.node = node
        self.ledger = ledger
        self.decision_timeout_s = float(decision_timeout_s)
        group = ReentrantCallbackGroup()      # goals wait; they must not block the planning
        self.apply_client = node.create_client(ApplyBlackoutUpdate, APPLY_BLACKOUT_UPDATE,
                                               callback_group=group)
        self.request_publisher = node.create_publisher(OperatorRequest, OPERATOR_REQUEST, EVENTS)
        self.goals = RequestBook()          # the goals' updates seen: a retried goal is a repeat
        self.goals_lock = threading.Lock()
        self.server = ActionServer(node, Replan, REPLAN_ACTION, execute_callback=self.execute,
                                   goal_callback=lambda goal: GoalResponse.ACCEPT,
                                   cancel_callback=self.on_cancel, callback_group=group)
        self._stopped = ''                    # why goals must end now ('' while serving)
        self._following = 0                   # goals in follow(), under ledger.cond

    def destroy(self, why: str = 'the scheduler shut down') -> None:
        """End every goal in flight (aborted, with `why`), then the server."""
        with self.ledger.cond:
            self._stopped = why
            self.ledger.cond.notify_all()
            self.ledger.cond.wait_for(lambda: self._following == 0, timeout=5.0)
        self.server.destroy()

    def apply(self, update) -> Tuple[bool, str, int, bool]:
        """Return the constraint node's judgement of the update.

        (accepted, reason, revision, answered): answered is False when no judgement came.
        """
        if not self.apply_client.wait_for_service(timeout_sec=10.0):
            return False, (f'no constraint input node answers {APPLY_BLACKOUT_UPDATE} '
                           '(is it running, on this ROS_DOMAIN_ID?)'), 0, False
        done = threading.Event()
        future = self.apply_client.call_async(ApplyBlackoutUpdate.Request(update=update))
        future.add_done_callback(lambda _: done.set())
        if not done.wait(30.0) or future.result() is None:
            return False, f'{APPLY_BLACKOUT_UPDATE} did not answer within 30 s', 0, False
        result = future.result().result
        return bool(result.accepted), str(result.reason), int(result.revision), True

    def record(self, kind: str, update, fields, accepted: bool, reason: str, revision: int,
               duplicate: bool = False, signature: Optional[str] = None) -> None:
        """Publish the audit record of one request on the OperatorRequest topic."""
        msg = OperatorRequest(kind=kind, request_id=update.update_id,
                              operator_id=update.operator_id,
                              signature=update.signature if signature is None else signature,
                              fields_json=fields_json(fields), accepted=bool(accepted),
                              duplicate=bool(duplicate), reason=str(reason),
                              revision=int(revision))
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.request_publisher.publish(msg)

    def on_cancel(self, goal_handle) -> CancelResponse:
        """Accept a cancel request (the update stays applied) and record who it was for."""
        update = goal_handle.request.update
        goal_id = bytes(goal_handle.goal_id.uuid).hex()
        self.record(OperatorRequest.KIND_REPLAN_CANCEL, update,
                    {'goal_id': goal_id, 'update_id': update.update_id,
                     'operator_id': update.operator_id}, True,
                    f'cancel of replan goal {goal_id} accepted: the update stays applied, its '
                    'planning cycle is cancelled', 0, signature='')
        return CancelResponse.ACCEPT

    def execute(self, goal_handle) -> Replan.Result:
        update = goal_handle.request.update
        fields = message_to_dict(update)
        with self.goals_lock:
            repeat = self.goals.lookup(fields)
        accepted, reason, revision, answered = self.apply(update)
        if answered:
            with self.goals_lock:
                self.goals.remember(fields, accepted, reason, revision, time.time())
        # A repeat: the same update as an earlier goal, answered with that goal's verdict (a
        # forged copy of it is not: the constraint node refuses it).
        duplicate = (repeat is not None and repeat.same_content
                     and (repeat.first.accepted, repeat.first.revision) == (accepted, revision))
        self.record(OperatorRequest.KIND_REPLAN_GOAL, update, fields, accepted, reason, revision,
                    duplicate=duplicate)
        result = Replan.Result(accepted=accepted, reason=reason, revision=revision,
                               cost=math.nan)
        if not accepted:
            result.outcome = f'update rejected: {reason}'
            goal_handle.abort()
            return result
        self.node.get_logger().info(f'replan goal {update.update_id!r}: revision {revision}, '
                                    'following its planning cycle')
        with self.ledger.cond:
            self._following += 1
        try:
            return self.follow(goal_handle, revision, result)
        finally:
            with self.ledger.cond:
                self._following -= 1
                self.ledger.cond.notify_all()

    def follow(self, goal_handle, revision: int, result: Replan.Result) -> Replan.Result:
        """Feedback from the cycle that plans `revision`, until its approval decision."""
        ledger, seen, candidate_at = self.ledger, 0, None
        while True:
            with ledger.cond:
                ledger.cond.wait(0.2)
                stopped = self._stopped
                cycle = ledger.cycle_for(revision)
                fresh = [s for s in ledger.statuses[seen:]
                         if cycle is not None and s.planning_cycle_id >= cycle]
                seen = len(ledger.statuses)
                outcome = ledger.outcomes.get(cycle) if cycle is not None else None
                decision = ledger.decisions.get(cycle) if cycle is not None else None
                # A newer revision superseded this cycle: the next cycle holds this change.
                superseded = (outcome is not None and outcome.event == 'cancelled'
                              and 'superseded' in outcome.message)
            for status in fresh:
                try:
                    goal_handle.publish_feedback(Replan.Feedback(status=status))
                except Exception:
                    if self.node.context.ok():
                        raise
                    stopped = stopped or 'the node set shut down'   # SIGINT took the context
                    break
            if stopped:
                result.planning_cycle_id = cycle or 0
                result.outcome = (f'{stopped} before blackout revision {revision} was planned: '
                                  'the update stays applied, and is planned when the '
                                  'scheduler runs again')
                try:
                    goal_handle.abort()
                except Exception:      # the context is down already (SIGINT): no one hears it
                    pass
                return result
            if goal_handle.is_cancel_requested:
                self.node.hold(revision)
                result.planning_cycle_id = cycle or 0
                result.outcome = (f'cancelled by the operator: blackout revision {revision} '
                                  'stays in force, unplanned; the last approved schedule stays '
                                  'published')
                goal_handle.canceled()
                return result
            if cycle is None:
                continue
            result.planning_cycle_id = cycle
            if superseded:
                revision = ledger.revisions[cycle] + 1
                continue
            if outcome is not None:                 # what the cycle did, whatever the verdict
                result.frozen_changes = list(outcome.frozen_changes)
                result.fallback = outcome.fallback
            if decision is not None:
                return self._decided(goal_handle, result, decision)
            if outcome is not None and outcome.event in ('failed', 'cancelled'):
                result.outcome = f'planning cycle {cycle} {outcome.event}: {outcome.message}'
                goal_handle.abort()
                return result
            if outcome is not None:                 # finished: the validators judge it now
                candidate_at = candidate_at or time.monotonic()
                if time.monotonic() - candidate_at > self.decision_timeout_s:
                    result.outcome = (f'no approval decision on cycle {cycle} within '
                                      f'{self.decision_timeout_s:.0f} s of its candidate (is the '
                                      'approving validator running?)')
                    goal_handle.abort()
                    return result

    @staticmethod
    def _decided(goal_handle, result: Replan.Result, decision) -> Replan.Result:
        result.approved = bool(decision.approved)
        # Not only "approved": a fallback and the frozen window's changes are part of it.
        result.outcome = str(decision.reason) + (
            f'; fallback: {result.fallback}' if result.fallback else '') + (
            f'; {len(result.frozen_changes)} change(s) inside the frozen window'
            if result.frozen_changes else '')
        if decision.approved:
            result.schedule_id = f'{decision.planning_cycle_id}/{decision.blackout_revision}'
            result.cost = float(decision.cost)
            result.n_blocks = int(decision.n_blocks)
            goal_handle.succeed()
        else:
            goal_handle.abort()
        return result


__all__ = ['CycleLedger', 'CycleOutcome', 'ReplanServer']
