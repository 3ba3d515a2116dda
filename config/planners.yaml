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
# Planners that need no training (carruthers_ros/planners/): what they share.
# Read by carruthers_ros/planners/star_budget.py.

# Time on stars as a second objective: the most of the horizon the heuristics
# and CP-SAT may spend on stars, counted as the results table counts "% time on stars"
# (each star block from its first image to its last image end).
star_budget:
  fraction: 1.0                # share of the horizon; 1.0: no budget (the schedules as before)
  pacing: linear               # none: a star is placed while the total stays within budget |
                               # linear: also at most fraction x (elapsed share) + slack by the
                               # block's end, so the budget is not spent in the first weeks
  slack: 0.05                  # share of the horizon the linear pace may run ahead
  rank: gain                   # while a budget binds, the OED rules rank stars by: gain (their
                               # own score) | gain_per_s (score per second of star time)
  visits: 0                    # the most star blocks of any one star; 0: no cap
                               # (1, every star once, gave lower J at less star time)
  save_regimes: false          # defer a star block that spends Regime-2/3 budget while the
                               # star has a cheaper start later (did nothing, docs/drl.md)
  new_first: false             # a repeat only where no new star is a candidate
  ration_regime3: false        # POWER-4's Regime-3 budget only for the stars without a start
                               # outside Regime 3, near their cheapest starts
  ration_slack_min: 30         # minutes of Regime 3 above a star's cheapest still allowed
