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
"""The offline `plan` tool: CP-SAT next to the heuristics, and a replan of an approved plan."""

import json

import pytest

from carruthers_ros.model.schedule import Blackout
from carruthers_ros.tools.plan_cli import main, mission_seconds, read_approved

START, END = '2025-11-10T00:00:00Z', '2025-11-14T00:00:00Z'     # the small scenario's


def test_a_replan_needs_both_the_approved_plan_and_mission_time(capsys):
    assert main(['--approved', 'x.schedule.json']) == 2
    assert 'needs both --approved and --now' in capsys.readouterr().err
    assert main(['--now', START]) == 2
    assert main(['--variants', '0', '--method', 'cpsat']) == 2
    assert '--variants must be > 0' in capsys.readouterr().err


def test_an_approved_plan_for_another_horizon_or_no_plan_is_refused(small_scenario, tmp_path):
    other = tmp_path / 'other.schedule.json'
    other.write_text(json.dumps({'horizon_start_utc': '2025-12-01T00:00:00+00:00',
                                 'horizon_s': small_scenario.horizon, 'blocks': []}))
    with pytest.raises(ValueError, match='planned for the horizon from 2025-12-01'):
        read_approved(other, small_scenario)
    junk = tmp_path / 'junk.schedule.json'
    junk.write_text('[1, 2]')
    with pytest.raises(ValueError, match='not a schedule this tool wrote'):
        read_approved(junk, small_scenario)
    with pytest.raises(ValueError, match='cannot read'):
        read_approved(tmp_path / 'missing.json', small_scenario)


def test_mission_time_is_seconds_from_the_horizon_start(small_scenario):
    assert mission_seconds(small_scenario, '2025-11-11T06:00:00Z') == 30 * 3600
    with pytest.raises(ValueError, match='after the horizon end'):
        mission_seconds(small_scenario, END)
    with pytest.raises(ValueError, match='not an ISO-8601 time'):
        mission_seconds(small_scenario, 'tomorrow')


@pytest.mark.slow
def test_plan_then_replan_with_cpsat_and_a_heuristic(small_scenario, tmp_path, capsys):
    pytest.importorskip('ortools')
    first = tmp_path / 'first'
    # Four days hold no slot for every SCI-4 target: no plan is validator-clean (exit 1).
    assert main(['--start', START, '--end', END, '--method', 'baseline', '--variants', '1',
                 '--out', str(first)]) == 1
    approved = read_approved(first / 'heuristic-baseline.schedule.json', small_scenario)
    assert approved.blocks and approved.blackouts == small_scenario.blackouts.windows
    again = tmp_path / 'again'
    code = main(['--start', START, '--end', END, '--method', 'cpsat', '--method', 'baseline',
                 '--variants', '1', '--time-limit', '8', '--approved',
                 str(first / 'heuristic-baseline.schedule.json'), '--now',
                 '2025-11-10T12:00:00Z', '--out', str(again)])
    assert code == 1
    out = capsys.readouterr().out
    assert 'frozen: ' in out and 'elsewhere: ' in out
    for method in ('cpsat', 'heuristic-baseline'):
        changes = json.loads((again / f'{method}.changes.json').read_text())
        # Nothing changed: every approved block is kept at its second, frozen or not.
        for region in ('frozen', 'elsewhere'):
            c = changes['counts'][region]
            assert c['kept'] > 0 and c['moved'] == c['removed'] == 0, (method, region, c)
        assert changes['freeze_s'] == 36 * 3600
    assert isinstance(approved.blackouts[0], Blackout)
