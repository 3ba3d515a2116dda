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
# The general policy: one policy for every month of the mission. Env settings in the form of a
# lever file (overrides of config/training.yaml's env section), so that
#
#   drl train --horizon one_month --profile small --env-config config/training_general.yaml
#
# trains it: the `slots` mapping makes training.make_env build the slot env
# (carruthers_ros/drl/slots.py, carruthers/SlotScheduleEnv-v1), whose observation and actions
# do not depend on the candidate set, and `slots.draws` draws each episode's horizon among the
# training months below (the --horizon scenario is only the first one built). The policy's
# training.json records all of it, so its rollouts rebuild the slot env on any horizon.

slots:
  k: 16                        # star slots: the allowed star blocks best by A-criterion gain
                               # per second of star time, then Earth, calibration, the SCI-4
                               # target due soonest and do-nothing
  gain_decades: 6              # a slot's gain: 10^-6 of A maps to 0, all of A to 1
  draws:
    # The training year: every 30-day month of the mission calendar (config/scenario.yaml,
    # epoch 2025-11-10) from the paper's month through the one starting 2026-10-06.
    first_start_utc: '2025-11-10T00:00:00Z'
    last_start_utc: '2026-10-06T00:00:00Z'
    month_days: 30
    # Held out: never trained on (no drawn horizon overlaps one), every other month, so that
    # each season has at least one (winter: Dec-Jan, Feb-Mar; spring: Apr-May; summer: Jun-Jul,
    # Aug-Sep; autumn: Oct-Nov). Left to train on: the paper's month (2025-11-10), 2026-01-09,
    # 2026-03-10, 2026-05-09, 2026-07-08 and 2026-09-06.
    held_out_starts:
      - '2025-12-10T00:00:00Z'
      - '2026-02-08T00:00:00Z'
      - '2026-04-09T00:00:00Z'
      - '2026-06-08T00:00:00Z'
      - '2026-08-07T00:00:00Z'
      - '2026-10-06T00:00:00Z'
    horizon_days: [7, 30]      # a week (the mission's weekly planning) or a month
    horizon_weights: [0.5, 0.5]
    start_step_days: 7         # a week starts 0, 7, 14 or 21 days into its month: 6 months and
                               # 24 weeks, 30 horizons in all
    episodes_per_draw: 8       # a month's scenario and tables take ~7 s to build (a week's ~2 s)
    cache: 30                  # all 30 kept per worker process once built (~2 GB: a month's
                               # tables are 100-300 MB, a week's a quarter of that)

# The levers of the shipped one-month policy (policies/one_month, lever file
# oed_objective_x10_twice_mild_new_first_ration3_budget61.yaml): visit caps, new stars first,
# Regime 3 rationed, the time-on-stars budget in the mask (the held pointing is on by default),
# and the noise-free OED objective instead of J'.
star_visits: 2
new_stars_first: true
ration_regime3: true
ration_regime3_slack_min: 30
star_budget:
  fraction: 0.61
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
