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
"""Add an operator's signing key to the operator key file (created with mode 0600).

    ros2 run carruthers_ros keygen --operator alice [--team mission_ops] [--keys FILE]

The file holds every operator's HMAC key (docs/hardening.md). An operator that already has a
key keeps it unless `--replace` is given and confirmed (at a terminal: typed "yes"; in a script:
`--yes`). `--team` also enters the operator in a sign-off team (mission_ops or science_ops:
a release for uplink needs one sign-off of each) or in `approvers`: the key is then the approving
validator's (`--operator mission_ops_validator --team approvers`), and the release node trusts
only schedules it signed. Prints what to set on the nodes and on the operator's commands.
The file is replaced whole or not at all: a key file that cannot be written (a read-only
directory, a full disk) is left as it was, with the reason.
Exit codes: 0 written, 1 refused (a key exists and was not replaced), 2 bad input, or the key
file cannot be read or written.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from carruthers_ros.interfaces.auth import (APPROVER_TEAM, AuthError, load_key_file, new_key,
                                            write_key_file)
from carruthers_ros.interfaces.release import REQUIRED_TEAMS

DEFAULT_KEYS = '~/.config/carruthers_ros/operator_keys.yaml'


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--operator', required=True, help='operator id (names the key)')
    parser.add_argument('--keys', default=DEFAULT_KEYS, help=f'key file (default {DEFAULT_KEYS})')
    parser.add_argument('--replace', action='store_true',
                        help="replace the operator's existing key (asks first)")
    parser.add_argument('--team', choices=REQUIRED_TEAMS + (APPROVER_TEAM,), default=None,
                        help='enter the operator in this sign-off team, or in the approving '
                        f'validators\' team ({APPROVER_TEAM})')
    parser.add_argument('--yes', action='store_true', help='do not ask (scripts)')
    options = parser.parse_args(argv)
    operator = options.operator.strip()
    if not operator or any(c.isspace() for c in operator):
        print(f'keygen: operator id {options.operator!r} must be one word', file=sys.stderr)
        return 2
    path = Path(options.keys).expanduser()
    keys, teams = {}, {}
    if _exists(path):
        try:
            found, teams = load_key_file(path)
            keys = {k: v.hex() for k, v in found.items()}
        except AuthError as exc:
            print(f'keygen: {exc}', file=sys.stderr)
            return 2
    if operator in keys and options.team and not options.replace:
        # A team for an operator that has a key: the key stays, the team is added.
        teams.setdefault(options.team, set()).add(operator)
        if not _write(path, keys, teams):
            return 2
        print(f'{operator!r} keeps its key in {path} and signs for {options.team}')
        _print_team(path, operator, options.team)
        return 0
    if operator in keys:
        if not options.replace:
            print(f'keygen: {operator!r} already has a key in {path}; kept (give --replace to '
                  'rotate it)', file=sys.stderr)
            return 1
        if not options.yes and not _confirm(f"replace {operator!r}'s key in {path}? "
                                            'Updates signed with the old key will be refused. '
                                            'Type yes: '):
            print('keygen: not replaced', file=sys.stderr)
            return 1
    keys[operator] = new_key()
    if options.team:
        teams.setdefault(options.team, set()).add(operator)
    if not _write(path, keys, teams):
        return 2
    print(f'wrote a key for {operator!r} to {path} (mode 0600, {len(keys)} operator(s))')
    if options.team != APPROVER_TEAM:
        print('on the constraint node:  -p constraint_input_node:operator_keys:=' + str(path))
        print(f'on the operator command: blackout_update --keys {path} --operator {operator} ...')
    _print_team(path, operator, options.team)
    print('copy the file to the operator over a private channel; never commit it')
    return 0


def _write(path: Path, keys, teams) -> bool:
    """Replace the key file whole (a new file beside it, renamed over it); say why not."""
    tmp = path.with_name(f'.{path.name}.{os.getpid()}.tmp')
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_key_file(tmp, keys, teams)
        os.replace(tmp, path)
    except OSError as exc:
        try:
            tmp.unlink()
        except OSError:
            pass
        print(f'keygen: cannot write the key file {path} ({exc.strerror or exc} in '
              f'{path.parent}); ' + ('it is unchanged' if _exists(path) else 'nothing written'),
              file=sys.stderr)
        return False
    return True


def _exists(path: Path) -> bool:
    try:
        return path.exists()
    except OSError:                     # a directory on the way that cannot be searched
        return False


def _print_team(path: Path, operator: str, team) -> None:
    """Say where the key is used for its team."""
    if team == APPROVER_TEAM:
        print(f'approves schedules: on the approving validator -p '
              f'mission_ops_validator:approver_keys:={path} -p '
              f'mission_ops_validator:approver_id:={operator}; the release node trusts its '
              f'approvals with -p release_node:operator_keys:={path}')
    elif team:
        print(f'signs releases for {team}: on the release node -p '
              f'release_node:operator_keys:={path}; the sign command: signoff --keys {path} '
              f'--operator {operator} --team {team}')


def _confirm(question: str) -> bool:
    if not sys.stdin.isatty():
        print('keygen: not at a terminal: give --yes to replace without asking',
              file=sys.stderr)
        return False
    return input(question).strip().lower() == 'yes'


if __name__ == '__main__':
    sys.exit(main())
