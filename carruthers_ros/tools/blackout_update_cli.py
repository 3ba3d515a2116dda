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
operator's key (the key file must be private, mode 0600; default keygen's,
~/.config/carruthers_ros/operator_keys.yaml), stamps it, and numbers it. It signs only an
update that can be applied: the arguments are checked first (whole seconds, a positive
duration, times the message fields can hold), then the update against the blackout set in
force and the horizon and planning grid of the constraint set, as the constraint node will
check it. With `--sign-only --base-revision` (no DDS) the check is of what is known offline:
the arguments and the scenario configuration's planning grid. By
default it sends the update as a goal of the scheduler's Replan action and prints the
planning status as it comes (with each block changed inside the frozen window and any planner
fallback named in the result); `--change-frozen` gives the operator's consent to move or
add blocks inside the frozen window. Ctrl-C cancels the goal (and the cycle; the update stays
applied). `--apply-only` uses the ApplyBlackoutUpdate service instead and returns once
the update is judged. `--sign-only` prints the signed update as YAML, for `ros2 topic pub`,
`ros2 service call` or `ros2 action send_goal` (`--for`), and touches no DDS when
`--base-revision` is given.

Exit status: 0 approved (with --apply-only: accepted; --sign-only: printed); 1 the update was
rejected (by the constraint node, or before signing by the same check: then nothing is signed
or sent); 3 accepted, but its replan was not approved (rejected, failed or cancelled);
4 no answer in time (an accepted update stays applied, its replan goes on); 2 bad usage, a bad
argument or keys.
"""

import argparse
import math
import sys
import time
from datetime import datetime, timezone

import rclpy
import yaml

from carruthers_interfaces.msg import Blackout, ConstraintSet
from builtin_interfaces.msg import Time

from carruthers_ros.interfaces.auth import AuthError, load_keys
from carruthers_ros.interfaces.msg_json import message_to_dict
from carruthers_ros.interfaces.qos import LATCHED
from carruthers_ros.interfaces.topics import CONSTRAINT_SET
from carruthers_ros.model.blackouts import (BlackoutChange, BlackoutRules, BlackoutSet,
                                            BlackoutUpdateError, apply_change, check_ranges)
from carruthers_ros.model.scenario import ScenarioError, load_config
from carruthers_ros.model.schedule import Blackout as ModelBlackout
from carruthers_ros.tools.operator_client import OperatorClient, make_update
from carruthers_ros.tools.operator_keygen import DEFAULT_KEYS

# What the message fields can hold (a value outside is cut to its low bits on the wire).
DURATION_MAX_S = 2 ** 32 - 1            # Blackout.duration_s: uint32
SHIFT_MAX_S = 2 ** 63 - 1               # BlackoutUpdate.shift_by_s: int64
TIME_MAX_S = 2 ** 31 - 1                # builtin_interfaces/Time.sec: int32


class BadArgument(ValueError):
    """A command-line value the update cannot carry; the message says which and why."""


def _time(text: str) -> Time:
    try:
        t = datetime.fromisoformat(text.replace('Z', '+00:00'))
    except ValueError:
        raise BadArgument(f'START_UTC {text!r} is not an ISO-8601 time '
                          '(e.g. 2025-11-20T00:00:00Z)') from None
    if t.tzinfo is None:
        t = t.replace(tzinfo=timezone.utc)
    if t.microsecond:
        raise BadArgument(f'START_UTC {text!r}: give whole seconds')
    sec = int(t.timestamp())
    if not 0 <= sec <= TIME_MAX_S:
        raise BadArgument(f'START_UTC {text!r} is out of range (1970-01-01 to 2038-01-19 UTC: '
                          'the message time holds int32 seconds)')
    return Time(sec=sec, nanosec=0)


def _seconds(text: str, what: str) -> int:
    try:
        return int(text, 10)
    except ValueError:
        raise BadArgument(f'{what} {text!r} is not a whole number of seconds') from None


def parse_change(shift, remove, add):
    """Return the arguments as (shift pairs, window ids to remove, Blackout messages).

    BadArgument says what cannot be sent: a value the message cannot hold, an empty id, a
    window named twice, nothing to change.
    """
    pairs = []
    for window_id, text in shift:
        by = _seconds(text, f'--shift {window_id}: SECONDS')
        if abs(by) > SHIFT_MAX_S:
            raise BadArgument(f'--shift {window_id}: {by} s is out of range (the message holds '
                              f'int64 seconds)')
        pairs.append((window_id, by))
    windows = []
    for window_id, start, text, reason in add:
        duration = _seconds(text, f'--add {window_id}: DURATION_S')
        if duration <= 0:
            raise BadArgument(f'--add {window_id}: DURATION_S {duration} must be positive '
                              '(a window lasts at least one second)')
        if duration > DURATION_MAX_S:
            raise BadArgument(f'--add {window_id}: DURATION_S {duration} is out of range (at '
                              f'most {DURATION_MAX_S} s: the message holds uint32 seconds)')
        windows.append(Blackout(id=window_id, start=_time(start), duration_s=duration,
                                reason=reason))
    named = [w for w, _ in pairs] + list(remove) + [w.id for w in windows]
    if any(not w.strip() for w in named):
        raise BadArgument('a window id is empty')
    twice = sorted({w for w in named if named.count(w) > 1})
    if twice:
        raise BadArgument(f'window {", ".join(twice)} is named more than once (shift, remove '
                          'and add each name a window once)')
    if not named:
        raise BadArgument('nothing to change: give --shift, --remove or --add')
    return pairs, list(remove), windows


def _model_change(update, t0: int) -> BlackoutChange:
    add = tuple(ModelBlackout(int(w.start.sec) - t0, int(w.duration_s), w.reason, w.id)
                for w in update.add)
    return BlackoutChange(base_revision=int(update.base_revision), add=add,
                          remove=tuple(update.remove),
                          shift=tuple(zip(update.shift_ids, (int(s) for s in update.shift_by_s))),
                          reason=update.reason, operator_id=update.operator_id)


def _rules(config, horizon: int) -> BlackoutRules:
    blackouts = config.get('blackouts') if isinstance(config.get('blackouts'), dict) else {}
    return BlackoutRules(horizon=horizon, step=int(config.get('step_s', 30)),
                         allow_overlap=bool(blackouts.get('allow_overlap', False)))


def check_update(update, blackouts, constraints) -> None:
    """Raise BlackoutUpdateError where the constraint node would reject the update.

    The same rules: against the blackout set in force (its revision and windows) and the
    constraint set's horizon, planning grid and overlap rule. Everything but the signature.
    """
    t0 = int(constraints.horizon_start.sec)
    horizon = int(constraints.horizon_end.sec) - t0
    try:
        config = yaml.safe_load(constraints.config_yaml) or {}
    except yaml.YAMLError:
        config = {}
    rules = _rules(config if isinstance(config, dict) else {}, horizon)
    current = BlackoutSet(int(blackouts.revision), tuple(
        ModelBlackout(int(w.start.sec) - t0, int(w.duration_s), w.reason, w.id)
        for w in blackouts.windows), blackouts.reason)
    change = _model_change(update, t0)
    check_ranges(change, rules)
    apply_change(current, change, rules)


def check_offline(update) -> int:
    """Check what is known without the node set: the scenario configuration's grid.

    Returns the grid step. Raises BlackoutUpdateError.
    """
    try:
        step = _rules(load_config(), 1).step
    except ScenarioError:
        step = 30
    for w in update.add:
        if w.start.sec % step or w.duration_s % step:
            raise BlackoutUpdateError(
                f'window {w.id}: start and duration must be multiples of {step} s (the '
                f'planning grid), got duration {w.duration_s} s')
    for window_id, by in zip(update.shift_ids, update.shift_by_s):
        if by % step:
            raise BlackoutUpdateError(
                f'shift of {window_id!r} by {by} s is not a multiple of {step} s')
    return step


def main(argv=None) -> int:
    argv = rclpy.utilities.remove_ros_args(argv if argv is not None else sys.argv)[1:]
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--keys', default=DEFAULT_KEYS,
                        help=f'operator key file (YAML, mode 0600; default {DEFAULT_KEYS}, '
                        "where keygen writes it)")
    parser.add_argument('--operator', required=True, help='operator id (names the key)')
    parser.add_argument('--shift', nargs=2, action='append', default=[],
                        metavar=('WINDOW_ID', 'SECONDS'), help='shift a window (repeatable)')
    parser.add_argument('--remove', action='append', default=[], metavar='WINDOW_ID')
    parser.add_argument('--add', nargs=4, action='append', default=[],
                        metavar=('WINDOW_ID', 'START_UTC', 'DURATION_S', 'REASON'))
    parser.add_argument('--reason', default='', help='why (recorded in the audit trail)')
    parser.add_argument('--change-frozen', action='store_true',
                        help='consent that the replan may move or add blocks inside the frozen '
                             '(uplinked) window, which then needs a new uplink; without it a '
                             'replan only removes there what the new blackouts rule out')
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
    try:
        shift, remove, add = parse_change(options.shift, options.remove, options.add)
        if options.base_revision is not None and options.base_revision < 0:
            raise BadArgument(f'--base-revision {options.base_revision}: revisions start at 1')
        if not (options.timeout >= 0 and options.connect_timeout >= 0):
            raise BadArgument('--timeout and --connect-timeout are seconds, >= 0')
    except BadArgument as exc:
        print(f'blackout_update: {exc}; nothing signed or sent', file=sys.stderr)
        return EXIT_USAGE
    key = None
    if not options.unsigned:
        try:
            keys = load_keys(options.keys)
        except AuthError as exc:
            default = ' (the default: give --keys, or create it with keygen)' \
                if options.keys == DEFAULT_KEYS else ''
            print(f'blackout_update: {exc}{default}', file=sys.stderr)
            return EXIT_USAGE
        if options.operator not in keys:
            print(f'blackout_update: no key for operator {options.operator!r} in {options.keys}',
                  file=sys.stderr)
            return EXIT_USAGE
        key = keys[options.operator]
    change = dict(base_revision=options.base_revision, add=add, remove=remove,
                  shift=shift, reason=options.reason, update_id=options.update_id,
                  change_frozen=options.change_frozen)

    if options.sign_only and options.base_revision is not None:
        # No node, no DDS: an update signed on one machine, published from another.
        unsigned = make_update(operator_id=options.operator, key=None, **dict(
            change, update_id=options.update_id or f'{options.operator}-{time.time_ns()}'))
        try:
            step = check_offline(unsigned)
        except BlackoutUpdateError as exc:
            print(f'blackout_update: REJECTED before signing: {exc}; nothing signed',
                  file=sys.stderr)
            return EXIT_REJECTED
        print(f'blackout_update: checked offline (the arguments and the {step} s planning '
              f'grid); the constraint node checks it against revision {options.base_revision} '
              'when it arrives', file=sys.stderr)
        update = make_update(operator_id=options.operator, key=key, **dict(
            change, update_id=unsigned.update_id))
        print(signed_yaml(update, options.form), end='')
        return EXIT_OK
    rclpy.init()
    client = None
    try:
        client = OperatorClient('blackout_update', operator_id=options.operator, key=key)
        constraints = []
        client.node.create_subscription(ConstraintSet, CONSTRAINT_SET, constraints.append,
                                        LATCHED)
        wait = options.connect_timeout
        # A new process discovers the node set first: on a loaded machine that can take
        # tens of seconds, so this wait has its own (generous) bound.
        blackouts = client.current_blackouts(wait)
        if change['base_revision'] is None:
            change['base_revision'] = blackouts.revision
        client.wait(lambda: constraints, wait, f'the constraint set ({CONSTRAINT_SET})')
        unsigned = client.make_update(sign=False, **change)
        change['update_id'] = unsigned.update_id
        try:
            check_update(unsigned, blackouts, constraints[-1])
        except BlackoutUpdateError as exc:
            print(f'REJECTED before signing: {exc} (revision stays {blackouts.revision}); '
                  'nothing signed or sent')
            return EXIT_REJECTED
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
    # What the replan changed inside the frozen window, and any planner fallback: an operator
    # must see these before the plan goes up, whatever the verdict.
    for change in result.frozen_changes:
        print(f'  frozen window: {change}')
    if result.fallback:
        print(f'  fallback: {result.fallback}')
    if end == 'succeeded' and result.approved:
        print(f'approved {update.update_id}: blackout revision {result.revision}, schedule '
              f'{result.schedule_id}, J = {result.cost:.3f}, {result.n_blocks} blocks')
        return EXIT_OK
    print(f'NOT APPROVED {update.update_id} ({end}): blackout revision {result.revision} is in '
          f'force; {result.outcome}')
    return EXIT_NOT_APPROVED


if __name__ == '__main__':
    sys.exit(main())
