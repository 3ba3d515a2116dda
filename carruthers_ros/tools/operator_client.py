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
"""The operator's side of the node set: send blackout updates, watch plans arrive.

`OperatorClient` spins its own node in a background thread, so a script (the main
job, the blackout_update tool, the integration tests) can call it like a library:
send an update and wait for its result, wait for the approved schedule of a
revision, and compare two schedules block by block.

An update has an id, so sending it again is harmless: the constraint node answers a repeat
with its first verdict. The client relies on that. A Replan goal whose response does not
come is confirmed by resending the same update (the verdict and the revision in force) and
sent again, rather than reported lost. The action requests are sent from the spinning thread:
rclpy's action client registers a request's future only after sending it, so a response the
spinning thread takes in between is dropped ("Ignoring unexpected goal response").
"""

from __future__ import annotations

import itertools
import threading
import time
from typing import Callable, Dict, List, Optional, Sequence, Tuple

from rclpy.action import ActionClient
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from action_msgs.msg import GoalStatus
from carruthers_interfaces.action import Replan
from carruthers_interfaces.srv import ApplyBlackoutUpdate, ApplyConstraintUpdate

from carruthers_interfaces.msg import (Blackout, BlackoutSet, BlackoutUpdate,
                                       BlackoutUpdateResult, ConstraintUpdate,
                                       ConstraintUpdateResult, OperatorRequest, PlanningStatus,
                                       ReleasedSchedule, Schedule, ValidationReport)

from carruthers_ros.interfaces.auth import sign as hmac_sign
from carruthers_ros.interfaces.msg_json import message_to_dict
from carruthers_ros.interfaces.qos import EVENTS, LATCHED
from carruthers_ros.interfaces.topics import (APPLY_BLACKOUT_UPDATE, APPLY_CONSTRAINT_UPDATE,
                                              APPROVED_SCHEDULE, BLACKOUT_SET, BLACKOUT_UPDATE,
                                              BLACKOUT_UPDATE_RESULT, OPERATOR_REQUEST,
                                              PLANNING_STATUS, RELEASED_SCHEDULE,
                                              REPLAN_ACTION, VALIDATION_REPORT)

# How a replan goal ended, by its GoalStatus.
GOAL_ENDS = {GoalStatus.STATUS_SUCCEEDED: 'succeeded', GoalStatus.STATUS_ABORTED: 'aborted',
             GoalStatus.STATUS_CANCELED: 'canceled'}

_ids = itertools.count(1)
GOAL_RESPONSE_S = 15.0     # a goal's response later than this is confirmed and the goal resent


