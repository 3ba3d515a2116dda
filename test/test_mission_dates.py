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
"""Any horizon of the mission: one blackout calendar, SCI-4 over the mission, bad dates refused."""

from datetime import timedelta

import numpy as np
import pytest

from carruthers_ros.model import sky
from carruthers_ros.model.blackouts import cadence_windows, parse_utc
from carruthers_ros.model.blocks import CALIBRATION_TARGET
from carruthers_ros.model.mission import MissionStateError, load_dates
from carruthers_ros.model.regimes import FORBIDDEN
from carruthers_ros.model.scenario import ScenarioError, load_config, load_scenario
from carruthers_ros.tools.plan_cli import check_dates, main

pytestmark = pytest.mark.unit

CONFIG = load_config()
DATES = load_dates(CONFIG)
CADENCE = CONFIG['blackouts']['cadence']
ALL_CAL = tuple(sky.load_calibration_targets())
DAY = 86400


def _absolute(t0, windows):
    return [(t0 + timedelta(seconds=w.start), w.duration, w.reason, w.window_id)
            for w in windows]


def _due(scenario):
    return {b.block_id for b in scenario.blocks if b.kind == CALIBRATION_TARGET}


@pytest.mark.slow
def test_the_papers_months_keep_their_blackouts_and_every_sci4_target():
    for name, days in (('one_month', 30), ('two_month', 61)):
        s = load_scenario(name)
        # The cadence counted from each horizon's own start, as before the mission epoch:
        # the paper's months start at the epoch, so nothing moves.
        assert s.t0 == DATES.epoch and s.horizon == days * DAY
        assert s.blackouts.windows == tuple(cadence_windows(s.t0, s.horizon, CADENCE, s.step))
        assert _due(s) == set(ALL_CAL) and s.sci4_not_visible == ()
        assert {q.name for q in s.rules.calibration_sequences} == set(ALL_CAL)


@pytest.mark.slow
def test_a_later_horizon_sees_the_same_calendar_as_the_two_month_one():
    two = load_scenario('two_month')
    t0 = parse_utc('2025-12-01T00:00:00Z')
    later = cadence_windows(t0, 31 * DAY, CADENCE, 30, epoch=DATES.epoch)
    # Counted from its own start the windows would sit elsewhere (comm every 56 h from +30 h).
    assert later != cadence_windows(t0, 31 * DAY, CADENCE, 30)
    lo, hi = t0, t0 + timedelta(days=31)
    inside = [w for w in _absolute(two.t0, two.blackouts.windows)
              if lo <= w[0] and w[0] + timedelta(seconds=w[1]) <= hi]
    assert _absolute(t0, later) == inside and len(later) > 10
    for w in later:
        entry = next(e for e in CADENCE if e['reason'] == w.reason and 'every_h' in e)
        since = (t0 + timedelta(seconds=w.start) - DATES.epoch).total_seconds()
        assert (since - entry['first_h'] * 3600) % (entry['every_h'] * 3600) == 0, w


def test_a_window_cut_by_the_horizon_edge_is_left_out_and_the_phase_runs_before_the_epoch():
    comm = [{'reason': 'communications', 'prefix': 'comm', 'duration_h': 4, 'every_h': 56,
             'first_h': 30}]
    epoch = DATES.epoch
    # The occurrence at epoch + 30 h runs 06:00-10:00 on 2025-11-11: a horizon from 08:00
    # does not get it (cut), the next one 56 h later is its first.
    t0 = epoch + timedelta(hours=32)
    got = cadence_windows(t0, 5 * DAY, comm, 30, epoch=epoch)
    assert got[0].start == 54 * 3600 and got[0].window_id == 'comm-20251113T1400'
    assert all(w.end <= 5 * DAY for w in got)
    # ... and one that the end cuts is left out too: 4 days hold the passes at +54 h only.
    assert [w.start for w in cadence_windows(t0, 4 * DAY, comm, 30, epoch=epoch)] == [54 * 3600]
    # Before the epoch (from launch) the cadence runs at negative n.
    launch = cadence_windows(DATES.launch, 10 * DAY, comm, 30, epoch=epoch)
    for w in launch:
        since = (DATES.launch + timedelta(seconds=w.start) - epoch).total_seconds()
        assert since < 0 and (since - 30 * 3600) % (56 * 3600) == 0
    assert len(launch) == 4 and launch[0].start < 56 * 3600


