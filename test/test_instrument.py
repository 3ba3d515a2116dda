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
"""config/instrument.yaml loads into the GCI model, and a broken one says why."""

import copy
import pathlib

import numpy as np
import pytest
import yaml

from carruthers_ros.model.instrument import load_instrument, parse_instrument
from carruthers_ros.model.schedule import CHANNELS

pytestmark = pytest.mark.unit

CONFIG = pathlib.Path(__file__).resolve().parents[1] / 'config' / 'instrument.yaml'


@pytest.fixture(scope='module')
def raw():
    with open(CONFIG) as fh:
        return yaml.safe_load(fh)


@pytest.fixture(scope='module')
def inst():
    return load_instrument(CONFIG)


def _filters(cfg, channel):
    return cfg['channels'][channel]['filters']


def test_two_channels_six_positions_one_blocked(inst):
    assert tuple(c.name for c in inst.channels) == CHANNELS
    for ch in inst.channels:
        assert len(ch.filters) == 6
        assert [f.position for f in ch.filters] == list(range(6))
        assert sum(f.blocked for f in ch.filters) == 1
        assert ch.blocked_filter.blocked


def test_exactly_ten_open_combinations(inst):
    combos = inst.open_combinations()
    assert len(combos) == 10
    assert len({(c.name, f.name) for c, f in combos}) == 10


def test_rule_constants(inst):
    assert inst.snr_required == 40
    assert inst.max_exposure == 3600
    assert inst.time_step == 30


def test_mission_rules_views(inst):
    names = inst.filter_names()
    blocked = inst.blocked_names()
    for ch in CHANNELS:
        assert len(names[ch]) == 6
        assert blocked[ch] in names[ch]


def test_responsivity_on_grid(inst):
    for ch, f in inst.open_combinations():
        wl, p = f.wavelengths_nm, f.responsivity
        assert wl.shape == p.shape and wl.size >= 60
        assert wl[0] == 115 and wl[-1] == 180
        assert np.all(p >= 0) and np.all(np.isfinite(p))
        assert p.max() == pytest.approx(f.peak_area_cm2)
        assert not p.flags.writeable
        assert len(f.critical_wavelengths_nm) > 0
        assert np.allclose(wl[f.critical_indices], f.critical_wavelengths_nm)


def test_filter_shapes_behave(inst):
    nfi = inst.channel('NFI')
    lya = nfi.filter('LYA')
    wl = lya.wavelengths_nm
    assert 117.0 <= wl[np.argmax(lya.responsivity)] <= 126.0
    assert lya.responsivity[wl == 122.0][0] > 0.8 * lya.peak_area_cm2
    assert lya.responsivity[wl == 150.0][0] < 1e-6 * lya.peak_area_cm2
    caf2 = nfi.filter('CAF2')
    # The CaF2 window blocks Ly-alpha and passes 130 nm.
    assert caf2.responsivity[wl == 121.0][0] < 0.1 * caf2.peak_area_cm2
    assert caf2.responsivity[wl == 130.0][0] > 0.5 * caf2.peak_area_cm2


def test_blocked_has_no_curve(inst):
    for ch in inst.channels:
        assert ch.blocked_filter.responsivity.size == 0


def test_missing_blocked_position(raw):
    cfg = copy.deepcopy(raw)
    for f in _filters(cfg, 'NFI'):
        if f.get('blocked'):
            f.update(blocked=False, shape='bandpass', center_nm=150, fwhm_nm=10,
                     peak_area_cm2=1e-3, background_rate=0.0,
                     critical_wavelengths_nm=[150])
    with pytest.raises(ValueError, match=r'channels\.NFI\.filters.*exactly one blocked.*got 0'):
        parse_instrument(cfg)


def test_two_blocked_positions(raw):
    cfg = copy.deepcopy(raw)
    _filters(cfg, 'WFI')[2] = {'name': 'DARK2', 'position': 2, 'blocked': True}
    with pytest.raises(ValueError, match=r'channels\.WFI\.filters.*exactly one blocked.*got 2'):
        parse_instrument(cfg)


def test_negative_area(raw):
    cfg = copy.deepcopy(raw)
    _filters(cfg, 'NFI')[1]['peak_area_cm2'] = -0.001
    with pytest.raises(ValueError,
                       match=r'channels\.NFI\.filters\[1\]\.peak_area_cm2 must be > 0'):
        parse_instrument(cfg)


def test_missing_key_is_named(raw):
    cfg = copy.deepcopy(raw)
    del _filters(cfg, 'WFI')[3]['edge_nm']
    with pytest.raises(ValueError, match=r'missing key channels\.WFI\.filters\[3\]\.edge_nm'):
        parse_instrument(cfg)
    cfg = copy.deepcopy(raw)
    del cfg['snr_required']
    with pytest.raises(ValueError, match=r'instrument\.snr_required'):
        parse_instrument(cfg)


def test_wrong_wheel_size_and_channels(raw):
    cfg = copy.deepcopy(raw)
    _filters(cfg, 'NFI').pop()
    with pytest.raises(ValueError, match=r'channels\.NFI\.filters must list 6'):
        parse_instrument(cfg)
    cfg = copy.deepcopy(raw)
    cfg['channels']['XFI'] = cfg['channels'].pop('WFI')
    with pytest.raises(ValueError, match=r'instrument\.channels'):
        parse_instrument(cfg)


def test_critical_wavelength_off_grid(raw):
    cfg = copy.deepcopy(raw)
    _filters(cfg, 'NFI')[1]['critical_wavelengths_nm'] = [121.3]
    with pytest.raises(ValueError, match=r'critical_wavelengths_nm.*121\.3'):
        parse_instrument(cfg)


def test_file_error_names_path(raw, tmp_path):
    cfg = copy.deepcopy(raw)
    _filters(cfg, 'NFI')[2]['background_rate'] = -1
    path = tmp_path / 'broken.yaml'
    path.write_text(yaml.safe_dump(cfg))
    with pytest.raises(ValueError, match=r'broken\.yaml.*background_rate must be >= 0'):
        load_instrument(path)
