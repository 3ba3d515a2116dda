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
"""Bad input to the operator's commands: a clear reason and the documented exit code.

No traceback, nothing signed or sent for a bad update, nothing lost or overwritten.
(`review` and `replay` of damaged recordings: test_bad_recordings.)
"""

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

pytest.importorskip('rclpy')

from builtin_interfaces.msg import Time  # noqa: E402
from carruthers_interfaces.msg import Blackout, BlackoutSet, ConstraintSet  # noqa: E402

from carruthers_ros.interfaces.auth import load_keys, sign, write_key_file  # noqa: E402
from carruthers_ros.model.blackouts import BlackoutUpdateError  # noqa: E402
from carruthers_ros.tools import blackout_update_cli, drl_cli, operator_keygen  # noqa: E402
from carruthers_ros.tools.operator_client import make_update  # noqa: E402

T0 = 1_762_732_800                # 2025-11-10T00:00:00Z, the default horizon's start
DAY = 86_400


@pytest.fixture
def keys(tmp_path):
    path = tmp_path / 'operator_keys.yaml'
    assert operator_keygen.main(['--operator', 'alice', '--keys', str(path)]) == 0
    return path


def _update(capsys, *argv):
    import rclpy
    code = blackout_update_cli.main(['blackout_update'] + [str(a) for a in argv])
    captured = capsys.readouterr()
    assert 'Traceback' not in captured.err
    return code, captured.out, captured.err, rclpy.ok()


@pytest.mark.unit
def test_a_negative_duration_is_a_bad_argument_not_a_rejection(keys, capsys):
    code, out, err, ros = _update(capsys, '--keys', keys, '--operator', 'alice',
                                  '--add', 'w', '2025-11-20T00:00:00Z', '-3600', 'x')
    assert code == blackout_update_cli.EXIT_USAGE == 2
    assert 'DURATION_S -3600 must be positive' in err and 'nothing signed or sent' in err
    assert out == '' and not ros                      # no DDS touched


@pytest.mark.unit
def test_an_out_of_range_duration_is_refused_before_signing(keys, capsys):
    code, out, err, ros = _update(capsys, '--keys', keys, '--operator', 'alice', '--sign-only',
                                  '--base-revision', '1',
                                  '--add', 'w', '2025-11-20T00:00:00Z', '99999999999', 'x')
    assert code == blackout_update_cli.EXIT_USAGE
    assert 'DURATION_S 99999999999 is out of range' in err and 'uint32' in err
    assert 'signature' not in out and not ros
    for bad, said in ((('--shift', 'w', '1.5'), 'not a whole number of seconds'),
                      (('--add', 'w', 'tomorrow', '3600', 'x'), 'not an ISO-8601 time'),
                      (('--add', 'w', '2040-01-01T00:00:00Z', '3600', 'x'), 'out of range'),
                      (('--shift', 'w', '60', '--remove', 'w'), 'named more than once'),
                      ((), 'nothing to change')):
        code, out, err, _ = _update(capsys, '--keys', keys, '--operator', 'alice',
                                    '--sign-only', '--base-revision', '1', *bad)
        assert code == 2 and said in err and out == '', (bad, err)


@pytest.mark.integration
def test_the_node_reports_a_cut_duration_as_out_of_range_not_forged(keys):
    """The uint32 duration keeps the low 32 bits of 99999999999 on the wire (1215752191 s):
    the signature, made over the whole value, no longer matches. The node checks the range
    first and says so."""
    import rclpy
    from rclpy.parameter import Parameter
    from rclpy.serialization import deserialize_message, serialize_message
    from carruthers_interfaces.msg import BlackoutUpdate
    from carruthers_ros.nodes.constraint_input_node import ConstraintInputNode
    key = load_keys(keys)['alice']
    big = make_update(operator_id='alice', key=key, base_revision=1, update_id='big',
                      add=[Blackout(id='w', start=Time(sec=T0 + DAY), duration_s=99999999999,
                                    reason='x')])
    wire = deserialize_message(serialize_message(big), BlackoutUpdate)
    assert wire.add[0].duration_s == 99999999999 % 2 ** 32
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = ConstraintInputNode(context=context, parameter_overrides=[
            Parameter('operator_keys', value=str(keys)),
            Parameter('start_utc', value='2025-11-10T00:00:00Z'),
            Parameter('end_utc', value='2025-11-14T00:00:00Z')])
        try:
            result = node.judge(wire)
            assert not result.accepted
            assert 'duration 1215752191 s is out of range' in result.reason, result.reason
            assert 'forged' not in result.reason
            # An update in range but signed over other content is still a forgery.
            fair = make_update(operator_id='alice', key=key, base_revision=1, update_id='fair',
                               add=[Blackout(id='w', start=Time(sec=T0 + DAY),
                                             duration_s=3600, reason='x')])
            fair.add[0].duration_s = 7200
            assert 'forged' in node.judge(fair).reason
            assert node.blackouts.revision == 1
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def _horizon(days: int = 4):
    return ConstraintSet(revision=1, horizon_start=Time(sec=T0),
                         horizon_end=Time(sec=T0 + days * DAY),
                         config_yaml=yaml.safe_dump({'step_s': 30, 'blackouts': {}}))


