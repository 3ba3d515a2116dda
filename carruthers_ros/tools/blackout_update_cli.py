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
"""Sign a blackout update, submit it as a replan, and follow it to the approval decision.

    ros2 run carruthers_ros blackout_update --keys ~/.config/carruthers_ros/operator_keys.yaml \
        --operator flight-director --shift sk-20251126T1600 259200 --reason "maneuver moved"

The operator never writes a signature by hand: the tool signs the update with the
operator's key (the key file must be private, mode 0600), stamps it, and numbers it. By
default it sends the update as a goal of the scheduler's Replan action and prints the
planning status as it comes; Ctrl-C cancels the goal (and the cycle; the update stays
applied). `--apply-only` uses the ApplyBlackoutUpdate service instead and returns once
the update is judged. `--sign-only` prints the signed update as YAML, for `ros2 topic pub`,
`ros2 service call` or `ros2 action send_goal` (`--for`), and touches no DDS when
`--base-revision` is given.

Exit status: 0 approved (with --apply-only: accepted; --sign-only: printed); 1 the update was
rejected; 3 accepted, but its replan was not approved (rejected, failed or cancelled);
4 no answer in time (an accepted update stays applied, its replan goes on); 2 bad usage or keys.
"""

import argparse
import math
import sys
import time
from datetime import datetime, timezone

import rclpy
import yaml

from carruthers_interfaces.msg import Blackout
from builtin_interfaces.msg import Time

from carruthers_ros.interfaces.auth import AuthError, load_keys
from carruthers_ros.interfaces.msg_json import message_to_dict
from carruthers_ros.tools.operator_client import OperatorClient, make_update


def _time(text: str) -> Time:
    t = datetime.fromisoformat(text.replace('Z', '+00:00'))
    if t.tzinfo is None:
        t = t.replace(tzinfo=timezone.utc)
    return Time(sec=int(t.timestamp()), nanosec=0)


def main(argv=None) -> int:
    argv = rclpy.utilities.remove_ros_args(argv if argv is not None else sys.argv)[1:]
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--keys', help='operator key file (YAML, mode 0600)')
    parser.add_argument('--operator', required=True, help='operator id (names the key)')
    parser.add_argument('--shift', nargs=2, action='append', default=[],
                        metavar=('WINDOW_ID', 'SECONDS'), help='shift a window (repeatable)')
    parser.add_argument('--remove', action='append', default=[], metavar='WINDOW_ID')
    parser.add_argument('--add', nargs=4, action='append', default=[],
                        metavar=('WINDOW_ID', 'START_UTC', 'DURATION_S', 'REASON'))
    parser.add_argument('--reason', default='', help='why (recorded in the audit trail)')
    parser.add_argument('--base-revision', type=int, default=None,
                        help='revision the update is made against (default: the current one)')
    parser.add_argument('--unsigned', action='store_true',
                        help='send without a signature (only a demo configuration accepts it)')
    parser.add_argument('--apply-only', action='store_true',
                        help='only apply the update (the ApplyBlackoutUpdate service); do not '
                             'wait for the replan')
    parser.add_argument('--sign-only', action='store_true',
                        help='print the signed update as YAML and exit (see --for)')
    parser.add_argument('--for', dest='form', choices=('topic', 'service', 'action'),
                        default='topic', help="--sign-only: YAML for `ros2 topic pub` (the "
                        "message), `ros2 service call` or `ros2 action send_goal` ({update: ...})")
    parser.add_argument('--update-id', default=None, help='update id (default: generated)')
    parser.add_argument('--timeout', type=float, default=600.0,
                        help='seconds to wait for the approval decision (default 600)')
    parser.add_argument('--connect-timeout', type=float, default=60.0,
                        help='seconds to wait for the node set to answer: the latched '
                             'blackout set, the action server, the goal taken (default 60)')
    options = parser.parse_args(argv)
    key = None
    if not options.unsigned:
        if not options.keys:
            parser.error('--keys is required unless --unsigned')
        try:
            keys = load_keys(options.keys)
        except AuthError as exc:
            print(f'blackout_update: {exc}', file=sys.stderr)
            return EXIT_USAGE
        if options.operator not in keys:
            print(f'blackout_update: no key for operator {options.operator!r} in {options.keys}',
                  file=sys.stderr)
            return EXIT_USAGE
        key = keys[options.operator]
    try:
        shift = [(w, int(s)) for w, s in options.shift]
        add = [Blackout(id=w, start=_time(start), duration_s=int(d), reason=r)
               for w, start, d, r in options.add]
    except ValueError as exc:
        print(f'blackout_update: {exc}', file=sys.stderr)
        return EXIT_USAGE
    change = dict(base_revision=options.base_revision, add=add, remove=options.remove,
                  shift=shift, reason=options.reason, update_id=options.update_id)

    if options.sign_only and options.base_revision is not None:
        # No node, no DDS: an update signed on one machine, published from another.
        update = make_update(operator_id=options.operator, key=key, **dict(
            change, update_id=options.update_id or f'{options.operator}-{time.time_ns()}'))
        print(signed_yaml(update, options.form), end='')
        return EXIT_OK
    rclpy.init()
    client = None
    try:
        client = OperatorClient('blackout_update', operator_id=options.operator, key=key)
        wait = options.connect_timeout
        if change['base_revision'] is None:
            # A new process discovers the node set first: on a loaded machine that can take
            # tens of seconds, so this wait has its own (generous) bound.
            change['base_revision'] = client.current_blackouts(wait).revision
        update = client.make_update(**change)
        if options.sign_only:
            print(signed_yaml(update, options.form), end='')
            return EXIT_OK
        if options.apply_only:
            return _judged(client.apply_update(update, wait))
        return _replan(client, update, options.timeout, wait)
    except TimeoutError as exc:
        print(f'blackout_update: {exc}', file=sys.stderr)
        return EXIT_NO_ANSWER
    finally:
        if client is not None:
            client.close()
        rclpy.try_shutdown()


