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
"""Calibration stars: the catalog, their modelled FUV flux, and SCI-2 times.

Real: Hipparcos (ESA I/311) positions, Hp and B-V, in data/stars.csv.
Modelled (see docs/stars-and-instrument.md):

* V from Hp with the leading terms of the Hp-V colour transformation.
* E(B-V) = (B-V) - (B-V)_0. The intrinsic colour comes from the MK type for
  CALSPEC standards, otherwise from a distance-based reddening prior
  (Hipparcos parallax, cosecant dust layer) clipped to the hot-star range;
  the build script stores both Teff and E(B-V) in the CSV.
* Teff from (B-V)_0 on the dwarf sequence of Pecaut & Mamajek (2013, table 5),
  interpolated in log Teff.
* Spectrum: Planck at Teff, scaled to the dereddened V magnitude
  (V = 0 <-> 3.63e-9 erg/s/cm^2/A at 550 nm), reddened with the Gordon et al.
  (2023) average Milky Way law (R_V = 3.1; dust_extinction G23, valid 91-3200
  nm, so 115-180 nm needs no extrapolation), times interstellar H I
  Lyman-alpha damping-wing absorption with N(HI) = 5.8e21 E(B-V) cm^-2
  (Bohlin, Savage & Drake 1978).

SCI-2: the integration each star needs on each open channel/filter for
SNR >= 40, photon-counting noise from star, sky background and dark, rounded
up to the 30 s planning grid.
"""

from __future__ import annotations

import csv
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Dict, Iterable, List, Optional, Sequence, Tuple

import numpy as np

from .paths import find_data_file

if TYPE_CHECKING:  # only for annotations: instrument.py imports nothing from here
    from .instrument import Instrument

CSV_COLUMNS = ('hip', 'name', 'ra_deg', 'dec_deg', 'hp_mag', 'v_mag', 'b_v',
               'teff_k', 'ebv', 'source')

# Physical constants, cgs.
H_PLANCK = 6.62607015e-27   # erg s
C_LIGHT = 2.99792458e10     # cm/s
K_BOLTZ = 1.380649e-16      # erg/K

V_ZERO_FLAMBDA = 3.63e-9    # erg/s/cm^2/A for V = 0 at 550 nm (Bessell 1998)
V_WAVELENGTH_NM = 550.0
R_V = 3.1                   # average diffuse Milky Way
NHI_PER_EBV = 5.8e21        # cm^-2 mag^-1, Bohlin, Savage & Drake (1978)
LYA_NM = 121.567
# Lorentzian damping-wing cross-section of H I Ly-alpha: sigma = C / dlambda^2,
# C = (pi e^2 / m c) f Gamma / (4 pi^2) * lambda^4 / c^2 = 4.26e-20 cm^2 A^2.
LYA_WING_CM2_A2 = 4.26e-20

# Intrinsic colour -> Teff, dwarf sequence (Pecaut & Mamajek 2013, table 5,
# 2022 revision): O9V ... A0V. Hotter than O9V B-V saturates near -0.32, so
# colour cannot tell an O5 from an O9; clamp rather than extrapolate.
_BV0_TABLE = np.array([-0.318, -0.301, -0.288, -0.278, -0.252, -0.215, -0.198,
                       -0.178, -0.165, -0.156, -0.140, -0.128, -0.109, -0.070,
                       -0.050, 0.000])
_TEFF_TABLE = np.array([32500., 31500., 29000., 26000., 24500., 20600., 18500.,
                        17000., 16700., 15700., 14500., 14000., 12500., 10700.,
                        10400., 9700.])
# The same rows as spectral-type codes (O0 = 0, B0 = 10, A0 = 20), for stars
# whose type is known (the CALSPEC standards).
_SPT_TABLE = np.array([9., 10., 10.5, 11., 11.5, 12., 12.5, 13., 14., 15., 16.,
                       17., 18., 19., 19.5, 20.])
BV0_HOTTEST = float(_BV0_TABLE[0])
BV0_COOLEST = float(_BV0_TABLE[-1])