class OperatorClient:
    """A node in its own thread that remembers what the node set published."""

    def __init__(self, name: str = 'operator', on_status: Optional[Callable] = None,
                 operator_id: str = 'operator', key: Optional[bytes] = None):
        self.node = Node(f'{name}_{int(time.time() * 1000) % 100000}')
        self.operator_id = operator_id
        self.key = key
        self.on_status = on_status
        self.cond = threading.Condition()
        self.approved: List[Schedule] = []
        self.blackouts: Optional[BlackoutSet] = None
        self.results: Dict[str, BlackoutUpdateResult] = {}
        self.statuses: List[PlanningStatus] = []
        self.reports: List[ValidationReport] = []
        self.released: List[ReleasedSchedule] = []
        self.requests: List[OperatorRequest] = []      # the audit records of every request
        self.goal_response_s = GOAL_RESPONSE_S
        self.log: Callable[[str], None] = lambda text: self.node.get_logger().warning(text)
        n = self.node
        self.update_publisher = n.create_publisher(BlackoutUpdate, BLACKOUT_UPDATE, EVENTS)
        n.create_subscription(Schedule, APPROVED_SCHEDULE, self._on_approved, LATCHED)
        n.create_subscription(BlackoutSet, BLACKOUT_SET, self._on_blackouts, LATCHED)
        n.create_subscription(ReleasedSchedule, RELEASED_SCHEDULE,
                              lambda m: self._store(lambda: self.released.append(m)), LATCHED)
        n.create_subscription(BlackoutUpdateResult, BLACKOUT_UPDATE_RESULT, self._on_result,
                              EVENTS)
        n.create_subscription(PlanningStatus, PLANNING_STATUS, self._on_status, EVENTS)
        n.create_subscription(OperatorRequest, OPERATOR_REQUEST,
                              lambda m: self._store(lambda: self.requests.append(m)), EVENTS)
        n.create_subscription(ValidationReport, VALIDATION_REPORT, self._on_report, EVENTS)
        self.apply_client = n.create_client(ApplyBlackoutUpdate, APPLY_BLACKOUT_UPDATE)
        self.apply_constraints_client = n.create_client(ApplyConstraintUpdate,
                                                        APPLY_CONSTRAINT_UPDATE)
        self.replan_client = ActionClient(n, Replan, REPLAN_ACTION)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(n)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def mission_clock(self, start_s: float, rate: float = 1.0) -> None:
        """Publish /clock from ``start_s`` (seconds since the epoch), advancing at ``rate``.

        Mission time for nodes run with use_sim_time (the demo and the tests). Called again, it
        sets the clock anew.
        """
        self._clock_base = (float(start_s), float(rate), time.monotonic())
        if getattr(self, '_clock_publisher', None) is None:
            from rosgraph_msgs.msg import Clock    # lazy: only a simulated mission needs it
            self._clock_publisher = self.node.create_publisher(Clock, '/clock', 10)
            self._clock_msg = Clock
            self.node.create_timer(0.1, self._tick_clock)
        self._tick_clock()

    def _tick_clock(self) -> None:
        start, rate, began = self._clock_base
        now = start + rate * (time.monotonic() - began)
        msg = self._clock_msg()
        msg.clock.sec, msg.clock.nanosec = int(now), int((now % 1) * 1e9)
        self._clock_publisher.publish(msg)

    def _spin(self):
        try:
            self.executor.spin()
        except Exception:  # shutdown while spinning
            pass

    def _store(self, fn):
        with self.cond:
            fn()
            self.cond.notify_all()

    def _on_approved(self, msg):
        self._store(lambda: self.approved.append(msg))

    def _on_blackouts(self, msg):
        self._store(lambda: setattr(self, 'blackouts', msg))

    def _on_result(self, msg):
        self._store(lambda: self.results.__setitem__(msg.update_id, msg))

    def _on_report(self, msg):
        self._store(lambda: self.reports.append(msg))

    def _on_status(self, msg):
        self._store(lambda: self.statuses.append(msg))
        if self.on_status is not None:
            self.on_status(msg)

    def wait(self, predicate: Callable[[], object], timeout: float, what: str):
        deadline = time.monotonic() + timeout
        with self.cond:
            while True:
                value = predicate()
                if value:
                    return value
                left = deadline - time.monotonic()
                if left <= 0:
                    raise TimeoutError(f'timed out after {timeout:.0f} s waiting for {what}')
                self.cond.wait(min(left, 0.5))

    def wait_for_subscribers(self, timeout: float = 20.0) -> None:
        """Until the constraint node listens, an update would be lost: wait for it."""
        deadline = time.monotonic() + timeout
        while self.update_publisher.get_subscription_count() == 0:
            if time.monotonic() > deadline:
                raise TimeoutError('no node subscribes to blackout updates')
            time.sleep(0.05)

    def current_blackouts(self, timeout: float = 30.0) -> BlackoutSet:
        return self.wait(lambda: self.blackouts, timeout, 'the blackout set')

    def approved_for(self, revision: int, timeout: float) -> Schedule:
        return self.wait(lambda: next((s for s in reversed(self.approved)
                                       if s.blackout_revision == revision), None),
                         timeout, f'an approved schedule for blackout revision {revision}')

    def released_for(self, schedule_id: str, timeout: float) -> ReleasedSchedule:
        """Return the released schedule of this id, once both teams signed.

        Ids are "<cycle>/<revision>".
        """
        return self.wait(lambda: next((r for r in reversed(self.released)
                                       if r.schedule_id == schedule_id), None),
                         timeout, f'the release of schedule {schedule_id}')

    def make_update(self, *, base_revision: Optional[int] = None,
                    operator_id: Optional[str] = None,
                    update_id: Optional[str] = None, sign: bool = True, **change
                    ) -> BlackoutUpdate:
        """Make a BlackoutUpdate against the current revision (unless given).

        Signed with the client's key if it has one (see `make_update`).
        """
        if base_revision is None:
            base_revision = self.current_blackouts().revision
        return make_update(operator_id=operator_id or self.operator_id,
                           key=self.key if sign else None, base_revision=base_revision,
                           update_id=update_id or f'{self.node.get_name()}-{next(_ids)}',
                           **change)

    def send_update(self, wait: float = 30.0, **kwargs) -> Optional[BlackoutUpdateResult]:
        """Make, sign and publish an update (see make_update); return its result."""
        msg = self.make_update(**kwargs)
        self.last_sent = msg
        return self.publish_raw(msg, wait)

    def publish_raw(self, msg: BlackoutUpdate, wait: float = 30.0
                    ) -> Optional[BlackoutUpdateResult]:
        """Publish a prepared update as it is (tests of forged and replayed updates)."""
        self.wait_for_subscribers()
        self.update_publisher.publish(msg)
        if not wait:
            return None
        return self.wait(lambda: self.results.get(msg.update_id), wait,
                         f'the result of update {msg.update_id}')

    def _done(self, future, timeout: float, what: str):
        """Return the future's result, once the spinning thread completes it."""
        self.wait(future.done, timeout, what)
        if future.exception() is not None:
            raise future.exception()
        return future.result()

    def apply_update(self, msg: BlackoutUpdate, timeout: float = 30.0) -> BlackoutUpdateResult:
        """Call the ApplyBlackoutUpdate service: the update's judgement, at once.

        No replan wait.
        """
        if not self.apply_client.wait_for_service(timeout_sec=timeout):
            raise TimeoutError(f'no constraint input node answers {APPLY_BLACKOUT_UPDATE}')
        future = self.apply_client.call_async(ApplyBlackoutUpdate.Request(update=msg))
        return self._done(future, timeout, f'the answer to update {msg.update_id}').result

    def make_constraint_update(self, *, base_revision: int, sign: bool = True,
                               update_id: Optional[str] = None, **change) -> ConstraintUpdate:
        """Make a ConstraintUpdate of constraint revision ``base_revision``, signed if it can."""
        return make_constraint_update(
            operator_id=self.operator_id, key=self.key if sign else None,
            base_revision=base_revision,
            update_id=update_id or f'{self.node.get_name()}-{next(_ids)}', **change)

    def apply_constraint_update(self, msg: ConstraintUpdate, timeout: float = 60.0
                                ) -> ConstraintUpdateResult:
        """Call the ApplyConstraintUpdate service: the update's judgement, at once."""
        if not self.apply_constraints_client.wait_for_service(timeout_sec=timeout):
            raise TimeoutError(f'no constraint input node answers {APPLY_CONSTRAINT_UPDATE}')
        future = self.apply_constraints_client.call_async(
            ApplyConstraintUpdate.Request(update=msg))
        return self._done(future, timeout,
                          f'the answer to constraint update {msg.update_id}').result

    def _in_spin_thread(self, request: Callable, timeout: float, what: str):
        """Run `request` (which sends and returns a future) in the spinning thread.

        There it cannot race its own response (see the module docstring).
        """
        return self._done(self.executor.create_task(request), timeout, what)

    def confirm(self, msg: BlackoutUpdate, timeout: float = 30.0) -> BlackoutUpdateResult:
        """Return the verdict on an update sent before, by sending it again (harmless).

        A repeat is answered with its first verdict and the revision it made.
        """
        return self.apply_update(msg, timeout)

    def send_replan(self, msg: BlackoutUpdate, on_feedback: Optional[Callable] = None,
                    timeout: float = 30.0):
        """Send a Replan goal; return its (accepted) goal handle. on_feedback(PlanningStatus).

        A goal response that does not come within `goal_response_s` is not taken as lost:
        the update's verdict is confirmed by resending it, and the same goal is sent again
        (a repeat changes nothing), until `timeout`.
        """
        deadline = time.monotonic() + timeout
        if not self.replan_client.wait_for_server(timeout_sec=timeout):
            raise TimeoutError(f'no scheduler serves the {REPLAN_ACTION} action')
        feedback = (None if on_feedback is None else
                    (lambda fb: on_feedback(fb.feedback.status)))
        goal = Replan.Goal(update=msg)
        confirmed = None
        while True:
            left = max(0.1, deadline - time.monotonic())
            future = self._in_spin_thread(
                lambda: self.replan_client.send_goal_async(goal, feedback_callback=feedback),
                left, f'goal {msg.update_id} to be sent')
            try:
                handle = self._done(future, min(self.goal_response_s, left),
                                    f'the scheduler to take goal {msg.update_id}')
                break
            except TimeoutError:
                if time.monotonic() >= deadline:
                    state = ('' if confirmed is None else
                             f' (update {msg.update_id} is '
                             + (f'applied: blackout revision {confirmed.revision})'
                                if confirmed.accepted else f'rejected: {confirmed.reason})'))
                    raise TimeoutError(f'the scheduler did not take goal {msg.update_id} '
                                       f'within {timeout:.0f} s{state}') from None
            try:
                confirmed = self.confirm(msg, max(1.0, min(30.0, deadline - time.monotonic())))
                verdict = (f'applied, blackout revision {confirmed.revision}'
                           if confirmed.accepted else f'rejected: {confirmed.reason}')
            except TimeoutError as exc:
                verdict = f'not confirmed ({exc})'
            self.log(f'no response to goal {msg.update_id} within {self.goal_response_s:.0f} s; '
                     f'the update is {verdict}; sending the same goal again')
        if not handle.accepted:
            raise RuntimeError(f'the scheduler refused replan goal {msg.update_id}')
        return handle

    def replan_result(self, handle, timeout: float) -> Tuple[str, 'Replan.Result']:
        """Wait for a goal to end: ('succeeded' | 'aborted' | 'canceled', its result)."""
        future = self._in_spin_thread(handle.get_result_async, timeout,
                                      'the result request to be sent')
        done = self._done(future, timeout, 'the replan goal to end')
        return GOAL_ENDS.get(done.status, f'status {done.status}'), done.result

    def cancel_replan(self, handle, timeout: float = 30.0) -> bool:
        """Ask the scheduler to cancel a goal (and its cycle); True when it agreed."""
        future = self._in_spin_thread(handle.cancel_goal_async, timeout,
                                      'the cancel request to be sent')
        response = self._done(future, timeout, 'the cancel answer')
        return bool(response.goals_canceling)

    def close(self):
        # The spinning thread must be out of rclpy before the process exits: a daemon thread
        # still inside the executor's wait at exit aborted the process ("terminate called
        # without an active exception", exit 134) in 6 of 10 runs of blackout_update.
        self.executor.shutdown(timeout_sec=2)
        self.thread.join(timeout=5)
        self.replan_client.destroy()
        self.node.destroy_node()


