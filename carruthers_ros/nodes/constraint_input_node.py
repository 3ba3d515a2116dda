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
"""Constraint inputs: the scenario configuration and the blackout set, latched.

Accepts BlackoutUpdate messages (on the update topic, or through the ApplyBlackoutUpdate
service, which answers at once), authenticates each (HMAC-SHA256 per operator, see
carruthers_ros/interfaces/auth.py), checks it against the current revision and the configured
rules, and answers every update with a BlackoutUpdateResult; an
accepted update publishes the next BlackoutSet revision, a rejected one leaves the
current revision exactly as it was.

Every update is also recorded as received, with its verdict, as an OperatorRequest (who
asked, every field, the signature). An update has an id: the same update sent again is
answered with its first verdict and changes nothing, the same id with other content is
refused (carruthers_ros/interfaces/requests.py; kept in the state file across restarts).

The horizon: ``horizon: clock`` (config/nodes.yaml) follows the node's ROS clock, the wall
clock or /clock with use_sim_time: 00:00 UTC of the day that contains now, ``horizon_days``
long (cycle/horizon.py ``clock_horizon``); a now outside the mission's dates stops the node
with the reason. A named horizon of the scenario config (``one_month``: the paper's month) or
``start_utc``/``end_utc`` give a fixed one instead.

The weekly cycle (``horizon: clock`` with ``planning_period_days``): operations never stop.
Each planning period (weekly) the horizon rolls on: ``planning_lead_s`` before the next week
starts, what the released plan in force put before that week becomes the executed timeline
(``model.mission.executed_state``: released and uplinked, so frozen), and the next constraint
set revision carries that mission state and the horizon [week start, + ``horizon_days``).
The blackout set moves with it (a new revision: the windows in force from the week's start,
and the configured cadence beyond the old horizon). The scheduler plans it, the validators
judge it with the history replayed before it, the two teams sign it off, the release node
releases it, and its first week is the history of the next. Each constraint set (with its
mission state) is on a latched topic the audit recorder records.
"""

import hmac
import json
import time
from datetime import datetime, timedelta, timezone
from typing import Optional

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
import yaml

from carruthers_interfaces.msg import (BlackoutSet, BlackoutUpdate, BlackoutUpdateResult,
                                       ConstraintSet, ConstraintUpdate, ConstraintUpdateResult,
                                       OperatorRequest, ReleasedSchedule)
from carruthers_interfaces.srv import ApplyBlackoutUpdate, ApplyConstraintUpdate

from carruthers_ros.interfaces.auth import (AuthError, UpdateVerifier, load_operator_keys,
                                            sign)
from carruthers_ros.interfaces.convert import blackout_change_from_msg, blackout_set_to_msg, stamp
from carruthers_ros.model.blackouts import BlackoutSet as ModelBlackoutSet
from carruthers_ros.model.blackouts import (BlackoutUpdateError, apply_change, check_ranges,
                                            check_windows)
from carruthers_ros.interfaces.msg_json import message_to_dict
from carruthers_ros.interfaces.requests import RequestBook, fields_json
from carruthers_ros.cycle.horizon import clock_horizon, windows_in
from carruthers_ros.model.constraint_changes import (ConstraintChange, ConstraintUpdateError,
                                                     apply_constraint_change)
from carruthers_ros.model.digests import sha256_text
from carruthers_ros.model.mission import (MissionDates, MissionState, RecordedBlackout,
                                          executed_state)
from carruthers_ros.model.scenario import load_config, load_scenario
from carruthers_ros.model.schedule import Blackout as ModelBlackout
from carruthers_ros.nodes import read_only, spin_nodes
from carruthers_ros.interfaces.qos import EVENTS, LATCHED
from carruthers_ros.interfaces.topics import (APPLY_BLACKOUT_UPDATE, APPLY_CONSTRAINT_UPDATE,
                                              BLACKOUT_SET, BLACKOUT_UPDATE,
                                              BLACKOUT_UPDATE_RESULT, CONSTRAINT_SET,
                                              CONSTRAINT_UPDATE, CONSTRAINT_UPDATE_RESULT,
                                              OPERATOR_REQUEST, RELEASED_SCHEDULE)


