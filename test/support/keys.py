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
"""Operator key files for tests: fresh keys, written as keygen writes them."""

from carruthers_ros.interfaces.auth import new_key, write_key_file


def operator_keys(path, *operators, teams=None):
    """Write a key file for ``operators`` (fresh keys): (its path, {operator: hex key})."""
    keys = {name: new_key() for name in operators}
    return write_key_file(path, keys, teams), keys
