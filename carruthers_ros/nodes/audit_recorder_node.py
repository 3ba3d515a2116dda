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
"""The audit recorder: every carruthers topic, as sent, to one MCAP file per planning cycle.

    ros2 run carruthers_ros audit_recorder_node --ros-args -p directory:=out/audit

Subscribes to every topic of the node set with raw (serialized) subscriptions and
writes the bytes it receives, unchanged, to a rosbag2 directory
(<directory>/<session>/, with metadata.yaml) of ROS 2 MCAP files: one per planning
cycle, closed when the cycle ends (see carruthers_ros.audit.bag_recorder for the rules), chunks
zstd-compressed and flushed every `flush_s` so a crash loses at most that much.
Review a recording with `review`, republish it with `replay`; docs/audit.md.
"""

from __future__ import annotations

import time
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Dict, Optional

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile
from rclpy.serialization import deserialize_message

from carruthers_interfaces.msg import (ApprovalDecision, BlackoutSet, BlackoutUpdate,
                                       BlackoutUpdateResult, ConstraintSet, ConstraintUpdate,
                                       ConstraintUpdateResult, OperatorRequest,
                                       PlanningCycle, PlanningStatus, ReleasedSchedule,
                                       ReleaseStatus, Schedule, SignOffDecision,
                                       ValidationReport)

from carruthers_ros.audit import bag_format, bag_recorder
from carruthers_ros.interfaces.convert import iso_utc
from carruthers_ros.nodes import read_only, spin_nodes
from carruthers_ros.interfaces.qos import EVENTS, LATCHED, STATE
from carruthers_ros.interfaces.topics import (APPROVAL_DECISION, APPROVED_SCHEDULE, BLACKOUT_SET,
                                              BLACKOUT_UPDATE, BLACKOUT_UPDATE_RESULT,
                                              CANDIDATE_SCHEDULE, CONSTRAINT_SET,
                                              CONSTRAINT_UPDATE, CONSTRAINT_UPDATE_RESULT,
                                              OPERATOR_REQUEST, PLANNING_CYCLE, PLANNING_STATUS,
                                              RELEASE_STATUS, RELEASED_SCHEDULE, SIGNOFF,
                                              VALIDATION_REPORT)

# Every topic of the node set: (message class, the QoS its publishers use).
TOPICS = {
    CONSTRAINT_SET: (ConstraintSet, LATCHED),
    BLACKOUT_SET: (BlackoutSet, LATCHED),
    BLACKOUT_UPDATE: (BlackoutUpdate, EVENTS),
    BLACKOUT_UPDATE_RESULT: (BlackoutUpdateResult, EVENTS),
    CONSTRAINT_UPDATE: (ConstraintUpdate, EVENTS),
    CONSTRAINT_UPDATE_RESULT: (ConstraintUpdateResult, EVENTS),
    # Every operator request as received (update, apply call, replan goal and cancel,
    # sign-off): who asked, every field, the signature, the verdict.
    OPERATOR_REQUEST: (OperatorRequest, EVENTS),
    PLANNING_CYCLE: (PlanningCycle, EVENTS),
    PLANNING_STATUS: (PlanningStatus, STATE),
    CANDIDATE_SCHEDULE: (Schedule, LATCHED),
    VALIDATION_REPORT: (ValidationReport, STATE),
    APPROVAL_DECISION: (ApprovalDecision, EVENTS),
    APPROVED_SCHEDULE: (Schedule, LATCHED),
    # Release for uplink: every sign-off's verdict, the release state, the released schedule.
    SIGNOFF: (SignOffDecision, EVENTS),
    RELEASE_STATUS: (ReleaseStatus, LATCHED),
    RELEASED_SCHEDULE: (ReleasedSchedule, LATCHED),
}
# Published latched as the newest state for late displays, but recorded as a log: read
# latched (the state in force when the recorder joined) with a deep history (a depth-1
# reader could lose a burst), never carried into a new file as a cycle's starting input.
STATE_TOPICS = (PLANNING_STATUS, VALIDATION_REPORT)
STATE_LOG = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=EVENTS.depth,
                       reliability=LATCHED.reliability,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)
LATCHED_TOPICS = [t for t, (_, q) in TOPICS.items() if q.durability ==
                  DurabilityPolicy.TRANSIENT_LOCAL and t not in STATE_TOPICS]


def type_name(msg_class) -> str:
    module = msg_class.__module__.split('.')[0]
    return f'{module}/msg/{msg_class.__name__}'


