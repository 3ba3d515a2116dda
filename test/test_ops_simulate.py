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
from datetime import datetime, timezone

import pytest

from support.nodes import ros_env

from carruthers_ros.tools.ops_cli import ANOMALY_KINDS, anomaly_script, main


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


@pytest.mark.slow
@pytest.mark.system
def test_two_weeks_with_three_anomalies_are_released_and_the_timeline_holds(tmp_path):
    out = tmp_path / 'ops'
    done = subprocess.run(
        [sys.executable, '-m', 'carruthers_ros.tools.ops_cli', 'simulate', '--start',
         '2025-11-10', '--weeks', '2', '--anomalies', '3', '--seed', '3', '--horizon-days',
         '10', '--planner', 'drl', '--rollouts', '8', '--repair-rollouts', '8', '--out',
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
