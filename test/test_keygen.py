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
"""keygen: the operator key file, written private, never overwritten without asking."""

import os
import stat

import pytest

from carruthers_ros.interfaces.auth import load_keys
from carruthers_ros.tools.operator_keygen import main

pytestmark = pytest.mark.unit


def test_keygen_writes_a_private_file_and_adds_operators(tmp_path, capsys):
    path = tmp_path / 'cfg' / 'operator_keys.yaml'
    assert main(['--operator', 'alice', '--keys', str(path)]) == 0
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o600
    assert main(['--operator', 'bob', '--keys', str(path)]) == 0
    keys = load_keys(path)
    assert set(keys) == {'alice', 'bob'} and keys['alice'] != keys['bob']
    out = capsys.readouterr().out
    assert f'operator_keys:={path}' in out and '--operator bob' in out


def test_keygen_keeps_an_existing_key_unless_replacing_is_confirmed(tmp_path, monkeypatch):
    path = tmp_path / 'operator_keys.yaml'
    assert main(['--operator', 'alice', '--keys', str(path)]) == 0
    first = load_keys(path)['alice']
    assert main(['--operator', 'alice', '--keys', str(path)]) == 1            # kept
    monkeypatch.setattr('sys.stdin.isatty', lambda: False)
    assert main(['--operator', 'alice', '--keys', str(path), '--replace']) == 1   # no terminal
    assert load_keys(path)['alice'] == first
    assert main(['--operator', 'alice', '--keys', str(path), '--replace', '--yes']) == 0
    assert load_keys(path)['alice'] != first


def test_keygen_refuses_a_readable_key_file_and_a_bad_operator_id(tmp_path, capsys):
    path = tmp_path / 'operator_keys.yaml'
    assert main(['--operator', 'alice', '--keys', str(path)]) == 0
    os.chmod(path, 0o644)
    assert main(['--operator', 'bob', '--keys', str(path)]) == 2
    assert main(['--operator', 'two words', '--keys', str(tmp_path / 'other.yaml')]) == 2
    assert 'keygen:' in capsys.readouterr().err
