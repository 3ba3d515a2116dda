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
"""``ops simulate``, reduced: two weeks of operations with three anomalies, on simulated time.

The full run (26 weeks, a dozen anomalies of every kind) is a bench
(docs/operations.md); this one checks the command end to end: the node set, the weekly roll,
the anomalies as signed requests, the releases, the stitched executed timeline, the record
and the report.
"""

import json
import subprocess
import sys
from datetime import datetime, timedelta, timezone

import pytest

from support.nodes import ros_env
from support.scenarios import four_days

from carruthers_ros.model.blackouts import BlackoutSet
from carruthers_ros.model.schedule import Blackout
from carruthers_ros.tools.ops_cli import (ANOMALY_KINDS, ReleaseSpan, anomaly_script,
                                          judge_executed, main, stitch)


@pytest.mark.unit
def test_the_anomaly_script_holds_every_kind_and_is_seeded():
    start = datetime(2025, 11, 10, tzinfo=timezone.utc)
    script = anomaly_script(start, 26, 12, 7)
    assert len(script) == 12 and {a.kind for a in script} == set(ANOMALY_KINDS)
    assert [a.kind for a in script].count('constraint_change') == 1
    assert script == anomaly_script(start, 26, 12, 7) != anomaly_script(start, 26, 12, 8)
    for a in script:          # 1-5 days into its week: before the next week's roll
        into = (a.at - start).total_seconds() - 7 * 86400 * a.week
        assert 86400 <= into < 5 * 86400, a


@pytest.mark.unit
@pytest.mark.parametrize('argv, reason', [
    (['--start', '2031-01-01'], 'outside the mission'),
    (['--start', 'yesterday'], '--start'),
    (['--weeks', '0'], '--weeks >= 1'),
    (['--rollouts', '0'], '--rollouts >= 1'),
])
def test_bad_arguments_exit_2_with_the_reason(argv, reason, capsys):
    assert main(['simulate', *argv]) == 2
    assert reason in capsys.readouterr().err


# A safe mode reported at 07:53 on 13 November 2025 whose window (from 08:03) runs over the
# star block under way since 05:14:30; the block before it, on a star outside Regime 1 then,
# ended as it began; a communications pass at 14:00 guards the 8 h before it (POWER-6).
UTC = timezone.utc
DAY0 = datetime(2025, 11, 13, tzinfo=UTC)
BEFORE = ('star:HIP25980', DAY0 + timedelta(hours=4, minutes=26, seconds=30), 2880)
UNDER_WAY = ('star:HIP16341', DAY0 + timedelta(hours=5, minutes=14, seconds=30), 14460)
AFTER = ('star:HIP21515', DAY0 + timedelta(hours=9, minutes=15, seconds=30), 6930)
REPORTED = DAY0 + timedelta(hours=7, minutes=53)


def _release(at, *blocks):
    return ReleaseSpan(at, tuple((s, i, d) for i, s, d in blocks))


@pytest.mark.unit
def test_a_block_under_way_when_a_release_no_longer_holds_it_is_cut_there():
    week = _release(DAY0 - timedelta(days=2), BEFORE, UNDER_WAY, AFTER)
    # The repair holds neither the cut block nor the block after it; a later release that
    # takes over while a block it still holds is under way lets it run on.
    repair = _release(REPORTED, (AFTER[0], AFTER[1] + timedelta(hours=2), AFTER[2]))
    later = _release(AFTER[1] + timedelta(hours=2, minutes=30),
                     (AFTER[0], AFTER[1] + timedelta(hours=2), AFTER[2]))
    executed = stitch([week, repair, later], DAY0 + timedelta(days=1))
    assert executed.whole == [(BEFORE[1], BEFORE[0]),
                              (AFTER[1] + timedelta(hours=2), AFTER[0])]
    assert executed.cut == [(UNDER_WAY[1], UNDER_WAY[0], REPORTED)]
    # The next week's plan, taking over at its horizon start, was planned after the block
    # under way then (its mission history), which it does not hold: it runs on.
    rolled = ReleaseSpan(REPORTED, (), at_horizon_start=True)
    assert stitch([week, rolled], DAY0 + timedelta(days=1)).cut == []
    # With no release after it, a block runs whole, if it ends by the end of the stitch.
    assert stitch([week], DAY0 + timedelta(days=1)).cut == []
    assert stitch([week], AFTER[1]).whole == [(BEFORE[1], BEFORE[0]),
                                              (UNDER_WAY[1], UNDER_WAY[0])]


