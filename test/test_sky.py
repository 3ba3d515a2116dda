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
"""Sun geometry, halo orbit and power regimes (carruthers_ros/model/sky.py)."""

import copy
from pathlib import Path

import numpy as np
import pytest

import astropy.units as u
from astropy.coordinates import CartesianRepresentation, GCRS, GeocentricTrueEcliptic
from astropy.time import Time

from carruthers_ros.model import sky
from carruthers_ros.model.regimes import FORBIDDEN, PowerRegimeTable

pytestmark = pytest.mark.unit

T0 = '2025-11-10T00:00:00'
T1 = '2026-01-10T00:00:00'
STARS = Path(__file__).resolve().parents[1] / 'data' / 'stars.csv'


@pytest.fixture(scope='module')
def geometry():
    return sky.load_geometry()


def _anti_sun_radec(t_utc):
    sun = sky.sun_position_km(Time([t_utc], scale='utc'))[0]
    v = -sun / np.linalg.norm(sun)
    return np.degrees(np.arctan2(v[1], v[0])) % 360, np.degrees(np.arcsin(v[2]))


def test_earth_is_regime1_over_the_two_month_horizon():
    table = sky.build_regime_table(T0, T1, sky.earth_target())
    assert table.n_steps == 175_680
    assert (table.regime[0] == 1).all()


def test_earth_is_regime1_over_a_full_halo_period(geometry):
    grid = sky.SkyGrid('2026-01-08T00:00:00', '2026-07-06T00:00:00',
                       sky.earth_target())
    angles = grid.panel_angles(np.arange(0, grid.horizon, 3600.0))[0]
    assert angles.max() < geometry['regimes']['regime1_max_deg']
    # Off the Sun-Earth line, as a halo is (not parked on L1).
    assert angles.min() > 2.0


def test_star_at_anti_sun_is_regime1_and_star_at_sun_is_forbidden():
    ra, dec = _anti_sun_radec('2025-12-01T12:00:00')
    targets = {
        'star:anti': {'kind': 'fixed', 'ra_deg': ra, 'dec_deg': dec},
        'star:sun': {'kind': 'fixed', 'ra_deg': (ra + 180) % 360, 'dec_deg': -dec},
        'star:near_sun': {'kind': 'fixed', 'ra_deg': (ra + 180) % 360,
                          'dec_deg': -dec + 20},
    }
    table = sky.build_regime_table('2025-12-01T00:00:00', '2025-12-02T00:00:00',
                                   targets)
    assert (table.regime[table.index['star:anti']] == 1).all()
    assert (table.regime[table.index['star:sun']] == FORBIDDEN).all()
    assert (table.regime[table.index['star:near_sun']] == FORBIDDEN).all()
    assert table.seconds_in_regime('star:anti', 1, 0, 86400) == 86400


def test_sun_ecliptic_longitude_at_december_solstice():
    # Solstice 2025-12-21 15:03 UTC: apparent longitude 270 deg of date.
    t = Time('2025-12-21T15:03:00', scale='utc')
    xyz = sky.sun_position_km(Time([t]))[0]
    c = GCRS(CartesianRepresentation(xyz * u.km), obstime=t)
    ecl = c.transform_to(GeocentricTrueEcliptic(obstime=t, equinox=t))
    assert abs(ecl.lon.deg - 270.0) < 0.02
    assert abs(ecl.lat.deg) < 0.01
    assert 0.98 < np.linalg.norm(xyz) / 1.495978707e8 < 0.99  # near perihelion