def route_of(topic: str, data: bytes) -> Dict[str, Any]:
    """Return what the recorder needs to know of a message to file it: its cycle and meaning."""
    if topic == PLANNING_CYCLE:
        m = deserialize_message(data, PlanningCycle)
        route = {'cycle': int(m.planning_cycle_id), 'event': m.event,
                 'revision': int(m.blackout_revision), 'message': m.message,
                 'kind': 'cycle_started' if m.event == PlanningCycle.EVENT_STARTED
                 else 'cycle_ended'}
        if m.event == PlanningCycle.EVENT_STARTED:
            route['meta'] = {
                'planning_cycle_id': m.planning_cycle_id, 'scheduler_run_id': m.scheduler_run_id,
                'blackout_revision': m.blackout_revision, 'blackout_reason': m.blackout_reason,
                'constraint_revision': m.constraint_revision, 'config_sha256': m.config_sha256,
                'scenario_name': m.scenario_name, 'horizon_start_utc': iso_utc(m.horizon_start),
                'horizon_end_utc': iso_utc(m.horizon_end), 'planner': m.planner,
                'heuristic': m.heuristic, 'variants': m.variants, 'seed': m.seed,
                'rollouts': m.rollouts, 'warm_start_steps': m.warm_start_steps,
                'policy_path': m.policy_path, 'policy_sha256': m.policy_sha256,
                'training_config_sha256': m.training_config_sha256}
        else:
            # A DRL cycle picks its policy (the operator's, the previous cycle's or the
            # shipped one) while it runs: only its end record names it.
            route['meta'] = {'policy_path': m.policy_path, 'policy_sha256': m.policy_sha256,
                             'training_config_sha256': m.training_config_sha256,
                             'method': m.method, 'scenario_fingerprint': m.scenario_fingerprint}
        return route
    if topic == PLANNING_STATUS:
        m = deserialize_message(data, PlanningStatus)
        route = {'kind': 'status', 'phase': m.phase, 'revision': int(m.blackout_revision),
                 'message': m.message}
        # Cycle 0 is the scheduler's idle state before its first cycle: about no cycle.
        return dict(route, cycle=int(m.planning_cycle_id)) if m.planning_cycle_id else route
    if topic in (CANDIDATE_SCHEDULE, APPROVED_SCHEDULE):
        m = deserialize_message(data, Schedule)
        return {'cycle': int(m.planning_cycle_id), 'revision': int(m.blackout_revision),
                'kind': 'candidate' if topic == CANDIDATE_SCHEDULE else 'approved'}
    if topic == VALIDATION_REPORT:
        m = deserialize_message(data, ValidationReport)
        return {'cycle': int(m.planning_cycle_id), 'kind': 'report', 'ok': m.ok,
                'revision': int(m.blackout_revision)}
    if topic == APPROVAL_DECISION:
        m = deserialize_message(data, ApprovalDecision)
        return {'cycle': int(m.planning_cycle_id), 'kind': 'decision', 'approved': m.approved,
                'reason': m.reason, 'revision': int(m.blackout_revision)}
    if topic == BLACKOUT_SET:
        m = deserialize_message(data, BlackoutSet)
        return {'kind': 'blackouts', 'revision': int(m.revision)}
    if topic == OPERATOR_REQUEST:
        m = deserialize_message(data, OperatorRequest)
        # An accepted update belongs with the cycle that plans its revision.
        return {'kind': 'request', 'accepted': bool(m.accepted), 'revision': int(m.revision),
                'request': m.kind}
    if topic == BLACKOUT_UPDATE_RESULT:
        m = deserialize_message(data, BlackoutUpdateResult)
        return {'kind': 'update_result', 'accepted': bool(m.accepted),
                'revision': int(m.revision)}
    return {}