CLOCK = 'clock'     # the horizon parameter's value for the horizon that follows the clock


class ConstraintInputNode(Node):
    """Owns the constraint set and the blackout revisions of the planning horizon."""

    def __init__(self, **kwargs):
        super().__init__('constraint_input_node', **kwargs)
        config_path = self.declare_parameter('scenario_config', '', read_only(
            description='scenario YAML (config/scenario.yaml form); empty: the embedded default'
        )).value
        horizon = self.declare_parameter('horizon', '', read_only(
            description="'clock': the horizon that contains the ROS clock's now (00:00 UTC of "
                        "its day, horizon_days long); else a named horizon of the scenario "
                        'config; empty: its default')).value
        days = self.declare_parameter('horizon_days', 0, read_only(
            description="horizon 'clock': its length in days; 0: the scenario config's "
                        'mission.month_days (30)')).value
        clock_wait_s = self.declare_parameter('clock_wait_s', 30.0, read_only(
            description="horizon 'clock' with use_sim_time: wait this long for the first "
                        '/clock message before giving up')).value
        start = self.declare_parameter('start_utc', '', read_only(
            description='custom horizon start (ISO-8601 UTC); needs end_utc')).value
        end = self.declare_parameter('end_utc', '', read_only(
            description='custom horizon end (ISO-8601 UTC)')).value
        self.authentication = self.declare_parameter('authentication', True, read_only(
            description='require HMAC-signed blackout updates (off only in demo configs)')).value
        keys_path = self.declare_parameter('operator_keys', '', read_only(
            description='YAML key file (mode 0600) of operator id: hex key, outside the repo'
        )).value
        max_age = self.declare_parameter('max_update_age_s', 600.0, read_only(
            description='reject signed updates older than this (replay window)')).value
        state_path = self.declare_parameter('replay_state', '', read_only(
            description='file keeping each operator\'s last sequence number across restarts'
        )).value
        self.verifier = None
        if self.authentication:
            if not keys_path:
                raise ValueError('authentication is on but parameter operator_keys is not set')
            self.verifier = UpdateVerifier(load_operator_keys(keys_path), max_age_s=max_age,
                                           state_path=state_path or None)
        else:
            self.get_logger().warning(
                'AUTHENTICATION IS OFF: any process on this DDS domain can change the blackout '
                'set (demo configuration; the mission configuration turns it on)')
        # A broken config must stop the node with the reason, not start it half-configured.
        self.config = load_config(config_path or None)
        clock_horizon_used = horizon == CLOCK and not (start or end)
        if clock_horizon_used:
            span = clock_horizon(self.clock_now(float(clock_wait_s)),
                                 int(days) or MissionDates.from_config(self.config).month_days,
                                 MissionDates.from_config(self.config))
            start, end, horizon = span.start_utc, span.end_utc, ''
            self.get_logger().info(f'the horizon follows the clock: {start}..{end}')
        elif horizon == CLOCK:
            horizon = ''                       # start_utc/end_utc given: they are the horizon
        self.scenario = load_scenario(horizon or None, config=self.config,
                                      start_utc=start or None, end_utc=end or None)
        self.blackouts = self.scenario.blackouts
        self.requests = RequestBook()
        self.constraint_requests = RequestBook()
        # The weekly cycle: the horizon rolls on each planning period (module doc).
        self.period_days = int(self.declare_parameter('planning_period_days', 0, read_only(
            description="horizon 'clock': roll the horizon on every this many days, planning "
                        'each period after the executed history (7: weekly operations; 0: one '
                        'horizon, never rolled)')).value)
        self.planning_lead_s = int(self.declare_parameter('planning_lead_s', 172800, read_only(
            description='the weekly cycle: roll to the next period this long before it starts '
                        '(more than the scheduler\'s uplink_lead_s, so that its plan can be '
                        'made, signed off and uplinked in time)')).value)
        if self.period_days < 0 or self.planning_lead_s < 0:
            raise ValueError('planning_period_days and planning_lead_s must be >= 0')
        if self.period_days and not clock_horizon_used:
            self.get_logger().info(f'planning_period_days {self.period_days}: no weekly cycle, '
                                   'the horizon is fixed (it rolls on only with horizon '
                                   "'clock')")
            self.period_days = 0
        self.horizon_days = int(days) or MissionDates.from_config(self.config).month_days
        self.frozen_lead_s = int(self.declare_parameter('frozen_lead_s', 86400, read_only(
            description='a storm campaign that ends before now + this (the scheduler\'s '
                        'uplink_lead_s: the frozen near term) is refused: nothing of it can '
                        'be planned')).value)
        self.mission_state: Optional[MissionState] = None
        self.released: Optional[ReleasedSchedule] = None
        self.constraint_revision = 1
        self.base_config_sha256 = sha256_text(yaml.safe_dump(self.config, sort_keys=True))
        self.next_period = (self.scenario.t0 + timedelta(days=self.period_days)
                            if self.period_days else None)
        self.state_file = self.declare_parameter('state_file', '', read_only(
            description='JSON file keeping the current blackout revision across restarts')).value
        if self.state_file:
            self.restore_state()
        config_yaml = yaml.safe_dump(self.scenario.config, sort_keys=True)
        state_json = (json.dumps(self.mission_state.to_json(), sort_keys=True)
                      if self.mission_state is not None else '')
        self.constraint_set = ConstraintSet(
            revision=self.constraint_revision, scenario_name=self.scenario.name,
            horizon_start=stamp(self.scenario, 0),
            horizon_end=stamp(self.scenario, self.scenario.horizon), config_yaml=config_yaml,
            config_sha256=sha256_text(config_yaml), mission_state_json=state_json,
            mission_state_sha256=sha256_text(state_json) if state_json else '')
        self.constraint_set.header.stamp = self.get_clock().now().to_msg()

        self.constraint_publisher = self.create_publisher(ConstraintSet, CONSTRAINT_SET, LATCHED)
        self.blackout_publisher = self.create_publisher(BlackoutSet, BLACKOUT_SET, LATCHED)
        self.result_publisher = self.create_publisher(
            BlackoutUpdateResult, BLACKOUT_UPDATE_RESULT, EVENTS)
        self.request_publisher = self.create_publisher(OperatorRequest, OPERATOR_REQUEST, EVENTS)
        self.update_subscription = self.create_subscription(
            BlackoutUpdate, BLACKOUT_UPDATE, self.on_update, EVENTS)
        # The same judgement as a service: a hand-typed `ros2 service call` cannot be lost to
        # late discovery the way a `ros2 topic pub --once` can, and it gets its answer.
        self.apply_service = self.create_service(ApplyBlackoutUpdate, APPLY_BLACKOUT_UPDATE,
                                                 self.on_apply)
        self.roll_retry_at = 0.0
        if self.period_days:
            self.released_subscription = self.create_subscription(
                ReleasedSchedule, RELEASED_SCHEDULE, self.on_released, LATCHED)
            # On the steady clock, reading the ROS clock: a simulated clock may jump a week.
            self.roll_timer = self.create_timer(0.5, self.roll_if_due,
                                                clock=Clock(clock_type=ClockType.STEADY_TIME))
            self.get_logger().info(
                f'weekly cycle: every {self.period_days} days, the next period from '
                f'{_utc_text(self.next_period)} rolled to at '
                f'{_utc_text(self.next_period - timedelta(seconds=self.planning_lead_s))}')
        # Constraint updates (the limits, the SCI-4 set): signed like blackout updates, with a
        # request book of their own (self.constraint_requests: an update id names one kind).
        self.constraint_result_publisher = self.create_publisher(
            ConstraintUpdateResult, CONSTRAINT_UPDATE_RESULT, EVENTS)
        self.constraint_update_subscription = self.create_subscription(
            ConstraintUpdate, CONSTRAINT_UPDATE, self.on_constraint_update, EVENTS)
        self.apply_constraint_service = self.create_service(
            ApplyConstraintUpdate, APPLY_CONSTRAINT_UPDATE, self.on_apply_constraints)
        self.constraint_publisher.publish(self.constraint_set)
        self.publish_blackouts()
        self.get_logger().info(
            f'scenario {self.scenario.name}: {len(self.scenario.blocks)} activity blocks, '
            f'blackout revision {self.blackouts.revision} ({len(self.blackouts.windows)} windows)')

    def on_released(self, msg: ReleasedSchedule):
        self.released = msg                  # the plan in force: what the spacecraft executes

    def roll_if_due(self):
        """Roll the horizon on to the next period once the ROS clock reaches its planning lead."""
        ns = self.get_clock().now().nanoseconds
        if not ns or self.next_period is None or time.monotonic() < self.roll_retry_at:
            return
        now = datetime.fromtimestamp(ns * 1e-9, timezone.utc)
        if now < self.next_period - timedelta(seconds=self.planning_lead_s):
            return
        try:
            self.roll(self.next_period)
        except (ValueError, KeyError) as exc:        # MissionStateError, ScenarioError
            # The constraint set in force stays; said, and tried again in a minute.
            self.roll_retry_at = time.monotonic() + 60.0
            self.get_logger().error(f'weekly cycle: cannot roll on to '
                                    f'{_utc_text(self.next_period)}: {exc}; the constraint '
                                    f'set revision {self.constraint_set.revision} stays in force')

    def executed_until(self, until: datetime) -> MissionState:
        """Return the mission state at ``until``: the released plan's blocks before it executed."""
        blocks = []
        if self.released is not None:
            blocks = [(b.id, _utc(b.start)) for b in self.released.schedule.blocks]
        state = self.mission_state
        if state is None:
            # The first roll: the executed timeline starts with the first released plan.
            if self.released is None:
                return MissionState.mission_start(until)
            state = MissionState.mission_start(_utc(self.released.schedule.horizon_start))
            if state.at >= until:
                return MissionState.mission_start(until)
        t0 = self.scenario.t0
        windows = [RecordedBlackout(t0 + timedelta(seconds=w.start), int(w.duration), w.reason,
                                    w.window_id) for w in self.blackouts.windows]
        return executed_state(state, blocks, windows, until, self.config)

    def roll(self, start: datetime) -> None:
        """Roll on to the period from ``start``: the next constraint set and blackout set."""
        dates = MissionDates.from_config(self.config)
        end = min(start + timedelta(days=self.horizon_days), dates.end)
        state = self.executed_until(start)
        scenario = load_scenario(config=self.config, start_utc=_utc_text(start),
                                 end_utc=_utc_text(end))
        # The windows in force from the new start (updates included), then the configured
        # cadence past the old horizon's end.
        old_t0, old_end = self.scenario.t0, self.scenario.t_end
        shift = int((start - old_t0).total_seconds())
        carried = [ModelBlackout(*w) for w in windows_in(scenario.horizon, [
            (w.start - shift, w.duration, w.reason, w.window_id)
            for w in self.blackouts.windows])]
        tail = int((old_end - start).total_seconds())
        fresh = [w for w in scenario.blackouts.windows if w.end > tail]
        # A configured window across the old end was cut there: the whole one replaces it.
        crossing = {w.window_id for w in fresh if w.start < tail}
        carried = [w for w in carried if w.window_id not in crossing]
        fresh = [w for w in fresh if w.start >= tail or w.window_id in crossing]
        revision = self.blackouts.revision + 1
        blackouts = ModelBlackoutSet(revision, tuple(sorted(carried + fresh,
                                                            key=lambda w: w.start)),
                                     f'weekly cycle: the period from {_utc_text(start)}')
        self.scenario = scenario.with_blackouts(blackouts)
        self.blackouts = blackouts
        self.mission_state = state
        self.next_period = start + timedelta(days=self.period_days)
        state_json = json.dumps(state.to_json(), sort_keys=True)
        cs = self.constraint_set
        self.constraint_set = ConstraintSet(
            revision=cs.revision + 1, scenario_name=scenario.name,
            horizon_start=stamp(scenario, 0), horizon_end=stamp(scenario, scenario.horizon),
            config_yaml=cs.config_yaml, config_sha256=cs.config_sha256,
            mission_state_json=state_json, mission_state_sha256=sha256_text(state_json))
        self.constraint_set.header.stamp = self.get_clock().now().to_msg()
        self.save_state()
        self.constraint_publisher.publish(self.constraint_set)
        self.publish_blackouts()
        self.get_logger().info(
            f'weekly cycle: constraint set revision {self.constraint_set.revision}, horizon '
            f'{_utc_text(start)}..{_utc_text(end)} after {len(state.executed)} executed blocks '
            f'in the history from {_utc_text(state.history_start)}; blackout revision '
            f'{revision} ({len(blackouts.windows)} windows)')

    def clock_now(self, wait_s: float) -> datetime:
        """Return the ROS clock's now; with use_sim_time, once the first /clock message came.

        ValueError when none came within ``wait_s``: a simulated clock that never started has
        no day to plan.
        """
        from rclpy.executors import SingleThreadedExecutor   # lazy: only a clock horizon
        clock = self.get_clock()
        deadline = time.monotonic() + max(0.0, wait_s)
        if clock.now().nanoseconds == 0:
            executor = SingleThreadedExecutor(context=self.context)
            executor.add_node(self)
            try:
                while clock.now().nanoseconds == 0 and time.monotonic() < deadline:
                    executor.spin_once(timeout_sec=0.1)
            finally:
                executor.remove_node(self)
                executor.shutdown()
        ns = clock.now().nanoseconds
        if ns == 0:
            raise ValueError(f'horizon {CLOCK!r} with use_sim_time: no /clock message within '
                             f'{wait_s:g} s, so no day to plan')
        return datetime.fromtimestamp(ns * 1e-9, timezone.utc)

    def _state_key(self):
        # The configuration file's, not the one constraint updates made of it (kept apart).
        return {'scenario': self.scenario.name, 'horizon_s': self.scenario.horizon,
                't0': self.scenario.t0.isoformat(), 'config_sha256': self.base_config_sha256}

    def restore_state(self):
        """Continue from the revisions in force before a restart, if they are for this scenario.

        The blackout revision and the judged requests; the constraint revision and the
        configuration constraint updates made; with the weekly cycle, the period in force and
        its mission state (the executed history), so a restart neither forgets what was
        executed nor plans from a fresh spacecraft.
        """
        try:
            with open(self.state_file, encoding='utf-8') as f:
                state = json.load(f)
        except FileNotFoundError:
            return
        except (OSError, ValueError) as exc:
            raise ValueError(f'blackout state file {self.state_file} is unreadable: {exc}')
        operations = state.get('operations') if isinstance(state, dict) else None
        key = state.get('key') if isinstance(state, dict) else None
        if (operations and self.period_days and isinstance(key, dict)
                and key.get('config_sha256') == self.base_config_sha256):
            try:
                config = yaml.safe_load(state['constraints']['config_yaml'])
                scenario = load_scenario(config=config, start_utc=operations['horizon_start'],
                                         end_utc=operations['horizon_end'])
                mission = operations.get('mission_state')
                self.mission_state = (MissionState.from_json(mission) if mission else None)
                self.next_period = datetime.fromisoformat(
                    operations['next_period'].replace('Z', '+00:00'))
            except (KeyError, TypeError, ValueError) as exc:
                raise ValueError(f'state file {self.state_file}: its weekly cycle is '
                                 f'malformed: {exc}')
            self.config, self.scenario = config, scenario
            self.get_logger().info(f'restored the weekly cycle from {self.state_file}: the '
                                   f'period {operations["horizon_start"]}..'
                                   f'{operations["horizon_end"]}, next '
                                   f'{operations["next_period"]}')
        if key != self._state_key():
            self.get_logger().warning(f'{self.state_file} belongs to another scenario: '
                                      'starting from the configured blackouts')
            return
        try:
            windows = tuple(ModelBlackout(int(w['start']), int(w['duration']), str(w['reason']),
                                          str(w['id'])) for w in state['windows'])
            check_windows(windows, self.scenario.blackout_rules)
            self.blackouts = ModelBlackoutSet(int(state['revision']), windows, state['reason'],
                                              bool(state.get('change_frozen', False)))
            self.requests = RequestBook.from_state(state.get('requests', []))
            constraints = state.get('constraints')
            if constraints:
                self.constraint_revision = int(constraints['revision'])
                self.constraint_requests = RequestBook.from_state(
                    constraints.get('requests', []))
                config = yaml.safe_load(constraints['config_yaml'])
                if config != self.config:     # constraint updates made it: rebuild with them
                    self.config = config
                    self.scenario = load_scenario(config=config,
                                                  start_utc=_utc_text(self.scenario.t0),
                                                  end_utc=_utc_text(self.scenario.t_end))
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f'blackout state file {self.state_file} is malformed: {exc}')
        self.scenario = self.scenario.with_blackouts(self.blackouts)
        self.get_logger().info(f'restored blackout revision {self.blackouts.revision} and '
                               f'{len(self.requests)} judged requests from {self.state_file}')

    def save_state(self):
        import os
        if not self.state_file:
            return
        state = {'key': self._state_key(), 'revision': self.blackouts.revision,
                 'reason': self.blackouts.reason,
                 'change_frozen': bool(self.blackouts.change_frozen),
                 'windows': [{'id': w.window_id, 'start': w.start, 'duration': w.duration,
                              'reason': w.reason} for w in self.blackouts.windows],
                 'requests': self.requests.to_state(),
                 'constraints': {
                     'revision': int(self.constraint_set.revision),
                     'config_yaml': yaml.safe_dump(self.config, sort_keys=True),
                     'requests': self.constraint_requests.to_state()}}
        if self.period_days:
            state['operations'] = {
                'horizon_start': _utc_text(self.scenario.t0),
                'horizon_end': _utc_text(self.scenario.t_end),
                'next_period': _utc_text(self.next_period),
                'mission_state': (self.mission_state.to_json()
                                  if self.mission_state is not None else None)}
        tmp = f'{self.state_file}.tmp'
        with open(tmp, 'w', encoding='utf-8') as f:
            json.dump(state, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self.state_file)   # a crash leaves the old or the new state, never half

    def publish_blackouts(self):
        msg = blackout_set_to_msg(self.scenario, self.blackouts)
        msg.header.stamp = self.get_clock().now().to_msg()
        self.blackout_publisher.publish(msg)

    def on_update(self, msg: BlackoutUpdate):
        self.judge(msg, OperatorRequest.KIND_BLACKOUT_UPDATE)

    def on_apply(self, request, response):
        """Serve the ApplyBlackoutUpdate service: judge the update and answer at once."""
        response.result = self.judge(request.update, OperatorRequest.KIND_APPLY_UPDATE)
        return response

    def judge(self, msg: BlackoutUpdate,
              kind: str = OperatorRequest.KIND_BLACKOUT_UPDATE) -> BlackoutUpdateResult:
        """Authenticate, check and apply one update (or answer a repeat of one).

        The request (as received) and its result go on their topics, the audit trail's
        record, whichever way the update came.
        """
        result = BlackoutUpdateResult(update_id=msg.update_id)
        now = self.get_clock().now()
        result.header.stamp = now.to_msg()
        fields = message_to_dict(msg)
        repeat = self.requests.lookup(fields)
        duplicate = False
        if repeat is not None and self._signed(fields):
            # Its first verdict (or, for other content under the same id, a refusal): the
            # sequence number and age are not checked again, since nothing will change.
            duplicate = repeat.same_content
            result.accepted = duplicate and repeat.first.accepted
            result.reason = repeat.reason
            result.revision = repeat.first.revision if duplicate else self.blackouts.revision
            self.get_logger().info(f'update {msg.update_id!r} from {msg.operator_id!r}: '
                                   f'{repeat.reason}')
        else:
            self._apply(msg, fields, result, now.nanoseconds * 1e-9)
        self.record_request(msg, kind, fields, result, duplicate)
        self.result_publisher.publish(result)
        return result

    def _apply(self, msg: BlackoutUpdate, fields, result: BlackoutUpdateResult,
               now_s: float) -> None:
        authenticated = False
        try:
            change = blackout_change_from_msg(self.scenario, msg)
            # Before the signature: a value out of range (one a too narrow field cut) is
            # reported as that, not as a forgery.
            check_ranges(change, self.scenario.blackout_rules)
            if self.verifier is not None:
                self.verifier.verify(fields, now_s)
            authenticated = True
            self.blackouts = apply_change(self.blackouts, change, self.scenario.blackout_rules)
        except (AuthError, BlackoutUpdateError, ValueError, OverflowError) as exc:
            result.accepted = False
            result.reason = str(exc)
            result.revision = self.blackouts.revision
            self.get_logger().warning(f'rejected blackout update {msg.update_id!r} from '
                                      f'{msg.operator_id!r}: {exc}')
        else:
            result.accepted = True
            result.revision = self.blackouts.revision
            self.get_logger().info(f'accepted update {msg.update_id!r} from {msg.operator_id!r}: '
                                   f'blackout revision {self.blackouts.revision}')
        if authenticated:       # a forger must not take an operator's update id in advance
            self.requests.remember(fields, result.accepted, result.reason, result.revision,
                                   now_s)
            self.save_state()
        if result.accepted:
            self.publish_blackouts()

    def on_constraint_update(self, msg: ConstraintUpdate):
        self.judge_constraints(msg, OperatorRequest.KIND_CONSTRAINT_UPDATE)

    def on_apply_constraints(self, request, response):
        """Serve ApplyConstraintUpdate: judge the update and answer at once."""
        response.result = self.judge_constraints(request.update,
                                                 OperatorRequest.KIND_APPLY_CONSTRAINT_UPDATE)
        return response

    def judge_constraints(self, msg: ConstraintUpdate, kind: str) -> ConstraintUpdateResult:
        """Authenticate, check and apply one constraint update (or answer a repeat of one).

        Accepted: the next ConstraintSet revision (the same horizon, blackouts and mission
        state; the changed configuration), which the scheduler replans. Refused: the
        constraint set in force stays. Either way the request is recorded with its verdict.
        """
        result = ConstraintUpdateResult(update_id=msg.update_id)
        now = self.get_clock().now()
        result.header.stamp = now.to_msg()
        fields = message_to_dict(msg)
        repeat = self.constraint_requests.lookup(fields)
        duplicate = False
        if repeat is not None and self._signed(fields):
            duplicate = repeat.same_content
            result.accepted = duplicate and repeat.first.accepted
            result.reason = repeat.reason
            result.revision = (repeat.first.revision if duplicate
                               else self.constraint_set.revision)
        else:
            self._apply_constraints(msg, fields, result, now.nanoseconds * 1e-9)
        self.record_request(msg, kind, fields, result, duplicate)
        self.constraint_result_publisher.publish(result)
        return result

    def _apply_constraints(self, msg: ConstraintUpdate, fields,
                           result: ConstraintUpdateResult, now_s: float) -> None:
        authenticated = False
        cs = self.constraint_set
        try:
            if len(msg.limit_names) != len(msg.limit_values_s):
                raise ConstraintUpdateError(f'{len(msg.limit_names)} limit names but '
                                            f'{len(msg.limit_values_s)} values')
            change = ConstraintChange(
                base_revision=int(msg.base_revision),
                limits=tuple(zip(msg.limit_names, (int(v) for v in msg.limit_values_s))),
                add_calibration_targets=tuple(msg.add_calibration_targets),
                remove_calibration_targets=tuple(msg.remove_calibration_targets),
                add_campaigns=tuple((c.id, _utc(c.start), _utc(c.end), int(c.every_s))
                                    for c in msg.add_campaigns),
                remove_campaigns=tuple(msg.remove_campaigns),
                reason=msg.reason, operator_id=msg.operator_id,
                change_frozen=bool(msg.change_frozen))
            # The content first: a value out of range is reported as that, not as a forgery.
            not_before = (datetime.fromtimestamp(now_s, timezone.utc)
                          + timedelta(seconds=self.frozen_lead_s))
            config = apply_constraint_change(self.config, change, int(cs.revision),
                                             not_before)
            if self.verifier is not None:
                self.verifier.verify(fields, now_s)
            authenticated = True
            # The horizon must still be plannable under the new constraints (SCI-4 targets
            # visible, the sequences fit): a ScenarioError refuses the change.
            scenario = load_scenario(config=config, start_utc=_utc_text(self.scenario.t0),
                                     end_utc=_utc_text(self.scenario.t_end))
            scenario = scenario.with_blackouts(self.blackouts)
        except (AuthError, ConstraintUpdateError, ValueError, OverflowError) as exc:
            result.accepted = False
            result.reason = str(exc)
            result.revision = cs.revision
            self.get_logger().warning(f'rejected constraint update {msg.update_id!r} from '
                                      f'{msg.operator_id!r}: {exc}')
        else:
            self.config, self.scenario = config, scenario
            config_yaml = yaml.safe_dump(scenario.config, sort_keys=True)
            self.constraint_set = ConstraintSet(
                revision=cs.revision + 1, scenario_name=cs.scenario_name,
                horizon_start=cs.horizon_start, horizon_end=cs.horizon_end,
                config_yaml=config_yaml, config_sha256=sha256_text(config_yaml),
                mission_state_json=cs.mission_state_json,
                mission_state_sha256=cs.mission_state_sha256)
            self.constraint_set.header.stamp = result.header.stamp
            result.accepted = True
            result.revision = self.constraint_set.revision
            result.reason = f'constraint revision {result.revision}: {change.summary()}'
            self.get_logger().info(f'accepted constraint update {msg.update_id!r} from '
                                   f'{msg.operator_id!r}: {result.reason}')
        if authenticated:       # a forger must not take an operator's update id in advance
            self.constraint_requests.remember(fields, result.accepted, result.reason,
                                              result.revision, now_s)
            self.save_state()
        if result.accepted:
            self.constraint_publisher.publish(self.constraint_set)

    def record_request(self, msg, kind: str, fields, result, duplicate: bool) -> None:
        """Publish the audit record of one update (blackout or constraint) and its verdict."""
        self.request_publisher.publish(OperatorRequest(
            header=result.header, kind=kind, request_id=msg.update_id,
            operator_id=msg.operator_id, signature=msg.signature, fields_json=fields_json(fields),
            accepted=result.accepted, duplicate=duplicate, reason=result.reason,
            revision=result.revision))

    def _signed(self, fields) -> bool:
        """Whether a repeat carries its operator's valid signature (always, without auth)."""
        if self.verifier is None:
            return True
        key = self.verifier.keys.get(str(fields.get('operator_id', '')))
        signature = str(fields.get('signature', ''))
        if key is None or not signature:
            return False
        try:
            return hmac.compare_digest(sign(fields, key), signature.lower())
        except AuthError:
            return False


def _utc(t) -> datetime:
    return datetime.fromtimestamp(t.sec + t.nanosec * 1e-9, timezone.utc)


def _utc_text(t: datetime) -> str:
    return t.astimezone(timezone.utc).strftime('%Y-%m-%dT%H:%M:%SZ')


def main(args=None):
    spin_nodes('constraint_input_node', lambda: [ConstraintInputNode()], args)


if __name__ == '__main__':
    main()
