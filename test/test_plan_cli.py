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

pytestmark = pytest.mark.integration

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
    # Every SCI-4 target due in four days has a slot (Jupiter, out of reach, is not due).
    assert main(['--start', START, '--end', END, '--method', 'baseline', '--variants', '1',
                 '--out', str(first)]) == 0
    approved = read_approved(first / 'heuristic-baseline.schedule.json', small_scenario)
    assert approved.blocks and approved.blackouts == small_scenario.blackouts.windows
    again = tmp_path / 'again'
    code = main(['--start', START, '--end', END, '--method', 'cpsat', '--method', 'baseline',
                 '--variants', '1', '--time-limit', '8', '--approved',
                 str(first / 'heuristic-baseline.schedule.json'), '--now',
                 '2025-11-10T12:00:00Z', '--out', str(again)])
    assert code == 0                                     # both repairs validator-clean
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


def _approved_file(small_scenario, tmp_path, blocks):
    """An approved plan as this tool writes it, with the given (block id, start s) blocks."""
    path = tmp_path / 'approved.schedule.json'
    path.write_text(json.dumps({
        'scenario': small_scenario.name, 'horizon_start_utc': small_scenario.t0.isoformat(),
        'horizon_s': small_scenario.horizon, 'method': 'heuristic-baseline', 'cost': 1.0,
        'blackouts': [{'start_s': w.start, 'duration_s': w.duration, 'reason': w.reason,
                       'window_id': w.window_id} for w in small_scenario.blackouts.windows],
        'blocks': [{'block_id': b, 'start_s': s} for b, s in blocks]}))
    return path


def _replan_main(path, out):
    return main(['--start', START, '--end', END, '--method', 'baseline', '--variants', '1',
                 '--approved', str(path), '--now', '2025-11-10T12:00:00Z', '--out', str(out)])


@pytest.mark.parametrize('start', [-5000, 10 ** 12, 45])
def test_an_approved_block_off_the_horizon_or_its_grid_is_refused(small_scenario, tmp_path,
                                                                  capsys, start):
    earth = next(b for b in small_scenario.blocks if b.kind == 'earth').block_id
    path = _approved_file(small_scenario, tmp_path, [(earth, 13 * 3600), (earth, start)])
    out = tmp_path / 'out'
    assert _replan_main(path, out) == 2
    captured = capsys.readouterr()
    assert f'{earth} at start_s {start}' in captured.err
    assert 'nothing was replanned' in captured.err and 'Traceback' not in captured.err
    assert not out.exists()                                   # nothing written, nothing lost


def test_an_approved_block_the_scenario_does_not_know_is_refused(small_scenario, tmp_path,
                                                                 capsys):
    earth = next(b for b in small_scenario.blocks if b.kind == 'earth').block_id
    path = _approved_file(small_scenario, tmp_path,
                          [(earth, 13 * 3600), ('star:NO-SUCH-STAR', 14 * 3600)])
    out = tmp_path / 'out'
    assert _replan_main(path, out) == 2
    captured = capsys.readouterr()
    assert "'star:NO-SUCH-STAR' (not a block of scenario" in captured.err
    assert 'Traceback' not in captured.err and 'removed' not in captured.out
    assert not out.exists()


@pytest.mark.slow
@pytest.mark.parametrize('consent', [False, True])
def test_a_replan_names_each_frozen_block_it_drops_with_its_reason(small_scenario, tmp_path,
                                                                   capsys, consent):
    import yaml
    from carruthers_ros.model.scenario import load_config
    first = tmp_path / 'first'
    main(['--start', START, '--end', END, '--method', 'baseline', '--variants', '1',
          '--out', str(first)])
    approved = read_approved(first / 'heuristic-baseline.schedule.json', small_scenario)
    # A 2 h safe-mode window 6 h after mission time (noon): inside the frozen 24 h.
    cfg = load_config()
    cfg['blackouts']['cadence'].append({'reason': 'safe mode', 'id': 'safe-1',
                                        'start_utc': '2025-11-10T18:00:00Z', 'duration_h': 2})
    config = tmp_path / 'changed.yaml'
    config.write_text(yaml.safe_dump(cfg))
    capsys.readouterr()
    again = tmp_path / 'again'
    main(['--start', START, '--end', END, '--config', str(config), '--method', 'baseline',
          '--variants', '1', '--approved', str(first / 'heuristic-baseline.schedule.json'),
          '--now', '2025-11-10T12:00:00Z', '--out', str(again)]
         + (['--change-frozen'] if consent else []))
    out = capsys.readouterr().out
    changes = json.loads((again / 'heuristic-baseline.changes.json').read_text())
    frozen = changes['counts']['frozen']
    assert frozen['removed'] + frozen['moved'] > 0, frozen
    assert changes['change_frozen'] is consent
    lines = changes['frozen_changes']
    assert len([x for x in lines if x.startswith(('removed frozen', 'moved frozen'))]) \
        == frozen['removed'] + frozen['moved']
    assert any('blackout safe-1 (safe mode' in x for x in lines), lines
    for x in lines:
        assert f'  {x}' in out                          # printed, not only written
    freeze = 36 * 3600
    new = json.loads((again / 'heuristic-baseline.schedule.json').read_text())['blocks']
    early = {(b['block_id'], b['start_s']) for b in new if b['start_s'] < freeze}
    if not consent:                                     # nothing moved or added there
        assert early <= {p for p in approved.blocks if p[1] < freeze}
        assert frozen['added'] == frozen['moved'] == 0
