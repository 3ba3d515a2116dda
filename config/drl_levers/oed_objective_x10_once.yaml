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
# A lever: every star at most once (star_visits: 1), with the OED objective at scale
# 2,000 and the mildest star price of the x10 rows (1e-5 per second). A repeat adds photon
# counts to a star already observed but not another star's independent catalog-spectrum
# error: A-optimal capped at one visit keeps its J within +0.05 at 42 % of the horizon on
# stars, where its paced 0.4 budget lost +0.19; every candidate once (no schedule) has J
# 11.462 at 62.8 %. So the policy chooses which new stars, and when, and time falls by itself.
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
