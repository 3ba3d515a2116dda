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
r"""Sign the approved schedule for release to the spacecraft, after showing what it is.

    ros2 run carruthers_ros signoff --keys ~/.config/carruthers_ros/operator_keys.yaml \
        --operator flight-director --team mission_ops

--keys defaults to keygen's key file, ~/.config/carruthers_ros/operator_keys.yaml.

Shows the approved schedule as the release authority has it (id, content hash, J, blocks,
what it changed against the plan before it, who approved it, whose signature the release
authority verified, the blackout and constraint revisions it was approved for and those in
force, whether it is stale, who has signed), then asks before it signs
(type yes; `--yes` in scripts). The sign-off names the schedule and its content hash and is
signed with the operator's key, as blackout updates are. `--schedule-id` and `--content-sha256`
sign a plan reviewed elsewhere (`review`): the release authority refuses them unless they
are the approved schedule's.

Exit status: 0 accepted (the output says whether the schedule is now released), 1 refused
(with the reason) or not confirmed, 2 bad usage or keys, 4 no answer in time.
"""

import argparse
from datetime import datetime, timezone
import math
import sys
import time

import rclpy
from rclpy.node import Node

from carruthers_interfaces.msg import ReleaseStatus, SignOff
from carruthers_interfaces.srv import SignSchedule

from carruthers_ros.interfaces.auth import AuthError, load_keys, sign
from carruthers_ros.interfaces.msg_json import message_to_dict
from carruthers_ros.interfaces.qos import LATCHED
from carruthers_ros.interfaces.topics import RELEASE_STATUS, SIGN_SCHEDULE
from carruthers_ros.tools.operator_keygen import DEFAULT_KEYS

EXIT_OK, EXIT_REFUSED, EXIT_USAGE, EXIT_NO_ANSWER = 0, 1, 2, 4


def describe(status: ReleaseStatus) -> str:
    """Describe what the operator is asked to sign, in lines."""
    if not status.schedule_id:
        return (status.message if status.message.startswith('no approved schedule')
                else f'no approved schedule yet ({status.message})')
    cost = 'n/a' if math.isnan(status.cost) else f'{status.cost:.3f}'
    signed = ', '.join(f'{t} by {o}' for t, o in zip(status.signed_teams,
                                                     status.signed_operators)) or 'nobody yet'
    # The teams a release still waits for: one sign-off of each required team.
    missing = [t for t in status.required_teams if t not in set(status.signed_teams)]
    approved_at = datetime.fromtimestamp(status.approved_at.sec, timezone.utc)
    lines = [
        f'approved schedule {status.schedule_id} ({status.method}): J = {cost}, '
        f'{status.n_blocks} activity blocks',
        f'  content sha256 {status.content_sha256}',
        f'  approved by {status.approver_id} (signature verified by the release node; '
        f'sequence {status.approval_sequence}, {approved_at:%Y-%m-%dT%H:%M:%SZ})',
        f'  approved for blackout revision {status.blackout_revision}, constraint revision '
        f'{status.constraint_revision} ({status.constraint_sha256[:12]}); in force: blackout '
        f'revision {status.blackout_revision_in_force or "?"}, constraint revision '
        f'{status.constraint_revision_in_force or "?"}'
        + (' -- STALE: sign-offs are refused' if status.stale else ''),
        f'  changes: {status.plan_changes or "none reported (a first plan)"}',
        f'  signed: {signed}; '
        + (f'still needs {", ".join(missing)}' if missing else 'every team has signed'),
        f'  {status.message}']
    return '\n'.join(lines)


def make_signoff(operator: str, team: str, key: bytes, schedule_id: str,
                 content_sha256: str) -> SignOff:
    """Make a SignOff stamped now, numbered, and signed with the operator's key."""
    msg = SignOff(operator_id=operator, team=team, schedule_id=schedule_id,
                  content_sha256=content_sha256)
    now = time.time_ns()
    msg.header.stamp.sec, msg.header.stamp.nanosec = now // 10**9, now % 10**9
    msg.sequence = now // 1000                 # strictly increasing across runs
    msg.signature = sign(message_to_dict(msg), key)
    return msg


