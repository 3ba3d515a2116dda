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
# A lever: per-action features, on the two-month budget lever without the star cost
# (..._budget56_no_cost.yaml, trained from step 0, so its checkpoints are the control at
# equal steps). observation.gains gives
# each star block's drop in the OED state's A-criterion now, over A: the ranking greedy
# A-optimal (the bar) acts on. H: J follows which stars, not how much star time (measured:
# 4.3 points more star time bought -0.003 +- 0.006); the policy cannot see a star's marginal
# gain, only counts, so it cannot tell the repeats that pay from those that do not.
star_visits: 3
new_stars_first: true
ration_regime3: true
ration_regime3_slack_min: 30
star_budget:
  fraction: 0.565
  pacing: linear
  slack: 0.05
observation:
  gains: true
  gain_decades: 6
reward:
  partial:
    scale: 0.0
  star_second: 0.0
  oed_potential:
    scale: 2000.0
    gamma: 1.0
    criterion: log_a
    a_cap: 1.0
