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
"""Application-level authentication of blackout updates, sign-offs and approvals.

The Fast DDS in the PyPI wheels has DDS Security compiled out, so SROS2 cannot keep
strangers on the domain from publishing. Instead every BlackoutUpdate carries its
operator's id, a strictly increasing sequence number and an HMAC-SHA256 over the
canonical content of all its other fields, keyed with that operator's secret from a
key file outside the repository. The constraint node rejects unsigned, forged,
replayed and stale updates, each with its reason.

The same scheme signs the release sign-offs (`release.ReleaseBook`) and the approving
validator's approval of a schedule (`ApprovalVerifier`): the approver's key is one more entry of
the key file, its id a member of the `approvers` team (`keygen --team approvers`).

Key file (YAML, mode 0600 or stricter, owned by the user running the node):

    operators:
      flight-director: 9f2c...   # hex, >= 32 bytes
      mission_ops_validator: 4be1...
    teams:                       # optional: who signs releases, who approves schedules
      mission_ops: [flight-director]
      approvers: [mission_ops_validator]
"""

from __future__ import annotations

import hashlib
import hmac
import json
import math
import os
import secrets
import stat
import threading
from pathlib import Path
from typing import Any, Dict, Mapping, Optional, Sequence, Set, Tuple

import yaml

MIN_KEY_BYTES = 32
# The key file's team of approving validators: the release node trusts their approvals only.
APPROVER_TEAM = 'approvers'


class AuthError(ValueError):
    """An update that fails authentication; the message says which check."""


def canonical_content(fields: Mapping[str, Any]) -> bytes:
    """Return the bytes a signature covers.

    Every field but `signature`, as sorted compact JSON.

    Floats never appear in an update (times are sec/nanosec integers), so the JSON form
    is exact; NaN or infinity would be a malformed update anyway.
    """
    content = {k: v for k, v in fields.items() if k != 'signature'}
    try:
        return json.dumps(content, sort_keys=True, separators=(',', ':'),
                          allow_nan=False).encode()
    except ValueError as exc:
        raise AuthError(f'update content cannot be signed: {exc}') from None


def sign(fields: Mapping[str, Any], key: bytes) -> str:
    return hmac.new(key, canonical_content(fields), hashlib.sha256).hexdigest()


def new_key() -> str:
    return secrets.token_hex(MIN_KEY_BYTES)


def check_private(path: Path) -> None:
    """Refuse a key file that others can read or write: the key would not be a secret."""
    try:
        st = path.stat()
    except OSError as exc:
        raise AuthError(f'operator key file {path}: {exc.strerror}') from None
    if not stat.S_ISREG(st.st_mode):
        raise AuthError(f'operator key file {path} is not a regular file')
    if st.st_mode & 0o077:
        raise AuthError(f'operator key file {path} has mode {stat.S_IMODE(st.st_mode):04o}: '
                        f'it must not be readable or writable by group or others (chmod 600)')


def load_keys(path) -> Dict[str, bytes]:
    """Load the keys: operator id -> key bytes, after the permission check."""
    return load_key_file(path)[0]


def load_operator_keys(path) -> Dict[str, bytes]:
    """Load the keys that may sign an operator's request: every key but the approvers'.

    An approving validator's key sits in the same file so that the release node can check its
    approvals; it must not also pass as an operator's and change the blackouts.
    """
    keys, teams = load_key_file(path)
    approvers = teams.get(APPROVER_TEAM, set())
    return {operator: key for operator, key in keys.items() if operator not in approvers}


