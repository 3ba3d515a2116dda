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
"""A safe mode inside the frozen day that removes the day's Earth sequence.

Found by ``ops simulate`` (bench/ops_simulate.md): with the operator's consent the repair
must place the sequence again later that day, and frozen star blocks after mission time make
room for it, each named. Without consent the frozen day only loses what the safe mode rules
out.
"""

import pytest
import yaml

from support.nodes import END, START, short_horizon_config

from carruthers_ros.cycle.planning_cycle import run_planning_cycle
from carruthers_ros.cycle.request import CycleRequest, PlannerSettings
from carruthers_ros.model.scenario import load_scenario

HOUR = 3600


@pytest.fixture(scope='module')
def safe_mode(tmp_path_factory):
    path = short_horizon_config(tmp_path_factory.mktemp('safe') / 'scenario.yaml')
    cfg = dict(yaml.safe_load(path.read_text()), calibration_targets=['moon'])
    scenario = load_scenario(config=cfg, start_utc=START, end_utc=END)
    windows = tuple((w.start, w.duration, w.reason, w.window_id)
                    for w in scenario.blackouts.windows)
    settings = PlannerSettings(planner='heuristic', heuristic='baseline', variants=1)
    first = run_planning_cycle(CycleRequest(config=cfg, start_utc=START, end_utc=END,
                                            blackouts=windows, revision=1, settings=settings),
                               lambda *a: None)
    t0 = first.schedule['horizon_start']['sec']
    approved = tuple((b['id'], b['start']['sec'] - t0) for b in first.schedule['blocks'])
    earth = next(s for i, s in approved if i == 'earth' and s > 86400)
    # Reported an hour before the day's Earth sequence: 6 h of safe mode from 10 min before it.
    window = (earth - 600, 6 * HOUR, 'safe mode', 'safe-mode-1')
    assert all(not (a < window[0] + window[1] and window[0] < a + d) for a, d, *_ in windows)

    def repair(consent, planner_settings=settings):
        return run_planning_cycle(CycleRequest(
            config=cfg, start_utc=START, end_utc=END, blackouts=tuple(sorted(windows + (window,))),
            revision=2, settings=planner_settings, previous_blocks=approved, now_s=earth - HOUR,
            change_frozen=consent), lambda *a: None)
    return dict(window=window, earth=earth, repair=repair, t0=t0)


@pytest.mark.slow
@pytest.mark.integration
def test_with_consent_the_earth_sequence_goes_after_the_safe_mode_the_same_day(safe_mode):
    result = safe_mode['repair'](True)
    assert result.feasible, result.violations
    t0, (start, duration, *_) = safe_mode['t0'], safe_mode['window']
    day = (safe_mode['earth'] // 86400) * 86400
    starts = [b['start']['sec'] - t0 for b in result.schedule['blocks'] if b['id'] == 'earth']
    assert any(start + duration <= s < day + 86400 for s in starts), starts
    lines = list(result.frozen_changes)
    assert any(line.startswith('moved frozen block earth') and 'consent' in line
               for line in lines), lines
    assert any('makes room for earth' in line for line in lines), lines


@pytest.mark.slow
@pytest.mark.integration
def test_without_consent_the_frozen_day_only_loses_what_the_safe_mode_rules_out(safe_mode):
    result = safe_mode['repair'](False)
    lines = list(result.frozen_changes)
    assert lines and all(line.startswith('removed frozen block') and 'safe-mode-1' in line
                         for line in lines), lines
    assert not result.feasible          # the day has lost its Earth sequence: said, not hidden
    assert any('SCI-3' in v for v in result.violations)


@pytest.mark.slow
@pytest.mark.integration
def test_the_general_policy_repairs_the_safe_mode_itself_in_both_readings(safe_mode):
    # The DRL repair, not the heuristic's: no specialist fits this short horizon, so the
    # general policy rolls out from the kept blocks, feasibly in both readings.
    result = safe_mode['repair'](True, PlannerSettings(planner='drl', rollouts=4))
    assert result.feasible, result.violations
    assert result.method == 'DRL' and not result.fallback, result.fallback
    assert result.policy_path.endswith('policies/general/model.zip')