# Reddening prior: a dust layer of scale height 125 pc with 0.55 mag/kpc of
# E(B-V) in the plane (A_V ~ 1.7 mag/kpc), no dust inside the ~80 pc Local Bubble.
EBV_PER_KPC = 0.55
DUST_SCALE_HEIGHT_PC = 125.0
LOCAL_BUBBLE_PC = 80.0
MAX_DISTANCE_PC = 2000.0    # parallax below 0.5 mas is no distance at all


@dataclass(frozen=True)
class Star:
    """One calibration-star candidate, as in data/stars.csv."""

    hip: int
    name: str
    ra_deg: float
    dec_deg: float
    hp_mag: float
    v_mag: float
    b_v: float
    teff_k: float
    ebv: float
    source: str = 'hip2'

    @property
    def target(self) -> str:
        return target_name(self.hip)


def target_name(hip: int) -> str:
    """Return the schedule's target string for a Hipparcos star."""
    return f'star:HIP{int(hip)}'


# --------------------------------------------------------------------------
# Catalog file
# --------------------------------------------------------------------------

def load_stars(path: Optional[os.PathLike] = None) -> List[Star]:
    """Read data/stars.csv (or `path`) into Star records, in file order."""
    path = Path(path) if path is not None else find_data_file('data/stars.csv')
    with open(path, newline='') as fh:
        reader = csv.DictReader(row for row in fh if not row.startswith('#'))
        missing = set(CSV_COLUMNS) - set(reader.fieldnames or ())
        if missing:
            raise ValueError(f'{path}: missing columns {sorted(missing)}')
        stars = []
        for n, row in enumerate(reader, start=2):
            try:
                stars.append(Star(
                    hip=int(row['hip']), name=row['name'],
                    ra_deg=float(row['ra_deg']), dec_deg=float(row['dec_deg']),
                    hp_mag=float(row['hp_mag']), v_mag=float(row['v_mag']),
                    b_v=float(row['b_v']), teff_k=float(row['teff_k']),
                    ebv=float(row['ebv']), source=row['source']))
            except (TypeError, ValueError) as exc:
                raise ValueError(f'{path}: bad row {n}: {exc}') from exc
    return stars


# --------------------------------------------------------------------------
# Photometric relations (also used by scripts/build_star_catalog.py)
# --------------------------------------------------------------------------

def v_from_hp(hp_mag, b_v):
    """Johnson V from Hipparcos Hp.

    Leading terms of the Hp-V transformation (Harmanec 1998); good to ~0.03 mag for the hot stars
    kept here.
    """
    b_v = np.asarray(b_v, dtype=float)
    return np.asarray(hp_mag, dtype=float) - 0.2964 * b_v + 0.1102 * b_v ** 2


def teff_from_intrinsic_colour(bv0):
    """Teff [K] of a dwarf of intrinsic colour (B-V)_0 (clamped to O9V..A0V)."""
    bv0 = np.clip(np.asarray(bv0, dtype=float), BV0_HOTTEST, BV0_COOLEST)
    return 10.0 ** np.interp(bv0, _BV0_TABLE, np.log10(_TEFF_TABLE))


def intrinsic_colour_from_spectral_type(spectral_type: str) -> Optional[float]:
    """(B-V)_0 of an O9-A0 MK type such as 'B0.5V'; None if the type is not O, B or A.

    Luminosity class ignored; earlier than O9 clamps to O9.
    """
    m = re.match(r'\s*([OBA])(\d+(?:\.\d+)?)', spectral_type or '')
    if not m:
        return None
    code = {'O': 0.0, 'B': 10.0, 'A': 20.0}[m.group(1)] + float(m.group(2))
    return float(np.interp(code, _SPT_TABLE, _BV0_TABLE))


def reddening_prior(distance_pc, gal_lat_deg):
    """E(B-V) expected to distance d at Galactic latitude b (cosecant law)."""
    d = np.clip(np.asarray(distance_pc, dtype=float) - LOCAL_BUBBLE_PC, 0.0, None)
    sin_b = np.maximum(np.abs(np.sin(np.radians(gal_lat_deg))), 1e-3)
    h = DUST_SCALE_HEIGHT_PC
    return EBV_PER_KPC * 1e-3 * h / sin_b * (1.0 - np.exp(-d * sin_b / h))