def load_key_file(path) -> Tuple[Dict[str, bytes], Dict[str, Set[str]]]:
    """(operator id -> key bytes, team -> operator ids), after the permission check.

    The file: ``operators: {id: hex key}`` and, for the release sign-off, ``teams: {team:
    [operator id, ...]}`` (mission_ops, science_ops; `keygen --team`). No teams: an empty map.
    """
    path = Path(path).expanduser()
    check_private(path)
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise AuthError(f'operator key file {path}: cannot read it: {exc}') from None
    keys = _operator_keys(path, data)
    teams = data.get('teams') or {}
    if not isinstance(teams, dict) or not all(isinstance(v, list) for v in teams.values()):
        raise AuthError(f'operator key file {path}: "teams" must map a team to a list of '
                        'operator ids')
    return keys, {str(t): {str(o) for o in ops} for t, ops in teams.items()}


def _operator_keys(path: Path, data: Any) -> Dict[str, bytes]:
    operators = data.get('operators') if isinstance(data, dict) else None
    if not isinstance(operators, dict) or not operators:
        raise AuthError(f'operator key file {path}: needs an "operators" mapping of id: hex key')
    keys = {}
    for operator, hexkey in operators.items():
        try:
            key = bytes.fromhex(str(hexkey))
        except ValueError:
            raise AuthError(f'operator key file {path}: key of {operator!r} is not hex') from None
        if len(key) < MIN_KEY_BYTES:
            raise AuthError(f'operator key file {path}: key of {operator!r} has {len(key)} bytes, '
                            f'needs at least {MIN_KEY_BYTES}')
        keys[str(operator)] = key
    return keys