@pytest.mark.unit
def test_sign_only_signs_only_an_update_that_can_be_applied(keys, capsys):
    # Offline (no DDS): the planning grid of the scenario configuration.
    code, out, err, ros = _update(capsys, '--keys', keys, '--operator', 'alice',
                                  '--sign-only', '--base-revision', '1', '--shift', 'w', '45')
    assert code == blackout_update_cli.EXIT_REJECTED
    assert 'REJECTED before signing' in err and 'multiple of 30 s' in err
    assert out == '' and not ros
    code, out, err, _ = _update(capsys, '--keys', keys, '--operator', 'alice', '--sign-only',
                                '--base-revision', '1', '--shift', 'w', '3600')
    assert code == 0 and 'checked offline' in err
    signed = yaml.safe_load(out)
    assert signed['shift_by_s'] == [3600] and signed['signature']
    # With the node set's state: what the constraint node would reject is not signed.
    current = BlackoutSet(revision=3, windows=[
        Blackout(id='w', start=Time(sec=T0 + DAY), duration_s=3600, reason='comm')])

    def change(**kw):
        return make_update(operator_id='alice', key=None, base_revision=kw.pop('base', 3),
                           update_id='u', **kw)
    blackout_update_cli.check_update(change(shift=[('w', 3600)]), current, _horizon())
    for update, said in ((change(shift=[('v', 3600)]), 'unknown window'),
                         (change(base=2, shift=[('w', 3600)]), 'stale update'),
                         (change(shift=[('w', 3 * DAY)]), 'outside the horizon'),
                         (change(add=[Blackout(id='x', start=Time(sec=T0 + DAY + 1800),
                                               duration_s=3600, reason='r')]), 'overlap'),
                         (change(add=[Blackout(id='x', start=Time(sec=T0 + 2 * DAY),
                                               duration_s=10 * DAY, reason='r')]),
                          'out of range')):
        with pytest.raises(BlackoutUpdateError, match=said):
            blackout_update_cli.check_update(update, current, _horizon())


def _unwritable_dir(tmp_path: Path) -> Path:
    """A directory no file can be created in: read-only by mode, or (root) sysfs."""
    locked = tmp_path / 'locked'
    locked.mkdir()
    os.chmod(locked, 0o500)
    if not os.access(locked, os.W_OK):
        return locked
    os.chmod(locked, 0o700)
    if Path('/sys').is_dir():
        try:
            open('/sys/carruthers-probe', 'w').close()
        except OSError:
            return Path('/sys')
    pytest.skip('no directory here refuses a write (root without sysfs)')


@pytest.mark.unit
def test_keygen_into_a_read_only_directory_says_so_and_writes_nothing(tmp_path, capsys):
    directory = _unwritable_dir(tmp_path)
    path = directory / 'operator_keys.yaml'
    try:
        assert operator_keygen.main(['--operator', 'alice', '--keys', str(path)]) == 2
        err = capsys.readouterr().err
        assert f'cannot write the key file {path}' in err and 'nothing written' in err
        assert 'Traceback' not in err and not path.exists()
    finally:
        os.chmod(tmp_path / 'locked', 0o700)
    # A write that fails half way (here: the new file cannot be made beside the old one)
    # leaves the existing key file as it was.
    home = tmp_path / 'keys'
    path = home / 'operator_keys.yaml'
    write_key_file(path, {'alice': '11' * 32})
    before = path.read_bytes()
    (home / f'.{path.name}.{os.getpid()}.tmp').mkdir()
    assert operator_keygen.main(['--operator', 'bob', '--keys', str(path)]) == 2
    err = capsys.readouterr().err
    assert 'it is unchanged' in err and 'Traceback' not in err
    assert path.read_bytes() == before


