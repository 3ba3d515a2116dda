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
"""The GeoCoronal Imager model: two channels, each a 6-position filter wheel.

Loads config/instrument.yaml (a modelled instrument, not mission data) into
frozen records. Each open filter carries its pre-launch responsivity p(lambda)
on its wavelength grid: the effective area in cm^2 (counts per incident photon
per cm^2), i.e. the prior p_{c,f} of the paper's retrieval and the r of the
forward model S = L r + w.
"""

from __future__ import annotations

import os
import types
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Tuple

import numpy as np
import yaml

from .paths import find_data_file
from .schedule import CHANNELS

WHEEL_POSITIONS = 6
SHAPES = ('bandpass', 'longpass')


@dataclass(frozen=True)
class Filter:
    """One filter-wheel position of one channel."""

    name: str
    position: int
    blocked: bool
    description: str = ''
    shape: str = ''                       # 'bandpass' | 'longpass' ('' if blocked)
    shape_params: Mapping[str, float] = field(default_factory=dict, compare=False)
    peak_area_cm2: float = 0.0
    background_rate: float = 0.0          # sky counts/s in the stellar aperture
    critical_wavelengths_nm: Tuple[float, ...] = ()    # Lambda_f of the cost J
    # Grid and p(lambda) in cm^2; read-only arrays, empty for the blocked position.
    wavelengths_nm: np.ndarray = field(default_factory=lambda: np.zeros(0),
                                       compare=False, repr=False)
    responsivity: np.ndarray = field(default_factory=lambda: np.zeros(0),
                                     compare=False, repr=False)

    @property
    def critical_indices(self) -> np.ndarray:
        """Indices of Lambda_f in wavelengths_nm."""
        return np.array([int(np.argmin(np.abs(self.wavelengths_nm - w)))
                         for w in self.critical_wavelengths_nm], dtype=int)


@dataclass(frozen=True)
class Channel:
    """One GCI channel (NFI or WFI) and its wheel, ordered by position."""

    name: str
    description: str
    dark_rate: float                      # detector counts/s in the stellar aperture
    filters: Tuple[Filter, ...]

    def filter(self, name: str) -> Filter:
        for f in self.filters:
            if f.name == name:
                return f
        raise KeyError(f'{self.name} has no filter {name!r}')

    @property
    def open_filters(self) -> Tuple[Filter, ...]:
        return tuple(f for f in self.filters if not f.blocked)

    @property
    def blocked_filter(self) -> Filter:
        return next(f for f in self.filters if f.blocked)


@dataclass(frozen=True)
class Instrument:
    """Both channels plus the exposure rules the star times depend on."""

    channels: Tuple[Channel, ...]
    snr_required: float                   # SCI-2
    max_exposure: int                     # INST-3, seconds
    time_step: int                        # planning grid, seconds
    max_channel_integration: int          # beyond this a star is too faint, seconds

    def channel(self, name: str) -> Channel:
        for c in self.channels:
            if c.name == name:
                return c
        raise KeyError(f'no channel {name!r}')

    def open_combinations(self) -> List[Tuple[Channel, Filter]]:
        """Return the open (channel, filter) pairs, channel then wheel order."""
        return [(c, f) for c in self.channels for f in c.open_filters]

    def filter_names(self) -> Dict[str, Tuple[str, ...]]:
        """Return the mapping channel -> wheel positions, as MissionRules.filters."""
        return {c.name: tuple(f.name for f in c.filters) for c in self.channels}

    def blocked_names(self) -> Dict[str, str]:
        """Return the mapping channel -> dark position, as MissionRules.blocked_filter."""
        return {c.name: c.blocked_filter.name for c in self.channels}


# --------------------------------------------------------------------------
# Filter curves
# --------------------------------------------------------------------------

def wavelength_grid(start_nm: float, stop_nm: float, step_nm: float) -> np.ndarray:
    """Bin centres start..stop inclusive."""
    n = int(round((stop_nm - start_nm) / step_nm)) + 1
    return start_nm + step_nm * np.arange(n)