def write_key_file(path, operators: Mapping[str, str],
                   teams: Optional[Mapping[str, Sequence[str]]] = None) -> Path:
    """Write a new key file readable by its owner only (for tests, demos and key rotation)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    content: Dict[str, Any] = {'operators': dict(operators)}
    if teams:
        content['teams'] = {str(t): sorted(str(o) for o in ops) for t, ops in teams.items()}
    with os.fdopen(fd, 'w') as f:
        yaml.safe_dump(content, f)
    os.chmod(path, 0o600)
    return path


class UpdateVerifier:
    """Checks signature, replay and age; remembers each operator's last sequence number.

    state_path, if given, keeps the last sequence numbers across restarts, so an update
    captured before a restart cannot be replayed after it.
    """

    def __init__(self, keys: Mapping[str, bytes], max_age_s: float = 600.0,
                 max_skew_s: float = 60.0, state_path: Optional[os.PathLike] = None,
                 what: str = 'update'):
        self.what = what                # 'update' or 'sign-off': the reasons name it
        self.keys = dict(keys)
        self.max_age_s = float(max_age_s)
        self.max_skew_s = float(max_skew_s)
        self.state_path = Path(state_path) if state_path else None
        self.last_sequence: Dict[str, int] = {}
        self.lock = threading.Lock()
        if self.state_path and self.state_path.exists():
            try:
                self.last_sequence = {str(k): int(v) for k, v in
                                      json.loads(self.state_path.read_text()).items()}
            except (OSError, ValueError, AttributeError) as exc:
                raise AuthError(f'replay state {self.state_path} is unreadable: {exc}') from None

    def verify(self, fields: Mapping[str, Any], now: float) -> None:
        """Raise AuthError with the reason, or accept (and record the sequence number)."""
        operator = str(fields.get('operator_id', ''))
        signature = str(fields.get('signature', ''))
        if not operator:
            raise AuthError(f'unsigned {self.what}: no operator id')
        if not signature:
            raise AuthError(f'unsigned {self.what} from {operator!r}: no signature')
        key = self.keys.get(operator)
        if key is None:
            raise AuthError(f'unknown operator {operator!r}: no key for it')
        expected = sign(fields, key)
        if not hmac.compare_digest(expected, signature.lower()):
            raise AuthError(f'forged or corrupted {self.what} from {operator!r}: the signature '
                            'does not match its content')
        stamp = fields.get('header', {}).get('stamp', {})
        sent = float(stamp.get('sec', 0)) + float(stamp.get('nanosec', 0)) * 1e-9
        if not math.isfinite(sent) or now - sent > self.max_age_s:
            raise AuthError(f'stale {self.what} from {operator!r}: signed {now - sent:.0f} s ago '
                            f'(limit {self.max_age_s:.0f} s)')
        if sent - now > self.max_skew_s:
            raise AuthError(f'{self.what} from {operator!r} is stamped {sent - now:.0f} s '
                            'in the future')
        sequence = int(fields.get('sequence', 0))
        with self.lock:
            last = self.last_sequence.get(operator, 0)
            if sequence <= last:
                raise AuthError(f'replayed {self.what} from {operator!r}: sequence {sequence}, '
                                f'last accepted {last}')
            self.last_sequence[operator] = sequence
            self._save()

    def _save(self) -> None:
        if self.state_path is None:
            return
        tmp = self.state_path.with_suffix('.tmp')
        tmp.write_text(json.dumps(self.last_sequence))
        os.replace(tmp, self.state_path)


class ApprovalVerifier:
    """Checks a schedule approval's signature and sequence; remembers each approver's newest.

    An approval is latched state, read whenever a release node joins, so it has no age limit.
    It must be signed by a member of the approvers team, and its sequence number must be above
    that of the newest approval held for its approver. The held approval delivered again (the
    same sequence number and signature: a latched re-delivery) is recognised as such.

    `check` only judges; `record` makes an approval the newest held (the release book records
    one only once it has taken it). state_path, if given, keeps the newest approvals across
    restarts, so an approval recorded before a restart cannot be replayed after it.
    """

    def __init__(self, keys: Mapping[str, bytes], approvers: Set[str],
                 state_path: Optional[os.PathLike] = None):
        self.keys = dict(keys)
        self.approvers = set(approvers)
        self.state_path = Path(state_path) if state_path else None
        self.newest: Dict[str, Tuple[int, str]] = {}     # approver -> (sequence, signature)
        self.lock = threading.Lock()
        if self.state_path and self.state_path.exists():
            try:
                self.newest = {str(k): (int(v[0]), str(v[1])) for k, v in
                               json.loads(self.state_path.read_text()).items()}
            except (OSError, ValueError, TypeError, IndexError, AttributeError) as exc:
                raise AuthError(f'approval replay state {self.state_path} is unreadable: '
                                f'{exc}') from None

    def check(self, fields: Mapping[str, Any]) -> bool:
        """Raise AuthError with the reason; else True when it is the newest held, again."""
        approver = str(fields.get('approver_id', ''))
        signature = str(fields.get('signature', '')).lower()
        if not approver:
            raise AuthError('unsigned approval: no approver id')
        if not signature:
            raise AuthError(f'unsigned approval from {approver!r}: no signature (the approving '
                            'validator has no key: its parameters approver_keys, approver_id)')
        key = self.keys.get(approver)
        if key is None:
            raise AuthError(f'unknown approver {approver!r}: no key for it in the operator '
                            'key file')
        if approver not in self.approvers:
            raise AuthError(f'{approver!r} is not an approver: not in team {APPROVER_TEAM} of '
                            f'the operator key file (keygen --team {APPROVER_TEAM})')
        if not hmac.compare_digest(sign(fields, key), signature):
            raise AuthError(f'forged or corrupted approval from {approver!r}: the signature '
                            'does not match its content')
        sequence = int(fields.get('sequence', 0))
        with self.lock:
            held = self.newest.get(approver)
        if held is None:
            return False
        if (sequence, signature) == held:
            return True
        if sequence <= held[0]:
            raise AuthError(f'replayed or older approval from {approver!r}: sequence {sequence}, '
                            f'the newest held is {held[0]}')
        return False

    def record(self, fields: Mapping[str, Any]) -> None:
        """Make a checked approval the newest held of its approver."""
        with self.lock:
            self.newest[str(fields['approver_id'])] = (int(fields['sequence']),
                                                       str(fields['signature']).lower())
            if self.state_path is not None:
                tmp = self.state_path.with_suffix('.tmp')
                tmp.write_text(json.dumps(self.newest))
                os.replace(tmp, self.state_path)
