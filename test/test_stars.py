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
"""The calibration-star catalog, its FUV flux model and the SCI-2 times."""

import csv
import dataclasses
import pathlib

import numpy as np
import pytest

from carruthers_ros.model.instrument import load_instrument
from carruthers_ros.model.stars import (
    CSV_COLUMNS, Star, channel_totals, deredden, fuv_photon_flux, load_stars,
    reddening_prior, required_integration, required_seconds,
    teff_from_intrinsic_colour, too_faint, v_from_hp)

pytestmark = pytest.mark.unit

ROOT = pathlib.Path(__file__).resolve().parents[1]
WL = np.arange(115.0, 181.0)


@pytest.fixture(scope='module')
def stars():
    return load_stars()


@pytest.fixture(scope='module')
def inst():
    return load_instrument()


def star(v=5.0, teff=20000.0, ebv=0.0, hip=1):
    return Star(hip=hip, name='test', ra_deg=0.0, dec_deg=0.0, hp_mag=v, v_mag=v,
                b_v=-0.2, teff_k=teff, ebv=ebv)


def test_catalog_header_and_size(stars):
    with open(ROOT / 'data' / 'stars.csv', newline='') as fh:
        assert tuple(next(csv.reader(fh))) == CSV_COLUMNS
    assert 800 <= len(stars) <= 1500
    assert (ROOT / 'data' / 'stars.csv').stat().st_size < 200_000


def test_catalog_contents(stars):
    targets = [s.target for s in stars]
    assert len(set(targets)) == len(targets)
    assert all(t.startswith('star:HIP') and t[8:].isdigit() for t in targets)
    ra = np.array([s.ra_deg for s in stars])
    dec = np.array([s.dec_deg for s in stars])
    assert np.all((ra >= 0) & (ra < 360)) and np.all(np.abs(dec) <= 90)
    # All-sky: both hemispheres and every quadrant of right ascension.
    assert (dec > 0).any() and (dec < 0).any()
    assert len(np.unique((ra // 90).astype(int))) == 4
    assert all(s.b_v < 0 and s.teff_k >= 9700 and s.ebv >= 0 for s in stars)
    assert all(s.source in ('hip2', 'hip2+calspec') for s in stars)


def test_flux_scales_with_v():
    f = fuv_photon_flux([star(v=5.0), star(v=7.5)], WL)
    assert f.shape == (2, WL.size)
    assert np.allclose(f[1] / f[0], 10 ** (-0.4 * 2.5), rtol=1e-12)


def test_hotter_star_brighter_in_fuv_at_fixed_v():
    f = fuv_photon_flux([star(teff=12000.0), star(teff=25000.0)], WL)
    assert np.all(f[1] > f[0])


def test_extinction_reduces_fuv_flux():
    f = fuv_photon_flux([star(ebv=0.0), star(ebv=0.1)], WL)
    assert np.all(f[1] < f[0])
    # At fixed observed V the star is A_V = 0.31 mag brighter intrinsically;
    # the steeper FUV extinction must still take more than that back.
    assert np.all(f[1] / f[0] < 10 ** (-0.4 * 0.31))


def test_interstellar_lyman_alpha_trough():
    f = fuv_photon_flux([star(ebv=0.05)], WL)[0]
    i = int(np.argmin(np.abs(WL - 122.0)))
    assert f[i] < 0.5 * np.sqrt(f[i - 3] * f[i + 3])


def test_visible_flux_normalisation():
    # A V = 0 star at 550 nm: 3.63e-9 erg/s/cm^2/A -> photons/s/cm^2/nm.
    f = fuv_photon_flux([star(v=0.0)], [550.0], bin_width_nm=1e-3)[0, 0]
    energy = 6.62607015e-27 * 2.99792458e10 / 550e-7
    assert f == pytest.approx(3.63e-9 * 10 / energy, rel=1e-3)


def test_colour_relations():
    t = teff_from_intrinsic_colour([-0.30, -0.2, -0.1, 0.0])
    assert np.all(np.diff(t) < 0) and 9000 < t[-1] < 10000 and t[0] > 30000
    assert teff_from_intrinsic_colour(-0.5) == teff_from_intrinsic_colour(-0.318)
    assert reddening_prior(50.0, 0.0) == 0.0                  # inside the Local Bubble
    assert reddening_prior(1000.0, 0.0) > reddening_prior(1000.0, 60.0) > 0
    bv0, ebv = deredden([-0.25, -0.10], [0.05, 0.30])
    assert np.allclose(bv0 + ebv, [-0.25, -0.10]) and np.all(ebv >= 0)
    assert v_from_hp(1.0, 0.0) == pytest.approx(1.0)
    assert v_from_hp(1.0, -0.2) > 1.0                         # Hp is bluer than V


def test_required_seconds_grid():
    t = required_seconds(np.array([100.0, 1.0, 0.1, 0.0]), 0.1, 40, 30)
    assert np.all(t % 30 == 0) and np.all(t > 0)
    assert t[0] == 30 and t[1] == 1770 and t[-1] > 10 ** 10
    # exactly on the grid stays there: R = 1, B = 0 needs 1600 s -> 1620.
    assert required_seconds(1.0, 0.0, 40, 30) == 1620
    assert required_seconds(1600 / 1200, 0.0, 40, 30) == 1200


def test_required_integration_keys_and_grid(stars, inst):
    req = required_integration(stars[:50], inst, exclude_too_faint=False)
    combos = {(c.name, f.name) for c, f in inst.open_combinations()}
    assert len(req) == 50 * 10
    assert {(ch, f) for _, ch, f in req} == combos
    assert all(isinstance(v, int) and v > 0 and v % 30 == 0 for v in req.values())


def test_brighter_star_needs_less_time(inst):
    faint, bright = star(v=6.0, hip=1), star(v=4.0, hip=2)
    req = required_integration([faint, bright], inst, exclude_too_faint=False)
    for ch, f in inst.open_combinations():
        t_faint = req[(faint.target, ch.name, f.name)]
        t_bright = req[(bright.target, ch.name, f.name)]
        assert t_bright < t_faint


def test_too_faint_excluded(inst):
    ok, dim = star(v=3.0, hip=1), star(v=9.5, teff=11000.0, ebv=0.2, hip=2)
    assert too_faint([ok, dim], inst) == [dim.target]
    req = required_integration([ok, dim], inst)
    assert {t for t, _, _ in req} == {ok.target}


def test_catalog_blocks_in_paper_regime(stars, inst):
    totals = channel_totals(stars, inst)
    block = np.maximum(totals['NFI'], totals['WFI']) / 3600.0
    assert 1.0 <= np.median(block) <= 3.0
    assert np.percentile(block, 10) < 0.5                     # bright stars are quick
    assert np.mean(block > 4.0) < 0.2                          # few too faint


def test_star_is_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        star().v_mag = 1.0
