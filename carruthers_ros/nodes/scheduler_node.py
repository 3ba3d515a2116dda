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
"""The scheduler: a planning cycle for every new constraint set or blackout revision.

A managed (lifecycle) node. configure reads the policies the DRL planner starts from and
subscribes to the inputs (the constraint set, which carries the scenario, and the blackouts);
activate starts planning; deactivate stops it, cancelling the cycle in flight; cleanup and
shutdown take down what configure made. With ``autostart`` (the default) it configures and
activates itself at start; ``ros2 lifecycle get /scheduler_node`` reports its state.

A cycle (training or loading a policy, Monte Carlo rollout, or the heuristic
planners; then the validator's check) runs in a child process, so the node keeps
answering; PlanningStatus (latched) reports its phase and progress. A newer revision
cancels the cycle in flight. The Replan action (`replan_action`) takes a signed update,
follows the cycle that plans it, and answers with the approval decision. The candidate
schedule is published for the validators; it is never marked feasible when the scheduler's
own check rejects it.
"""

import json
import os
import time
from dataclasses import asdict, replace
from datetime import datetime, timezone
from typing import Optional

from rclpy.clock import Clock, ClockType
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
import yaml

from carruthers_interfaces.msg import (ApprovalDecision, BlackoutSet, CandidateResult,
                                       ConstraintSet, PlanningCycle, PlanningStatus, Schedule)

from carruthers_ros.interfaces.msg_json import dict_to_message
from carruthers_ros.nodes import read_only, spin_nodes
from carruthers_ros.nodes.replan_action import CycleLedger, ReplanServer
from carruthers_ros.cycle.horizon import Span, first_plan_start, windows_in
from carruthers_ros.cycle.policy_check import load_policies
from carruthers_ros.cycle.request import NODE_PARAMETERS, CycleRequest, PlannerSettings
from carruthers_ros.cycle.outcome import CycleResult
from carruthers_ros.cycle.worker import CycleDone, CycleFailed, CycleProgress, PlanningWorker
from carruthers_ros.interfaces.qos import EVENTS, LATCHED, STATE
from carruthers_ros.interfaces.topics import (APPROVAL_DECISION, APPROVED_SCHEDULE, BLACKOUT_SET,
                                              CANDIDATE_SCHEDULE, CONSTRAINT_SET,
                                              PLANNING_CYCLE, PLANNING_STATUS)
from carruthers_ros.model.digests import sha256_file, sha256_text
from carruthers_ros.model.paths import find_data_file


