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
# A sweep small enough for a test or a first look (seconds per run): the 4-day horizon of
# the tests, smoke networks, no J' rewards. `drl sweep config/sweeps/smoke.yaml`.
sweep:
  name: smoke
  storage: runs/sweeps/smoke       # relative to the working directory; on a cluster, a path
                                   # every node reaches
  problem:
    start_utc: '2025-11-10T00:00:00Z'
    end_utc: '2025-11-14T00:00:00Z'
  profile: smoke                   # config/training.yaml
  seeds: [0, 1]                    # training seeds
  budgets: [128]                   # total timesteps of each training
  variants:                        # overrides of config/training.yaml's env section
    paper: {}
    no_do_nothing_penalty:
      reward: {do_nothing: 0.0}
  jprime: false                    # no J' rewards while training (fast); the score is J anyway
  rollout: {episodes: 2, seed: 1000}
  scoring: {select_seeds: '100-101', report_seeds: '1-3'}
  resources: {num_cpus: 1}         # per training task (smoke: its envs run in-process)
  max_retries: 3                   # a task whose worker dies is run again, this often at most
