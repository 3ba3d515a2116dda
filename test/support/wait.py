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
"""`wait_for`, the one way a test waits for a condition."""

import time


def wait_for(predicate, timeout, what, interval=0.05):
    """Poll ``predicate`` until it returns something true (returned), or raise TimeoutError."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() >= deadline:
            raise TimeoutError(f'timed out after {timeout:.0f} s waiting for {what}')
        time.sleep(interval)


def still_after(predicate, hold_s, what):
    """Check that ``predicate`` stays true for ``hold_s`` seconds.

    An absence ("nothing else happens") has no event to wait for, so it is watched for a
    bounded time; the first moment it is false fails at once (AssertionError naming ``what``).
    """
    deadline = time.monotonic() + hold_s
    while time.monotonic() < deadline:
        assert predicate(), what
        time.sleep(0.05)
    assert predicate(), what
