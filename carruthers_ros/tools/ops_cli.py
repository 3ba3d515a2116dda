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
"""``ops simulate``: the node set run week after week on simulated time, with anomalies.

    ops simulate --start 2025-11-10 --weeks 26 --anomalies 12 --seed 7 --out out/ops

A real node set (``bringup``) plans on a simulated mission clock that this command publishes
and moves in jumps (it stands still while the node set plans). Each week the constraint
input node rolls the horizon on (docs/operations.md); the plan is approved, signed off by
one operator of each team, and released. Between the rolls the scripted anomalies come, each
at its mission time, as an operator would send them: a safe mode, a maneuver shift or an
extra pass as a signed Replan goal; a storm campaign or a constraint change (POWER-2 from
8 h to 6 h) as a signed constraint update. Each replan's plan is released too. The audit
recorder records every cycle to MCAP.

What it writes under ``--out``: ``simulation.json`` (every week and every anomaly: when,
what, how long from request to approval, the share of blocks kept away from the change, the
fallback if any, a campaign's coverage), the stitched executed timeline as
``timeline.json`` with the validator's verdict on it in both readings, and ``report.html``
with its pictures. Exit 0 when every released plan was feasible, the stitched timeline
passes the validator and every request was answered; 1 otherwise; 2 for bad arguments.
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from datetime import datetime, timedelta, timezone
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from carruthers_ros.interfaces.auth import APPROVER_TEAM, new_key, write_key_file
from carruthers_ros.model.blackouts import parse_utc
from carruthers_ros.model.paths import find_data_file

UTC = timezone.utc
DAY = 86400
HOUR = 3600
#: The kinds of anomaly, in the order a script of at least five holds one of each.
ANOMALY_KINDS = ('safe_mode', 'maneuver_shift', 'extra_pass', 'storm', 'constraint_change')
SIGNERS = (('ops-flight-director', 'mission_ops'), ('ops-science-lead', 'science_ops'))
APPROVER = 'mission_ops_validator'
OPERATOR = 'ops-operator'


@dataclass(frozen=True)
class Anomaly:
    """One scripted anomaly: its kind, and when (mission time) it is reported."""

    kind: str
    at: datetime
    week: int


@dataclass
class Replan:
    """What one request led to: the verdict, the time to approval, what was kept."""

    kind: str
    at: str
    accepted: bool
    reason: str
    approved: bool = False
    seconds: float = float('nan')
    kept_elsewhere: float = float('nan')
    fallback: str = ''
    coverage: str = ''
    cost_before: float = float('nan')
    cost_after: float = float('nan')
    schedule_id: str = ''


@dataclass
class Week:
    """One period: its plan, how long its cycle took, and what it released."""

    week: int
    start: str
    schedule_id: str = ''
    seconds: float = float('nan')
    feasible: bool = False
    cost: float = float('nan')
    released: bool = False
    method: str = ''
    fallback: str = ''
    replans: List[Replan] = field(default_factory=list)


def anomaly_script(start: datetime, weeks: int, count: int, seed: int) -> List[Anomaly]:
    """Return ``count`` anomalies over ``weeks`` weeks from ``start``, seeded.

    Each kind at least once when ``count`` is five or more; the constraint change once at
    most. Each comes 1-5 days into its week, on the minute.
    """
    rng = np.random.default_rng(int(seed))
    kinds = list(ANOMALY_KINDS[:min(count, len(ANOMALY_KINDS))])
    others = [k for k in ANOMALY_KINDS if k != 'constraint_change']
    kinds += [others[int(i)] for i in rng.integers(0, len(others), max(0, count - len(kinds)))]
    rng.shuffle(kinds)
    out = []
    slots = sorted(rng.choice(max(1, weeks), size=len(kinds), replace=len(kinds) > weeks))
    for kind, week in zip(kinds, slots):
        minutes = int(rng.integers(DAY // 60, 5 * DAY // 60))
        out.append(Anomaly(kind, start + timedelta(days=7 * int(week), minutes=minutes),
                           int(week)))
    return sorted(out, key=lambda a: a.at)


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = argparse.ArgumentParser(prog='ops', description=__doc__.split('\n\n')[0])
    sub = parser.add_subparsers(dest='command', required=True)
    sim = sub.add_parser('simulate', help='weekly operations on simulated time, with anomalies')
    sim.add_argument('--start', default='2025-11-10', help='the first week, a date (UTC)')
    sim.add_argument('--weeks', type=int, default=26)
    sim.add_argument('--anomalies', type=int, default=12, help='how many anomalies in all')
    sim.add_argument('--seed', type=int, default=7, help='seed of the anomaly script')
    sim.add_argument('--horizon-days', type=int, default=30)
    sim.add_argument('--planner', choices=('heuristic', 'drl'), default='heuristic')
    sim.add_argument('--rollouts', type=int, default=50,
                     help='drl: Monte Carlo rollout episodes per cycle (the node\'s default 50)')
    sim.add_argument('--repair-rollouts', type=int, default=50,
                     help='drl: rollout episodes per repair (the node\'s default 50)')
    sim.add_argument('--scenario-config', default='', help='scenario YAML (default: shipped)')
    sim.add_argument('--timeout', type=float, default=600.0,
                     help='seconds to wait for any one plan')
    sim.add_argument('--out', default='out/ops')
    options = parser.parse_args(argv)
    try:
        start = parse_utc(options.start if 'T' in options.start
                          else f'{options.start}T00:00:00Z')
    except ValueError as exc:
        print(f'ops simulate: --start: {exc}', file=sys.stderr)
        return 2
    if (options.weeks < 1 or options.anomalies < 0 or options.horizon_days < 8
            or options.rollouts < 1 or options.repair_rollouts < 1):
        print('ops simulate: --weeks >= 1, --anomalies >= 0, --horizon-days >= 8, '
              '--rollouts >= 1, --repair-rollouts >= 1', file=sys.stderr)
        return 2
    # lazy: loads astropy, not needed to print the usage
    from carruthers_ros.model.mission import MissionStateError, load_dates
    try:
        load_dates(options.scenario_config or None).check_horizon(
            start - timedelta(days=1), start + timedelta(days=7 * options.weeks
                                                      + options.horizon_days))
    except (MissionStateError, ValueError) as exc:
        print(f'ops simulate: {exc}', file=sys.stderr)
        return 2
    return Simulation(options, start).run()


class Simulation:
    """The node set, the mission clock, the operators, and the record of what happened."""

    def __init__(self, options, start: datetime):
        self.options = options
        self.start = start
        self.out = Path(options.out)
        self.script = anomaly_script(start, options.weeks, options.anomalies, options.seed)
        self.weeks: List[Week] = []
        self.releases: List[Tuple[datetime, object]] = []    # (mission time, ReleasedSchedule)
        self.blackout_sets: List[object] = []
        self.cycles: List[object] = []
        self.constraints: List[object] = []

    # -- the node set --------------------------------------------------------------------

    def _bringup(self, secrets: Path):
        keys = write_key_file(secrets / 'operator_keys.yaml',
                              {OPERATOR: new_key(), APPROVER: new_key(),
                               **{o: new_key() for o, _ in SIGNERS}},
                              {APPROVER_TEAM: [APPROVER], **{t: [o] for o, t in SIGNERS}})
        import yaml
        o = self.options
        constraint = {'operator_keys': str(keys), 'horizon': 'clock',
                      'horizon_days': o.horizon_days, 'planning_period_days': 7,
                      'use_sim_time': True, 'clock_wait_s': 120.0,
                      'max_update_age_s': 600.0}
        if o.scenario_config:
            constraint['scenario_config'] = str(Path(o.scenario_config).resolve())
        (secrets / 'nodes.yaml').write_text(yaml.safe_dump({
            'constraint_input_node': {'ros__parameters': constraint},
            'scheduler_node': {'ros__parameters': {
                'planner': o.planner, 'use_sim_time': True, 'rollouts': int(o.rollouts),
                'repair_rollouts': int(o.repair_rollouts),
                'policy_dir': str(self.out / 'drl'), 'decision_timeout_s': o.timeout}},
            'mission_ops_validator': {'ros__parameters': {'approver_keys': str(keys),
                                                          'approver_id': APPROVER}},
            'audit_recorder_node': {'ros__parameters': {'directory': str(self.out / 'audit')}},
            'release_node': {'ros__parameters': {'operator_keys': str(keys),
                                                 'uplink_dir': str(self.out / 'uplink')}}}))
        self.log = open(self.out / 'nodes.log', 'w')
        self.nodes = subprocess.Popen(
            [sys.executable, '-m', 'carruthers_ros.nodes.bringup', '--ros-args',
             '--params-file', str(find_data_file('config/nodes.yaml')),
             '--params-file', str(secrets / 'nodes.yaml')],
            stdout=self.log, stderr=subprocess.STDOUT, start_new_session=True)
        # lazy: as above
        from carruthers_ros.interfaces.auth import load_key_file
        return load_key_file(keys)[0]

    def run(self) -> int:
        import rclpy
        from carruthers_interfaces.msg import BlackoutSet, ConstraintSet, PlanningCycle
        from carruthers_interfaces.srv import SignSchedule
        # lazy: loads rclpy (this module does not, at import)
        from carruthers_ros.interfaces.qos import EVENTS, LATCHED
        # lazy: as above
        from carruthers_ros.interfaces.topics import (BLACKOUT_SET, CONSTRAINT_SET,
                                                      PLANNING_CYCLE, SIGN_SCHEDULE)
        # lazy: as above
        from carruthers_ros.tools.operator_client import OperatorClient
        self.out.mkdir(parents=True, exist_ok=True)
        secrets = Path(tempfile.mkdtemp(prefix='carruthers-ops-keys-'))
        keys = self._bringup(secrets)
        rclpy.init()
        self.client = client = OperatorClient('ops_operator', operator_id=OPERATOR,
                                              key=keys[OPERATOR])
        client.sign_on_mission_clock = True
        self.keys = keys
        n = client.node
        n.create_subscription(ConstraintSet, CONSTRAINT_SET, self.constraints.append, LATCHED)
        n.create_subscription(BlackoutSet, BLACKOUT_SET, self.blackout_sets.append, LATCHED)
        n.create_subscription(PlanningCycle, PLANNING_CYCLE, self.cycles.append, EVENTS)
        self.sign_client = n.create_client(SignSchedule, SIGN_SCHEDULE)
        # The clock stands still while the node set plans. It starts at the first week's
        # 00:00 UTC: the weekly periods count from there, and the first plan starts a day on
        # (the first 00:00 UTC at or after now + the uplink lead).
        self.now = self.start
        client.mission_clock(self.now.timestamp(), rate=0.0)
        began = time.perf_counter()
        code = 1
        try:
            code = self._operate()
        except TimeoutError as exc:
            print(f'ops simulate: {exc}; see {self.out / "nodes.log"}', file=sys.stderr)
        finally:
            client.close()
            rclpy.try_shutdown()
            if self.nodes.poll() is None:
                self.nodes.send_signal(signal.SIGINT)
                try:
                    self.nodes.wait(timeout=60)
                except subprocess.TimeoutExpired:
                    self.nodes.kill()
            self.log.close()
            import shutil
            shutil.rmtree(secrets, ignore_errors=True)
        print(f'ops simulate: {len(self.weeks)} weeks, '
              f'{sum(len(w.replans) for w in self.weeks)} anomalies in '
              f'{time.perf_counter() - began:.0f} s; {self.out / "report.html"}', flush=True)
        return code

    def _set_clock(self, t: datetime) -> None:
        self.now = t
        self.client.mission_clock(t.timestamp(), rate=0.0)

    def _operate(self) -> int:
        o = self.options
        pending = list(self.script)
        for k in range(o.weeks):
            week_start = self.start + timedelta(days=7 * k)
            week = Week(k + 1, week_start.strftime('%Y-%m-%dT%H:%M:%SZ'))
            self.weeks.append(week)
            began = time.perf_counter()
            before = self.cycles[-1].planning_cycle_id if self.cycles else 0
            cs = self._constraint_set(lambda c: _utc(c.horizon_start) == week_start,
                                      f'week {k + 1}')
            plan = self._approved(cs.revision, f'the plan of week {k + 1}')
            week.seconds = time.perf_counter() - began
            week.schedule_id = _schedule_id(plan)
            week.feasible = _feasible(plan)
            week.cost = float(plan.cost)
            week.method = str(plan.method)
            record = self._record(plan.planning_cycle_id, before)
            week.fallback = record.fallback if record is not None else ''
            week.released = self._release(plan)
            print(f'week {k + 1} ({week.start}): {week.schedule_id} {week.method} J '
                  f'{week.cost:.3f}, {"feasible" if week.feasible else "INFEASIBLE"}, '
                  f'{week.seconds:.0f} s, '
                  f'{"released" if week.released else "NOT released"}'
                  + (f', FALLBACK {week.fallback}' if week.fallback else ''), flush=True)
            next_week = week_start + timedelta(days=7)
            while pending and pending[0].at < next_week - timedelta(days=2):
                anomaly = pending.pop(0)
                self._set_clock(anomaly.at)
                replan = self._anomaly(anomaly, plan)
                week.replans.append(replan)
                print(f'  {anomaly.kind} at {replan.at}: '
                      + (f'approved in {replan.seconds:.1f} s, kept elsewhere '
                         f'{100 * replan.kept_elsewhere:.1f} %'
                         + (f', FALLBACK {replan.fallback}' if replan.fallback else '')
                         + (f', {replan.coverage}' if replan.coverage else '')
                         if replan.approved else f'NOT approved: {replan.reason}'), flush=True)
                if replan.approved:
                    plan = self.client.approved[-1]
                    self._release(plan)
            # The roll to the next week comes its planning lead (2 days) before it.
            if k + 1 < o.weeks:
                self._set_clock(next_week - timedelta(days=2) + timedelta(minutes=1))
        return self._report()

    def _constraint_set(self, predicate, what: str):
        def found():
            self._alive()
            return next((c for c in reversed(self.constraints) if predicate(c)), None)
        return self.client.wait(found, self.options.timeout, f'the constraint set of {what}')

    def _alive(self) -> None:
        if self.nodes.poll() is not None:
            raise TimeoutError(f'the node set exited ({self.nodes.returncode})')

    def _approved(self, constraint_revision: int, what: str, after: int = 0):
        def found():
            self._alive()
            blackouts = self.client.blackouts
            return next((s for s in reversed(self.client.approved)
                         if s.approval.constraint_revision == constraint_revision
                         and blackouts is not None
                         and s.blackout_revision == blackouts.revision
                         and s.planning_cycle_id > after), None)
        return self.client.wait(found, self.options.timeout, what)

    def _release(self, plan) -> bool:
        """Both teams sign ``plan`` off; True once it is released."""
        from carruthers_interfaces.srv import SignSchedule
        # lazy: loads rclpy (this module does not, at import)
        from carruthers_ros.interfaces.content_hash import schedule_content_hash
        # lazy: as above
        from carruthers_ros.tools.signoff_cli import make_signoff
        schedule_id, digest = _schedule_id(plan), schedule_content_hash(plan)
        if not self.sign_client.wait_for_service(timeout_sec=60):
            raise TimeoutError('no release node answers the sign-off service')
        for operator, team in SIGNERS:
            for _ in range(20):      # the release node may not hold this approval yet
                future = self.sign_client.call_async(SignSchedule.Request(
                    signoff=make_signoff(operator, team, self.keys[operator], schedule_id,
                                         digest)))
                answer = self.client.answer(future, 60, f'the sign-off of {schedule_id}')
                if answer.accepted or 'already' in answer.reason:
                    break
                time.sleep(0.5)
            else:
                print(f'  sign-off of {schedule_id} by {operator} refused: {answer.reason}',
                      flush=True)
                return False
        released = self.client.released_for(schedule_id, 60)
        self.releases.append((self.now, released))
        return True

    def _anomaly(self, anomaly: Anomaly, plan) -> Replan:
        """Send one anomaly as an operator would; follow it to the approved plan."""
        from carruthers_interfaces.msg import Blackout
        client = self.client
        at = anomaly.at
        replan = Replan(anomaly.kind, at.strftime('%Y-%m-%dT%H:%M:%SZ'), False, '',
                        cost_before=float(plan.cost))
        began = time.perf_counter()
        before = self.cycles[-1].planning_cycle_id if self.cycles else 0
        if anomaly.kind in ('safe_mode', 'maneuver_shift', 'extra_pass'):
            blackouts = client.current_blackouts()
            taken = [(w.start.sec, w.start.sec + int(w.duration_s)) for w in blackouts.windows]
            if anomaly.kind == 'safe_mode':
                # The spacecraft safes itself now: 6 h without science, inside the frozen day
                # (with the operator's consent to change it), up to the next window.
                a = _free_start(taken, int(at.timestamp()) + 600, HOUR)
                duration = min(6 * HOUR, min([s - 60 - a for s, _ in taken if s > a],
                                             default=6 * HOUR))
                window = Blackout(id=f'safe-mode-{at:%Y%m%dT%H%M}', duration_s=int(duration),
                                  reason='safe mode')
                window.start.sec = a
                update = client.make_update(add=[window], change_frozen=True,
                                            reason='safe mode, recovery under way')
            elif anomaly.kind == 'extra_pass':
                window = Blackout(id=f'extra-pass-{at:%Y%m%dT%H%M}', duration_s=4 * HOUR,
                                  reason='communications')
                window.start.sec = _free_start(taken, int(at.timestamp()) + 2 * DAY + 3 * HOUR,
                                               4 * HOUR)
                update = client.make_update(add=[window], reason='an extra DSN pass')
            else:
                later = [w for w in blackouts.windows if w.reason in ('maneuver',
                                                                     'momentum_dump')
                         and w.start.sec > at.timestamp() + 2 * DAY]
                if not later:
                    replan.reason = ('not sent: no maneuver or momentum dump in the horizon '
                                     'after the frozen day')
                    return replan
                update = client.make_update(shift=[(later[0].id, 3 * HOUR)],
                                            reason=f'{later[0].id} moved by 3 h')
            end, result = client.replan_result(client.send_replan(update), self.options.timeout)
            replan.accepted = bool(result.accepted)
            replan.reason = result.reason or result.outcome or end  # why, if not approved
            replan.approved = bool(result.approved)
            replan.fallback = result.fallback
        else:
            cs = self.constraints[-1]
            if anomaly.kind == 'storm':
                start = at + timedelta(days=1, hours=12)
                change = dict(add_campaigns=[(f'storm-{at:%Y%m%d}', start.timestamp(),
                                              (start + timedelta(days=1)).timestamp(),
                                              6 * HOUR)],
                              reason='geomagnetic storm forecast: Earth every 6 h for a day')
            else:
                change = dict(limits=[('power_negative_max', 6 * HOUR)],
                              reason='battery ageing: POWER-2 from 8 h to 6 h')
            result = client.apply_constraint_update(client.make_constraint_update(
                base_revision=cs.revision, **change))
            replan.accepted, replan.reason = bool(result.accepted), result.reason
            if result.accepted:
                try:
                    self._approved(result.revision, f'the plan after {anomaly.kind}')
                    replan.approved = True
                except TimeoutError as exc:
                    replan.reason = str(exc)
        replan.seconds = time.perf_counter() - began
        if replan.approved:
            after = client.approved[-1]
            replan.schedule_id = _schedule_id(after)
            replan.cost_after = float(after.cost)
            record = self._record(after.planning_cycle_id, before)
            if record is not None:
                replan.fallback = replan.fallback or record.fallback
                replan.coverage = '; '.join(n for n in record.notes
                                            if n.startswith('storm campaign ')
                                            and 'slots covered' in n)
                if record.plan_changes_json:
                    counts = json.loads(record.plan_changes_json)['counts']['elsewhere']
                    total = counts['kept'] + counts['moved'] + counts['removed']
                    replan.kept_elsewhere = counts['kept'] / total if total else 1.0
        return replan

    def _record(self, cycle: int, after: int):
        from carruthers_interfaces.msg import PlanningCycle
        try:
            return self.client.wait(lambda: next(
                (c for c in self.cycles if c.planning_cycle_id == cycle
                 and c.planning_cycle_id > after
                 and c.event == PlanningCycle.EVENT_FINISHED), None), 30,
                f'the record of cycle {cycle}')
        except TimeoutError:
            return None

    # -- the record and the report -------------------------------------------------------

    def _timeline(self):
        """Return the executed timeline, validated in both readings (`stitch`, `judge_executed`).

        Judged under the constraints of the first week: each release was approved under the
        constraints in force then, and a constraint change tightens them only from its own
        revision on.
        """
        # lazy: loads astropy, which only the record at the end needs
        from carruthers_ros.model.blackouts import BlackoutSet as ModelBlackoutSet
        # lazy: as above
        from carruthers_ros.model.mission import MissionState, horizon_scenario
        # lazy: as above
        from carruthers_ros.model.schedule import Blackout
        import yaml
        first = _utc(self.releases[0][1].schedule.horizon_start)
        end = first + timedelta(days=7 * self.options.weeks)
        # The plan in force runs on past the last week: its next day is judged too (whole
        # blocks only), so that the last day is not an empty one.
        executed = stitch([ReleaseSpan(
            max(t, _utc(r.schedule.horizon_start)),
            tuple((_utc(x.start), x.id, int(x.duration_s)) for x in r.schedule.blocks),
            at_horizon_start=_utc(r.schedule.horizon_start) >= t) for t, r in self.releases],
            end + timedelta(days=1))
        cfg = yaml.safe_load(self.constraints[0].config_yaml)
        # On the mission's calendar: POWER-3's UTC days and POWER-4's 4-week blocks from the
        # epoch, as every week was planned (a scenario of its own would count from `first`).
        scenario = horizon_scenario(MissionState.mission_start(first), end + timedelta(days=1),
                                    cfg)
        index = {b.block_id: n for n, b in enumerate(scenario.blocks)}

        def at(t: datetime) -> int:
            return int((t - first).total_seconds())
        timeline = [(index[i], at(s)) for s, i in executed.whole if i in index]
        cut = [(index[i], at(s), at(c)) for s, i, c in executed.cut if i in index]
        unknown = sorted({i for _, i in executed.whole if i not in index}
                         | {i for _, i, _ in executed.cut if i not in index})
        windows: Dict[str, Blackout] = {}
        for bs in self.blackout_sets:       # each window as last in force
            for w in bs.windows:
                a = int(w.start.sec - first.timestamp())
                a, b = max(a, 0), min(a + int(w.duration_s), scenario.horizon)
                if b > a:
                    windows[w.id] = Blackout(a, b - a, w.reason, w.id)
        chosen: List[Blackout] = []
        for w in sorted(windows.values(), key=lambda w: w.start):
            if not any(x.start < w.end and w.start < x.end for x in chosen):
                chosen.append(w)
        scenario = scenario.with_blackouts(ModelBlackoutSet(1, tuple(chosen), 'as in force'))
        report = judge_executed(scenario, timeline, cut)
        return scenario, timeline, cut, report, unknown, [
            f'{i} at {_text(s)}, ran until {_text(c)}' for s, i, c in executed.cut]

    def _report(self) -> int:
        scenario, timeline, cut, verdict, unknown, interrupted = self._timeline()
        replans = [r for w in self.weeks for r in w.replans]
        summary = {
            'weeks': len(self.weeks),
            'anomalies': len(replans),
            'kinds': sorted({r.kind for r in replans}),
            'every_released_plan_feasible': all(w.feasible for w in self.weeks),
            'every_week_released': all(w.released for w in self.weeks),
            'requests_answered': all(r.accepted or r.reason for r in replans),
            'stitched_timeline_valid': bool(verdict.ok),
            'stitched_violations': [f'{v.constraint}: {v.message}'
                                    for v in verdict.violations[:10]],
            'longest_week_s': max((w.seconds for w in self.weeks), default=float('nan')),
            'longest_replan_s': max((r.seconds for r in replans if r.approved),
                                    default=float('nan')),
            'least_kept_elsewhere': min((r.kept_elsewhere for r in replans
                                         if not math.isnan(r.kept_elsewhere)),
                                        default=float('nan')),
            'planner': self.options.planner,
            'fallbacks': ([f'week {w.week}: {w.fallback}' for w in self.weeks if w.fallback]
                          + [f'{r.kind} at {r.at}: {r.fallback}' for r in replans
                             if r.fallback]),
            # The planner's own plan, with no fallback: of the weeks, and of the replans
            # that were planned (a request refused or never sent plans nothing).
            'weeks_without_fallback': sum(1 for w in self.weeks if w.schedule_id
                                          and not w.fallback),
            'replans_without_fallback': sum(1 for r in replans if r.approved
                                            and not r.fallback),
            'replans_approved': sum(1 for r in replans if r.approved),
            'blocks_executed': len(timeline),
            'blocks_not_in_the_library': unknown,
            'blocks_cut_short': interrupted,
        }
        record = {'command': 'ops ' + ' '.join(sys.argv[1:]), 'summary': summary,
                  'weeks': [asdict(w) for w in self.weeks]}
        (self.out / 'simulation.json').write_text(json.dumps(record, indent=2, default=str))
        (self.out / 'timeline.json').write_text(json.dumps({
            't0': scenario.t0.isoformat(), 'blocks': [
                [scenario.blocks[b].block_id, s] for b, s in timeline],
            'cut_short': [[scenario.blocks[b].block_id, s, c] for b, s, c in cut],
            'blackouts': [[w.window_id, w.start, w.duration, w.reason]
                          for w in scenario.blackouts.windows]}, indent=1))
        # lazy: loads matplotlib, for the report at the end
        from carruthers_ros.audit.plots import schedule_timeline
        schedule_timeline(scenario, timeline, self.out / 'timeline.png',
                          title=f'executed timeline, {len(self.weeks)} weeks',
                          marks=[(int((parse_utc(r.at) - scenario.t0).total_seconds()), r.kind)
                                 for r in replans])
        _cost_picture(self.weeks, self.out / 'cost.png')
        (self.out / 'report.html').write_text(_html(summary, self.weeks))
        ok = (summary['every_released_plan_feasible'] and summary['every_week_released']
              and summary['requests_answered'] and summary['stitched_timeline_valid'])
        print(json.dumps(summary, indent=1, default=str), flush=True)
        return 0 if ok else 1


@dataclass(frozen=True)
class ReleaseSpan:
    """One released plan as the spacecraft takes it up: from when, and its blocks.

    ``takes_over``: its mission time, or its horizon start when later (a week's plan).
    ``blocks``: (start, block id, duration s) of each block it holds.
    ``at_horizon_start``: it takes over at its horizon start, so it was planned after the
    blocks under way then (its mission history runs them whole, model/mission.py), which it
    does not hold itself.
    """

    takes_over: datetime
    blocks: Tuple[Tuple[datetime, str, int], ...]
    at_horizon_start: bool = False


@dataclass(frozen=True)
class Executed:
    """The stitched executed timeline: the blocks that ran whole, and those cut short.

    ``cut``: (start, block id, when the release that no longer held it took over).
    """

    whole: List[Tuple[datetime, str]]
    cut: List[Tuple[datetime, str, datetime]]


def stitch(releases: Sequence[ReleaseSpan], until: datetime) -> Executed:
    """Return what the spacecraft executed of ``releases`` (in release order) up to ``until``.

    Release k runs from when it takes over (never before the release before it) to when the
    next one does; its blocks that start in that span and end by ``until`` were begun. A block
    still under way when a later release takes over runs on if that release holds it too (at
    the same start: the frozen day), or if that release is a new horizon's plan, planned
    after it; otherwise it was cut short there (a replan dropped it: a safe mode's window
    over it): its images that ended by then were taken, and the spacecraft pointed at its
    target from its start to then. Dropping it whole would leave the block before it holding
    its target over that time, which in the paper's reading of the held pointing (POWER-3..6)
    is a pointing the spacecraft never had.
    """
    bounds: List[datetime] = []
    for r in releases:
        bounds.append(max([r.takes_over] + bounds[-1:]))
    bounds.append(max([until] + bounds[-1:]))
    held = [{(s, i) for s, i, _ in r.blocks} for r in releases]
    whole: List[Tuple[datetime, str]] = []
    cut: List[Tuple[datetime, str, datetime]] = []
    for k, r in enumerate(releases):
        for s, i, d in r.blocks:
            e = s + timedelta(seconds=d)
            if not (bounds[k] <= s < bounds[k + 1] and e <= until):
                continue
            ended = next((bounds[j] for j in range(k + 1, len(releases))
                          if bounds[j] < e and (s, i) not in held[j]
                          and not releases[j].at_horizon_start), None)
            if ended is None:
                whole.append((s, i))
            else:
                cut.append((s, i, ended))
    return Executed(sorted(whole), sorted(cut))


def judge_executed(scenario, whole: Sequence[Tuple[int, int]],
                   cut: Sequence[Tuple[int, int, int]]):
    """Validate an executed timeline in both readings; return the ValidationReport.

    ``whole``: (block index, start s) of the blocks that ran whole; ``cut``: (block index,
    start s, cut at s) of those cut short. A cut block's images that ended by its cut are in
    the schedule judged, and so is its pointing: each check but SCI-2 sees them. SCI-2 is
    judged without them: a star observation cut short is the anomaly's loss, not a plan's, so
    it does not make its star required (a star observed whole elsewhere still is).
    """
    # lazy: the validator, only for the record at the end
    from carruthers_ros.model.schedule import Image, Schedule, schedule_of
    # lazy: as above
    from carruthers_ros.model.validator import (
        BOTH, CHECK_IDS, ValidationReport, validate, validate_readings)
    planned = schedule_of(scenario, sorted(whole, key=lambda p: p[1]))
    taken = [Image(i.start, i.duration, i.channel, i.filter, i.target, b)
             for b, s, c in sorted(cut, key=lambda p: p[1])
             for i in scenario.blocks[b].place(s) if i.end <= c]
    # The cut images come last, so the images a SCI-2 row names index both schedules.
    executed = Schedule(planned.images + taken, planned.blackouts)
    rules = scenario.rules
    report = validate_readings(executed, rules,
                               checks=[c for c in CHECK_IDS if c != 'SCI-2'])
    sci2 = validate(planned, rules, checks=['SCI-2'])
    return ValidationReport(
        violations=sorted(report.violations + sci2.violations,
                          key=lambda v: CHECK_IDS.index(v.constraint)),
        checks_run=CHECK_IDS, readings=BOTH, passed=report.passed if sci2.ok else ())


def _utc(t) -> datetime:
    return datetime.fromtimestamp(t.sec + t.nanosec * 1e-9, UTC)


def _free_start(taken: Sequence[Tuple[int, int]], start: int, duration: int) -> int:
    """Return the first start at or after ``start`` (on the minute) whose window is free."""
    a = start - start % 60
    while any(s - 60 < a + duration and a < e + 60 for s, e in taken):
        a += 1800
    return a


def _text(t: datetime) -> str:
    return t.strftime('%Y-%m-%dT%H:%M:%SZ')


def _schedule_id(plan) -> str:
    return f'{plan.planning_cycle_id}/{plan.blackout_revision}'


def _feasible(plan) -> bool:
    from carruthers_interfaces.msg import Schedule
    return plan.feasibility == Schedule.FEASIBILITY_FEASIBLE


def _cost_picture(weeks: Sequence[Week], path: Path) -> None:
    """Draw J of each week's plan and of each replan's, against the week."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(9, 3.2))
    ax.plot([w.week for w in weeks], [w.cost for w in weeks], 'o-', label="the week's plan")
    xs = [w.week + 0.5 for w in weeks for _ in w.replans]
    ax.plot(xs, [r.cost_after for w in weeks for r in w.replans], 'x', color='C3',
            label='after an anomaly')
    ax.set_xlabel('week')
    ax.set_ylabel('J of the horizon (lower is better)')
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _html(summary: Dict, weeks: Sequence[Week]) -> str:
    """Write the mission report: the verdict first, then the pictures and every replan."""
    from html import escape
    ok = (summary['every_released_plan_feasible'] and summary['stitched_timeline_valid']
          and summary['requests_answered'] and summary['every_week_released'])
    rows = []
    for w in weeks:
        rows.append(f'<tr><td>{w.week}</td><td>{w.start}</td><td>{escape(w.schedule_id)}</td>'
                    f'<td>{"yes" if w.feasible else "NO"}</td><td>{w.cost:.3f}</td>'
                    f'<td>{escape(w.method)}</td>'
                    f'<td>{w.seconds:.0f}</td><td>{"yes" if w.released else "NO"}</td>'
                    f'<td>{escape(w.fallback) or "none"}</td></tr>')
    replans = []
    for w in weeks:
        for r in w.replans:
            kept = '' if math.isnan(r.kept_elsewhere) else f'{100 * r.kept_elsewhere:.1f} %'
            replans.append(
                f'<tr><td>{w.week}</td><td>{r.at}</td><td>{escape(r.kind)}</td>'
                f'<td>{"approved" if r.approved else escape("not approved: " + r.reason)}</td>'
                f'<td>{r.seconds:.1f}</td><td>{kept}</td><td>{escape(r.fallback) or "none"}'
                f'</td><td>{escape(r.coverage)}</td><td>{r.cost_before:.3f} &rarr; '
                f'{r.cost_after:.3f}</td></tr>')
    violations = ''.join(f'<li>{escape(v)}</li>' for v in summary['stitched_violations'])
    verdict = ('Every released plan was feasible, every request answered, and the executed '
               'timeline passes the validator.' if ok else 'ATTENTION: see below.')
    return f'''<!doctype html><html><head><meta charset="utf-8">
<title>Mission operations report</title>
<style>body{{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}}
table{{border-collapse:collapse;margin:1em 0}}td,th{{border:1px solid #ccc;padding:3px 8px;
font-size:90%}}.ok{{color:#176e2c}}.bad{{color:#b00020}}img{{max-width:100%}}</style></head>
<body><h1>Mission operations: {summary['weeks']} weeks, {summary['anomalies']} anomalies</h1>
<p class="{'ok' if ok else 'bad'}" style="font-size:130%"><b>{verdict}</b></p>
<ul><li>released plans feasible: {summary['every_released_plan_feasible']}</li>
<li>stitched executed timeline valid (both readings): {summary['stitched_timeline_valid']}
({summary['blocks_executed']} blocks)</li><ul>{violations}</ul>
<li>every request answered: {summary['requests_answered']}</li>
<li>longest weekly cycle: {summary['longest_week_s']:.0f} s; longest anomaly replan:
{summary['longest_replan_s']:.1f} s; least kept away from a change:
{100 * summary['least_kept_elsewhere']:.1f} %</li>
<li>planner {escape(summary['planner'])}: its own plan (no fallback) in
{summary['weeks_without_fallback']} of {summary['weeks']} weeks and
{summary['replans_without_fallback']} of {summary['replans_approved']} approved replans</li>
<li>fallbacks: {escape('; '.join(summary['fallbacks'])) or 'none'}</li></ul>
<h2>The executed timeline</h2><img src="timeline.png" alt="executed timeline">
<h2>J over the weeks</h2><img src="cost.png" alt="J per week">
<h2>Anomalies and their replans</h2><table><tr><th>week</th><th>reported</th><th>kind</th>
<th>verdict</th><th>s to approval</th><th>kept elsewhere</th><th>fallback</th>
<th>campaign</th><th>J</th></tr>{''.join(replans)}</table>
<h2>Weeks</h2><table><tr><th>week</th><th>starts</th><th>schedule</th><th>feasible</th>
<th>J</th><th>method</th><th>s to approval</th><th>released</th><th>fallback</th></tr>
{''.join(rows)}</table>
</body></html>'''


if __name__ == '__main__':
    sys.exit(main())
