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
"""ROS message <-> plain dict (JSON) conversion for any generated message type.

The PyPI wheels do not ship rosidl_runtime_py, so this is the small part of it the
project needs: schedules and blackout updates written to and read from JSON files.
"""

from __future__ import annotations

import math
from typing import Any, Dict

# Field type prefixes of sequences as reported by get_fields_and_field_types().
_SEQUENCE_PREFIXES = ('sequence<',)


def _is_message(value: Any) -> bool:
    return hasattr(type(value), 'get_fields_and_field_types')


def message_to_dict(msg: Any) -> Dict[str, Any]:
    """Every field of `msg`, recursively, as JSON-ready Python values."""
    out: Dict[str, Any] = {}
    for name in msg.get_fields_and_field_types():
        out[name] = _to_plain(getattr(msg, name))
    return out


def _to_plain(value: Any) -> Any:
    if _is_message(value):
        return message_to_dict(value)
    if isinstance(value, (list, tuple)) or type(value).__name__ == 'array':
        return [_to_plain(v) for v in value]
    if hasattr(value, 'tolist'):  # numpy arrays of primitive sequences
        return value.tolist()
    if isinstance(value, float) and math.isnan(value):
        return 'NaN'  # JSON has no NaN; keep it explicit
    return value


def _element_class(msg_class: Any, field_name: str) -> Any:
    """Python class of the elements of a nested-message sequence field."""
    slot_types = msg_class.SLOT_TYPES
    index = list(msg_class.get_fields_and_field_types()).index(field_name)
    slot = slot_types[index]
    value_type = getattr(slot, 'value_type', slot)
    namespaces = getattr(value_type, 'namespaces', None)
    if not namespaces:
        return None
    module = __import__('.'.join(namespaces), fromlist=[value_type.name])
    return getattr(module, value_type.name)


def dict_to_message(data: Dict[str, Any], msg_class: Any) -> Any:
    """Build a `msg_class` from a dict made by message_to_dict (or written by hand).

    Unknown keys are an error, so a typo in a hand-written file is not silently ignored.
    """
    if not isinstance(data, dict):
        raise ValueError(f'{msg_class.__name__}: expected an object, got {type(data).__name__}')
    fields = msg_class.get_fields_and_field_types()
    unknown = sorted(str(k) for k in set(data) - set(fields))
    if unknown:
        raise ValueError(f'{msg_class.__name__}: unknown field(s) {", ".join(unknown)}')
    msg = msg_class()
    for name, value in data.items():
        current = getattr(msg, name)
        try:
            if _is_message(current):
                setattr(msg, name, dict_to_message(value, type(current)))
            elif fields[name].startswith(_SEQUENCE_PREFIXES) and _element_class(msg_class, name):
                element = _element_class(msg_class, name)
                setattr(msg, name, [dict_to_message(v, element) for v in value])
            else:
                if value == 'NaN':
                    value = math.nan
                setattr(msg, name, value)
        except (AssertionError, TypeError) as exc:
            raise ValueError(f'{msg_class.__name__}.{name}: {exc or "invalid value"}') from None
    return msg