def deredden(b_v, ebv_prior) -> Tuple[np.ndarray, np.ndarray]:
    """Intrinsic colour and E(B-V) = observed - intrinsic, E >= 0.

    The prior only picks the intrinsic colour; clipping it to the hot-star
    table keeps a star's colour excess consistent with its own photometry.
    """
    b_v = np.asarray(b_v, dtype=float)
    bv0 = np.clip(b_v - np.asarray(ebv_prior, dtype=float), BV0_HOTTEST, BV0_COOLEST)
    bv0 = np.minimum(bv0, b_v)
    return bv0, b_v - bv0


# --------------------------------------------------------------------------
# FUV flux model
# --------------------------------------------------------------------------

def _planck_lambda(wl_nm: np.ndarray, teff: np.ndarray) -> np.ndarray:
    """B_lambda up to a constant; broadcasts (wl, teff)."""
    x = (H_PLANCK * C_LIGHT / K_BOLTZ) / (wl_nm * 1e-7 * teff)
    return wl_nm ** -5.0 / np.expm1(x)


def extinction_ratio(wl_nm) -> np.ndarray:
    """A(lambda)/A(V) of the G23 average Milky Way law, R_V = 3.1."""
    import astropy.units as u
    from dust_extinction.parameter_averages import G23
    return np.asarray(G23(Rv=R_V)(np.asarray(wl_nm, dtype=float) * u.nm), dtype=float)


def _as_arrays(stars: Sequence[Star]) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    v = np.array([s.v_mag for s in stars], dtype=float)
    t = np.array([s.teff_k for s in stars], dtype=float)
    e = np.array([s.ebv for s in stars], dtype=float)
    return v, t, e


def _bin_widths(wl: np.ndarray) -> np.ndarray:
    return np.gradient(wl) if wl.size > 1 else np.ones_like(wl)


def fuv_photon_flux(stars: Sequence[Star], wavelengths_nm,
                    bin_width_nm=None, subsamples: int = 8) -> np.ndarray:
    """Modelled photon flux of each star, photons/s/cm^2/nm, shape (n_stars, n_wl).

    Each value is the mean over the bin centred on the wavelength (width from
    the grid spacing unless given), so the narrow interstellar Ly-alpha trough
    is integrated rather than point-sampled. This is the L of S = L r + w once
    multiplied by the bin width.
    """
    wl = np.atleast_1d(np.asarray(wavelengths_nm, dtype=float))
    if wl.ndim != 1 or np.any(wl <= 0):
        raise ValueError('wavelengths_nm must be a 1-D array of positive values')
    width = (np.broadcast_to(np.asarray(bin_width_nm, dtype=float), wl.shape)
             if bin_width_nm is not None else _bin_widths(wl))
    v, teff, ebv = _as_arrays(stars)
    # Sub-sample positions inside each bin: (n_wl, n_sub).
    frac = (np.arange(subsamples) + 0.5) / subsamples - 0.5
    sub = wl[:, None] + frac[None, :] * width[:, None]
    a_ratio = extinction_ratio(sub.ravel()).reshape(sub.shape)

    # Photon flux at 550 nm of the unreddened star, photons/s/cm^2/nm.
    v0 = v - R_V * ebv
    flam_v = V_ZERO_FLAMBDA * 10.0 ** (-0.4 * v0) * 10.0          # per nm
    t = teff[:, None, None]
    shape = _planck_lambda(sub[None], t) / _planck_lambda(np.array(V_WAVELENGTH_NM), t)
    energy = H_PLANCK * C_LIGHT / (sub * 1e-7)                     # erg/photon
    flux = flam_v[:, None, None] * shape / energy[None]
    # Dust, then the interstellar H I Ly-alpha damping wing.
    a_v = (R_V * ebv)[:, None, None]
    flux *= 10.0 ** (-0.4 * a_v * a_ratio[None])
    dl_a = np.maximum(np.abs(sub - LYA_NM) * 10.0, 1e-3)            # A
    tau = (NHI_PER_EBV * ebv)[:, None, None] * LYA_WING_CM2_A2 / dl_a[None] ** 2
    flux *= np.exp(-np.minimum(tau, 700.0))
    return flux.mean(axis=2)