def test_interpolated_angles_match_direct_evaluation(geometry):
    targets = {
        'earth': {'kind': 'earth'},
        'moon': {'kind': 'body', 'body': 'moon'},
        'jupiter': {'kind': 'body', 'body': 'jupiter'},
        'star': {'kind': 'fixed', 'ra_deg': 83.8, 'dec_deg': -5.4},
    }
    t0, t1 = '2025-12-03T00:00:00', '2025-12-03T06:00:00'
    grid = sky.SkyGrid(t0, t1, targets)
    seconds = np.arange(0, grid.horizon + 1, 30.0)
    exact = sky.exact_panel_angles(t0, seconds, targets)
    interp = grid.panel_angles(seconds)
    bound = sky.interpolation_error_bound_deg(geometry['sampling']['node_step_s'])
    assert bound < 1e-3
    err = np.abs(exact - interp).max(axis=1)
    assert (err <= bound).all(), dict(zip(targets, err))
    # Node times are exact.
    np.testing.assert_allclose(interp[:, ::60], exact[:, ::60], atol=1e-9)


def test_halo_orbit_stays_about_1p5e6_km_sunward(geometry):
    days = np.arange(0, 178, 1.0)
    times = Time('2026-01-08T00:00:00', scale='utc') + days * u.day
    sc = sky.spacecraft_position_km(geometry, times)
    sun = sky.sun_position_km(times)
    dist = np.linalg.norm(sc, axis=1)
    assert 1.25e6 < dist.min() and dist.max() < 1.75e6
    assert abs(dist.mean() / 1.5e6 - 1) < 0.1
    sunward = np.sum(sc * sun, axis=1) / np.linalg.norm(sun, axis=1)
    h = geometry['halo']
    d = geometry['l1']['distance_km']
    assert (np.abs(sunward - d) <= h['ax_km'] * 1.01).all()
    # Out-of-ecliptic excursion reaches +-az.
    z = sc @ sky.ECLIPTIC_POLE
    assert abs(np.abs(z).max() / h['az_km'] - 1) < 0.01


def test_regime_table_agrees_with_thresholds_at_random_samples(geometry):
    rng = np.random.default_rng(7)
    ra0, dec0 = _anti_sun_radec('2025-12-10T00:00:00')
    targets = {'earth': {'kind': 'earth'}, 'moon': {'kind': 'body', 'body': 'moon'}}
    # Stars scattered over 0..60 deg from anti-Sun, so every regime occurs.
    for n in range(40):
        targets[f'star:{n}'] = {'kind': 'fixed',
                                'ra_deg': ra0 + rng.uniform(-60, 60),
                                'dec_deg': float(np.clip(dec0 + rng.uniform(-50, 50), -89, 89))}
    t0, t1 = '2025-12-09T00:00:00', '2025-12-11T00:00:00'
    table = sky.build_regime_table(t0, t1, targets)
    assert set(np.unique(table.regime)) == {0, 1, 2, 3}
    ti = rng.integers(0, len(targets), 300)
    cells = rng.integers(0, table.n_steps, 300)
    names = list(targets)
    r = geometry['regimes']
    limits = np.array([r['regime1_max_deg'], r['regime2_max_deg'], r['regime3_max_deg']])
    # Exact evaluation at both ends of each sampled cell.
    ends = np.concatenate([cells * 30.0, cells * 30.0 + 30])
    exact = sky.exact_panel_angles(t0, ends, targets)
    n = len(cells)
    for k in range(n):
        worst = max(exact[ti[k], k], exact[ti[k], n + k])
        expected = sky.classify(worst, geometry)
        got = table.regime_at(names[ti[k]], int(cells[k]) * 30 + 15)
        if got != expected:
            # Only interpolation-sized disagreements right at a limit.
            assert np.abs(limits - worst).min() < 1e-3


def test_calibration_targets_are_18_and_each_imageable_in_month_one():
    cal = sky.load_calibration_targets()
    assert len(cal) == 18
    assert all(name.startswith('cal:') for name in cal)
    table = sky.build_regime_table(T0, '2025-12-10T00:00:00', cal)
    runs = sky.longest_visible_run(table)
    short = {t: r / 3600 for t, r in zip(table.targets, runs) if r < 6 * 3600}
    assert not short, short