def make_update(*, operator_id: str, key: Optional[bytes], base_revision: int, update_id: str,
                add: Sequence[Blackout] = (), remove: Sequence[str] = (),
                shift: Sequence[Tuple[str, int]] = (), reason: str = '',
                change_frozen: bool = False) -> BlackoutUpdate:
    """Make a BlackoutUpdate stamped now, numbered, and signed with `key` (unsigned when None).

    `change_frozen` is the operator's consent that the replan may move or add blocks inside
    the frozen (uplinked) window; without it, only what the new blackouts rule out goes.
    """
    msg = BlackoutUpdate(update_id=update_id, base_revision=int(base_revision), add=list(add),
                         remove=list(remove), shift_ids=[s[0] for s in shift],
                         shift_by_s=[int(s[1]) for s in shift], operator_id=operator_id,
                         reason=reason, change_frozen=bool(change_frozen))
    now = time.time_ns()
    msg.header.stamp.sec, msg.header.stamp.nanosec = now // 10**9, now % 10**9
    # Microseconds since the epoch: strictly increasing across restarts of the tool.
    msg.sequence = now // 1000
    if key is not None:
        msg.signature = hmac_sign(message_to_dict(msg), key)
    return msg


def make_constraint_update(*, operator_id: str, key: Optional[bytes], base_revision: int,
                           update_id: str, limits: Sequence[Tuple[str, int]] = (),
                           add_calibration_targets: Sequence[str] = (),
                           remove_calibration_targets: Sequence[str] = (), reason: str = '',
                           change_frozen: bool = False) -> ConstraintUpdate:
    """Make a ConstraintUpdate stamped now, numbered, and signed with `key` (None: unsigned).

    ``limits`` are (name, seconds) of model/rules.py ``ADJUSTABLE_LIMITS``.
    """
    msg = ConstraintUpdate(update_id=update_id, base_revision=int(base_revision),
                           limit_names=[n for n, _ in limits],
                           limit_values_s=[int(v) for _, v in limits],
                           add_calibration_targets=list(add_calibration_targets),
                           remove_calibration_targets=list(remove_calibration_targets),
                           operator_id=operator_id, reason=reason,
                           change_frozen=bool(change_frozen))
    now = time.time_ns()
    msg.header.stamp.sec, msg.header.stamp.nanosec = now // 10**9, now % 10**9
    msg.sequence = now // 1000          # shared with the operator's blackout updates
    if key is not None:
        msg.signature = hmac_sign(message_to_dict(msg), key)
    return msg


def block_changes(before: Schedule, after: Schedule) -> Dict[str, List[str]]:
    """Find what changed between two schedules: blocks added, removed and moved (by block id)."""
    def starts(s):
        out: Dict[str, List[int]] = {}
        for b in s.blocks:
            out.setdefault(b.id, []).append(b.start.sec)
        return out
    a, b = starts(before), starts(after)
    added, removed, moved = [], [], []
    for block_id in sorted(set(a) | set(b)):
        old, new = sorted(a.get(block_id, [])), sorted(b.get(block_id, []))
        if not old:
            added += [block_id] * len(new)
        elif not new:
            removed += [block_id] * len(old)
        else:
            if len(new) > len(old):
                added += [block_id] * (len(new) - len(old))
            elif len(old) > len(new):
                removed += [block_id] * (len(old) - len(new))
            if old[:len(new)] != new[:len(old)]:
                moved.append(block_id)
    return {'added': added, 'removed': removed, 'moved': moved}