# --------------------------------------------------------------------------
# SCI-2 integration times
# --------------------------------------------------------------------------

Combos = Dict[Tuple[str, str], np.ndarray]   # (channel, filter) -> one value per star


def count_rates(stars: Sequence[Star], instrument: 'Instrument') -> Combos:
    """Return the detected stellar counts/s per star for every open (channel, filter)."""
    rates: Combos = {}
    cache: Dict[Tuple[float, ...], np.ndarray] = {}
    for ch, flt in instrument.open_combinations():
        wl = flt.wavelengths_nm
        key = tuple(wl)
        if key not in cache:
            cache[key] = fuv_photon_flux(stars, wl) * _bin_widths(wl)[None, :]
        rates[(ch.name, flt.name)] = cache[key] @ flt.responsivity
    return rates


def required_seconds(signal_rate, background_rate, snr: float, step: int) -> np.ndarray:
    """Shortest multiple of `step` with S/sqrt(S + B) >= snr (Poisson counts).

    Solves (R t)^2 = snr^2 (R + B) t  ->  t = snr^2 (R + B) / R^2.
    """
    r = np.asarray(signal_rate, dtype=float)
    with np.errstate(divide='ignore', invalid='ignore'):
        t = snr ** 2 * (r + background_rate) / r ** 2
    t = np.where(r > 0, t, np.inf)
    # Guard float noise so an exact grid value does not round up a step.
    steps = np.ceil(np.minimum(t, 1e12) / step - 1e-9)
    return (np.maximum(steps, 1) * step).astype(np.int64)


def integration_table(stars: Sequence[Star], instrument: 'Instrument') -> Combos:
    """Return the required seconds per star (array in star order) for each open combo."""
    rates = count_rates(stars, instrument)
    out = {}
    for ch, flt in instrument.open_combinations():
        bkg = flt.background_rate + ch.dark_rate
        out[(ch.name, flt.name)] = required_seconds(
            rates[(ch.name, flt.name)], bkg, instrument.snr_required, instrument.time_step)
    return out


def _totals(table: Combos, n_stars: int) -> Dict[str, np.ndarray]:
    totals: Dict[str, np.ndarray] = {}
    for (ch, _), t in table.items():
        totals[ch] = totals.get(ch, np.zeros(n_stars, dtype=np.int64)) + t
    return totals


def _too_faint_mask(table: Combos, n_stars: int, cap: int) -> np.ndarray:
    totals = _totals(table, n_stars)
    return np.max(np.vstack(list(totals.values())), axis=0) > cap


def channel_totals(stars: Sequence[Star], instrument: 'Instrument') -> Dict[str, np.ndarray]:
    """Per channel, the summed required integration over its open filters."""
    return _totals(integration_table(stars, instrument), len(stars))


def too_faint(stars: Sequence[Star], instrument: 'Instrument') -> List[str]:
    """Targets whose longer channel would need more than the per-channel cap."""
    mask = _too_faint_mask(integration_table(stars, instrument), len(stars),
                           instrument.max_channel_integration)
    return [s.target for s, m in zip(stars, mask) if m]


def required_integration(stars: Sequence[Star], instrument: 'Instrument',
                         exclude_too_faint: bool = True) -> Dict[Tuple[str, str, str], int]:
    """SCI-2 d_star: {(target, channel, filter): seconds}, as MissionRules.star_required.

    Stars whose longer channel exceeds instrument.max_channel_integration are
    left out unless exclude_too_faint is False: no activity block could hold them.
    """
    table = integration_table(stars, instrument)
    faint = (_too_faint_mask(table, len(stars), instrument.max_channel_integration)
             if exclude_too_faint else np.zeros(len(stars), dtype=bool))
    out: Dict[Tuple[str, str, str], int] = {}
    for n, s in enumerate(stars):
        if faint[n]:
            continue
        for (ch, flt), t in table.items():
            out[(s.target, ch, flt)] = int(t[n])
    return out


def stars_by_target(stars: Iterable[Star]) -> Dict[str, Star]:
    return {s.target: s for s in stars}


def magnitude_scale(delta_v: float) -> float:
    """Flux ratio for a V-magnitude difference (brighter is negative)."""
    return math.pow(10.0, -0.4 * delta_v)
