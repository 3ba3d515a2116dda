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
# The independent DRL trainings of the results page's quick profile (bench/results.py:
# one month, profile small, 40,000 steps, training seeds 0 and 1, 10 rollout episodes),
# as a sweep. bench/ray_scale.py overhead runs it sequentially and on Ray (docs/scale.md).
sweep:
  name: quick
  storage: runs/sweeps/quick
  problem: {horizon: one_month}
  profile: small
  seeds: [0, 1]
  budgets: [40000]
  variants:
    paper: {}
  jprime: true
  rollout: {episodes: 10, seed: 1000}
  scoring: {select_seeds: '100-109', report_seeds: '1-40'}
  resources: {num_cpus: 2}         # profile small: 2 env worker processes per training
  max_retries: 3
