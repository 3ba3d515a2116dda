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
"""Scenarios built once per test session: the tests that read one share it.

A scenario is built in seconds (ephemerides, sky, blocks); the tests read it and never
change it, so the builds are cached here rather than repeated per module.
"""

import functools

START, END = '2025-11-10T00:00:00Z', '2025-11-14T00:00:00Z'


@functools.lru_cache(maxsize=None)
def scenario(name=None, start_utc=None, end_utc=None):
    """Build the shipped config's scenario, by horizon name or by start and end (cached)."""
    from carruthers_ros.model.scenario import load_scenario
    return load_scenario(name, start_utc=start_utc, end_utc=end_utc)


def four_days():
    """Four days from the default start: the real model on a horizon tests can afford."""
    return scenario(None, START, END)
