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
# A lever: the two-month budget lever
# (oed_objective_x10_thrice_mild_new_first_ration3_budget56.yaml) without the cost per second
# on stars. H: with the 56.5 % budget in the mask the budget already prices star time; the
# mild cost (1e-5/s) on top of it outweighs the OED potential of the late stars of a long
# horizon, so the policy stops short of the budget (54.7 % measured with it) and leaves J on
# the table.
star_visits: 3
new_stars_first: true
ration_regime3: true
ration_regime3_slack_min: 30
star_budget:
  fraction: 0.565
  pacing: linear
  slack: 0.05
reward:
  partial:
    scale: 0.0
  star_second: 0.0
  oed_potential:
    scale: 2000.0
    gamma: 1.0
    criterion: log_a
    a_cap: 1.0
