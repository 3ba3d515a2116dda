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
"""SHA-256 digests of texts and files, in one place.

The provenance hashes of the audit trail (configs, policies, training configs) are all written
the same way, as 64 hex digits.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Union


def sha256_text(text: str) -> str:
    """SHA-256 (hex) of a text's UTF-8 bytes; empty for an empty text (nothing to name)."""
    return hashlib.sha256(text.encode()).hexdigest() if text else ''


def sha256_file(path: Union[str, Path, None]) -> str:
    """SHA-256 (hex) of a file's bytes, read in blocks; empty when there is none to read."""
    try:
        with open(path, 'rb') as f:
            return hashlib.file_digest(f, 'sha256').hexdigest()
    except (OSError, TypeError):
        return ''
