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
# A lever: the slot env (carruthers_ros/drl/slots.py: 16 star slots best by A-criterion gain
# per second, the required sequences and do-nothing) with the levers of the shipped one-month
# policy (oed_objective_x10_twice_mild_new_first_ration3_budget61.yaml): one policy whose
# observation and actions do not depend on the horizon's candidate set, trained on one horizon.
# config/training_general.yaml is the same with the horizon drawn per episode.
slots:
  k: 16
  gain_decades: 6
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
