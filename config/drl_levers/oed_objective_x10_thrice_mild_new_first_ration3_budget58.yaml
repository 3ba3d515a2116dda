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
# A lever, at rollout only: the two-month policy trained with the 56.5 % budget
# (oed_objective_x10_thrice_mild_new_first_ration3_budget56.yaml), which used only 54.7 % of
# the horizon on stars, rolled out with the budget at 58 % (paced linearly, 5 % slack, as the
# heuristics' star_budget); `bench/star_tradeoff.py drl --star-cap 56.8` then chooses among
# the rollouts at most 56.8 %, 0.85x the best other two-month planner's 66.8 % (A-optimal, at
# most 3 visits, new stars first).
star_visits: 3
new_stars_first: true
ration_regime3: true
ration_regime3_slack_min: 30
star_budget:
  fraction: 0.58
  pacing: linear
  slack: 0.05
reward:
  partial:
    scale: 0.0
  star_second: 1.0e-5
  oed_potential:
    scale: 2000.0
    gamma: 1.0
    criterion: log_a
    a_cap: 1.0