@pytest.mark.skipif(not STARS.exists(), reason='data/stars.csv not built')
def test_visible_star_count_near_the_papers_321():
    stars = sky.load_star_targets(STARS)
    grid = sky.SkyGrid(T0, T1, stars)
    # Hourly samples: a star visible for >= 3 h shows in >= 3 of them (or 2).
    angles = grid.panel_angles(np.arange(0, grid.horizon + 1, 3600.0))
    limit = sky.load_geometry()['regimes']['regime3_max_deg']
    visible = int(((angles <= limit).sum(axis=1) >= 3).sum())
    assert 280 <= visible <= 400, visible


def test_cache_round_trip(tmp_path):
    targets = {'earth': {'kind': 'earth'},
               'star:x': {'kind': 'fixed', 'ra_deg': 70.0, 'dec_deg': 20.0}}
    t0, t1 = '2025-12-01T00:00:00', '2025-12-01T06:00:00'
    a = sky.build_regime_table(t0, t1, targets, cache_dir=tmp_path)
    files = list(tmp_path.glob('regimes-*.npz'))
    assert len(files) == 1
    b = sky.build_regime_table(t0, t1, targets, cache_dir=tmp_path)
    np.testing.assert_array_equal(a.regime, b.regime)
    # Another geometry is another key.
    g = copy.deepcopy(sky.load_geometry())
    g['regimes']['regime1_max_deg'] = 29.0
    sky.build_regime_table(t0, t1, targets, geometry=g, cache_dir=tmp_path)
    assert len(list(tmp_path.glob('regimes-*.npz'))) == 2


@pytest.mark.parametrize('mutate, key', [
    (lambda g: g['regimes'].pop('regime2_max_deg'), 'regimes.regime2_max_deg'),
    (lambda g: g['halo'].update(ay_km='big'), 'halo.ay_km'),
    (lambda g: g['halo'].update(period_days=0), 'halo.period_days'),
    (lambda g: g['halo'].update(epoch_utc='not a date'), 'halo.epoch_utc'),
    (lambda g: g['regimes'].update(regime3_max_deg=200), 'regimes.regime3_max_deg'),
    (lambda g: g['regimes'].update(regime2_max_deg=20), 'regimes.regime1_max_deg'),
    (lambda g: g['solar_panel'].update(normal='boresight'), 'solar_panel.normal'),
    (lambda g: g['l1'].update(distance_kms=1.5e6), 'l1.distance_kms'),
    (lambda g: g.pop('sampling'), 'sampling'),
])
def test_broken_geometry_config_names_the_key(mutate, key):
    g = copy.deepcopy(sky.load_geometry())
    mutate(g)
    with pytest.raises(ValueError, match=key.replace('.', r'\.')):
        sky.load_geometry(g)
    with pytest.raises(ValueError, match=key.replace('.', r'\.')):
        sky.build_regime_table(T0, '2025-11-10T01:00:00', sky.earth_target(), g)


def test_bad_targets_and_grids_are_rejected():
    with pytest.raises(ValueError, match='ra_deg'):
        sky.build_regime_table(T0, '2025-11-10T01:00:00', {'star:x': {'kind': 'fixed'}})
    with pytest.raises(ValueError, match='body'):
        sky.build_regime_table(T0, '2025-11-10T01:00:00',
                               {'cal:sun': {'kind': 'body', 'body': 'sun'}})
    with pytest.raises(ValueError, match='multiple'):
        sky.build_regime_table(T0, '2025-11-10T00:00:45', sky.earth_target())


def test_longest_visible_run():
    regime = np.array([[0, 1, 2, 3, 0, 1, 1, 0],
                       [0, 0, 0, 0, 0, 0, 0, 0],
                       [1, 1, 1, 1, 1, 1, 1, 1]], dtype=np.int8)
    table = PowerRegimeTable(['a', 'b', 'c'], regime, step=30)
    assert list(sky.longest_visible_run(table)) == [90, 0, 240]
    assert sky.visible_targets(table, 90) == ['a', 'c']
