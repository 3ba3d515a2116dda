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
# A lever: every star at most twice (star_visits: 2), the OED objective at scale
# 2,000 and a star price of 4e-5 per second (two fifths of a late block's value per second).
# The one-visit cap (oed_objective_x10_once) holds the policy at about 42 % of the horizon on
# stars, where A-optimal capped at one visit has J 11.589; A-optimal at two visits has 11.533
# at 71.2 %. Here the policy chooses which second visits are worth their price.
star_visits: 2
reward:
  partial:
    scale: 0.0
  star_second: 4.0e-5
  oed_potential:
    scale: 2000.0
    gamma: 1.0
    criterion: log_a
    a_cap: 1.0
