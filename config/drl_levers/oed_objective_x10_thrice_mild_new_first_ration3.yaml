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
# A lever: the two-month three-visit, new-stars-first mild lever, and Regime 3
# rationed (ration_regime3, as oed_objective_x10_twice_mild_new_first_ration3.yaml): a block
# enters Regime 3 only for a star without a start outside it, within 30 min of Regime 3 of
# that star's cheapest start. POWER-4's 12 h per 4-week block then goes to the stars that can
# only be had in Regime 3.
star_visits: 3
new_stars_first: true
ration_regime3: true
ration_regime3_slack_min: 30
reward:
  partial:
    scale: 0.0
  star_second: 1.0e-5
  oed_potential:
    scale: 2000.0
    gamma: 1.0
    criterion: log_a
    a_cap: 1.0
