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
"""Sun geometry, the L1 halo orbit, target directions and power regimes.

Frame: GCRS, Cartesian, km. Its axes are ICRS-aligned, so Hipparcos ICRS
directions are used as they are (aberration, <=0.006 deg, is ignored). The
Sun, Moon and planets come from astropy's builtin ephemeris (erfa; no
download). The spacecraft is Earth + (L1 offset + halo) in a frame built from
the geocentric Sun and the J2000 ecliptic pole (config/geometry.yaml).

Panel angle of a target: the angle between the panel normal (= -boresight)
and the spacecraft-to-Sun line, i.e. the boresight's angle from the anti-Sun
point. Regime 1/2/3/FORBIDDEN follow from thresholds on it.

Speed: all geometry is evaluated on a coarse node grid (default 30 min) and
the unit vectors are linearly interpolated (then renormalised) to the 30 s
planning grid. See `interpolation_error_bound_deg` for the error.
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import os
from pathlib import Path
from typing import Any, Dict, List, Mapping, Sequence, Union

import numpy as np
import yaml

from astropy.utils import iers

# Never reach the network: the bundled IERS tables cover the horizon.
iers.conf.auto_download = False

import astropy.units as u  # noqa: E402
from astropy.coordinates import (  # noqa: E402
    BarycentricMeanEcliptic, SkyCoord, get_body, get_sun,
    solar_system_ephemeris)
from astropy.time import Time, TimeDelta  # noqa: E402

from .paths import find_data_file  # noqa: E402
from .regimes import FORBIDDEN, PowerRegimeTable  # noqa: E402
from .schedule import EARTH  # noqa: E402

DEFAULT_GEOMETRY = 'config/geometry.yaml'                 # via paths.find_data_file
DEFAULT_CALIBRATION_TARGETS = 'config/calibration_targets.yaml'

# Bump when the model changes so that stale cache entries are not reused.
MODEL_VERSION = 1

# J2000 mean obliquity (IAU 2006): the ecliptic pole moves <1"/yr, so a fixed
# pole is exact enough for the halo frame.
_OBLIQUITY = math.radians(23.439279444)
ECLIPTIC_POLE = np.array([0.0, -math.sin(_OBLIQUITY), math.cos(_OBLIQUITY)])

# Bodies astropy's builtin ephemeris serves offline (the Sun is no target).
BODIES = ('mercury', 'venus', 'moon', 'mars', 'jupiter', 'saturn', 'uranus',
          'neptune')

Geometry = Dict[str, Any]
TargetSpec = Mapping[str, Any]

# Every key the geometry config must have, with its check.
_GEOMETRY_KEYS = {
    'l1': {'distance_km': 'positive'},
    'halo': {'ax_km': 'nonneg', 'ay_km': 'nonneg', 'az_km': 'nonneg',
             'period_days': 'positive', 'epoch_utc': 'time',
             'phase_deg': 'number'},
    'solar_panel': {'normal': ('anti_boresight',)},
    'regimes': {'regime1_max_deg': 'angle', 'regime2_max_deg': 'angle',
                'regime3_max_deg': 'angle'},
    'sampling': {'node_step_s': 'positive'},
}


# --------------------------------------------------------------------------
# Configuration
# --------------------------------------------------------------------------

def load_geometry(source: Union[str, os.PathLike, Mapping, None] = None) -> Geometry:
    """Read and validate the geometry config (a path, a dict, or the default).

    Raises ValueError naming the offending key ('section.key').
    """
    if source is None:
        source = find_data_file(DEFAULT_GEOMETRY)
    if isinstance(source, Mapping):
        raw = source
    else:
        with open(source) as fh:
            raw = yaml.safe_load(fh)
    if not isinstance(raw, Mapping):
        raise ValueError('geometry config must be a mapping of sections')
    extra = set(raw) - set(_GEOMETRY_KEYS)
    if extra:
        raise ValueError(f'geometry config: unknown section(s) {sorted(extra)}')
    out: Geometry = {}
    for section, keys in _GEOMETRY_KEYS.items():
        sec = raw.get(section)
        if not isinstance(sec, Mapping):
            raise ValueError(f'geometry config: missing section {section!r}')
        extra = set(sec) - set(keys)
        if extra:
            raise ValueError(f'geometry config: unknown key(s) '
                             f'{[f"{section}.{k}" for k in sorted(extra)]}')
        out[section] = {}
        for key, kind in keys.items():
            name = f'{section}.{key}'
            if key not in sec:
                raise ValueError(f'geometry config: missing key {name!r}')
            out[section][key] = _check_value(name, sec[key], kind)
    r = out['regimes']
    if not (r['regime1_max_deg'] < r['regime2_max_deg'] < r['regime3_max_deg']):
        raise ValueError('geometry config: need regimes.regime1_max_deg < '
                         'regimes.regime2_max_deg < regimes.regime3_max_deg')
    return out


def _check_value(name: str, value: Any, kind: Any) -> Any:
    if isinstance(kind, tuple):
        if value not in kind:
            raise ValueError(f'geometry config: {name!r} must be one of {kind}, '
                             f'got {value!r}')
        return value
    if kind == 'time':
        try:
            Time(str(value), scale='utc')
        except ValueError as exc:
            raise ValueError(f'geometry config: {name!r} is not a UTC time: '
                             f'{value!r}') from exc
        return str(value)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f'geometry config: {name!r} must be a number, '
                         f'got {value!r}')
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f'geometry config: {name!r} must be finite')
    if kind == 'positive' and value <= 0:
        raise ValueError(f'geometry config: {name!r} must be > 0, got {value}')
    if kind == 'nonneg' and value < 0:
        raise ValueError(f'geometry config: {name!r} must be >= 0, got {value}')
    if kind == 'angle' and not 0 < value <= 180:
        raise ValueError(f'geometry config: {name!r} must be in (0, 180] deg, '
                         f'got {value}')
    return value


def _check_spec(name: str, spec: TargetSpec) -> Dict[str, Any]:
    """Normalise a target spec to {'kind': 'earth'|'fixed'|'body', ...}."""
    kind = spec.get('kind')
    if kind == 'earth':
        return {'kind': 'earth'}
    if kind == 'fixed':
        try:
            ra, dec = float(spec['ra_deg']), float(spec['dec_deg'])
        except (KeyError, TypeError, ValueError):
            raise ValueError(f'target {name!r}: fixed targets need numeric '
                             f'ra_deg and dec_deg') from None
        if not -90 <= dec <= 90:
            raise ValueError(f'target {name!r}: dec_deg out of range: {dec}')
        return {'kind': 'fixed', 'ra_deg': ra, 'dec_deg': dec}
    if kind == 'body':
        body = str(spec.get('body', '')).lower()
        if body not in BODIES:
            raise ValueError(f'target {name!r}: body must be one of {BODIES}, '
                             f'got {spec.get("body")!r}')
        return {'kind': 'body', 'body': body}
    raise ValueError(f'target {name!r}: kind must be earth, fixed or body, '
                     f'got {kind!r}')


def load_star_targets(csv_path: Union[str, os.PathLike]) -> Dict[str, Dict[str, Any]]:
    """Stars from data/stars.csv as {'star:HIP<n>': fixed spec}, file order."""
    out: Dict[str, Dict[str, Any]] = {}
    with open(csv_path, newline='') as fh:
        for row in csv.DictReader(fh):
            name = f'star:HIP{int(row["hip"])}'
            out[name] = {'kind': 'fixed', 'ra_deg': float(row['ra_deg']),
                         'dec_deg': float(row['dec_deg'])}
    return out


def load_calibration_targets(
        path: Union[str, os.PathLike, None] = None) -> Dict[str, Dict[str, Any]]:
    """SCI-4 targets as {'cal:<name>': spec}; ecliptic/galactic converted to ICRS."""
    with open(path or find_data_file(DEFAULT_CALIBRATION_TARGETS)) as fh:
        raw = yaml.safe_load(fh)
    out: Dict[str, Dict[str, Any]] = {}
    for entry in raw['targets']:
        name = f'cal:{entry["name"]}'
        if name in out:
            raise ValueError(f'duplicate calibration target {name!r}')
        if 'body' in entry:
            out[name] = _check_spec(name, {'kind': 'body', 'body': entry['body']})
            continue
        frame = entry.get('frame', 'icrs')
        if frame == 'icrs':
            ra, dec = entry['ra_deg'], entry['dec_deg']
        elif frame == 'ecliptic':
            # Directions at infinity: the barycentric J2000 ecliptic is right.
            c = SkyCoord(lon=entry['lon_deg'] * u.deg, lat=entry['lat_deg'] * u.deg,
                         frame=BarycentricMeanEcliptic()).icrs
            ra, dec = c.ra.deg, c.dec.deg
        elif frame == 'galactic':
            c = SkyCoord(l=entry['l_deg'] * u.deg, b=entry['b_deg'] * u.deg,
                         frame='galactic').icrs
            ra, dec = c.ra.deg, c.dec.deg
        else:
            raise ValueError(f'target {name!r}: unknown frame {frame!r}')
        out[name] = _check_spec(name, {'kind': 'fixed', 'ra_deg': ra, 'dec_deg': dec})
    return out


# --------------------------------------------------------------------------
# Exact geometry (astropy), at arbitrary times
# --------------------------------------------------------------------------

def _times(t0: Time, seconds: np.ndarray) -> Time:
    return t0 + TimeDelta(np.asarray(seconds, dtype=float), format='sec')


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def radec_to_unit(ra_deg, dec_deg) -> np.ndarray:
    ra, dec = np.radians(ra_deg), np.radians(dec_deg)
    return np.stack([np.cos(dec) * np.cos(ra), np.cos(dec) * np.sin(ra),
                     np.sin(dec)], axis=-1)


def sun_position_km(times: Time) -> np.ndarray:
    """Geocentric Sun (GCRS, apparent: light time and aberration), km, (n, 3)."""
    with solar_system_ephemeris.set('builtin'):
        sun = get_sun(times)
    return np.atleast_2d(sun.cartesian.xyz.to_value(u.km).T)


def body_position_km(body: str, times: Time) -> np.ndarray:
    """Geocentric body (GCRS) from the builtin ephemeris, km, (n, 3)."""
    with solar_system_ephemeris.set('builtin'):
        c = get_body(body, times)
    return np.atleast_2d(c.cartesian.xyz.to_value(u.km).T)


# get_body costs ~0.3 ms a time; positions are smooth, so the node grid takes
# them from a cubic spline through 6-hourly samples. Its error is ~r (w h)^4
# 5/384: 0.06 km for the Moon (2e-6 deg seen from L1), less for planets.
BODY_SPLINE_STEP_S = 6 * 3600.0


def _body_position_splined(body: str, t0: Time, seconds: np.ndarray) -> np.ndarray:
    from scipy.interpolate import CubicSpline
    lo = math.floor(seconds.min() / BODY_SPLINE_STEP_S) - 2
    hi = math.ceil(seconds.max() / BODY_SPLINE_STEP_S) + 2
    knots = np.arange(lo, hi + 1) * BODY_SPLINE_STEP_S
    pos = body_position_km(body, _times(t0, knots))
    return CubicSpline(knots, pos, axis=0)(seconds)


def halo_offset_km(geometry: Geometry, times: Time,
                   sun_km: np.ndarray) -> np.ndarray:
    """Spacecraft minus Earth (GCRS, km): L1 offset plus the modelled halo."""
    g = load_geometry(geometry)
    h = g['halo']
    z_hat = ECLIPTIC_POLE
    # Sunward axis in the ecliptic plane (the Sun's ecliptic latitude is <1").
    x = sun_km - np.outer(sun_km @ z_hat, z_hat)
    x_hat = _unit(x)
    y_hat = np.cross(z_hat, x_hat)
    days = (times - Time(h['epoch_utc'], scale='utc')).to_value('day')
    phi = 2 * np.pi * np.atleast_1d(days) / h['period_days'] + math.radians(h['phase_deg'])
    dx = g['l1']['distance_km'] - h['ax_km'] * np.cos(phi)
    dy = h['ay_km'] * np.sin(phi)
    dz = h['az_km'] * np.cos(phi)
    return dx[:, None] * x_hat + dy[:, None] * y_hat + dz[:, None] * z_hat


def spacecraft_position_km(geometry: Geometry, times: Time) -> np.ndarray:
    """Geocentric spacecraft position (GCRS, km), (n, 3)."""
    return halo_offset_km(geometry, times, sun_position_km(times))


def _directions(targets: Mapping[str, TargetSpec], times: Time,
                geometry: Geometry, body_fn=body_position_km):
    """Sun-from-spacecraft unit vectors (n, 3) and each target's boresight.

    Boresights: (3,) for fixed targets, (n, 3) for moving ones.
    body_fn(body, times) -> geocentric km (n, 3).
    """
    sun = sun_position_km(times)
    sc = halo_offset_km(geometry, times, sun)
    sun_dir = _unit(sun - sc)
    bore: List[np.ndarray] = []
    body_cache: Dict[str, np.ndarray] = {}
    for name, spec in targets.items():
        spec = _check_spec(name, spec)
        if spec['kind'] == 'fixed':
            bore.append(radec_to_unit(spec['ra_deg'], spec['dec_deg']))
        elif spec['kind'] == 'earth':
            bore.append(_unit(-sc))
        else:
            if spec['body'] not in body_cache:
                body_cache[spec['body']] = body_fn(spec['body'], times)
            bore.append(_unit(body_cache[spec['body']] - sc))
    return sun_dir, bore


def _angle_deg(cos: np.ndarray) -> np.ndarray:
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def exact_panel_angles(t0_utc: str, seconds: Sequence[float],
                       targets: Mapping[str, TargetSpec],
                       geometry: Union[Geometry, str, None] = None) -> np.ndarray:
    """Panel angles (deg), (n_targets, len(seconds)), by astropy at every time.

    Slow for long grids; the reference the interpolated grid is checked against.
    """
    g = load_geometry(geometry)
    seconds = np.asarray(seconds, dtype=float)
    sun_dir, bore = _directions(targets, _times(Time(t0_utc, scale='utc'), seconds), g)
    out = np.empty((len(bore), len(seconds)))
    for n, b in enumerate(bore):
        # Panel normal is -boresight.
        out[n] = _angle_deg(-np.sum(np.broadcast_to(b, sun_dir.shape) * sun_dir, axis=1))
    return out


# --------------------------------------------------------------------------
# Fast geometry: node grid + interpolation
# --------------------------------------------------------------------------

def interpolation_error_bound_deg(node_step_s: float) -> float:
    """Upper bound on the linear-interpolation error of a panel angle.

    Chord error of a direction turning at angular rate w with angular
    acceleration a over a node step h is <= a h^2 / 8. The worst case here is
    the Moon seen from L1 (~14 deg of parallax swinging with the 27.3 d
    sidereal month, plus the halo's ~24 deg over 178 d, plus the Sun's
    1 deg/day circle): a <= 14.4 deg * (2 pi / 27.3 d)^2 + 24.1 deg *
    (2 pi / 178 d)^2 + 1 deg/day * 2 pi / 365 d. Doubled: boresight and Sun
    both err. The body spline adds <2e-6 deg (BODY_SPLINE_STEP_S).
    """
    day = 86400.0
    a = (14.4 * (2 * math.pi / (27.3 * day)) ** 2
         + 24.1 * (2 * math.pi / (178.0 * day)) ** 2
         + (1.0 / day) * (2 * math.pi / (365.25 * day)))  # deg / s^2
    return 2 * a * node_step_s ** 2 / 8


class SkyGrid:
    """Node-grid geometry for a horizon; panel angles at any second within it."""

    def __init__(self, t0_utc: str, t_end_utc: str,
                 targets: Mapping[str, TargetSpec],
                 geometry: Union[Geometry, str, None] = None):
        self.geometry = load_geometry(geometry)
        self.t0 = Time(t0_utc, scale='utc')
        t_end = Time(t_end_utc, scale='utc')
        self.horizon = int(round((t_end - self.t0).to_value('s')))
        if self.horizon <= 0:
            raise ValueError(f'horizon end {t_end_utc} is not after {t0_utc}')
        self.targets = list(targets)
        self.node_step = float(self.geometry['sampling']['node_step_s'])
        n_nodes = int(math.ceil(self.horizon / self.node_step)) + 1
        self.node_seconds = np.arange(n_nodes) * self.node_step
        sun_dir, bore = _directions(
            targets, _times(self.t0, self.node_seconds), self.geometry,
            body_fn=lambda body, _: _body_position_splined(body, self.t0,
                                                           self.node_seconds))
        self.sun_dir = sun_dir
        fixed = [n for n, b in enumerate(bore) if b.ndim == 1]
        self.fixed_idx = np.array(fixed, dtype=int)
        self.fixed_bore = (np.array([bore[n] for n in fixed]) if fixed
                           else np.zeros((0, 3)))
        self.moving = [(n, b) for n, b in enumerate(bore) if b.ndim == 2]

    def _interp(self, nodes: np.ndarray, seconds: np.ndarray) -> np.ndarray:
        x = seconds / self.node_step
        i = np.clip(np.floor(x).astype(int), 0, len(nodes) - 2)
        f = (x - i)[:, None]
        return _unit(nodes[i] * (1 - f) + nodes[i + 1] * f)

    def cos_panel(self, seconds: np.ndarray) -> np.ndarray:
        """cos(panel angle), (n_targets, len(seconds))."""
        seconds = np.asarray(seconds, dtype=float)
        if seconds.size and (seconds.min() < 0 or seconds.max() > self.node_seconds[-1]):
            raise ValueError('seconds outside the node grid')
        s = self._interp(self.sun_dir, seconds)
        out = np.empty((len(self.targets), len(seconds)))
        if len(self.fixed_idx):
            out[self.fixed_idx] = -(self.fixed_bore @ s.T)
        for n, b in self.moving:
            out[n] = -np.einsum('ij,ij->i', self._interp(b, seconds), s)
        return out

    def panel_angles(self, seconds: Sequence[float]) -> np.ndarray:
        """Panel angles (deg), (n_targets, len(seconds))."""
        return _angle_deg(self.cos_panel(np.asarray(seconds, dtype=float)))

    def regimes(self, step: int = 30, chunk: int = 4096) -> np.ndarray:
        """Regime per target per cell [n*step, (n+1)*step), int8.

        A cell takes the larger panel angle of its two ends: within 30 s the
        angle is monotone, so this is the cell's worst case (conservative for
        POWER-1..4).
        """
        if self.horizon % step:
            raise ValueError(f'horizon {self.horizon} s is not a multiple of '
                             f'step {step} s')
        n_steps = self.horizon // step
        r = self.geometry['regimes']
        # cos is decreasing in angle: compare cosines, skip arccos.
        c1, c2, c3 = (math.cos(math.radians(r[k])) for k in
                      ('regime1_max_deg', 'regime2_max_deg', 'regime3_max_deg'))
        out = np.empty((len(self.targets), n_steps), dtype=np.int8)
        for a in range(0, n_steps, chunk):
            b = min(a + chunk, n_steps)
            c = self.cos_panel(np.arange(a, b + 1) * float(step))
            c = np.minimum(c[:, :-1], c[:, 1:])
            out[:, a:b] = classify_cos(c, c1, c2, c3)
        return out


def classify_cos(c: np.ndarray, c1: float, c2: float, c3: float) -> np.ndarray:
    """Regime from cos(panel angle) given the cosines of the three limits."""
    n = ((c >= c1).astype(np.int8) + (c >= c2) + (c >= c3)).astype(np.int8)
    # n = 3, 2, 1, 0  ->  regime 1, 2, 3, FORBIDDEN.
    return np.where(n == 0, np.int8(FORBIDDEN), (4 - n).astype(np.int8))


def classify(angle_deg: np.ndarray, geometry: Union[Geometry, str, None] = None) -> np.ndarray:
    """Regime (int8) of panel angles in degrees, per the config thresholds."""
    r = load_geometry(geometry)['regimes']
    a = np.asarray(angle_deg)
    out = np.full(a.shape, FORBIDDEN, dtype=np.int8)
    out[a <= r['regime3_max_deg']] = 3
    out[a <= r['regime2_max_deg']] = 2
    out[a <= r['regime1_max_deg']] = 1
    return out


def panel_angles(t0_utc: str, t_end_utc: str, targets: Mapping[str, TargetSpec],
                 geometry: Union[Geometry, str, None] = None,
                 step: int = 30) -> np.ndarray:
    """Interpolated panel angles (deg) at t0 + n*step, n = 0..horizon/step.

    (n_targets, n_steps + 1) float64: ~1.4 GB for two months x 400 targets,
    so use SkyGrid.panel_angles on slices for big cases.
    """
    grid = SkyGrid(t0_utc, t_end_utc, targets, geometry)
    return grid.panel_angles(np.arange(0, grid.horizon + 1, step))


# --------------------------------------------------------------------------
# Regime table, with an on-disk cache
# --------------------------------------------------------------------------

def default_cache_dir() -> Path:
    """$CARRUTHERS_CACHE_DIR, else ~/.cache/carruthers_ros/sky."""
    env = os.environ.get('CARRUTHERS_CACHE_DIR')
    return Path(env) if env else Path.home() / '.cache' / 'carruthers_ros' / 'sky'


def cache_key(t0_utc: str, t_end_utc: str, targets: Mapping[str, TargetSpec],
              geometry: Geometry, step: int) -> str:
    """Hash of everything the regime array depends on."""
    blob = json.dumps({
        'v': MODEL_VERSION,
        't0': Time(t0_utc, scale='utc').isot,
        't_end': Time(t_end_utc, scale='utc').isot,
        'step': int(step),
        'targets': [[n, _check_spec(n, s)] for n, s in targets.items()],
        'geometry': geometry,
    }, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:32]


def build_regime_table(t0_utc: str, t_end_utc: str,
                       targets: Mapping[str, TargetSpec],
                       geometry: Union[Geometry, str, None] = None,
                       step: int = 30,
                       cache_dir: Union[str, os.PathLike, None] = None
                       ) -> PowerRegimeTable:
    """Build the PowerRegimeTable for `targets` over [t0, t_end) on a `step`-second grid.

    targets: name -> spec, spec one of {'kind': 'earth'},
    {'kind': 'fixed', 'ra_deg', 'dec_deg'} (ICRS), {'kind': 'body', 'body'}.
    cache_dir: if given, the regime array is stored there under a hash of all
    inputs and reused on the next identical call.
    """
    g = load_geometry(geometry)
    names = list(targets)
    path = None
    if cache_dir is not None:
        key = cache_key(t0_utc, t_end_utc, targets, g, step)
        path = Path(cache_dir) / f'regimes-{key}.npz'
        if path.exists():
            with np.load(path, allow_pickle=False) as z:
                if list(z['targets']) == names:
                    return PowerRegimeTable(names, z['regime'], step=step)
    regime = SkyGrid(t0_utc, t_end_utc, targets, g).regimes(step)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        # Write then rename: a concurrent reader never sees half a file.
        tmp = path.with_suffix(f'.tmp{os.getpid()}.npz')
        np.savez_compressed(tmp, regime=regime, targets=np.array(names))
        os.replace(tmp, path)
    return PowerRegimeTable(names, regime, step=step)


def longest_visible_run(table: PowerRegimeTable) -> np.ndarray:
    """Per target, the longest continuous non-forbidden stretch, seconds."""
    out = np.zeros(len(table.targets), dtype=np.int64)
    for t in range(len(table.targets)):
        ok = table.regime[t] != FORBIDDEN
        if not ok.any():
            continue
        # Run lengths of True via the indices where ok changes.
        edges = np.flatnonzero(np.diff(np.concatenate(([0], ok.view(np.int8), [0]))))
        out[t] = int((edges[1::2] - edges[::2]).max()) * table.step
    return out


def visible_targets(table: PowerRegimeTable, min_seconds: int = 3 * 3600) -> List[str]:
    """Targets not forbidden for at least `min_seconds` in one stretch."""
    runs = longest_visible_run(table)
    return [t for t, r in zip(table.targets, runs) if r >= min_seconds]


# mission_visibility's results in this process, by everything they depend on.
_MISSION_RUNS: Dict[str, Dict[str, int]] = {}


def mission_visibility(t0_utc: str, t_end_utc: str, targets: Mapping[str, TargetSpec],
                       geometry: Union[Geometry, str, None] = None, step: int = 3600,
                       cache_dir: Union[str, os.PathLike, None] = None) -> Dict[str, int]:
    """Per target, its longest non-forbidden stretch (s) over a long span on a coarse grid.

    For the mission's whole calendar (launch to end: two years), where the 30 s planning
    grid is not needed: an hourly cell takes the worse panel angle of its two ends, like the
    planning grid's (the angle of a fixed target moves < 0.05 deg in an hour, so the two
    grids find the same stretches to within a cell). Kept in memory for the process and,
    with cache_dir, on disk (build_regime_table's cache).
    """
    g = load_geometry(geometry)
    key = cache_key(t0_utc, t_end_utc, targets, g, step)
    if key not in _MISSION_RUNS:
        table = build_regime_table(t0_utc, t_end_utc, targets, g, step=step,
                                   cache_dir=cache_dir)
        _MISSION_RUNS[key] = {t: int(r) for t, r in zip(table.targets,
                                                         longest_visible_run(table))}
    return dict(_MISSION_RUNS[key])


def earth_target() -> Dict[str, Dict[str, Any]]:
    """Return the Earth target spec under the schedule's name for it."""
    return {EARTH: {'kind': 'earth'}}


__all__ = [
    'BODIES', 'DEFAULT_CALIBRATION_TARGETS', 'DEFAULT_GEOMETRY', 'SkyGrid',
    'body_position_km', 'build_regime_table', 'cache_key', 'classify',
    'classify_cos', 'default_cache_dir', 'earth_target', 'exact_panel_angles',
    'halo_offset_km', 'interpolation_error_bound_deg', 'load_calibration_targets',
    'load_geometry', 'load_star_targets', 'longest_visible_run', 'mission_visibility',
    'panel_angles',
    'radec_to_unit', 'spacecraft_position_km', 'sun_position_km',
    'visible_targets',
]
