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
#
# DEMO overrides, layered after config/nodes.yaml:
#   bringup --ros-args --params-file config/nodes.yaml --params-file config/demo_nodes.yaml
# AUTHENTICATION IS OFF here: any process on the DDS domain can change the blackout set.
# The constraint node says so in its log at start. Never use this for operations.
constraint_input_node:
  ros__parameters:
    authentication: false

# No key file: the approver's approvals are unsigned and the release node refuses them and every
# sign-off (it says why on its status topic), so a demo schedule is approved but never released
# for uplink.
mission_ops_validator:
  ros__parameters:
    approver_keys: ''

release_node:
  ros__parameters:
    operator_keys: ''
