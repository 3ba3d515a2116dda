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
"""The node set's topic names, in one place and without rclpy.

The nodes pair each with a QoS profile from `qos`; the review and replay tools, the
audit trail and the tests read recordings by these names without importing ROS.
"""

CANDIDATE_SCHEDULE = '/carruthers/schedule/candidate'
APPROVED_SCHEDULE = '/carruthers/schedule/approved'
CONSTRAINT_SET = '/carruthers/constraint_set'
BLACKOUT_SET = '/carruthers/blackouts'
BLACKOUT_UPDATE = '/carruthers/blackouts/update'
BLACKOUT_UPDATE_RESULT = '/carruthers/blackouts/update_result'
PLANNING_STATUS = '/carruthers/planning_status'
VALIDATION_REPORT = '/carruthers/validation_report'
# The audit trail's own records: the scheduler's per-cycle record and the approver's decision.
PLANNING_CYCLE = '/carruthers/planning_cycle'
APPROVAL_DECISION = '/carruthers/approval_decision'
# Every operator request as received (who, what, signature) and its verdict: OperatorRequest.
OPERATOR_REQUEST = '/carruthers/operator_request'
CONSTRAINT_UPDATE = '/carruthers/constraints/update'
CONSTRAINT_UPDATE_RESULT = '/carruthers/constraints/update_result'

# Requests with an answer: the replan action (goal: a signed update; feedback: the planning
# status; result: the approval decision) on the scheduler, and the service that only applies
# an update, on the constraint input node.
REPLAN_ACTION = '/carruthers/replan'
APPLY_BLACKOUT_UPDATE = '/carruthers/blackouts/apply'
APPLY_CONSTRAINT_UPDATE = '/carruthers/constraints/apply'

# Release for uplink (release node): sign-offs are judged through the service, each verdict is
# recorded on SIGNOFF, the state is latched on RELEASE_STATUS, and a schedule signed by every
# required team is latched on RELEASED_SCHEDULE.
SIGN_SCHEDULE = '/carruthers/release/sign'
SIGNOFF = '/carruthers/signoff'
RELEASE_STATUS = '/carruthers/release/status'
RELEASED_SCHEDULE = '/carruthers/schedule/released'