def _duration(d) -> Dict[str, int]:
    ns = int(d.nanoseconds)
    if ns == 0:
        return {'sec': 0, 'nsec': 0}                 # unspecified: the RMW default
    return {'sec': ns // 1_000_000_000, 'nsec': ns % 1_000_000_000}


def qos_to_dict(q: QoSProfile, designed: Optional[QoSProfile] = None) -> Dict[str, Any]:
    """Return a QoS profile in rosbag2's metadata form.

    DDS discovery does not carry history and depth (they come back 'unknown', 0); the node set's
    designed values fill them in.
    """
    history, depth = q.history, q.depth
    if designed is not None and history in (HistoryPolicy.UNKNOWN, HistoryPolicy.SYSTEM_DEFAULT):
        history, depth = designed.history, designed.depth
    return bag_format.qos_dict(history.name.lower(), depth, q.reliability.name.lower(),
                          q.durability.name.lower(), q.liveliness.name.lower(),
                          _duration(q.deadline), _duration(q.lifespan),
                          _duration(q.liveliness_lease_duration),
                          q.avoid_ros_namespace_conventions)


class AuditRecorderNode(Node):
    """Records the node set's topics, one MCAP file per planning cycle."""

    def __init__(self, **kwargs):
        super().__init__('audit_recorder_node', **kwargs)

        def param(name, default, description):
            return self.declare_parameter(name, default, read_only(
                description=description)).value
        directory = param('directory', 'out/audit', 'where recordings go: one bag directory '
                          'per recorder run under it')
        session = param('session', '', 'bag directory name; empty: carruthers_<UTC start>')
        linger = param('linger_s', 2.0, 'seconds a cycle file stays open after the cycle ends '
                       '(late reports and the approved schedule still land in it)')
        idle = param('idle_s', 3.0, 'seconds messages outside a cycle wait for one to start '
                     'before they go to an idle file')
        flush = param('flush_s', 1.0, 'the chunk in progress is written (and fsynced) this '
                      'often: the most a crash of the recorder can lose')
        chunk = param('chunk_size', 256 * 1024, 'bytes of messages per zstd chunk at most')
        no_decision = param('no_decision_s', 900.0, 'close a cycle file this long after its '
                            'schedule came out if no approval decision arrives')
        fsync = param('fsync', True, 'fsync each flush (survives a machine crash too)')

        session = session or f'carruthers_{datetime.now(timezone.utc):%Y%m%dT%H%M%SZ}'
        path = Path(directory) / session
        n = 1
        while path.exists():
            n += 1
            path = Path(directory) / f'{session}_{n}'
        self.bag = bag_recorder.BagDirectory(path, self.topic_info, chunk_size=int(chunk),
                                      fsync=bool(fsync))
        self.recorder = bag_recorder.CycleRecorder(
            self.bag, LATCHED_TOPICS, list(TOPICS), linger_s=float(linger), idle_s=float(idle),
            flush_s=float(flush), no_decision_s=float(no_decision),
            log=lambda text: self.get_logger().info(text))
        for topic, (msg_class, qos) in TOPICS.items():
            self.create_subscription(msg_class, topic, self._callback(topic),
                                     STATE_LOG if topic in STATE_TOPICS else qos, raw=True)
        self.create_timer(min(0.25, float(flush)), self.recorder.tick)
        self.get_logger().info(f'recording {len(TOPICS)} topics to {path}/')

    @property
    def path(self) -> Path:
        return self.bag.path

    def _callback(self, topic: str):
        def on_message(data: bytes, info: Dict[str, Any]):
            received = int(info.get('received_timestamp') or time.time_ns())
            published = int(info.get('source_timestamp') or received)
            try:
                route = route_of(topic, data)
            except Exception as exc:   # undecodable: record it anyway, filed by time
                self.get_logger().warning(f'{topic}: cannot read a message ({exc}); '
                                          'recorded as received')
                route = {}
            self.recorder.on_message(topic, data, received, published,
                                     int(info.get('publication_sequence_number') or 0), route)
        return on_message

    def topic_info(self, topic: str) -> bag_recorder.Topic:
        """Type, offered QoS (from the publishers on the graph) and type hash of a topic."""
        msg_class, designed = TOPICS[topic]
        name = type_name(msg_class)
        profiles, digest = [], ''
        for endpoint in self.get_publishers_info_by_topic(topic):
            if endpoint.node_name == self.get_name():
                continue
            profiles.append(qos_to_dict(endpoint.qos_profile, designed))
            value = getattr(endpoint.topic_type_hash, 'value', b'')
            if not digest and value:
                digest = f'RIHS0{endpoint.topic_type_hash.version}_{bytes(value).hex()}'
        if not profiles:          # no publisher on the graph now: the node set's design
            profiles = [qos_to_dict(designed)]
        return bag_recorder.Topic(topic, name, profiles, digest or bag_format.type_hash(name))

    def destroy_node(self):
        # Every open file is closed properly: a clean stop loses nothing.
        if not self.context.ok():      # after SIGINT/SIGTERM /rosout is gone: plain stdout
            self.recorder.log = lambda text: print(f'[audit_recorder_node] {text}', flush=True)
        self.recorder.close('recorder shutdown')
        return super().destroy_node()


def main(args=None):
    spin_nodes('audit_recorder_node', lambda: [AuditRecorderNode()], args)


if __name__ == '__main__':
    main()
