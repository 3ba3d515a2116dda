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
"""The README's main job: the full planning cycle on the embedded default scenario.

Starts the node set (constraint inputs, scheduler, mission- and science-operations
validators) as its own process, waits for the first approved schedule, then runs
the paper's operational-readiness test: a maneuver blackout shifted by three days,
sent as a goal of the replan action, and a replanned schedule, validated and approved,
that honours it. Prints what changed and writes both plans (JSON and a timeline
picture) under out/. The approving validator signs its approvals with a demo key of its
own; two demo operators, one of each team, then sign the replanned schedule and it is
released for uplink (out/uplink/); the review of the replan
(listing, overlay picture, diff, HTML) goes under out/ too.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from carruthers_ros.audit.plots import schedule_timeline
from carruthers_ros.interfaces.auth import APPROVER_TEAM, new_key, write_key_file
from carruthers_ros.interfaces.content_hash import schedule_content_hash
from carruthers_ros.interfaces.convert import blackout_set_from_msg, iso_utc, placements_from_msg
from carruthers_ros.interfaces.msg_json import message_to_dict
from carruthers_ros.model.paths import find_data_file

DAY = 86400


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--out', default='out', help='output directory')
    parser.add_argument('--params-file', default='',
                        help='node parameters (default: config/nodes.yaml)')
    parser.add_argument('--timeout', type=float, default=900, help='seconds per planning cycle')
    options = parser.parse_args(argv)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

    import rclpy
    from carruthers_interfaces.msg import Schedule
    # lazy: loads rclpy, which this module does not load at import
    from carruthers_ros.tools.operator_client import OperatorClient, block_changes

    out = Path(options.out)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    # The mission configuration authenticates blackout updates: this run's operator gets a
    # fresh key in a private file outside the repository.
    import tempfile
    secrets_dir = Path(tempfile.mkdtemp(prefix='carruthers-keys-'))
    key = new_key()
    # Two demo operators sign the replanned schedule for release, one of each team; the
    # approving validator signs its approvals with a key of its own, in the approvers team.
    keys = write_key_file(secrets_dir / 'operator_keys.yaml',
                          {'readiness-test': key, APPROVER: new_key(),
                           **{o: new_key() for o, _ in SIGNERS}},
                          {APPROVER_TEAM: [APPROVER], **{team: [o] for o, team in SIGNERS}})
    override = secrets_dir / 'nodes.yaml'
    override.write_text(f"constraint_input_node:\n  ros__parameters:\n"
                        f"    operator_keys: '{keys}'\n"
                        f"mission_ops_validator:\n  ros__parameters:\n"
                        f"    approver_keys: '{keys}'\n"
                        f"    approver_id: '{APPROVER}'\n"
                        f"release_node:\n  ros__parameters:\n"
                        f"    operator_keys: '{keys}'\n"
                        f"    uplink_dir: '{out / 'uplink'}'\n")
    command = [sys.executable, '-m', 'carruthers_ros.nodes.bringup', '--ros-args',
               '--params-file', options.params_file or str(find_data_file('config/nodes.yaml')),
               '--params-file', str(override),
               # The run's audit trail goes under the output directory (docs/audit.md).
               '-p', f'audit_recorder_node:directory:={out / "audit"}',
               # Warm-started policies (drl planner) too.
               '-p', f'scheduler_node:policy_dir:={out / "drl"}',
               # The paper's month (config/nodes.yaml follows the clock), and mission time
               # from the demo's /clock: a date inside it.
               '-p', f'constraint_input_node:horizon:={DEMO_HORIZON}',
               '-p', 'scheduler_node:use_sim_time:=true']
    log = open(out / 'nodes.log', 'w')
    print(f'[1/5] starting the node set (log: {out / "nodes.log"})', flush=True)
    nodes = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT)
    rclpy.init()
    last = {}

    def show(status):
        key = (status.planning_cycle_id, status.phase)
        if last.get('key') != key or status.phase in ('done', 'failed', 'cancelled'):
            print(f'      cycle {status.planning_cycle_id} [{status.phase:>10}] '
                  f'{100 * status.progress:3.0f}%  {status.message}', flush=True)
        last['key'] = key

    operator = OperatorClient('readiness_test', on_status=show, operator_id='readiness-test',
                              key=bytes.fromhex(key))
    try:
        blackouts = operator.current_blackouts(timeout=120)
        # lazy: loads astropy, which the node set loads anyway
        from carruthers_ros.model.scenario import load_config
        cfg = load_config()
        horizon = cfg['horizons'][DEMO_HORIZON]
        t0 = _epoch(horizon['start_utc'])
        now = t0 + MISSION_DAY * DAY
        # The first plan is made before the month (no /clock yet: mission time 0), so it
        # covers all of it; a first plan made at mission time would start after now + 24 h.
        print(f'[2/5] first planning cycle against blackout revision {blackouts.revision} '
              f'({len(blackouts.windows)} windows)', flush=True)
        first = operator.approved_for(blackouts.revision, options.timeout)
        _report(first, time.perf_counter() - started)
        operator.mission_clock(now)
        print(f'      mission time (/clock): {iso(now)}, day {MISSION_DAY} of the horizon; '
              f'blocks before it + 24 h are frozen in a replan', flush=True)
        _write(out / 'approved-rev1.json', message_to_dict(first))

        maneuver = next((w for w in blackouts.windows if w.reason == 'maneuver'), None)
        if maneuver is None:
            print('no maneuver blackout in this scenario: nothing to shift', file=sys.stderr)
            return 1
        end = first.horizon_end.sec
        shift = 3 * DAY if maneuver.start.sec + maneuver.duration_s + 3 * DAY <= end else -3 * DAY
        print(f'[3/5] readiness test: shift maneuver blackout {maneuver.id} by '
              f'{shift // DAY:+d} days', flush=True)
        t_update = time.perf_counter()
        # As an operator would: a Replan goal, followed to its approval decision.
        update = operator.make_update(shift=[(maneuver.id, shift)],
                                      reason=f'maneuver moved by {shift // DAY:+d} days')
        end, result = operator.replan_result(operator.send_replan(update), options.timeout)
        if not result.accepted:
            # An aborted goal with no verdict carries no reason: say so, not "rejected: ".
            print(f'update rejected: {result.reason}' if result.reason else
                  f'the replan goal ended {end} with no verdict on the update (see '
                  f'{options.out}/nodes.log)', file=sys.stderr)
            return 1
        print(f'      replan goal {end}: blackout revision {result.revision}, '
              f'{result.outcome}', flush=True)
        if not result.approved:
            print(f'the replan was not approved: {result.outcome}', file=sys.stderr)
            return 1
        second = operator.approved_for(result.revision, 60)
        replan = time.perf_counter() - t_update
        _report(second, replan, label='replanned')
        _write(out / f'approved-rev{result.revision}.json', message_to_dict(second))
        changes = block_changes(first, second)
        print(f'[4/5] what changed: {len(changes["added"])} blocks added, '
              f'{len(changes["removed"])} removed, {len(changes["moved"])} moved; '
              f'J {first.cost:.3f} -> {second.cost:.3f}', flush=True)
        for kind in ('added', 'removed', 'moved'):
            if changes[kind]:
                shown = ', '.join(changes[kind][:8])
                more = f' (+{len(changes[kind]) - 8} more)' if len(changes[kind]) > 8 else ''
                print(f'      {kind}: {shown}{more}')
        split = _split(first, second, blackouts, operator.current_blackouts(),
                       int(now - t0) + 86400)
        released = _release(operator, second, keys, out)
        _pictures(first, second, blackouts, operator.current_blackouts(), out)
        print(f'done in {time.perf_counter() - started:.0f} s (replanning took {replan:.0f} s); '
              f'results in {out}/', flush=True)
        print(f'      audit trail: {out / "audit"}/ (ros2 run carruthers_ros review '
              f'{out / "audit"})', flush=True)
        feasible = second.feasibility == Schedule.FEASIBILITY_FEASIBLE
        code = 0 if feasible and split and released else 1
    except TimeoutError as exc:
        print(f'main: {exc}; see {out / "nodes.log"}', file=sys.stderr)
        return 1
    finally:
        operator.close()
        rclpy.try_shutdown()
        if nodes.poll() is None:
            nodes.send_signal(signal.SIGINT)
            try:
                nodes.wait(timeout=30)
            except subprocess.TimeoutExpired:
                nodes.kill()
        log.close()
        import shutil
        shutil.rmtree(secrets_dir, ignore_errors=True)
    # The recorder has closed its files: the review of the replan, as an operator reads it.
    return code if _review(out) else 1


MISSION_DAY = 5          # the demo's mission time: five days into the horizon
DEMO_HORIZON = 'one_month'   # the demo's horizon: the paper's month (config/scenario.yaml)
# The demo's release signers (operator id, team): keys made by the demo, thrown away after it.
SIGNERS = (('demo-flight-director', 'mission_ops'), ('demo-science-lead', 'science_ops'))
# The approving validator's key id (the mission-operations validator approves).
APPROVER = 'mission_ops_validator'


def _epoch(utc: str) -> float:
    from datetime import datetime
    return datetime.fromisoformat(utc.replace('Z', '+00:00')).timestamp()


def iso(seconds: float) -> str:
    from datetime import datetime, timezone
    return datetime.fromtimestamp(seconds, timezone.utc).strftime('%Y-%m-%dT%H:%M:%SZ')


def _split(first, second, first_blackouts, second_blackouts, freeze_s: int) -> bool:
    """Print what the replan kept, by frozen / near the change / elsewhere.

    True when it meets the replanning targets (frozen identical, >= 95 % kept elsewhere).
    """
    # lazy: model.scenario loads astropy, which only this summary at the end needs
    from carruthers_ros.model.plan_changes import changed_windows, compare_plans
    # lazy: as above
    from carruthers_ros.model.scenario import load_scenario
    scenario = load_scenario(start_utc=iso_utc(first.horizon_start),
                             end_utc=iso_utc(first.horizon_end))
    t0 = first.horizon_start.sec
    before = [(b.id, b.start.sec - t0) for b in first.blocks]
    after = [(b.id, b.start.sec - t0) for b in second.blocks]
    old = blackout_set_from_msg(scenario, first_blackouts).windows
    new = blackout_set_from_msg(scenario, second_blackouts).windows
    report = compare_plans(scenario, before, after, changed_windows(old, new), freeze_s,
                           cost_before=first.cost, cost_after=second.cost)
    for region in ('frozen', 'near_change', 'elsewhere'):
        c = report.counts[region]
        approved = c['kept'] + c['moved'] + c['removed']
        print(f'      {region.replace("_", " "):>12}: {c["kept"]:3d} of {approved:3d} approved '
              f'blocks kept at the same second, {c["moved"]} moved, {c["removed"]} removed, '
              f'{c["added"]} added', flush=True)
    ok = report.kept_share('frozen') == 1.0 and report.kept_share('elsewhere') >= 0.95
    print(f'      targets (frozen identical, >= 95 % kept elsewhere): '
          f'{"met" if ok else "NOT met"}', flush=True)
    return ok


def _report(schedule, seconds, label='approved'):
    images = sum(len(b.nfi_images) + len(b.wfi_images) for b in schedule.blocks)
    print(f'      {label}: cycle {schedule.planning_cycle_id}, blackout revision '
          f'{schedule.blackout_revision}, {schedule.method}, J = {schedule.cost:.3f}, '
          f'{len(schedule.blocks)} activity blocks, {images} images ({seconds:.0f} s)',
          flush=True)


def _release(operator, schedule, keys: Path, out: Path) -> bool:
    """Both demo operators sign the replanned schedule with the `signoff` command.

    True when it is released and its uplink product holds the hash they signed.
    """
    digest = schedule_content_hash(schedule)
    schedule_id = f'{schedule.planning_cycle_id}/{schedule.blackout_revision}'
    print(f'[5/5] release for uplink: schedule {schedule_id}, content {digest[:16]}..., '
          f'one sign-off of each team', flush=True)
    for operator_id, team in SIGNERS:
        # The plan reviewed here, by id and hash: a newer approval would refuse the sign-off.
        signed = subprocess.run(
            [sys.executable, '-m', 'carruthers_ros.tools.signoff_cli', '--keys', str(keys),
             '--operator', operator_id, '--team', team, '--yes', '--schedule-id', schedule_id,
             '--content-sha256', digest], capture_output=True, text=True, timeout=120)
        for line in (signed.stdout + signed.stderr).splitlines():
            print(f'      {line}', flush=True)
        if signed.returncode != 0:
            print(f'sign-off by {operator_id} failed (exit {signed.returncode})',
                  file=sys.stderr)
            return False
    released = operator.released_for(schedule_id, 60)
    product = out / 'uplink' / f'{schedule_id.replace("/", "_")}_{digest[:12]}.json'
    ok = released.content_sha256 == digest and product.is_file() and json.loads(
        product.read_text())['content_sha256'] == digest
    print(f'      released {schedule_id}: signed by '
          + ', '.join(f'{s.operator_id} ({s.team})' for s in released.signoffs)
          + f'; uplink product {product}' + ('' if ok else ' -- HASH MISMATCH'), flush=True)
    return ok


def _review(out: Path) -> bool:
    """Write the review of the last cycle under out/.

    Its listing, the overlay of the old and the new plan, the full diff and the HTML report.
    """
    from carruthers_ros.audit import review       # lazy: mcap, matplotlib, only at the end
    listing = out / 'review.txt'
    with open(listing, 'w') as f, contextlib.redirect_stdout(f):
        code = review.main([str(out / 'audit'), 'last', '--png', str(out / 'review-overlay.png'),
                            '--diff', str(out / 'review-diff.json'),
                            '--html', str(out / 'review.html')])
    print(f'      review of the replan: {listing}, {out / "review-overlay.png"} (old and new '
          f'plan overlaid), {out / "review-diff.json"}, {out / "review.html"}'
          + ('' if code == 0 else f' -- review exited {code}'), flush=True)
    return code == 0


def _write(path: Path, data) -> None:
    path.write_text(json.dumps(data, indent=1))


def _pictures(first, second, first_blackouts, second_blackouts, out: Path) -> None:
    """Timeline pictures of both approved plans, drawn from the messages."""
    # lazy: loads astropy, which only the pictures at the end need
    from carruthers_ros.model.scenario import load_scenario
    scenario = load_scenario(start_utc=iso_utc(first.horizon_start),
                             end_utc=iso_utc(first.horizon_end))
    for msg, windows in ((first, first_blackouts), (second, second_blackouts)):
        planned = scenario.with_blackouts(blackout_set_from_msg(scenario, windows))
        schedule_timeline(planned, placements_from_msg(planned, msg),
                          out / f'timeline-rev{msg.blackout_revision}.png',
                          f'blackout revision {msg.blackout_revision}: {msg.method}, '
                          f'J = {msg.cost:.3f}, {len(msg.blocks)} activity blocks')


if __name__ == '__main__':
    sys.exit(main())
