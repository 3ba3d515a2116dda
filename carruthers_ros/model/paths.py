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
"""Where the package's config/ and data/ files are, in a checkout or an install."""

from __future__ import annotations

import os
import sys
from pathlib import Path


def find_data_file(relative: str) -> Path:
    """Find a package data file: the source tree first, then installed share dirs.

    An install (colcon layout) puts config/ and data/ under
    <prefix>/share/carruthers_ros; AMENT_PREFIX_PATH is walked by hand so the
    mission model never imports ROS.
    """
    here = Path(__file__).resolve().parents[2] / relative
    if here.exists():
        return here
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    for prefix in prefixes + [sys.prefix]:
        p = Path(prefix) / 'share' / 'carruthers_ros' / relative
        if p.exists():
            return p
    raise FileNotFoundError(f'carruthers_ros data file {relative!r} not found in the source '
                            'tree or under AMENT_PREFIX_PATH/share/carruthers_ros')
