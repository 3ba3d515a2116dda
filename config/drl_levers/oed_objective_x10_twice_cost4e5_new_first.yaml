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
# A lever: at most two visits per star, and a repeat only while no star not yet observed
# is allowed (new_stars_first). Two visits alone let repeats crowd new stars out (164 stars
# against 191 at one visit); A-optimal's second visit is what takes it from 11.589 to 11.533.
# The ×10 OED objective as in the other rows, star price 4.0e-5 per second.
star_visits: 2
new_stars_first: true
reward:
  partial:
    scale: 0.0
  star_second: 4.0e-5
  oed_potential:
    scale: 2000.0
    gamma: 1.0
    criterion: log_a
    a_cap: 1.0
