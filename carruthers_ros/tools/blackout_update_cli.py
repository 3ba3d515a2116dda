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
"""Sign and publish a blackout update, and print the constraint node's answer.

    ros2 run carruthers_ros blackout_update --keys ~/.config/carruthers_ros/operator_keys.yaml \
        --operator flight-director --shift sk-20251126T1600 259200 --reason "maneuver moved"

The operator never writes a signature by hand: the tool signs the update with the
operator's key (the key file must be private, mode 0600), stamps it, and numbers it.
"""

import argparse
import sys
from datetime import datetime, timezone

import rclpy

from carruthers_interfaces.msg import Blackout
from builtin_interfaces.msg import Time

from carruthers_ros.interfaces.auth import AuthError, load_keys
from carruthers_ros.tools.operator_client import OperatorClient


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
    parser.add_argument('--timeout', type=float, default=30.0)
    options = parser.parse_args(argv)
    key = None
    if not options.unsigned:
        if not options.keys:
            parser.error('--keys is required unless --unsigned')
        try:
            keys = load_keys(options.keys)
        except AuthError as exc:
            print(f'blackout_update: {exc}', file=sys.stderr)
            return 2
        if options.operator not in keys:
            print(f'blackout_update: no key for operator {options.operator!r} in {options.keys}',
                  file=sys.stderr)
            return 2
        key = keys[options.operator]
    try:
        shift = [(w, int(s)) for w, s in options.shift]
        add = [Blackout(id=w, start=_time(start), duration_s=int(d), reason=r)
               for w, start, d, r in options.add]
    except ValueError as exc:
        print(f'blackout_update: {exc}', file=sys.stderr)
        return 2

    rclpy.init()
    client = OperatorClient('blackout_update', operator_id=options.operator, key=key)
    try:
        result = client.send_update(base_revision=options.base_revision, add=add,
                                    remove=options.remove, shift=shift, reason=options.reason,
                                    wait=options.timeout)
    except TimeoutError as exc:
        print(f'blackout_update: {exc}', file=sys.stderr)
        return 1
    finally:
        client.close()
        rclpy.try_shutdown()
    if result.accepted:
        print(f'accepted {result.update_id}: blackout revision {result.revision}')
        return 0
    print(f'REJECTED {result.update_id}: {result.reason} (revision stays {result.revision})')
    return 1


if __name__ == '__main__':
    sys.exit(main())
