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
"""HMAC authentication of blackout updates, without DDS."""

import json
import os

import pytest
from hypothesis import given, settings, strategies as st

from carruthers_ros.interfaces.auth import (AuthError, UpdateVerifier, canonical_content,
                                            load_keys, load_operator_keys, new_key, sign,
                                            write_key_file)

pytestmark = pytest.mark.unit

KEY = bytes.fromhex(new_key())


def update(**over):
    fields = {'header': {'stamp': {'sec': 1000, 'nanosec': 0}, 'frame_id': ''},
              'update_id': 'u1', 'base_revision': 3, 'add': [], 'remove': ['comm-1'],
              'shift_ids': [], 'shift_by_s': [], 'operator_id': 'fd', 'reason': 'test',
              'sequence': 1}
    fields.update(over)
    fields['signature'] = sign(fields, KEY)
    return fields


def verifier(**kw):
    return UpdateVerifier({'fd': KEY}, **kw)


def test_a_signed_update_is_accepted_once():
    v = verifier()
    v.verify(update(), now=1001)
    with pytest.raises(AuthError, match='replayed'):
        v.verify(update(), now=1002)
    v.verify(update(sequence=2), now=1002)


@pytest.mark.parametrize('tamper, reason', [
    (lambda f: f.update(signature=''), 'unsigned'),
    (lambda f: f.update(operator_id=''), 'no operator id'),
    (lambda f: f.update(operator_id='mallory'), 'unknown operator'),
    (lambda f: f.update(remove=['maneuver-hoi']), 'forged'),
    (lambda f: f.update(signature='0' * 64), 'forged'),
])
def test_tampered_updates_are_rejected(tamper, reason):
    fields = update()
    tamper(fields)
    with pytest.raises(AuthError, match=reason):
        verifier().verify(fields, now=1001)


def test_stale_and_future_updates_are_rejected():
    with pytest.raises(AuthError, match='stale'):
        verifier(max_age_s=600).verify(update(), now=1000 + 601)
    with pytest.raises(AuthError, match='future'):
        verifier(max_skew_s=60).verify(update(), now=1000 - 61)


def test_replay_state_survives_a_restart(tmp_path):
    state = tmp_path / 'replay.json'
    verifier(state_path=state).verify(update(sequence=7), now=1001)
    with pytest.raises(AuthError, match='replayed'):
        verifier(state_path=state).verify(update(sequence=7), now=1001)
    assert json.loads(state.read_text()) == {'fd': 7}


def test_key_file_must_be_private(tmp_path):
    path = write_key_file(tmp_path / 'keys.yaml', {'fd': new_key()})
    assert load_keys(path)['fd']
    os.chmod(path, 0o644)
    with pytest.raises(AuthError, match='chmod 600'):
        load_keys(path)


def test_an_approvers_key_cannot_sign_an_operators_request(tmp_path):
    """The approving validator's key is in the file for the release node, not for updates."""
    path = write_key_file(tmp_path / 'keys.yaml', {'fd': new_key(), 'validator': new_key()},
                          {'approvers': ['validator'], 'mission_ops': ['fd']})
    assert set(load_keys(path)) == {'fd', 'validator'}
    assert set(load_operator_keys(path)) == {'fd'}


@pytest.mark.parametrize('content, reason', [
    ('operators: {fd: nothex}', 'not hex'),
    ('operators: {fd: abcd}', 'at least 32'),
    ('[1, 2]', 'needs an "operators" mapping'),
])
def test_bad_key_files_say_why(tmp_path, content, reason):
    path = tmp_path / 'keys.yaml'
    path.write_text(content)
    os.chmod(path, 0o600)
    with pytest.raises(AuthError, match=reason):
        load_keys(path)


@pytest.mark.slow
@settings(max_examples=200, deadline=None)
@given(st.dictionaries(st.sampled_from(['update_id', 'reason', 'operator_id', 'remove']),
                       st.one_of(st.text(max_size=20), st.lists(st.text(max_size=8), max_size=3)),
                       min_size=1))
def test_any_change_to_signed_content_breaks_the_signature(change):
    fields = update()
    changed = dict(fields, **change)
    if canonical_content(changed) == canonical_content(fields):
        return
    v = UpdateVerifier({'fd': KEY, **({changed['operator_id']: KEY}
                                      if isinstance(changed.get('operator_id'), str)
                                      and changed['operator_id'] else {})})
    with pytest.raises(AuthError):
        v.verify(changed, now=1001)
