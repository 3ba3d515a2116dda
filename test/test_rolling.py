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
"""A rolling chain: each horizon from the state the one before leaves, stitched and judged."""

import json

import numpy as np
import pytest

from carruthers_ros.model.blackouts import parse_utc
from carruthers_ros.model.cost import observations_from_images
from carruthers_ros.model.mission import mission_cost
from carruthers_ros.model.scenario import load_config
from carruthers_ros.planners.rolling import mission_j, rolling_chain, stitched_timeline
from carruthers_ros.tools import plan_cli

pytestmark = pytest.mark.integration


def week_config():
    cfg = load_config()
    cfg['mission'] = dict(cfg['mission'], month_days=7)
    return cfg


@pytest.fixture(scope='module')
def chain():
    return rolling_chain(parse_utc('2025-11-10'), 3, 'baseline', config=week_config())


@pytest.mark.slow
def test_every_week_of_the_chain_is_feasible_from_the_state_the_last_one_left(chain):
    assert [m.start.isoformat()[:10] for m in chain.months] == [
        '2025-11-10', '2025-11-17', '2025-11-24']
    for before, after in zip(chain.months, chain.months[1:]):
        assert after.state_before == before.state_after
        # The replayed history is exactly what the week before executed there.
        history = [(after.scenario.blocks[b].block_id,
                    after.scenario.t0.timestamp() + s)
                   for b, s in sorted(after.scenario.history, key=lambda p: p[1])]
        executed = [(before.scenario.blocks[b].block_id, before.scenario.t0.timestamp() + s)
                    for b, s in sorted(before.result.placements, key=lambda p: p[1])
                    if before.scenario.t0.timestamp() + s >= after.scenario.t0.timestamp()
                    and s < before.end_s]
        assert history == executed
        # ... and the week keeps it: every history block is in its placements, unmoved.
        assert set(after.scenario.history) <= set(after.result.placements)
        assert all(s >= after.scenario.plan_start_s for b, s in after.new_placements)
    for m in chain.months:
        assert m.result.feasible, (m.index, m.result.report.summary(limit=8))


@pytest.mark.slow
def test_the_stitched_timeline_passes_the_validator_with_nothing_at_the_boundaries(chain):
    timeline = stitched_timeline(chain)
    report = timeline.validate()
    assert timeline.boundary_violations(report) == []
    assert report.ok, report.summary(limit=10)
    # Every SCI-4 target the weeks did, exactly once over the chain.
    assert len(timeline.rules.calibration_sequences) == len(chain.months[-1].state_after.sci4_done)


def test_the_mission_j_falls_as_the_mission_gathers_data(chain):
    j = mission_j(chain, [5000, 5001, 5002])
    assert j.shape == (3, 3)
    assert np.all(np.diff(j.mean(axis=1)) < 0)
    # The same quantity as each month's planner scores (the earlier data as the cost's prior,
    # the replayed history in its schedule), up to the month's end.
    at_end = mission_j(chain, [0])[:, 0]
    for m, j_end in zip(chain.months, at_end):
        cost = mission_cost(m.scenario, m.state_before, seed=0)
        executed = [i for b, s in m.result.placements if s < m.end_s
                    for i in m.scenario.blocks[b].place(s)]
        assert cost.J(observations_from_images(executed, m.scenario.instrument)) == \
            pytest.approx(j_end)


@pytest.mark.slow
def test_plan_rolling_writes_the_table_the_pictures_and_refuses_bad_input(tmp_path, capsys):
    cfg = tmp_path / 'scenario.yaml'
    import yaml
    cfg.write_text(yaml.safe_dump(week_config()))
    out = tmp_path / 'rolling'
    rc = plan_cli.main(['--rolling', '--start', '2025-11-10', '--months', '2', '--method',
                        'baseline', '--method', 'a_optimal', '--seeds', '3', '--config', str(cfg),
                        '--out', str(out)])
    assert rc == 0, capsys.readouterr().out[-2000:]
    record = json.loads((out / 'rolling.json').read_text())
    assert [r['month'] for r in record['rows']] == [1, 2, 1, 2]
    assert all(s['ok'] and not s['boundary_violations'] for s in record['stitched'].values())
    assert len(record['paired_vs_baseline']) == 2
    for method in ('baseline', 'a_optimal'):
        for k in (1, 2):
            assert (out / method / f'month-{k:02d}' / 'timeline.png').stat().st_size > 10000
    assert (out / 'summary.png').stat().st_size > 10000
    assert 'Stitched timelines' in (out / 'rolling.md').read_text()
    for bad, why in ((['--start', '2025-08-01'], 'outside the mission'),
                     (['--start', '2025-11-10T06:00:00Z'], '00:00 UTC'),
                     (['--start', '2025-11-10', '--months', '0'], 'months')):
        assert plan_cli.main(['--rolling', '--out', str(tmp_path / 'x')] + bad) == 2
        assert why in capsys.readouterr().err
