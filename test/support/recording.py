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
"""The audit recorder's own storage code without DDS: recordings for tests to read or damage."""

from pathlib import Path
from typing import Callable, Tuple


def offline_recorder(root: Path, clock: Callable[[], int]) -> Tuple[object, object]:
    """Return (bag directory, cycle recorder) writing root/bag, on the test's `clock` (ns).

    The node's topics, QoS and routing; short linger and idle times, no fsync.
    """
    from carruthers_ros.audit import bag_format, bag_recorder
    from carruthers_ros.nodes.audit_recorder_node import (LATCHED_TOPICS, TOPICS, qos_to_dict,
                                                          type_name)

    def info(topic):
        cls, qos = TOPICS[topic]
        return bag_recorder.Topic(topic, type_name(cls), [qos_to_dict(qos)],
                                  bag_format.type_hash(type_name(cls)))
    bag = bag_recorder.BagDirectory(root / 'bag', info, fsync=False)
    rec = bag_recorder.CycleRecorder(bag, LATCHED_TOPICS, list(TOPICS), linger_s=0.5,
                                     idle_s=2.0, open_wait_s=0.2, clock=clock,
                                     log=lambda _: None)
    return bag, rec