@pytest.mark.unit
def test_the_executed_part_of_a_block_a_safe_mode_cut_short_holds_the_pointing():
    """The cut block's images up to the repair count: without them the paper's reading has
    the block before it holding its star until the safe mode, into the pass's POWER-6 guard."""
    sc = four_days()
    index = {b.block_id: n for n, b in enumerate(sc.blocks)}

    def at(t):
        return int((t - sc.t0).total_seconds())
    safe = at(REPORTED) + 600
    pass_ = at(DAY0 + timedelta(hours=14))
    sc = sc.with_blackouts(BlackoutSet(1, (
        Blackout(safe, pass_ - 60 - safe, 'safe mode', 'safe-mode-20251113T0753'),
        Blackout(pass_, 4 * 3600, 'communications', 'comm-20251113T1400')), 'test'))
    before = [(index[BEFORE[0]], at(BEFORE[1]))]
    cut = [(index[UNDER_WAY[0]], at(UNDER_WAY[1]), at(REPORTED))]

    def power6(report):
        return [v for v in report.violations if v.constraint == 'POWER-6']
    dropped_whole = power6(judge_executed(sc, before, []))
    assert dropped_whole and all('star:HIP25980' in v.message
                                 and 'paper reading only' in v.message
                                 for v in dropped_whole), dropped_whole
    report = judge_executed(sc, before, cut)
    assert power6(report) == [], power6(report)
    assert not [v for v in report.violations if v.constraint in ('INST-8', 'POWER-1')]
    # The star it did not finish is not required by SCI-2 on account of its images; they
    # are judged by every other check: cut later, they run into the safe mode (INST-8).
    assert not [v for v in report.violations if v.constraint == 'SCI-2'
                and 'HIP16341' in v.message]
    late = judge_executed(sc, before, [cut[0][:2] + (safe + 3600,)])
    assert [v.constraint for v in late.violations if v.constraint == 'INST-8']


@pytest.mark.slow
@pytest.mark.system
def test_two_weeks_with_three_anomalies_are_released_and_the_timeline_holds(tmp_path):
    out = tmp_path / 'ops'
    done = subprocess.run(
        [sys.executable, '-m', 'carruthers_ros.tools.ops_cli', 'simulate', '--start',
         '2025-11-10', '--weeks', '2', '--anomalies', '3', '--seed', '3', '--horizon-days',
         '10', '--planner', 'drl', '--rollouts', '4', '--repair-rollouts', '4', '--out',
         str(out)], env=ros_env(),
        capture_output=True, text=True,
        timeout=900)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    record = json.loads((out / 'simulation.json').read_text())
    summary = record['summary']
    assert summary['weeks'] == 2 and summary['anomalies'] == 3
    assert summary['every_released_plan_feasible'] and summary['every_week_released']
    assert summary['stitched_timeline_valid'], summary['stitched_violations']
    assert summary['requests_answered'] and not summary['blocks_not_in_the_library']
    replans = [r for w in record['weeks'] for r in w['replans']]
    assert all(r['reason'] for r in replans)                 # each with its verdict
    approved = [r for r in replans if r['approved']]
    assert approved and all(r['kept_elsewhere'] >= 0.95 for r in approved), approved
    # Each week's plan starts where the last left off, and was released.
    assert [w['start'] for w in record['weeks']] == ['2025-11-10T00:00:00Z',
                                                     '2025-11-17T00:00:00Z']
    assert all(w['released'] for w in record['weeks'])
    # Neither horizon is the paper's month (10 days, then rolled a week on): the general
    # policy plans both through the node set, no fallback to the heuristic.
    assert [w['method'] for w in record['weeks']] == ['DRL', 'DRL'], record['weeks']
    assert summary['weeks_without_fallback'] == 2, summary['fallbacks']
    page = (out / 'report.html').read_text()
    assert 'executed timeline passes the validator' in page
    assert (out / 'timeline.png').is_file() and (out / 'cost.png').is_file()
    assert any((out / 'audit').rglob('*.mcap'))               # every cycle recorded