def transmission(shape: str, params: Mapping[str, float], wl: np.ndarray) -> np.ndarray:
    """Unit-peak filter shape.

    bandpass: super-Gaussian exp(-ln2 |2(l - center)/fwhm|^(2 order)), the
    flat-topped profile of a multilayer interference filter.
    longpass: logistic cut-on at edge_nm (50 %) of width edge_width_nm, the
    absorption edge of a crystal window.
    """
    if shape == 'bandpass':
        z = np.abs(2.0 * (wl - params['center_nm']) / params['fwhm_nm'])
        return np.exp(-np.log(2.0) * z ** (2.0 * params.get('order', 1.0)))
    if shape == 'longpass':
        return 1.0 / (1.0 + np.exp(-(wl - params['edge_nm']) / params['edge_width_nm']))
    raise ValueError(f'unknown filter shape {shape!r}')


def detector_qe(wl: np.ndarray, qe: Mapping[str, float]) -> np.ndarray:
    """Relative photocathode QE: exponential red fall-off from ref_nm."""
    return np.exp(-(wl - qe['ref_nm']) / qe['efold_nm'])


# --------------------------------------------------------------------------
# Loading
# --------------------------------------------------------------------------

def _need(d: Mapping[str, Any], key: str, where: str) -> Any:
    if not isinstance(d, Mapping) or key not in d:
        raise ValueError(f'instrument config: missing key {where}.{key}')
    return d[key]


def _number(d: Mapping[str, Any], key: str, where: str, *, positive: bool = False,
            non_negative: bool = False, default: Optional[float] = None) -> float:
    if default is not None and (not isinstance(d, Mapping) or key not in d):
        return float(default)
    v = _need(d, key, where)
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError(f'instrument config: {where}.{key} must be a number, got {v!r}')
    v = float(v)
    if not np.isfinite(v):
        raise ValueError(f'instrument config: {where}.{key} must be finite, got {v}')
    if positive and v <= 0:
        raise ValueError(f'instrument config: {where}.{key} must be > 0, got {v}')
    if non_negative and v < 0:
        raise ValueError(f'instrument config: {where}.{key} must be >= 0, got {v}')
    return v


def _grid(spec: Mapping[str, Any], where: str) -> np.ndarray:
    start = _number(spec, 'start_nm', where, positive=True)
    stop = _number(spec, 'stop_nm', where, positive=True)
    step = _number(spec, 'step_nm', where, positive=True)
    if stop <= start:
        raise ValueError(f'instrument config: {where}.stop_nm must exceed start_nm')
    return wavelength_grid(start, stop, step)


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.flags.writeable = False
    return a


def _filter(spec: Mapping[str, Any], where: str, grid: np.ndarray,
            qe: Mapping[str, float]) -> Filter:
    name = _need(spec, 'name', where)
    if not isinstance(name, str) or not name:
        raise ValueError(f'instrument config: {where}.name must be a non-empty string')
    position = _need(spec, 'position', where)
    if isinstance(position, bool) or not isinstance(position, int) \
            or not 0 <= position < WHEEL_POSITIONS:
        raise ValueError(f'instrument config: {where}.position must be an integer '
                         f'0..{WHEEL_POSITIONS - 1}, got {position!r}')
    blocked = spec.get('blocked', False)
    if not isinstance(blocked, bool):
        raise ValueError(f'instrument config: {where}.blocked must be true or false')
    description = str(spec.get('description', ''))
    if blocked:
        return Filter(name=name, position=position, blocked=True, description=description)

    shape = _need(spec, 'shape', where)
    if shape not in SHAPES:
        raise ValueError(f'instrument config: {where}.shape must be one of {SHAPES}, '
                         f'got {shape!r}')
    keys = ('center_nm', 'fwhm_nm') if shape == 'bandpass' else ('edge_nm', 'edge_width_nm')
    params = {k: _number(spec, k, where, positive=True) for k in keys}
    if shape == 'bandpass':
        params['order'] = _number(spec, 'order', where, positive=True, default=1.0)
    area = _number(spec, 'peak_area_cm2', where, positive=True)
    background = _number(spec, 'background_rate', where, non_negative=True)
    if 'wavelength_grid' in spec:
        grid = _grid(spec['wavelength_grid'], f'{where}.wavelength_grid')
    crit = _need(spec, 'critical_wavelengths_nm', where)
    if not isinstance(crit, list) or not crit:
        raise ValueError(f'instrument config: {where}.critical_wavelengths_nm '
                         f'must be a non-empty list')
    half_step = 0.5 * (grid[1] - grid[0]) if grid.size > 1 else 0.5
    for w in crit:
        if isinstance(w, bool) or not isinstance(w, (int, float)) \
                or np.min(np.abs(grid - w)) > 1e-6 * half_step + 1e-9:
            raise ValueError(f'instrument config: {where}.critical_wavelengths_nm: '
                             f'{w!r} is not a point of the wavelength grid')
    curve = transmission(shape, params, grid) * detector_qe(grid, qe)
    curve = area * curve / curve.max()
    return Filter(name=name, position=position, blocked=False, description=description,
                  shape=shape, shape_params=types.MappingProxyType(params), peak_area_cm2=area,
                  background_rate=background,
                  critical_wavelengths_nm=tuple(float(w) for w in crit),
                  wavelengths_nm=_readonly(grid), responsivity=_readonly(curve))


