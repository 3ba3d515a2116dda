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
"""carruthers_ros: a ROS 2 ground-segment node set that schedules Carruthers' operations."""

import os

# The mission model's linear algebra is on matrices of at most a few dozen rows (the cost
# model's information matrices): OpenBLAS's threads cost more than they give there, three
# times over on two cores (a month's heuristic plan: 4.8 s with the default threads, 1.1-1.4 s
# with one), and more with a second planner or test worker beside it. OpenBLAS reads this
# when numpy is first imported, so it is set here, before any module of the package imports
# numpy; a value the user set stays. (Torch keeps its own threads, set where it trains.)
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