class SchedulerNode(LifecycleNode):
    """Plans against the latest constraint set and blackout revision, while active."""

    def __init__(self, **kwargs):
        super().__init__('scheduler_node', **kwargs)
        self.autostart = self.declare_parameter('autostart', True, read_only(
            'configure and activate at start (false: stay unconfigured until `ros2 lifecycle '
            'set` or a launch file\'s LifecycleNode drives it)')).value
        self.settings = self.declare_planner_settings().check()   # ValueError: a bad value
        self.policy_dir = self.declare_parameter('policy_dir', 'out/drl', ParameterDescriptor(
            description='drl: where warm-started policies are written, one folder per cycle '
                        '(relative to the working directory)')).value
        # the newest cycle's policy: warm starts go on from it
        self.last_policy = ''
        self.approved: Optional[Schedule] = None
        self.settle_s = self.declare_parameter('settle_s', 1.0, ParameterDescriptor(
            description='wait this long after the newest revision before planning, so a burst '
                        'of updates costs one planning cycle, not one per update')).value
        self.pending_since: Optional[float] = None
        self.discovery_settle_s = self.declare_parameter(
            'discovery_settle_s', 2.0, ParameterDescriptor(
                description='before the first cycle, wait until the subscribers of the cycle '
                            'record have not changed for this long (at most 5x), so the audit '
                            'recorder gets the first record too: a volatile message sent before '
                            'DDS discovery matched a reader never reaches it',
                read_only=True)).value
        if self.settle_s < 0 or self.discovery_settle_s < 0:
            raise ValueError('settle_s and discovery_settle_s must be >= 0')
        self.decision_timeout_s = self.declare_parameter('decision_timeout_s', 600.0, read_only(
            'replan action: abort a goal whose candidate gets no approval decision within '
            'this many seconds')).value
        if self.decision_timeout_s <= 0:
            raise ValueError(f'decision_timeout_s must be > 0, got {self.decision_timeout_s}')
        # Every other parameter applies from the next planning cycle, once checked.
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self._started = time.monotonic()
        self._subscribers = (-1, self._started)

        self.constraint_set: Optional[ConstraintSet] = None
        self.blackout_set: Optional[BlackoutSet] = None
        self.revisions: dict = {}                   # blackout revision -> its windows
        self.mission_time = self.get_clock().now().to_msg()
        self.cycle = 0
        self.worker = PlanningWorker()
        self.running: Optional[tuple] = None        # (cycle, revision) in flight
        # The audit trail's record of each cycle (PlanningCycle, at its start and end).
        self.run_id = _run_id()
        self.running_inputs: Optional[tuple] = None  # (constraint set, blackout set) in flight
        # What the replan action's goals follow: cycles, their ends, and the approver's word.
        self.ledger = CycleLedger()
        self.held_revision = 0                      # a cancelled goal's revision stays unplanned
        # Made by on_configure, taken down by on_cleanup / on_shutdown.
        self.cycle_publisher = None
        self.candidate_publisher = None
        self.status_publisher = None
        self.replan_server: Optional[ReplanServer] = None
        self.timer = None
        self.inputs: list = []                      # the subscriptions
        self.policies: tuple = ()                   # what the drl planner may start from
        self.configured = False                     # inactive or active
        self.transition_error = ''                  # why the last transition failed

    def declare_planner_settings(self) -> PlannerSettings:
        """Declare the planner parameters and read them into the settings every cycle gets.

        One parameter per `NODE_PARAMETERS` entry, with `PlannerSettings`' default: the node
        and every offline caller of a cycle start from the same settings.
        """
        defaults = PlannerSettings()
        values = {}
        for name, description in NODE_PARAMETERS.items():
            default = getattr(defaults, name)
            value = self.declare_parameter(name, default, ParameterDescriptor(
                description=description)).value
            values[name] = type(default)(value)
        return PlannerSettings(**values)

    def on_set_parameters(self, params) -> SetParametersResult:
        """Check a `ros2 param set`; apply it from the next planning cycle, or refuse it."""
        if self.configured and any(p.name == 'use_sim_time' for p in params):
            # Mission time decides what is frozen and stamps every status and schedule: a
            # clock switched under a cycle would stamp its results 0 (no /clock yet).
            return SetParametersResult(successful=False, reason=(
                'use_sim_time is fixed while the scheduler is configured'
                + (f' (planning cycle {self.running[0]} runs)' if self.running else '')
                + ': deactivate and clean it up (ros2 lifecycle set /scheduler_node cleanup), '
                'set it, then configure again'))
        names = set(NODE_PARAMETERS)
        changes = {p.name: p.value for p in params if p.name in names}
        try:
            settings = replace(self.settings, **changes).check()
            settle = next((float(p.value) for p in params if p.name == 'settle_s'),
                          self.settle_s)
            if settle < 0:
                raise ValueError(f'settle_s must be >= 0, got {settle}')
        except (ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.settings, self.settle_s = settings, settle
        self.policy_dir = next((str(p.value) for p in params if p.name == 'policy_dir'),
                               self.policy_dir)
        self.get_logger().info('parameters set, applied from the next planning cycle: '
                               + ', '.join(f'{p.name}={p.value!r}' for p in params))
        return SetParametersResult(successful=True)

    def cycle_request(self, cs: ConstraintSet, bs: BlackoutSet) -> CycleRequest:
        """Return the request of the next cycle.

        The inputs as the model reads them, and the settings. The span planned: a replan's is
        the approved schedule's; a first plan's starts no earlier than mission time + the
        uplink lead (cycle/horizon.py ``first_plan_start``). ValueError when a first plan has
        nothing left to plan.
        """
        stamp = self.get_clock().now()           # mission time: wall, or /clock (use_sim_time)
        self.mission_time = stamp.to_msg()
        now = stamp.nanoseconds * 1e-9
        previous = tuple(self.previous_blocks(cs))
        horizon = Span(_utc(cs.horizon_start), _utc(cs.horizon_end))
        if previous:
            span = Span(_utc(self.approved.horizon_start), horizon.end)
        else:
            span = first_plan_start(horizon, datetime.fromtimestamp(now, timezone.utc),
                                    int(self.settings.uplink_lead_s))
        t0 = span.start.timestamp()
        length = span.end.timestamp() - t0
        return CycleRequest(
            config=yaml.safe_load(cs.config_yaml), start_utc=span.start_utc,
            end_utc=span.end_utc,
            blackouts=windows_in(length, [(w.start.sec + w.start.nanosec * 1e-9 - t0,
                                           int(w.duration_s), w.reason, w.id)
                                          for w in bs.windows]),
            revision=bs.revision, cycle=self.cycle, scenario_name=cs.scenario_name,
            reason=bs.reason, previous_blocks=previous,
            settings=replace(self.settings, last_policy=self.last_policy, run_dir=os.path.join(
                self.policy_dir, f'{self.run_id}-cycle{self.cycle}')),
            now_s=int(now - t0) if previous else None,
            previous_blackouts=self.approved_windows(t0) if previous else (),
            previous_cost=float(self.approved.cost) if previous else None,
            change_frozen=bool(bs.change_frozen),
            mission_state=(json.loads(cs.mission_state_json) if cs.mission_state_json
                           else None))

    def approved_windows(self, t0: float):
        """Return the blackout windows the approved plan was planned against.

        Empty if this node did not see them.
        """
        windows = self.revisions.get(int(self.approved.blackout_revision), ())
        end = self.approved.horizon_end
        return windows_in(end.sec + end.nanosec * 1e-9 - t0,
                          [(w.start.sec + w.start.nanosec * 1e-9 - t0, int(w.duration_s),
                            w.reason, w.id) for w in windows])

    def on_constraints(self, msg: ConstraintSet):
        self.constraint_set = msg
        self.request_cycle()

    def on_approved(self, msg: Schedule):
        self.approved = msg                           # what a replan should disturb least

    def previous_blocks(self, cs: ConstraintSet):
        """Return the approved plan's (block id, start s from its start), if it is of this horizon.

        Of this horizon: it ends at the horizon end and starts inside it (a first plan made
        after the horizon start covers its tail).
        """
        a = self.approved
        if a is None or a.horizon_end.sec != cs.horizon_end.sec or not (
                cs.horizon_start.sec <= a.horizon_start.sec < cs.horizon_end.sec):
            return []
        return [(b.id, int(b.start.sec - a.horizon_start.sec)) for b in a.blocks]

    def on_blackouts(self, msg: BlackoutSet):
        if self.blackout_set is not None and msg.revision <= self.blackout_set.revision:
            return  # a re-delivered or older revision
        self.blackout_set = msg
        self.revisions[int(msg.revision)] = list(msg.windows)   # for the change report
        self.request_cycle()

    def request_cycle(self):
        """Handle new inputs.

        Stop the cycle in flight now, start the next once the inputs settle.
        """
        if self.worker.cancel() and self.running:
            revision = self.blackout_set.revision if self.blackout_set else 0
            self.status('cancelled', 0.0, f'superseded by blackout revision {revision}',
                        *self.running)
            self.record(PlanningCycle.EVENT_CANCELLED, self.running[0],
                        message=f'superseded by blackout revision {revision}')
            self.running = None
        self.pending_since = time.monotonic()

    def discovery_settled(self) -> bool:
        """Whether the set of readers of the cycle record stopped changing (or waited enough)."""
        now = time.monotonic()
        count = self.cycle_publisher.get_subscription_count()
        if count != self._subscribers[0]:
            self._subscribers = (count, now)
        return (now - self._subscribers[1] >= self.discovery_settle_s
                or now - self._started >= 5 * self.discovery_settle_s)

    def hold(self, revision: int) -> None:
        """Leave blackout revision `revision` (and older) unplanned: a cancelled replan goal.

        Called from the action's thread; poll() acts on it. A newer revision plans again.
        """
        self.held_revision = max(self.held_revision, int(revision))

    def release_held(self) -> None:
        """Cancel the cycle in flight or pending for a held revision (in poll's thread)."""
        held = self.held_revision
        if self.running and self.running[1] <= held and self.worker.cancel():
            why = f'cancelled by the operator (replan goal for blackout revision {held})'
            self.status('cancelled', 0.0, why, *self.running)
            self.record(PlanningCycle.EVENT_CANCELLED, self.running[0], message=why)
            self.running = None
        if (self.pending_since is not None and self.blackout_set is not None
                and self.blackout_set.revision <= held):
            self.pending_since = None

    def plan(self):
        if self.constraint_set is None or self.blackout_set is None:
            return
        if self.cycle == 0 and not self.discovery_settled():
            return                              # poll() asks again in 0.2 s
        self.pending_since = None
        self.cycle += 1
        cs, bs = self.constraint_set, self.blackout_set
        self.running_inputs = (cs, bs)
        try:
            request = self.cycle_request(cs, bs)
        except ValueError as exc:                # nothing left to plan: said, never silent
            why = f'{exc}; blackout revision {bs.revision} is in force but unplanned'
            self.record(PlanningCycle.EVENT_STARTED, self.cycle)
            self.get_logger().error(f'planning cycle {self.cycle} failed: {why}')
            self.status('failed', 1.0, f'planning cycle {self.cycle} FAILED: {why}', self.cycle,
                        bs.revision)
            self.record(PlanningCycle.EVENT_FAILED, self.cycle, message=why)
            return
        self.running = (self.cycle, bs.revision)
        self.worker.start(request)
        self.record(PlanningCycle.EVENT_STARTED, self.cycle)
        self.status('training', 0.0, f'planning cycle {self.cycle} against blackout revision '
                    f'{bs.revision} ({self.settings.planner})', *self.running)

    def poll(self):
        if self.held_revision:
            self.release_held()
        if (self.pending_since is not None
                and time.monotonic() - self.pending_since >= self.settle_s):
            self.plan()
        if self.running is None:
            return
        cycle, revision = self.running
        for item in self.worker.poll():
            if isinstance(item, CycleProgress):
                self.status(item.phase, item.fraction, item.message, cycle, revision,
                            item.best_cost)
            elif isinstance(item, CycleFailed):
                self.running = None
                # Never silent: the revision is in force, but no plan of it is.
                approved = self.approved
                if approved is not None and approved.blackout_revision >= revision:
                    why = (f'{item.why}; the approved schedule ({approved.planning_cycle_id}/'
                           f'{approved.blackout_revision}) of blackout revision {revision} '
                           'stays in force')
                else:
                    why = (f'{item.why}; blackout revision {revision} is in force but '
                           'unplanned: the approved schedule '
                           + (f'({approved.planning_cycle_id}/{approved.blackout_revision}) '
                              'is of an older revision' if approved is not None
                              else 'is none yet'))
                self.get_logger().error(f'planning cycle {cycle} failed: {why}')
                self.status('failed', 1.0, f'planning cycle {cycle} FAILED: {why}', cycle,
                            revision)
                self.record(PlanningCycle.EVENT_FAILED, cycle, message=why)
            elif isinstance(item, CycleDone):
                self.running = None
                result = item.result
                if result.method == 'DRL' and result.policy_path:
                    self.last_policy = result.policy_path
                self.publish_candidate(result, cycle, revision)
                self.record(PlanningCycle.EVENT_FINISHED, cycle, result=result)

    def publish_candidate(self, result: CycleResult, cycle, revision):
        try:
            msg = dict_to_message(result.schedule, Schedule)
        except ValueError as exc:
            self.status('failed', 1.0, f'cannot publish the schedule: {exc}', cycle, revision)
            return
        msg.header.stamp = self.get_clock().now().to_msg()
        self.candidate_publisher.publish(msg)
        verdict = 'feasible' if result.feasible else (
            f'INFEASIBLE ({result.n_violations} violations: '
            + '; '.join(result.violations[:3]) + ')')
        frozen = result.frozen_changes
        told = (f'; FALLBACK: {result.fallback}' if result.fallback else '') + (
            f'; frozen window: {len(frozen)} change(s): ' + '; '.join(frozen)
            if frozen else '')
        self.status('done', 1.0, f'cycle {cycle}: {result.method} J = {result.cost:.3f}, '
                    f'{len(msg.blocks)} blocks, {verdict}, {result.wall_s:.1f} s{told}',
                    cycle, revision, result.cost if result.feasible else float('nan'))

    def status(self, phase, progress, message, cycle, revision, best_cost=float('nan')):
        if self.status_publisher is None:
            return                                  # not configured: no one to tell
        msg = PlanningStatus(planning_cycle_id=int(cycle), blackout_revision=int(revision),
                             phase=phase, progress=float(progress), message=message,
                             best_cost=float(best_cost))
        msg.header.stamp = self.get_clock().now().to_msg()
        self.status_publisher.publish(msg)
        self.ledger.status(msg)
        self.get_logger().info(f'[cycle {cycle}] {phase} {100 * progress:.0f}%: {message}')

    def record(self, event, cycle, result: Optional[CycleResult] = None, message=''):
        """Publish the cycle's PlanningCycle record: inputs and settings, and the results."""
        if self.running_inputs is None or self.cycle_publisher is None:
            return
        cs, bs = self.running_inputs
        if event == PlanningCycle.EVENT_STARTED:
            self.ledger.started(int(cycle), int(bs.revision))
        else:
            self.ledger.ended(int(cycle), event, message or (
                '; '.join(result.violations[:3]) if result is not None else ''),
                list(result.frozen_changes) if result is not None else [],
                result.fallback if result is not None else '')
        msg = PlanningCycle(
            scheduler_run_id=self.run_id, planning_cycle_id=int(cycle), event=event,
            constraint_revision=int(cs.revision), config_sha256=cs.config_sha256,
            scenario_name=cs.scenario_name, horizon_start=cs.horizon_start,
            horizon_end=cs.horizon_end, blackout_revision=int(bs.revision),
            blackout_reason=bs.reason, n_blackout_windows=len(bs.windows),
            planner=self.settings.planner, heuristic=self.settings.heuristic,
            variants=self.settings.variants, seed=self.settings.seed,
            rollouts=self.settings.rollouts, warm_start_steps=self.settings.warm_start_steps,
            chosen_candidate=-1,
            cost=float('nan'), message=message, change_frozen=bool(bs.change_frozen))
        if self.settings.planner == 'drl':
            # A DRL plan names the policy it rolled out and the training configuration its
            # environment was built from; otherwise (started, failed, or the heuristic
            # fallback) the record names the configured policy and the installed configuration.
            drl = result is not None and bool(result.policy_path)
            policy = result.policy_path if drl else self.settings.policy_path
            msg.policy_path = str(policy)
            msg.policy_sha256 = sha256_file(policy)
            msg.training_config_yaml = (result.training_config_yaml if drl else
                                        _training_config_text())
            msg.training_config_sha256 = sha256_text(msg.training_config_yaml)
        if result is not None:
            # A Candidate has CandidateResult's fields (test_cycle_outcome checks them).
            msg.candidates = [CandidateResult(**dict(asdict(c), violated_constraints=list(
                c.violated_constraints))) for c in result.candidates]
            msg.chosen_candidate = int(result.chosen_candidate)
            msg.method = result.method
            msg.cost = float(result.cost)
            msg.feasible = bool(result.feasible)
            msg.n_violations = int(result.n_violations)
            msg.wall_s = float(result.wall_s)
            msg.notes = [str(n) for n in result.notes]
            msg.scenario_fingerprint = result.scenario_fingerprint
            msg.message = '; '.join(result.violations[:5])
            msg.frozen_changes = list(result.frozen_changes)
            msg.fallback = result.fallback
            if result.changes is not None:
                msg.plan_changes = result.changes_summary
                msg.plan_changes_json = json.dumps(result.changes_record())
                msg.uplink_lead_s = int(self.settings.uplink_lead_s)
                msg.mission_time = self.mission_time
        msg.header.stamp = self.get_clock().now().to_msg()
        self.cycle_publisher.publish(msg)

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Read the policies, make the publishers, subscribe to the inputs and serve Replan.

        The latched constraint set (the scenario) and blackout set arrive while inactive and
        wait for activation.

        :return: SUCCESS leads to "inactive"; FAILURE (a policy that cannot be read, reason
            in the log and `transition_error`) back to "unconfigured".
        """
        try:
            self.policies = load_policies(self.settings)
        except ValueError as exc:
            return self._transition_failed('configure', exc)
        for policy in self.policies:
            self.get_logger().info(f'drl policy: {policy.describe()}')
        self.cycle_publisher = self.create_lifecycle_publisher(PlanningCycle, PLANNING_CYCLE,
                                                               EVENTS)
        self.candidate_publisher = self.create_lifecycle_publisher(
            Schedule, CANDIDATE_SCHEDULE, LATCHED)
        # Latched: a display (or `ros2 topic echo --once`) that joins while idle gets the state.
        self.status_publisher = self.create_lifecycle_publisher(PlanningStatus,
                                                                PLANNING_STATUS, STATE)
        self.inputs = [
            self.create_subscription(ApprovalDecision, APPROVAL_DECISION, self.ledger.decided,
                                     EVENTS),
            self.create_subscription(ConstraintSet, CONSTRAINT_SET, self.on_constraints,
                                     LATCHED),
            self.create_subscription(BlackoutSet, BLACKOUT_SET, self.on_blackouts, LATCHED),
            self.create_subscription(Schedule, APPROVED_SCHEDULE, self.on_approved, LATCHED)]
        self.replan_server = ReplanServer(self, self.ledger, self.decision_timeout_s)
        # Polling runs on the steady clock: with use_sim_time the node's own clock is mission
        # time, which stands still until /clock says otherwise. Activation starts it.
        self.timer = self.create_timer(0.2, self.poll,
                                       clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.timer.cancel()
        self.configured = True
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Start planning: the publishers go live and the inputs in hand are planned.

        :return: SUCCESS leads to "active".
        """
        result = super().on_activate(state)           # enables the lifecycle publishers
        self._started = time.monotonic()              # discovery settles from here
        self._subscribers = (-1, self._started)
        # Inputs that arrived while inactive, or a cycle deactivation cancelled, left
        # pending_since set: poll() plans them now.
        if self.constraint_set is None or self.blackout_set is None:
            self.status('idle', 0.0, 'waiting for the constraint set and the blackout set',
                        self.cycle, 0)
        else:
            self.status('idle', 0.0, 'active', self.cycle, self.blackout_set.revision)
        self.timer.reset()
        return result

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop planning: cancel the cycle in flight (activation plans its inputs again).

        :return: SUCCESS leads to "inactive".
        """
        self.timer.cancel()
        self._stop_planning('the scheduler was deactivated')
        self.status('idle', 0.0, 'inactive: not planning (ros2 lifecycle set /scheduler_node '
                    'activate)', self.cycle,
                    self.blackout_set.revision if self.blackout_set else 0)
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Take down what configure made, and forget the inputs.

        :return: SUCCESS leads to "unconfigured".
        """
        self._tidy('the scheduler was cleaned up')
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop planning and take everything down, from whichever state.

        :return: SUCCESS leads to "finalized".
        """
        self._tidy('the scheduler shut down')
        return TransitionCallbackReturn.SUCCESS

    def _transition_failed(self, transition: str, exc: Exception) -> TransitionCallbackReturn:
        self.transition_error = str(exc)
        self.get_logger().error(f'{transition} failed: {exc}')
        return TransitionCallbackReturn.FAILURE

    def _stop_planning(self, why: str) -> None:
        """Cancel the cycle in flight, if any (its inputs are planned again on activation)."""
        if self.worker.cancel() and self.running:
            self.status('cancelled', 0.0, why, *self.running)
            self.record(PlanningCycle.EVENT_CANCELLED, self.running[0], message=why)
            self.running = None
            self.pending_since = time.monotonic()

    def _tidy(self, why: str) -> None:
        """Cancel the cycle and end the goals in flight; destroy what configure made."""
        if self.timer is not None:
            self.timer.cancel()
        if self.replan_server is not None:          # first: no goal hears of what follows
            self.replan_server.destroy(why)
            self.destroy_client(self.replan_server.apply_client)
            self.replan_server = None
        self._stop_planning(why)
        if self.timer is not None:
            self.destroy_timer(self.timer)
        for subscription in self.inputs:
            self.destroy_subscription(subscription)
        for publisher in (self.cycle_publisher, self.candidate_publisher,
                          self.status_publisher):
            if publisher is not None:
                self.destroy_lifecycle_publisher(publisher)
        self.timer, self.inputs = None, []
        self.cycle_publisher = self.candidate_publisher = self.status_publisher = None
        self.constraint_set = self.blackout_set = None
        self.pending_since = None
        self.configured = False

    def destroy_node(self):
        # No orphaned planning process, and no goal left waiting, after shutdown. With the
        # context already down (SIGINT) no transition can be announced: tidy directly, the
        # cycle cancelled first, as nothing can be published about it any more.
        if self.configured and self.context.ok():
            try:
                self.trigger_shutdown()
            except Exception as exc:      # RCLError: the context went down meanwhile
                self.get_logger().warning(f'shutdown transition failed ({exc}); tidying up')
        self.worker.cancel()
        if self.configured:
            self._tidy('the scheduler shut down')
        return super().destroy_node()


def _utc(t) -> datetime:
    """Return a message time as an aware UTC datetime."""
    return datetime.fromtimestamp(t.sec + t.nanosec * 1e-9, timezone.utc)


def _run_id() -> str:
    import os
    import socket
    from datetime import datetime, timezone
    return (f'{datetime.now(timezone.utc):%Y%m%dT%H%M%SZ}-{socket.gethostname()}-'
            f'{os.getpid()}')


def _training_config_text() -> str:
    try:
        return find_data_file('config/training.yaml').read_text()
    except (OSError, FileNotFoundError):
        return ''


def main(args=None):
    # Threads for the replan action's goals, which wait on the cycle beside the planning.
    spin_nodes('scheduler_node', lambda: [SchedulerNode()], args, threads=4)


if __name__ == '__main__':
    main()