def _channel(name: str, spec: Mapping[str, Any], default_grid: np.ndarray) -> Channel:
    where = f'channels.{name}'
    dark = _number(spec, 'dark_rate', where, non_negative=True)
    qe_spec = _need(spec, 'detector_qe', where)
    qe = {'ref_nm': _number(qe_spec, 'ref_nm', f'{where}.detector_qe', positive=True),
          'efold_nm': _number(qe_spec, 'efold_nm', f'{where}.detector_qe', positive=True)}
    grid = _grid(spec['wavelength_grid'], f'{where}.wavelength_grid') \
        if 'wavelength_grid' in spec else default_grid
    specs = _need(spec, 'filters', where)
    if not isinstance(specs, list):
        raise ValueError(f'instrument config: {where}.filters must be a list')
    if len(specs) != WHEEL_POSITIONS:
        raise ValueError(f'instrument config: {where}.filters must list {WHEEL_POSITIONS} '
                         f'wheel positions, got {len(specs)}')
    filters = [_filter(s, f'{where}.filters[{n}]', grid, qe) for n, s in enumerate(specs)]
    n_blocked = sum(f.blocked for f in filters)
    if n_blocked != 1:
        raise ValueError(f'instrument config: {where}.filters must have exactly one '
                         f'blocked position, got {n_blocked}')
    for attr in ('name', 'position'):
        values = [getattr(f, attr) for f in filters]
        if len(set(values)) != len(values):
            raise ValueError(f'instrument config: {where}.filters: duplicate {attr} in {values}')
    filters.sort(key=lambda f: f.position)
    return Channel(name=name, description=str(spec.get('description', '')),
                   dark_rate=dark, filters=tuple(filters))


def parse_instrument(cfg: Mapping[str, Any]) -> Instrument:
    """Build the Instrument from an already-parsed config mapping."""
    if not isinstance(cfg, Mapping):
        raise ValueError('instrument config: top level must be a mapping')
    snr = _number(cfg, 'snr_required', 'instrument', positive=True)
    limits = {}
    for key in ('max_exposure_s', 'time_step_s', 'max_channel_integration_s'):
        v = _number(cfg, key, 'instrument', positive=True)
        if v != int(v):
            raise ValueError(f'instrument config: instrument.{key} must be whole seconds, got {v}')
        limits[key] = int(v)
    grid = _grid(_need(cfg, 'wavelength_grid', 'instrument'), 'instrument.wavelength_grid')
    chans = _need(cfg, 'channels', 'instrument')
    if not isinstance(chans, Mapping) or set(chans) != set(CHANNELS):
        got = sorted(chans) if isinstance(chans, Mapping) else chans
        raise ValueError(f'instrument config: instrument.channels must be exactly '
                         f'{list(CHANNELS)}, got {got}')
    channels = tuple(_channel(n, chans[n], grid) for n in CHANNELS)
    return Instrument(channels=channels, snr_required=snr,
                      max_exposure=limits['max_exposure_s'],
                      time_step=limits['time_step_s'],
                      max_channel_integration=limits['max_channel_integration_s'])


def load_instrument(path: Optional[os.PathLike] = None) -> Instrument:
    """Read config/instrument.yaml (or `path`); ValueError names a broken key."""
    if path is None:
        path = find_data_file('config/instrument.yaml')
    path = Path(path)
    with open(path) as fh:
        try:
            cfg = yaml.safe_load(fh)
        except yaml.YAMLError as exc:
            raise ValueError(f'{path}: not valid YAML: {exc}') from exc
    try:
        return parse_instrument(cfg)
    except ValueError as exc:
        raise ValueError(f'{path}: {exc}') from exc