@pytest.mark.unit
def test_drl_rollout_refuses_a_negative_episode_count(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        drl_cli.main(['rollout', '--model', str(tmp_path / 'model.zip'), '--episodes', '-3'])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert '--episodes: -3: expected a whole number >= 1' in err
    assert 'min()' not in err and not any(tmp_path.iterdir())


def _in_home(home: Path, module: str, *argv):
    env = dict(os.environ, HOME=str(home), PYTHONUNBUFFERED='1')
    return subprocess.run([sys.executable, '-m', module] + [str(a) for a in argv], env=env,
                          capture_output=True, text=True, timeout=120)


@pytest.mark.integration
@pytest.mark.slow
def test_the_operator_commands_take_keygens_key_file_by_default(tmp_path):
    home = tmp_path / 'home'
    home.mkdir()
    missing = _in_home(home, 'carruthers_ros.tools.blackout_update_cli', '--operator', 'alice',
                       '--sign-only', '--base-revision', '1', '--shift', 'w', '3600')
    assert missing.returncode == 2 and 'create it with keygen' in missing.stderr
    assert 'Traceback' not in missing.stderr
    made = _in_home(home, 'carruthers_ros.tools.operator_keygen', '--operator', 'alice',
                    '--team', 'mission_ops')
    assert made.returncode == 0, made.stderr
    default = home / '.config' / 'carruthers_ros' / 'operator_keys.yaml'
    key = load_keys(default)['alice']
    signed = _in_home(home, 'carruthers_ros.tools.blackout_update_cli', '--operator', 'alice',
                      '--sign-only', '--base-revision', '1', '--shift', 'w', '3600')
    assert signed.returncode == 0, signed.stderr
    fields = yaml.safe_load(signed.stdout)
    assert fields['signature'] == sign(fields, key)         # signed with keygen's key
    # signoff: the default key file is read (no key for bob: refused before any DDS).
    refused = _in_home(home, 'carruthers_ros.tools.signoff_cli', '--operator', 'bob',
                       '--team', 'mission_ops', '--timeout', '1')
    assert refused.returncode == 2, refused.stderr
    assert f"no key for operator 'bob' in {operator_keygen.DEFAULT_KEYS}" in refused.stderr


@pytest.mark.unit
def test_the_operators_consent_to_change_the_frozen_window_is_signed_with_the_update(keys,
                                                                                      capsys):
    """--change-frozen goes into the update, and the signature covers it: no one can add it."""
    from carruthers_ros.interfaces.auth import AuthError, UpdateVerifier
    args = ('--keys', keys, '--operator', 'alice', '--sign-only', '--base-revision', '1',
            '--shift', 'w', '3600')
    code, out, _, _ = _update(capsys, *args)
    assert code == 0 and yaml.safe_load(out)['change_frozen'] is False
    code, out, _, _ = _update(capsys, *args, '--change-frozen')
    signed = yaml.safe_load(out)
    assert code == 0 and signed['change_frozen'] is True
    stamp = signed['header']['stamp']['sec']
    UpdateVerifier(load_keys(keys)).verify(signed, now=stamp)
    signed['change_frozen'] = False
    signed['sequence'] += 1
    with pytest.raises(AuthError, match='forged'):
        UpdateVerifier(load_keys(keys)).verify(signed, now=stamp)
    forged = make_update(operator_id='alice', key=load_keys(keys)['alice'], base_revision=1,
                         update_id='u', shift=[('w', 3600)])
    forged.change_frozen = True
    from carruthers_ros.interfaces.msg_json import message_to_dict
    with pytest.raises(AuthError, match='forged'):
        UpdateVerifier(load_keys(keys)).verify(message_to_dict(forged), now=time.time())
