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
# A lever: oed_objective_x10_once.yaml plus the chances in the observation (per star block, the
# static starts left whose span is Regime 1 throughout, at most Regime 2, any). Hypothesis:
# the regime budgets bound the distinct stars; a policy that sees which stars still have
# Regime-1 chances saves the Regime-2/3 budget for those that have none (docs/drl.md).
star_visits: 1
reward:
  partial:
    scale: 0.0
  star_second: 1.0e-5
  oed_potential:
    scale: 2000.0
    gamma: 1.0
    criterion: log_a
    a_cap: 1.0
observation:
  chances: true
