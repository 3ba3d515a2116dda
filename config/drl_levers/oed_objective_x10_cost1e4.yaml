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
# A lever: the OED objective at scale 2,000 with the star-time cost at 1e-4 per
# second, a late star block's whole value per second (2000 x 5e-8). Prices of 1e-5, 2e-5 and
# 4e-5 (a tenth to two fifths of it) kept 68-72 % of the horizon on stars at 600k; the
# must-show asks for at most 61.3 % (0.85x A-optimal's 72.1 %).
reward:
  partial:
    scale: 0.0
  star_second: 1.0e-4
  oed_potential:
    scale: 2000.0
    gamma: 1.0
    criterion: log_a
    a_cap: 1.0