def main(argv=None) -> int:
    argv = rclpy.utilities.remove_ros_args(argv if argv is not None else sys.argv)[1:]
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--keys', default=DEFAULT_KEYS,
                        help=f'operator key file (YAML, mode 0600; default {DEFAULT_KEYS}, '
                        'where keygen writes it)')
    parser.add_argument('--operator', required=True, help='operator id (names the key)')
    parser.add_argument('--team', required=True, help='the team signed for (mission_ops, '
                        'science_ops)')
    parser.add_argument('--schedule-id', default='', help='sign this schedule id (default: '
                        'the approved one shown)')
    parser.add_argument('--content-sha256', default='', help='sign this content hash '
                        '(default: the approved schedule\'s)')
    parser.add_argument('--yes', action='store_true', help='sign without asking (scripts)')
    parser.add_argument('--timeout', type=float, default=30.0)
    options = parser.parse_args(argv)
    try:
        key = load_keys(options.keys).get(options.operator)
    except AuthError as exc:
        default = ' (the default: give --keys, or create it with keygen)' \
            if options.keys == DEFAULT_KEYS else ''
        print(f'signoff: {exc}{default}', file=sys.stderr)
        return EXIT_USAGE
    if key is None:
        print(f'signoff: no key for operator {options.operator!r} in {options.keys}',
              file=sys.stderr)
        return EXIT_USAGE
    rclpy.init()
    node = Node(f'signoff_{int(time.time() * 1000) % 100000}')
    try:
        return _sign(node, options, key)
    except TimeoutError as exc:
        print(f'signoff: {exc}', file=sys.stderr)
        return EXIT_NO_ANSWER
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def _spin_until(node, done, timeout: float, what: str):
    deadline = time.monotonic() + timeout
    while not done():
        if time.monotonic() > deadline:
            raise TimeoutError(f'timed out after {timeout:.0f} s waiting for {what}')
        rclpy.spin_once(node, timeout_sec=0.1)


def _sign(node, options, key: bytes) -> int:
    seen = []
    node.create_subscription(ReleaseStatus, RELEASE_STATUS, seen.append, LATCHED)
    client = node.create_client(SignSchedule, SIGN_SCHEDULE)
    _spin_until(node, lambda: seen, options.timeout,
                f'the release status ({RELEASE_STATUS}: is the release node running?)')
    status = seen[-1]
    print(describe(status), flush=True)
    schedule_id = options.schedule_id or status.schedule_id
    content = options.content_sha256 or status.content_sha256
    if not schedule_id:
        print('signoff: nothing to sign', file=sys.stderr)
        return EXIT_REFUSED
    if not options.yes:
        if not sys.stdin.isatty():
            print('signoff: not at a terminal: give --yes to sign without asking',
                  file=sys.stderr)
            return EXIT_REFUSED
        answer = input(f'sign {schedule_id} (content {content[:16]}...) for {options.team} '
                       f'as {options.operator}? Type yes: ')
        if answer.strip().lower() != 'yes':
            print('signoff: not signed', file=sys.stderr)
            return EXIT_REFUSED
    if not client.wait_for_service(timeout_sec=options.timeout):
        raise TimeoutError(f'no release node answers {SIGN_SCHEDULE}')
    future = client.call_async(SignSchedule.Request(signoff=make_signoff(
        options.operator, options.team, key, schedule_id, content)))
    _spin_until(node, future.done, options.timeout, 'the release node\'s answer')
    answer = future.result()
    if not answer.accepted:
        print(f'REFUSED: {answer.reason}')
        return EXIT_REFUSED
    print(f'accepted: {answer.reason}' + (' -- RELEASED for uplink' if answer.status.released
                                           else ''))
    return EXIT_OK


if __name__ == '__main__':
    sys.exit(main())