EXIT_OK, EXIT_REJECTED, EXIT_USAGE, EXIT_NOT_APPROVED, EXIT_NO_ANSWER = 0, 1, 2, 3, 4


def signed_yaml(update, form: str) -> str:
    """Return the update as YAML: the message itself (topic) or a request/goal holding it."""
    fields = message_to_dict(update)
    return yaml.safe_dump(fields if form == 'topic' else {'update': fields}, sort_keys=False)


def _judged(result) -> int:
    if result.accepted:
        print(f'accepted {result.update_id}: blackout revision {result.revision}')
        return EXIT_OK
    print(f'REJECTED {result.update_id}: {result.reason} (revision stays {result.revision})')
    return EXIT_REJECTED


def _replan(client: OperatorClient, update, timeout: float, connect_timeout: float) -> int:
    """Follow the Replan goal to its end; Ctrl-C cancels it."""
    def feedback(status):
        best = '' if math.isnan(status.best_cost) else f', best J {status.best_cost:.3f}'
        print(f'  cycle {status.planning_cycle_id} {status.phase} {100 * status.progress:.0f}%'
              f'{best}: {status.message}', flush=True)

    handle = client.send_replan(update, on_feedback=feedback, timeout=connect_timeout)
    try:
        end, result = client.replan_result(handle, timeout)
    except KeyboardInterrupt:
        agreed = client.cancel_replan(handle)
        end, result = client.replan_result(handle, 60.0)
        print('cancel ' + ('accepted' if agreed else 'refused'), file=sys.stderr)
    if not result.accepted:
        print(f'REJECTED {update.update_id}: {result.reason} (revision stays '
              f'{result.revision})')
        return EXIT_REJECTED
    if end == 'succeeded' and result.approved:
        print(f'approved {update.update_id}: blackout revision {result.revision}, schedule '
              f'{result.schedule_id}, J = {result.cost:.3f}, {result.n_blocks} blocks')
        return EXIT_OK
    print(f'NOT APPROVED {update.update_id} ({end}): blackout revision {result.revision} is in '
          f'force; {result.outcome}')
    return EXIT_NOT_APPROVED


if __name__ == '__main__':
    sys.exit(main())