@pytest.mark.parametrize('start, end, not_due', [
    # Andromeda leaves the anti-Sun cone late in November (the paper's month still has it).
    ('2025-12-10T00:00:00Z', '2026-01-09T00:00:00Z', {'cal:andromeda'}),
    # In June the anti-Sun point is in Sagittarius: of the 18 targets only the Moon is near it.
    ('2026-06-01T00:00:00Z', '2026-07-01T00:00:00Z', set(ALL_CAL) - {'cal:moon'}),
])
def test_sci4_due_set_is_exactly_the_targets_visible_in_the_horizon(start, end, not_due):
    s = load_scenario(start_utc=start, end_utc=end)
    due = set(ALL_CAL) - not_due
    assert _due(s) == due and set(s.sci4_not_visible) == not_due
    assert {q.name for q in s.rules.calibration_sequences} == due
    assert not set(s.regimes.targets) & not_due
    # Independently of the regime table: the exact geometry (astropy, every 6 h) puts each
    # target left out beyond the forbidden limit all the horizon, and each due one inside
    # it for a stretch that holds its sequence.
    limit = sky.load_geometry()['regimes']['regime3_max_deg']
    seconds = np.arange(0, s.horizon + 1, 6 * 3600)
    specs = sky.load_calibration_targets()
    angles = sky.exact_panel_angles(start[:-1], seconds, {t: specs[t] for t in ALL_CAL})
    by = dict(zip(ALL_CAL, angles))
    for t in not_due:
        assert (by[t] > limit).all(), (t, by[t].min())
    for t in due:
        row = s.regimes.regime[s.regimes.index[t]]
        assert (row != FORBIDDEN).sum() * s.step >= s.block(t).duration, t
        assert (by[t] <= limit).any(), t


def test_every_calibration_target_is_visible_somewhere_in_the_mission():
    runs = sky.mission_visibility(DATES.launch.strftime('%Y-%m-%dT%H:%M:%S'),
                                  DATES.end.strftime('%Y-%m-%dT%H:%M:%S'),
                                  sky.load_calibration_targets())
    s = load_scenario()
    assert set(runs) == set(ALL_CAL)
    for t in ALL_CAL:
        assert runs[t] >= s.block(t).duration, (t, runs[t])
    # The Moon stays near Earth seen from L1, so it never leaves the cone.
    assert runs['cal:moon'] == int((DATES.end - DATES.launch).total_seconds())


@pytest.mark.slow
def test_the_sky_model_runs_from_launch_to_mission_end_without_warnings():
    import warnings
    iso = '%Y-%m-%dT%H:%M:%S'
    with warnings.catch_warnings():
        # An IERS table or ephemeris out of its range would warn (or try the network).
        warnings.simplefilter('error')
        table = sky.build_regime_table(DATES.launch.strftime(iso), DATES.end.strftime(iso),
                                       sky.earth_target(), step=3600, cache_dir=None)
        angles = sky.exact_panel_angles(DATES.launch.strftime(iso),
                                        [0, (DATES.end - DATES.launch).total_seconds()],
                                        sky.earth_target())
    # The halo keeps Earth 4-25 deg from the anti-Sun point: Regime 1 all mission long.
    assert (table.regime == 1).all() and table.regime.shape[1] == 730 * 24
    assert ((angles > 4) & (angles < 25)).all(), angles


def test_a_target_no_horizon_can_see_is_a_configuration_error(monkeypatch):
    specs = dict(sky.load_calibration_targets())
    # The north ecliptic pole is 90 deg from the anti-Sun point all year (beyond 47 deg).
    specs['cal:ecliptic_pole'] = {'kind': 'fixed', 'ra_deg': 270.0, 'dec_deg': 66.56}
    monkeypatch.setattr(sky, 'load_calibration_targets', lambda path=None: dict(specs))
    with pytest.raises(ScenarioError, match=r'cal:ecliptic_pole can never meet SCI-4.*'
                                            r'2025-09-24.*2027-09-24'):
        load_scenario(start_utc='2025-11-10T00:00:00Z', end_utc='2025-11-12T00:00:00Z')


def test_a_scenario_may_start_off_midnight_but_a_planned_horizon_may_not():
    # A scenario built from history starts where the history starts.
    s = load_scenario(start_utc='2025-11-10T06:00:00Z', end_utc='2025-11-12T00:00:00Z')
    assert s.horizon == 42 * 3600
    with pytest.raises(MissionStateError, match='starts at 00:00 UTC'):
        check_dates('2025-11-10T06:00:00Z', '2025-11-12T00:00:00Z')


@pytest.mark.parametrize('start, end, message', [
    ('2025-09-01T00:00:00Z', '2025-10-01T00:00:00Z', 'outside the mission'),
    ('2027-09-01T00:00:00Z', '2027-10-01T00:00:00Z', 'outside the mission'),
    ('2025-12-01T00:00:00Z', '2025-12-01T12:00:00Z', 'shorter than a day'),
    ('2025-12-10T00:00:00Z', '2025-12-01T00:00:00Z', 'is not after --start'),
    ('2025-12-10T00:00:00Z', '2025-12-10T00:00:00Z', 'is not after --start'),
    ('2025-12-01T03:00:00Z', '2025-12-05T00:00:00Z', 'starts at 00:00 UTC'),
    ('yesterday', '2025-12-05T00:00:00Z', 'not an ISO-8601'),
])
def test_plan_refuses_dates_the_mission_cannot_plan(start, end, message, capsys, tmp_path):
    assert main(['--start', start, '--end', end, '--method', 'baseline',
                 '--out', str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert message in err and 'Traceback' not in err
    assert not any(tmp_path.iterdir())                       # nothing was planned or written


def test_plan_needs_both_ends_of_a_custom_horizon(capsys):
    assert main(['--start', '2025-12-01T00:00:00Z', '--method', 'baseline']) == 2
    assert 'needs both --start and --end' in capsys.readouterr().err
