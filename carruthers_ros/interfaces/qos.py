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
"""QoS profiles of the node set, chosen in one place (topic names: `topics`)."""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# Latched state (constraint set, blackout set, approved schedule): a late joiner must get the
# current value, so both ends use TRANSIENT_LOCAL; KEEP_LAST 1 because only the newest matters.
LATCHED = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    # Schedules are large and must arrive whole and once.
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

# Event streams (blackout updates, their results, status, reports): every message matters, none is
# replayed to late joiners.
EVENTS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

# The current state of a stream (planning status, each validator's last report): the newest
# sample only, kept for late joiners, so a display or `ros2 topic echo --once` that starts
# while the scheduler is idle gets where things stand. Not a log: the audit trail's record of
# every cycle is the PlanningCycle topic (EVENTS); a reader too slow for a burst of statuses
# gets the newest one.
STATE = LATCHED    # the same profile as a latched input: newest sample, kept for late joiners

# A late joiner's end of a state topic with several publishers (each validator keeps its own
# newest report). DDS delivers every publisher's kept sample at once into one reader history; a
# reader of depth 1 keeps only the last of them, so a display would see one validator's report
# and never the other's (measured: one CI run in about four missed science_ops). Depth 10 holds
# one sample of each publisher with room to spare; durability and reliability stay STATE's.
STATE_READER = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=STATE.reliability,
    durability=STATE.durability,
)
