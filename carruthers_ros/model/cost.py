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
"""Science-quality cost J of a schedule (paper eq. 2) and the OED heuristics' scores.

Forward model per open (channel c, filter f): a star k observed for t_k seconds
gives S_k = L_k . r + w_k with L_k(lambda) = t_k flux_k(lambda) dlambda (counts
per unit responsivity) and w_k ~ N(0, expected counts + (sky + dark) t_k).
The retrieval is eq. 1 with the data term chi^2-weighted (rows divided by the
predicted sigma_k), solved in closed form:

    (L^T W L + R) r = L^T W S + R p,   R = gamma (p o D)^T (p o D) + ridge I.

J sums, over combinations, ground truths g and the critical wavelengths
Lambda_f, mean + 1/4 std of |r_hat - g| / g over seeded noisy trials that carry
photon noise and an error in each star's spectrum. docs/cost.md explains every
choice; config/cost.yaml holds the numbers.

Responsivities are handled in units of each filter's peak p_max internally (so
gamma means the same on every filter); curves handed out are in cm^2.
"""

from __future__ import annotations

import copy
import os
from dataclasses import dataclass
from pathlib import Path
from typing import (Any, Dict, Iterable, List, Mapping, NamedTuple, Optional, Sequence, Tuple,
                    Union)

import numpy as np
import scipy.linalg
import scipy.linalg.blas
import yaml

from .instrument import Filter, Instrument, transmission
from .schedule import Image
from .stars import Star, fuv_photon_flux, find_data_file

Combo = Tuple[str, str]
Observations = Mapping[Combo, Sequence[Tuple[str, float]]]
STAR_PREFIX = 'star:'
GROUND_TRUTH_KINDS = ('scale', 'contamination', 'edge_shift', 'dip', 'red_loss')
SPECTRAL_ERROR_MODES = ('truth', 'retrieval')


# --------------------------------------------------------------------------
# Configuration
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class GroundTruth:
    """One degradation profile g of the set G, applied to every filter."""

    name: str
    kind: str
    params: Mapping[str, float]
    rationale: str


@dataclass(frozen=True)
class CostConfig:
    trials: int
    gamma: float
    ridge: float
    window_threshold: float
    std_weight: float
    unobserved_penalty: float
    scale_rms: float
    tilt_rms: float
    apply_to: str
    ground_truths: Tuple[GroundTruth, ...]


_GT_PARAMS = {
    'scale': ('factor',),
    'contamination': ('tau_ref', 'ref_nm', 'efold_nm'),
    'edge_shift': ('shift_nm',),
    'dip': ('depth', 'fwhm_nm'),
    'red_loss': ('loss',),
}


def _num(d: Mapping[str, Any], key: str, where: str, lo: Optional[float] = None,
         lo_open: bool = False) -> float:
    if not isinstance(d, Mapping) or key not in d:
        raise ValueError(f'cost config: missing key {where}.{key}')
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
        raise ValueError(f'cost config: {where}.{key} must be a finite number, got {v!r}')
    v = float(v)
    if lo is not None and (v <= lo if lo_open else v < lo):
        op = '>' if lo_open else '>='
        raise ValueError(f'cost config: {where}.{key} must be {op} {lo}, got {v}')
    return v


def parse_cost_config(cfg: Mapping[str, Any]) -> CostConfig:
    """Validate an already-parsed config mapping; ValueError names the key."""
    if not isinstance(cfg, Mapping):
        raise ValueError('cost config: top level must be a mapping')
    trials = _num(cfg, 'trials', 'cost', lo=2)
    if trials != int(trials):
        raise ValueError(f'cost config: cost.trials must be an integer, got {trials}')
    err = cfg.get('spectral_error')
    if not isinstance(err, Mapping):
        raise ValueError('cost config: missing key cost.spectral_error')
    apply_to = err.get('apply_to', 'truth')
    if apply_to not in SPECTRAL_ERROR_MODES:
        raise ValueError(f'cost config: spectral_error.apply_to must be one of '
                         f'{SPECTRAL_ERROR_MODES}, got {apply_to!r}')
    gts = cfg.get('ground_truths')
    if not isinstance(gts, list) or not gts:
        raise ValueError('cost config: cost.ground_truths must be a non-empty list')
    parsed = []
    for n, g in enumerate(gts):
        where = f'ground_truths[{n}]'
        if not isinstance(g, Mapping):
            raise ValueError(f'cost config: {where} must be a mapping')
        name, kind, why = g.get('name'), g.get('kind'), g.get('rationale')
        if not isinstance(name, str) or not name:
            raise ValueError(f'cost config: {where}.name must be a non-empty string')
        if kind not in GROUND_TRUTH_KINDS:
            raise ValueError(f'cost config: {where}.kind must be one of '
                             f'{GROUND_TRUTH_KINDS}, got {kind!r}')
        if not isinstance(why, str) or not why.strip():
            raise ValueError(f'cost config: {where}.rationale must say why the '
                             f'profile is expected')
        params = {k: _num(g, k, where) for k in _GT_PARAMS[kind]}
        parsed.append(GroundTruth(name, kind, params, why.strip()))
    names = [g.name for g in parsed]
    if len(set(names)) != len(names):
        raise ValueError(f'cost config: duplicate ground-truth names {names}')
    return CostConfig(
        trials=int(trials),
        gamma=_num(cfg, 'gamma', 'cost', lo=0),
        ridge=_num(cfg, 'ridge', 'cost', lo=0, lo_open=True),
        window_threshold=_num(cfg, 'window_threshold', 'cost', lo=0, lo_open=True),
        std_weight=_num(cfg, 'std_weight', 'cost', lo=0),
        unobserved_penalty=_num(cfg, 'unobserved_penalty', 'cost', lo=0, lo_open=True),
        scale_rms=_num(err, 'scale_rms', 'spectral_error', lo=0),
        tilt_rms=_num(err, 'tilt_rms', 'spectral_error', lo=0),
        apply_to=apply_to,
        ground_truths=tuple(parsed))


def load_cost_config(path: Optional[os.PathLike] = None) -> CostConfig:
    """Read config/cost.yaml (or `path`)."""
    path = Path(path) if path is not None else find_data_file('config/cost.yaml')
    with open(path) as fh:
        try:
            cfg = yaml.safe_load(fh)
        except yaml.YAMLError as exc:
            raise ValueError(f'{path}: not valid YAML: {exc}') from exc
    try:
        return parse_cost_config(cfg)
    except ValueError as exc:
        raise ValueError(f'{path}: {exc}') from exc


# --------------------------------------------------------------------------
# Eq. 1: the regularised retrieval
# --------------------------------------------------------------------------

def first_difference(n: int) -> np.ndarray:
    """D with (D x)_i = x_i - x_{i-1}, shape (n-1, n)."""
    return np.eye(n, k=1)[:-1] - np.eye(n)[:-1]


def regulariser(prior: np.ndarray, gamma: float, ridge: float = 0.0) -> np.ndarray:
    """R = gamma (p o D)^T (p o D) + ridge I: eq. 1's penalty as a quadratic form.

    The Hadamard product weights each difference by p at its upper bin.
    """
    p = np.asarray(prior, dtype=float)
    pd = p[1:, None] * first_difference(p.size)
    return gamma * pd.T @ pd + ridge * np.eye(p.size)


def retrieve(L: np.ndarray, S: np.ndarray, sigma: np.ndarray, prior: np.ndarray,
             gamma: float, ridge: float = 0.0) -> np.ndarray:
    """Eq. 1 in closed form, data term chi^2-weighted by 1/sigma.

    argmin |(S - L r)/sigma|^2 + gamma |p o D(r - p)|^2 + ridge |r - p|^2.
    S may be (m,) or (m, k) for k right-hand sides; returns (n,) or (n, k).
    """
    L = np.asarray(L, dtype=float)
    S = np.asarray(S, dtype=float)
    p = np.asarray(prior, dtype=float)
    w = 1.0 / np.asarray(sigma, dtype=float) ** 2
    R = regulariser(p, gamma, ridge)
    A = (L.T * w) @ L + R
    # Solve for r - p: the prior-predicted signal drops out, which is exact when S = L p.
    resid = S - (L @ p if S.ndim == 1 else (L @ p)[:, None])
    rhs = (L.T * w) @ resid
    delta = scipy.linalg.solve(A, rhs, assume_a='pos')
    return p + delta if S.ndim == 1 else p[:, None] + delta


# --------------------------------------------------------------------------
# Ground truths
# --------------------------------------------------------------------------

def ground_truth_curve(gt: GroundTruth, flt: Filter, wl: np.ndarray, p: np.ndarray,
                       span_nm: Optional[Tuple[float, float]] = None) -> np.ndarray:
    """Return the degraded responsivity g(lambda) of profile `gt` for filter `flt` on `wl`.

    span_nm: the detector's wavelength range for red_loss (default: the filter's grid).
    """
    q = gt.params
    if gt.kind == 'scale':
        return q['factor'] * p
    if gt.kind == 'contamination':
        tau = q['tau_ref'] * np.exp(-(wl - q['ref_nm']) / q['efold_nm'])
        return p * np.exp(-tau)
    if gt.kind == 'edge_shift':
        # Move the filter's own shape, keep the detector QE: p * T_shifted / T.
        key = 'center_nm' if flt.shape == 'bandpass' else 'edge_nm'
        moved = dict(flt.shape_params)
        moved[key] = moved[key] + q['shift_nm']
        t0 = transmission(flt.shape, flt.shape_params, wl)
        t1 = transmission(flt.shape, moved, wl)
        return p * np.where(t0 > 0, t1 / np.where(t0 > 0, t0, 1.0), 0.0)
    if gt.kind == 'dip':
        centre = float(np.sum(wl * p) / np.sum(p))
        z = (wl - centre) / q['fwhm_nm']
        return p * (1.0 - q['depth'] * np.exp(-4 * np.log(2) * z ** 2))
    if gt.kind == 'red_loss':
        lo, hi = span_nm or (flt.wavelengths_nm[0], flt.wavelengths_nm[-1])
        x = np.clip((wl - lo) / (hi - lo), 0.0, 1.0)
        return p * (1.0 - q['loss'] * x)
    raise ValueError(f'unknown ground-truth kind {gt.kind!r}')


# --------------------------------------------------------------------------
# Observations
# --------------------------------------------------------------------------

def observations_from_images(images: Iterable[Image], instrument: Optional[Instrument] = None
                             ) -> Dict[Combo, List[Tuple[str, int]]]:
    """Star exposures of a schedule as J's input: (channel, filter) -> [(target, seconds)].

    Non-star images are ignored; so are images on a blocked position when the
    instrument is given (the star blocks' dark frames carry the star's target).
    Repeated exposures of one star on one filter stay separate entries here;
    ScienceCost sums them.
    """
    blocked = set()
    if instrument is not None:
        blocked = {(c.name, c.blocked_filter.name) for c in instrument.channels}
    out: Dict[Combo, List[Tuple[str, int]]] = {}
    for im in images:
        if not im.target.startswith(STAR_PREFIX) or (im.channel, im.filter) in blocked:
            continue
        out.setdefault((im.channel, im.filter), []).append((im.target, int(im.duration)))
    return out


# --------------------------------------------------------------------------
# OED helpers (per combination, any rank)
# --------------------------------------------------------------------------

def _chol(info: np.ndarray) -> np.ndarray:
    return scipy.linalg.cholesky(info, lower=True)


def _logdet(info: np.ndarray) -> float:
    return 2.0 * float(np.sum(np.log(np.diag(_chol(info)))))


def _weighted_trace_inv(info: np.ndarray, weights: Optional[np.ndarray]) -> float:
    """tr(W info^-1) = |W^1/2 C^-1|_F^2 with info = C C^T."""
    c = _chol(info)
    cinv = scipy.linalg.solve_triangular(c, np.eye(c.shape[0]), lower=True)
    diag = np.sum(cinv ** 2, axis=0)          # diag of info^-1
    return float(np.sum(diag if weights is None else weights * diag))


def a_optimal_gain(current_info: np.ndarray, candidate_info: np.ndarray,
                   weights: Optional[np.ndarray] = None) -> float:
    """Drop in (weighted) tr Sigma_post from adding candidate_info to current_info.

    Both are information (precision) matrices; current_info includes the prior.
    weights (n,) picks / weights the variances; None: the plain trace.
    """
    return (_weighted_trace_inv(current_info, weights)
            - _weighted_trace_inv(current_info + candidate_info, weights))


def d_optimal_gain(current_info: np.ndarray, candidate_info: np.ndarray) -> float:
    """Drop in log det Sigma_post (information gain, nats x 2) from candidate_info."""
    return _logdet(current_info + candidate_info) - _logdet(current_info)


# --------------------------------------------------------------------------
# The cost
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class _Combo:
    """Per (channel, filter): the retrieval window and everything J reuses."""

    index: int
    channel: str
    filter: str
    window: slice              # into the filter's wavelength grid
    wl: np.ndarray             # (n,) nm
    p: np.ndarray              # (n,) prior, units of p_max
    p_max: float               # cm^2
    crit: np.ndarray           # Lambda_f as indices into the window
    truths: np.ndarray         # (G, n) ground truths, units of p_max
    background: float          # sky + dark, counts/s
    R: np.ndarray              # (n, n) regulariser incl. ridge
    tilt: np.ndarray           # (n,) spectral-tilt basis u(lambda) in [-1, 1]
    rate: np.ndarray           # (n_stars, n) counts/s per bin per unit p_max
    pred_rate: np.ndarray      # (n_stars,) prior-predicted stellar counts/s
    rel_var: np.ndarray        # (n_stars,) catalog-spectrum variance of those counts, relative


def _build_combos(instrument: Instrument, stars: Sequence[Star], cfg: CostConfig
                  ) -> Tuple[List[_Combo], Tuple[float, float]]:
    """Return every open combination's `_Combo`, and the FUV range all filters share."""
    flux_cache: Dict[Tuple[float, ...], np.ndarray] = {}
    open_combos = instrument.open_combinations()
    # The FUV range all filters share: a star's spectral tilt pivots on it.
    span = (min(f.wavelengths_nm[0] for _, f in open_combos),
            max(f.wavelengths_nm[-1] for _, f in open_combos))
    combos = []
    for n, (ch, flt) in enumerate(open_combos):
        key = tuple(flt.wavelengths_nm)
        if key not in flux_cache:
            wl = flt.wavelengths_nm
            width = np.gradient(wl) if wl.size > 1 else np.ones(1)
            flux_cache[key] = fuv_photon_flux(stars, wl) * width[None, :]
        combos.append(_build_combo(n, ch.name, ch.dark_rate, flt, flux_cache[key], cfg, span))
    return combos, span


def _build_combo(index: int, channel: str, dark: float, flt: Filter, photons: np.ndarray,
                 cfg: CostConfig, span: Tuple[float, float]) -> _Combo:
    """Return one combination's window, prior, ground truths, regulariser and count rates."""
    full_p = flt.responsivity
    p_max = float(full_p.max())
    keep = np.flatnonzero(full_p >= cfg.window_threshold * p_max)
    crit_full = flt.critical_indices
    lo = int(min(keep.min(), crit_full.min()))
    hi = int(max(keep.max(), crit_full.max())) + 1
    window = slice(lo, hi)
    wl = np.array(flt.wavelengths_nm[window])
    p = full_p[window] / p_max
    lo_nm, hi_nm = span
    # A star's spectral error is smooth over the whole FUV range, shared by all filters.
    tilt = (wl - 0.5 * (lo_nm + hi_nm)) / (0.5 * (hi_nm - lo_nm))
    truths = np.array([ground_truth_curve(g, flt, wl, p, span)
                       for g in cfg.ground_truths])
    background = flt.background_rate + dark
    rate = np.ascontiguousarray(photons[:, window] * p_max)
    pred_rate = rate @ p
    # Linearised: a scale error s and tilt b change the counts by s + b u_k, u_k the
    # signal-weighted mean tilt basis of star k on this filter.
    u_k = (rate * tilt) @ p / pred_rate
    rel_var = cfg.scale_rms ** 2 + (cfg.tilt_rms * u_k) ** 2
    for a in (wl, p, truths, rate, pred_rate, rel_var, tilt):
        a.flags.writeable = False
    R = regulariser(p, cfg.gamma, cfg.ridge)
    R.flags.writeable = False
    return _Combo(index=index, channel=channel, filter=flt.name, window=window, wl=wl,
                  p=p, p_max=p_max, crit=crit_full - lo, truths=truths,
                  background=background, R=R, tilt=tilt, rate=rate,
                  pred_rate=pred_rate, rel_var=rel_var)


# -------------------------------------------------- the draws and the simulated retrieval

class _Draws:
    """The random draws of every trial per star: spectrum scale, tilt and counting noise.

    Filled lazily, one generator per star keyed by (seed, HIP number), so a star's draws
    do not depend on which other stars were drawn before it.
    """

    def __init__(self, cfg: CostConfig, seed: int, hips: np.ndarray, n_combos: int):
        self._cfg = cfg
        self._seed = seed
        self._hips = hips
        self._n_combos = n_combos
        self.scale = self.tilt = self.noise = self.drawn = None

    def fill(self, idx: np.ndarray) -> None:
        """Fill the draw tables for stars not drawn yet (one generator per star)."""
        cfg = self._cfg
        if self.scale is None:
            n, T, G = len(self._hips), cfg.trials, len(cfg.ground_truths)
            # np.empty pages in lazily: memory grows with the stars actually used.
            self.scale = np.empty((n, T))
            self.tilt = np.empty((n, T))
            # Combo-major: J gathers one combination's stars at a time.
            self.noise = np.empty((self._n_combos, n, G, T))
            self.drawn = np.zeros(n, dtype=bool)
        T, G = cfg.trials, len(cfg.ground_truths)
        for k in idx[~self.drawn[idx]]:
            rng = np.random.default_rng([self._seed, int(self._hips[k])])
            # Log-normal scale: the catalog/truth ratio has the same law either way round.
            self.scale[k] = np.exp(cfg.scale_rms * rng.standard_normal(T))
            self.tilt[k] = cfg.tilt_rms * rng.standard_normal(T)
            self.noise[:, k] = rng.standard_normal((self._n_combos, G, T))
            self.drawn[k] = True


def _sigma2(c: _Combo, idx: np.ndarray, counts: np.ndarray, bkg: np.ndarray) -> np.ndarray:
    """Variance the retrieval assigns a row: photons + background + catalog-spectrum error."""
    return counts + bkg + c.rel_var[idx] * counts ** 2


def _simulated_counts(cfg: CostConfig, c: _Combo, draws: _Draws, idx: np.ndarray,
                      secs: np.ndarray, gsel: np.ndarray):
    """Simulate the counts of every trial and the L the retrieval uses.

    Returns (S (m, T, G'), L_retrieval (m, n) or (T, m, n), sigma^2 (m,) or (T, m)).
    """
    draws.fill(idx)
    L = secs[:, None] * c.rate[idx]                                # (m, n) catalog L
    bkg = c.background * secs                                      # (m,)
    truths = c.truths[gsel]                                        # (G', n)
    scale, tilt = draws.scale[idx], draws.tilt[idx]                # (m, T)
    noise = draws.noise[c.index, idx][:, gsel].transpose(0, 2, 1)  # (m, T, G')
    nominal = L @ truths.T                                         # (m, G') counts
    if cfg.apply_to == 'truth':
        # True spectrum = catalog x scale x (1 + tilt u): L_true . g is two dot products.
        tilted = (L * c.tilt) @ truths.T
        mu = scale[:, :, None] * (nominal[:, None, :] + tilt[:, :, None] * tilted[:, None, :])
        L_used = L
        sigma2 = _sigma2(c, idx, L @ c.p, bkg)                     # predicted from the prior
    else:
        mu = np.broadcast_to(nominal[:, None, :], noise.shape)
        factor = scale.T[:, :, None] * (1.0 + tilt.T[:, :, None] * c.tilt)   # (T, m, n)
        L_used = L[None] * factor
        sigma2 = _sigma2(c, idx, L_used @ c.p, bkg)                # (T, m)
    S = mu + np.sqrt(mu + bkg[:, None, None]) * noise
    return S, L_used, sigma2


def _retrieval_errors(c: _Combo, S: np.ndarray, L: np.ndarray, sigma2: np.ndarray,
                      full: bool = False) -> np.ndarray:
    """Return retrieved minus prior of simulated counts, (T, n_out, G').

    On Lambda_f (or the whole window if full).
    """
    m, T, G = S.shape
    rows = np.arange(c.p.size) if full else c.crit
    if L.ndim == 2:
        # One normal matrix for all trials: factor once, keep only the rows of
        # (L^T W L + R)^-1 L^T W that reach the wavelengths J looks at.
        w = 1.0 / sigma2
        A = (L.T * w) @ L + c.R
        cho = scipy.linalg.cho_factor(A, lower=True, check_finite=False)
        X = scipy.linalg.cho_solve(cho, np.eye(c.p.size)[:, rows], check_finite=False)
        H = (X.T @ L.T) * w                                        # (k, m)
        Z = S - (L @ c.p)[:, None, None]
        delta = (H @ Z.reshape(m, T * G)).reshape(rows.size, T, G)
        return delta.transpose(1, 0, 2)
    # Per-trial normal matrices (apply_to: retrieval).
    sw = 1.0 / np.sqrt(sigma2)                                     # (T, m)
    M = L * sw[:, :, None]                                         # (T, m, n)
    A = np.matmul(M.transpose(0, 2, 1), M) + c.R
    Z = (S.transpose(1, 0, 2) - (L @ c.p)[:, :, None]) * sw[:, :, None]   # (T, m, G)
    rhs = np.matmul(M.transpose(0, 2, 1), Z)                       # (T, n, G)
    delta = np.linalg.solve(A, rhs)
    return delta[:, rows, :]


def _error_terms(cfg: CostConfig, c: _Combo, delta: np.ndarray, gsel: np.ndarray) -> np.ndarray:
    """Return mean + std_weight * std of |r_hat - g| / g, (G', |Lambda_f|).

    delta is `_retrieval_errors` on Lambda_f. Capped at the penalty.
    """
    truth = c.truths[gsel][:, c.crit].T                            # (k, G')
    rel = np.abs(c.p[c.crit][None, :, None] + delta - truth[None]) / truth[None]
    value = rel.mean(axis=0) + cfg.std_weight * rel.std(axis=0, ddof=1)
    # A retrieval worse than the no-star penalty is no better than none.
    return np.minimum(value, cfg.unobserved_penalty).T


def _check_ground_truth(ground_truth_index: int, G: int) -> None:
    if not 0 <= int(ground_truth_index) < G:
        raise ValueError(f'ground_truth_index must be 0..{G - 1}, got {ground_truth_index}')


def _dense_rows(seconds: np.ndarray) -> Dict[int, Tuple[np.ndarray, np.ndarray]]:
    """Return `ScienceCost._rows` of a `dense_seconds` array: observed stars per combination."""
    rows = {}
    for ci in np.flatnonzero(seconds.any(axis=1)):
        idx = np.flatnonzero(seconds[ci] > 0)
        rows[int(ci)] = (idx, seconds[ci, idx])
    return rows


# ---------------------------------------------------------------- the OED side

def _fisher_scale(c: _Combo, k: np.ndarray, seconds: np.ndarray) -> np.ndarray:
    """Return the scale a with Fisher = a F_k F_k^T.

    a = t^2 / sigma^2(t), F_k the star's rate row.
    """
    counts = seconds * c.pred_rate[k]
    return seconds ** 2 / _sigma2(c, k, counts, c.background * seconds)


def _critical_weights(c: _Combo) -> np.ndarray:
    """A-optimality weights of a combination: 1/p^2 on Lambda_f, 0 elsewhere."""
    w = np.zeros(c.p.size)
    w[c.crit] = 1.0 / c.p[c.crit] ** 2
    return w


def _candidate_rows(cost: ScienceCost,
                    candidates: Sequence[Tuple[str, Mapping[Combo, float]]]
                    ) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Return (candidate, combination, star, seconds) arrays, one entry per candidate's combo.

    The blank is skipped; an unknown star or combination raises ValueError.
    """
    cand, combo, star, secs = [], [], [], []
    index = cost._combo_index
    for i, (target, integration) in enumerate(candidates):
        k = cost._star(target)
        for key, t in integration.items():
            ci = index.get(key)
            if ci is None:
                if tuple(key) in cost._blocked:
                    continue
                cost._combo(*key)                                  # raises: unknown
            cand.append(i)
            combo.append(ci)
            star.append(k)
            secs.append(t)
    return (np.asarray(cand, dtype=np.int64), np.asarray(combo, dtype=np.int64),
            np.asarray(star, dtype=np.int64), np.asarray(secs, dtype=float))


def _candidate_gains(combos: Sequence[_Combo], state: OEDState, n: int,
                     rows: Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
                     rule: str) -> np.ndarray:
    """Return the A or D gain of each of n candidates, rows as `_candidate_rows` gives them."""
    cand_a, combo_a, star_a, secs_a = rows
    keep = secs_a > 0
    gain = np.zeros(n)
    for c in combos:
        sel = keep & (combo_a == c.index)
        if not sel.any():
            continue
        k, t = star_a[sel], secs_a[sel]
        a = state._fisher_increase(c, k, t)                        # (N,)
        F = c.rate[k]                                              # (N, n)
        Y = F @ state._cov[c.index]                                # Sigma F_k
        q = a * np.einsum('ij,ij->i', Y, F)                        # a F^T Sigma F
        if rule == 'D':
            g = np.log1p(q)
        else:
            g = a * (Y[:, c.crit] ** 2 @ state._weights[c.index][c.crit]) / (1.0 + q)
        np.add.at(gain, cand_a[sel], g)
    return gain


class ScienceCost:
    """J(I), J'(I) and the OED scores for one instrument and star catalog.

    seed fixes every random draw. Draws are keyed by (seed, HIP number), so a
    star's noise does not change when other stars are added: successive J'
    values differ by the schedule, not by reshuffled noise.
    """

    def __init__(self, instrument: Instrument, stars: Sequence[Star],
                 config: Union[CostConfig, Mapping[str, Any], os.PathLike, str, None] = None,
                 seed: int = 0):
        if config is None:
            config = load_cost_config()
        elif isinstance(config, (str, os.PathLike)):
            config = load_cost_config(config)
        elif not isinstance(config, CostConfig):
            config = parse_cost_config(config)
        self.config: CostConfig = config
        self.instrument = instrument
        self.seed = int(seed)
        self.stars = list(stars)
        self._star_index = {s.target: n for n, s in enumerate(self.stars)}
        if len(self._star_index) != len(self.stars):
            raise ValueError('star catalog has duplicate targets')
        self._hips = np.array([s.hip for s in self.stars], dtype=np.int64)
        self._blocked = {(c.name, c.blocked_filter.name) for c in instrument.channels}
        self._combos, self._span = _build_combos(instrument, self.stars, config)
        self._by_name: Dict[Combo, _Combo] = {(c.channel, c.filter): c for c in self._combos}
        self._combo_index = {k: c.index for k, c in self._by_name.items()}
        self._draws = _Draws(config, self.seed, self._hips, len(self._combos))
        # The star data the mission gathered before the scheduled timeline (model/mission.py):
        # J and the OED state count it, so a planner optimises the marginal gain.
        self.prior: Dict[Combo, List[Tuple[str, float]]] = {}

    def with_prior(self, observations: Observations) -> 'ScienceCost':
        """Return the same cost (noise draws included) over the mission's earlier data too."""
        other = copy.copy(self)
        other.prior = {k: list(v) for k, v in observations.items() if v}
        unknown = sorted({t for v in other.prior.values() for t, _ in v} - set(self._star_index))
        if unknown:
            raise ValueError(f'earlier star data names stars outside the catalog: {unknown[:5]}')
        return other

    def _with_prior(self, observations: Optional[Observations]) -> Observations:
        if not self.prior:
            return observations or {}
        merged: Dict[Combo, List[Tuple[str, float]]] = {k: list(v) for k, v in self.prior.items()}
        for k, v in (observations or {}).items():
            merged.setdefault(k, []).extend(v)
        return merged

    # ---------------------------------------------------------------- lookup

    @property
    def combinations(self) -> List[Combo]:
        """Open (channel, filter) pairs in instrument order."""
        return [(c.channel, c.filter) for c in self._combos]

    @property
    def ground_truth_names(self) -> List[str]:
        return [g.name for g in self.config.ground_truths]

    @property
    def n_ground_truths(self) -> int:
        return len(self.config.ground_truths)

    def observations_from_images(self, images: Iterable[Image]
                                 ) -> Dict[Combo, List[Tuple[str, int]]]:
        """Call the module function with this cost's instrument (dark frames dropped)."""
        return observations_from_images(images, self.instrument)

    def window(self, channel: str, filter: str) -> np.ndarray:
        """Wavelengths (nm) the retrieval of this combination solves for."""
        return self._combo(channel, filter).wl

    def _combo(self, channel: str, filter: str) -> _Combo:
        try:
            return self._by_name[(channel, filter)]
        except KeyError:
            raise ValueError(f'no open combination ({channel!r}, {filter!r})') from None

    def _star(self, target: str) -> int:
        try:
            return self._star_index[target]
        except KeyError:
            raise ValueError(f'unknown star target {target!r}') from None

    def _rows(self, observations: Observations) -> Dict[int, Tuple[np.ndarray, np.ndarray]]:
        """Return the mapping combo index -> (star indices, summed seconds), one row per star.

        Repeats of a star on a filter are summed: Poisson counts add, and the
        star's spectral error is common to them, so separate rows would only
        duplicate it.
        """
        out: Dict[int, Tuple[np.ndarray, np.ndarray]] = {}
        for key, obs in observations.items():
            key = tuple(key)
            if key in self._blocked:
                continue                          # the blank: no stellar signal
            combo = self._combo(*key)
            seconds: Dict[int, float] = {}
            for target, t in obs:
                t = float(t)
                if not np.isfinite(t) or t < 0:
                    raise ValueError(f'{key}: {target} has bad seconds {t!r}')
                k = self._star(target)
                seconds[k] = seconds.get(k, 0.0) + t
            seconds = {k: t for k, t in seconds.items() if t > 0}
            if seconds:
                idx = np.fromiter(sorted(seconds), dtype=np.int64, count=len(seconds))
                out[combo.index] = (idx, np.array([seconds[k] for k in idx]))
        return out

    # ---------------------------------------------------------------- retrieval

    @property
    def _drawn(self) -> Optional[np.ndarray]:
        """Which stars have their draws (None before the first): test_cost checks laziness."""
        return self._draws.drawn

    def _simulate(self, c: _Combo, idx: np.ndarray, secs: np.ndarray, gsel: np.ndarray):
        """Return `_simulated_counts` with this cost's config and draws."""
        return _simulated_counts(self.config, c, self._draws, idx, secs, gsel)

    def _errors(self, c: _Combo, idx: np.ndarray, secs: np.ndarray, gsel: np.ndarray,
                full: bool = False) -> np.ndarray:
        """Return retrieved minus prior, (T, n_out, G'), on Lambda_f (or the whole window)."""
        return _retrieval_errors(c, *self._simulate(c, idx, secs, gsel), full=full)

    def _table(self, observations: Observations, gsel: np.ndarray,
               observed_only: bool, rows=None) -> Dict[int, np.ndarray]:
        """Return the mapping combo index -> (G', |Lambda_f|) terms.

        Unobserved combos get the penalty.
        """
        if rows is None:
            rows = self._rows(observations)
        penalty = self.config.unobserved_penalty
        out: Dict[int, np.ndarray] = {}
        for c in self._combos:
            if c.index in rows:
                out[c.index] = _error_terms(self.config, c, self._errors(c, *rows[c.index], gsel),
                                            gsel)
            elif not observed_only:
                out[c.index] = np.full((gsel.size, c.crit.size), penalty)
        return out

    # ---------------------------------------------------------------- public cost

    def J(self, observations: Observations) -> float:
        """Eq. 2 over every open combination and every ground truth (and the prior data)."""
        gsel = np.arange(len(self.config.ground_truths))
        return float(sum(v.sum() for v in self._table(self._with_prior(observations), gsel,
                                                      False).values()))

    def J_breakdown(self, observations: Observations) -> Dict[Tuple[str, str, str], float]:
        """(channel, filter, ground truth) -> sum over Lambda_f of mean + 1/4 std; sums to J."""
        gsel = np.arange(len(self.config.ground_truths))
        names = self.ground_truth_names
        out = {}
        for ci, v in self._table(self._with_prior(observations), gsel, False).items():
            c = self._combos[ci]
            for g, row in enumerate(v):
                out[(c.channel, c.filter, names[g])] = float(row.sum())
        return out

    def J_partial(self, observations: Observations, ground_truth_index: int) -> float:
        """Return the paper's J': one ground truth, only combinations with at least one star."""
        _check_ground_truth(ground_truth_index, len(self.config.ground_truths))
        gsel = np.array([int(ground_truth_index)])
        return float(sum(v.sum() for v in self._table(observations, gsel, True).values()))

    # ------------------------------------------------- dense form (the DRL env's J')

    def dense_index(self, channel: str, filter: str, target: str) -> Optional[Tuple[int, int]]:
        """Return the (combination row, star column) of a `dense_seconds` array.

        None for the blank.
        """
        if (channel, filter) in self._blocked:
            return None
        return self._combo(channel, filter).index, self._star(target)

    def dense_seconds(self) -> np.ndarray:
        """Zero seconds per (open combination, star): what `J_partial_dense` reads."""
        return np.zeros((len(self._combos), len(self.stars)))

    def J_partial_dense(self, seconds: np.ndarray, ground_truth_index: int) -> float:
        """`J_partial` of observations held as a `dense_seconds` array (same value).

        The environment adds each star block's seconds in place and asks for J' every two
        simulated days; this skips rebuilding and parsing the observation lists.
        """
        _check_ground_truth(ground_truth_index, len(self.config.ground_truths))
        gsel = np.array([int(ground_truth_index)])
        rows = _dense_rows(seconds)
        return float(sum(v.sum() for v in self._table({}, gsel, True, rows).values()))

    def retrieve_trials(self, observations: Observations, channel: str, filter: str,
                        ground_truth_index: int) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(wavelengths nm, retrieved r (T, n) cm^2, true g (n,) cm^2) of one combination.

        The same trials J uses; with no star observed every trial returns p.
        """
        c = self._combo(channel, filter)
        gsel = np.array([int(ground_truth_index)])
        rows = self._rows({(channel, filter): observations.get((channel, filter), ())})
        truth = c.truths[ground_truth_index] * c.p_max
        if c.index not in rows:
            return c.wl, np.tile(c.p * c.p_max, (self.config.trials, 1)), truth
        delta = self._errors(c, *rows[c.index], gsel, full=True)[:, :, 0]
        return c.wl, (c.p[None] + delta) * c.p_max, truth

    # ---------------------------------------------------------------- OED

    def prior_precision(self, channel: str, filter: str) -> np.ndarray:
        """R of eq. 1 (gamma (p o D)^T (p o D) + ridge I), units of p_max^-2.

        With the chi^2 data term the retrieval is the posterior mean under the
        prior N(p, R^-1), so R is the prior information the OED scores update.
        """
        return np.array(self._combo(channel, filter).R)

    def prior_covariance(self, channel: str, filter: str) -> np.ndarray:
        """R^-1 (units of p_max^2)."""
        R = self.prior_precision(channel, filter)
        return scipy.linalg.cho_solve(scipy.linalg.cho_factor(R), np.eye(R.shape[0]))

    def fisher_information(self, star_target: str, channel: str, filter: str,
                           seconds: float) -> np.ndarray:
        """L_k^T L_k / sigma_k^2, sigma_k^2 as the retrieval weights the row (units of p_max^-2).

        Not linear in seconds: the catalog-spectrum error does not average down.
        """
        c = self._combo(channel, filter)
        k = np.array([self._star(star_target)])
        a = _fisher_scale(c, k, np.array([float(seconds)]))[0]
        return a * np.outer(c.rate[k[0]], c.rate[k[0]])

    def critical_weights(self, channel: str, filter: str) -> np.ndarray:
        """A-optimality weights: 1/p^2 on Lambda_f, 0 elsewhere (relative variance, as J)."""
        return _critical_weights(self._combo(channel, filter))

    def oed_state(self, observations: Optional[Observations] = None) -> 'OEDState':
        """Prior precision plus the Fisher information of `observations`.

        Without observations, a copy of one state kept per cost (and per mission prior):
        the DRL environment takes a fresh state at every reset.
        """
        if not observations:
            start = self.__dict__.get('_oed_start')
            if start is None or start[0] is not self.prior:
                state = OEDState(self)
                if self.prior:
                    state.add_observations(self._with_prior(None))
                start = self.__dict__['_oed_start'] = (self.prior, state)
            state = start[1].copy()
            state._origin = start[1]
            return state
        state = OEDState(self)
        state.add_observations(self._with_prior(observations))
        return state

    def score_candidates(self, state: 'OEDState',
                         candidates: Sequence[Tuple[str, Mapping[Combo, float]]],
                         rule: str = 'A') -> np.ndarray:
        """Gain of each candidate (star_target, {(channel, filter): seconds}); higher is better.

        rule 'A': drop in the sum over combinations of the relative posterior
        variance on Lambda_f (critical_weights); 'D': drop in log det Sigma_post
        summed over combinations. A candidate adds rank one per combination (a
        star already in the state adds the increase of its row's information),
        so Sherman-Morrison gives both exactly from the state's covariance.
        """
        rule = rule.upper()
        if rule not in ('A', 'D'):
            raise ValueError(f"rule must be 'A' or 'D', got {rule!r}")
        rows = _candidate_rows(self, candidates)
        return _candidate_gains(self._combos, state, len(candidates), rows, rule)


class DropPlanEntry(NamedTuple):
    """One combination's items of an `OEDState.drop_plan`: the caller's rows, stars, seconds."""

    combo: int
    rows: np.ndarray
    stars: np.ndarray
    seconds: np.ndarray


class _OEDArrays:
    """A cost's combinations stacked for `OEDState`: every window padded to the widest.

    Zero padding is exact: a padded rate row or covariance entry is 0, so it adds nothing
    to a product. Built once per cost (`_oed_arrays`): the prior covariances of a fresh
    state are copied from here, not re-inverted.
    """

    def __init__(self, cost: 'ScienceCost'):
        combos = cost._combos
        self.sizes = np.array([c.p.size for c in combos], dtype=np.int64)
        n_c, width, n_s = len(combos), int(self.sizes.max()), len(cost.stars)
        self.cov = np.zeros((n_c, width, width))
        self.weights = np.zeros((n_c, width))
        self.rate = np.zeros((n_c, n_s, width))
        self.pred_rate = np.zeros((n_c, n_s))
        self.rel_var = np.zeros((n_c, n_s))
        self.background = np.zeros(n_c)
        self.rows = np.arange(n_c)[:, None]
        # Lambda_f per combination, padded with its first index (weight 0 there).
        self.crit = np.zeros((n_c, max(c.crit.size for c in combos)), dtype=np.int64)
        self.crit_weights = np.zeros(self.crit.shape)
        for c in combos:
            self.crit[c.index] = c.crit[0]
            self.crit[c.index, :c.crit.size] = c.crit
            self.crit_weights[c.index, :c.crit.size] = 1.0 / c.p[c.crit] ** 2
            n = c.p.size
            cho = scipy.linalg.cho_factor(c.R, lower=True)
            self.cov[c.index, :n, :n] = scipy.linalg.cho_solve(cho, np.eye(n))
            self.weights[c.index, :n] = _critical_weights(c)
            self.rate[c.index, :, :n] = c.rate
            self.pred_rate[c.index] = c.pred_rate
            self.rel_var[c.index] = c.rel_var
            self.background[c.index] = c.background
        for a in (self.cov, self.weights, self.rate, self.pred_rate, self.rel_var,
                  self.background, self.rows, self.crit, self.crit_weights):
            a.flags.writeable = False

    def fisher_scale(self, ci: np.ndarray, k: np.ndarray, seconds: np.ndarray) -> np.ndarray:
        """`_fisher_scale` of items on several combinations at once (the same arithmetic)."""
        counts = seconds * self.pred_rate[ci, k]
        sigma2 = counts + self.background[ci] * seconds + self.rel_var[ci, k] * counts ** 2
        return seconds ** 2 / sigma2


def _oed_arrays(cost: 'ScienceCost') -> _OEDArrays:
    """Return the cost's `_OEDArrays`, built on first use (a copy of the cost shares them)."""
    arrays = cost.__dict__.get('_oed_stacked')
    if arrays is None:
        arrays = cost.__dict__['_oed_stacked'] = _OEDArrays(cost)
    return arrays


class BlockPlan:
    """Star blocks' items, for `OEDState.track_blocks` and `OEDState.add_block`.

    :param cost: the `ScienceCost` whose states use the plan.
    :param blocks: per block (a row), its items (star target, channel, filter, seconds).
        Blocked combinations and empty items drop out, as they do in `OEDState.add`.

    Each block's drop in the A-criterion is the sum over its items of
    a u / (1 + a v), with a the growth of its star's Fisher scale on that combination
    (`_fisher_scale`), v = F Sigma F^T and u = F Sigma W Sigma F^T for its star's rate row F.
    Kept per (combination, star): v, and Sigma F^T on Lambda_f (where W is not 0), so u
    is four products; per item: a.
    """

    def __init__(self, cost: 'ScienceCost',
                 blocks: Sequence[Sequence[Tuple[str, str, str, float]]]):
        rows, combos, stars, seconds = [], [], [], []
        for r, items in enumerate(blocks):
            for target, channel, filter, t in items:
                if (channel, filter) in cost._blocked or t <= 0:
                    continue
                rows.append(r)
                combos.append(cost._combo(channel, filter).index)
                stars.append(cost._star(target))
                seconds.append(float(t))
        self.n_rows = len(blocks)
        self.row = np.asarray(rows, dtype=np.int64)
        self.combo = np.asarray(combos, dtype=np.int64)
        self.star = np.asarray(stars, dtype=np.int64)
        self.seconds = np.asarray(seconds, dtype=np.float64)
        self.offsets = np.searchsorted(self.row, np.arange(self.n_rows + 1))
        # A row that repeats a combination adds its items one at a time (they compound).
        self.unique = np.array([np.unique(self.combo[a:b]).size == b - a
                                for a, b in zip(self.offsets[:-1], self.offsets[1:])],
                               dtype=bool)
        # The stars tracked (those of some item), their rate rows, each item's star among them.
        self.tracked, self.local = np.unique(self.star, return_inverse=True)
        self.local = self.local.astype(np.int64)
        self.rate = np.ascontiguousarray(_oed_arrays(cost).rate[:, self.tracked, :])
        self.rate_t = np.ascontiguousarray(self.rate.transpose(0, 2, 1))    # (C, n, S)
        self.flat = self.combo * self.tracked.size + self.local             # into (C, S)
        # The items of each cost star, whose growth a changes when the star is observed.
        order = np.argsort(self.star, kind='stable')
        bounds = np.searchsorted(self.star[order], np.arange(len(cost.stars) + 1))
        self._items_by_star = order
        self._star_bounds = bounds
        # Per row, the items whose growth its observation changes (those of its stars).
        self.row_items = [self.items_of_stars(np.unique(self.star[a:b]))
                          for a, b in zip(self.offsets[:-1], self.offsets[1:])]
        # The first state tracked from each fresh start, its (u, v, a): reused at every reset.
        self._start: Optional[Tuple[Any, np.ndarray, np.ndarray, np.ndarray]] = None

    def items_of_stars(self, stars: np.ndarray) -> np.ndarray:
        """Return the items (indices) whose star is one of ``stars``."""
        lo, hi = self._star_bounds[stars], self._star_bounds[stars + 1]
        if stars.size == 0:
            return np.zeros(0, dtype=np.int64)
        if stars.size == 1:
            return self._items_by_star[lo[0]:hi[0]]
        return np.concatenate([self._items_by_star[a:b] for a, b in zip(lo, hi)])


class OEDState:
    """Per-combination information matrix (prior + Fisher of the stars so far) and its inverse.

    The covariances of all combinations are kept stacked (`_OEDArrays`), so a star block's
    items on several combinations update in one step (`add_block`); ``_cov[c]`` is a view of
    one combination's window. The information matrix is formed when asked for
    (`_information`), from the seconds per star: only `add` and `d_value` need it.
    """

    def __init__(self, cost: ScienceCost):
        self._cost = cost
        arrays = self._arrays = _oed_arrays(cost)
        self._cov_all = np.array(arrays.cov)
        self._views()
        self._weights = [cost.critical_weights(c.channel, c.filter) for c in cost._combos]
        self._seconds = np.zeros((len(cost._combos), len(cost.stars)))  # per combo, per star
        # track_drops: per tracked plan entry, its stars' rate rows F and F @ cov.
        self._tracked: List[Tuple[DropPlanEntry, np.ndarray, np.ndarray]] = []
        # track_blocks: the plan; per (combination, tracked star) v and Sigma F^T on Lambda_f
        # (_g); a per item.
        self._plan: Optional[BlockPlan] = None
        self._g = self._v = self._a = self._block_drops = None
        # The cached fresh state this one is an unchanged copy of (`ScienceCost.oed_state`).
        self._origin: Any = None

    def _views(self) -> None:
        sizes = self._arrays.sizes
        self._cov = [self._cov_all[c, :n, :n] for c, n in enumerate(sizes)]

    def copy(self) -> 'OEDState':
        """Return an independent state equal to this one, its tracking too."""
        other = copy.copy(self)
        other._cov_all = self._cov_all.copy()
        other._views()
        other._seconds = self._seconds.copy()
        other._tracked = [(e, F, G.copy()) for e, F, G in self._tracked]
        for name in ('_g', '_v', '_a', '_block_drops'):
            value = getattr(self, name)
            setattr(other, name, None if value is None else value.copy())
        return other

    def _refresh(self, n: int) -> None:
        # Re-invert from the Cholesky factor: exact, and O(n^3) ~ 0.1 ms.
        info = self._information(n)
        cho = scipy.linalg.cho_factor(info, lower=True)
        self._cov[n][...] = scipy.linalg.cho_solve(cho, np.eye(info.shape[0]))
        for e, (entry, F, _) in enumerate(self._tracked):
            if entry.combo == n:
                self._tracked[e] = (entry, F, F @ self._cov[n])
        if self._plan is not None:
            g, v = self._block_gv(np.array([n]))
            self._g[n], self._v[n] = g[0], v[0]
            self._block_drops = None

    def _information(self, n: int) -> np.ndarray:
        """Return combination n's information matrix: R + sum over stars of a_k F_k F_k^T."""
        c = self._cost._combos[n]
        k = np.flatnonzero(self._seconds[n] > 0)
        if not k.size:
            return np.array(c.R)
        F = c.rate[k]
        return c.R + (F.T * _fisher_scale(c, k, self._seconds[n, k])) @ F

    def _fisher_increase(self, c: _Combo, k: np.ndarray, seconds: np.ndarray) -> np.ndarray:
        """Growth of a F F^T when `seconds` join what star k already has (one row per star)."""
        have = self._seconds[c.index, k]
        new = _fisher_scale(c, k, have + seconds)
        seen = have > 0                   # only these: a stand-in 1e-300 underflows, slowly
        if seen.any():
            new[seen] -= _fisher_scale(c, k[seen], have[seen])
        return new

    def _increase(self, ci: np.ndarray, k: np.ndarray, seconds: np.ndarray) -> np.ndarray:
        """`_fisher_increase` of items on several combinations at once."""
        have = self._seconds[ci, k]
        fs = self._arrays.fisher_scale
        new = fs(ci, k, have + seconds)
        seen = have > 0                   # only these, as `_fisher_increase`
        if seen.any():
            new[seen] -= fs(ci[seen], k[seen], have[seen])
        return new

    def _add_rows(self, ci: int, k: np.ndarray, seconds: np.ndarray) -> None:
        np.add.at(self._seconds[ci], k, seconds)
        self._origin = None
        self._stars_changed(k)
        self._refresh(ci)

    def add(self, star_target: str, channel: str, filter: str, seconds: float) -> None:
        """Observe a star for `seconds` more on (channel, filter)."""
        if (channel, filter) in self._cost._blocked or seconds <= 0:
            return
        ci = self._cost._combo(channel, filter).index
        self._add_rows(ci, np.array([self._cost._star(star_target)]), np.array([float(seconds)]))

    def add_rank_one(self, star_target: str, channel: str, filter: str, seconds: float) -> None:
        """`add`, with the covariance updated by Sherman-Morrison instead of re-inverted.

        O(n^2) instead of O(n^3) per block: what the DRL environment's OED potential uses
        on every star block (the re-inversion made a random episode 4x slower). Agrees with
        `add` to rounding (test_cost.py).
        """
        if (channel, filter) in self._cost._blocked or seconds <= 0:
            return
        c = self._cost._combo(channel, filter)
        self._add_items(np.array([c.index]), np.array([self._cost._star(star_target)]),
                        np.array([float(seconds)]))

    def add_block(self, plan: BlockPlan, row: int) -> None:
        """Observe the items of row ``row`` of ``plan`` (what `track_blocks` tracks, if any).

        As `add_rank_one` on each item, the combinations in one step: a star block of ten
        items cost ten calls and ten updates of every tracked product before.
        """
        lo, hi = int(plan.offsets[row]), int(plan.offsets[row + 1])
        if hi == lo:
            return
        changed = plan.row_items[row] if plan is self._plan else None
        if plan.unique[row]:
            self._add_items(plan.combo[lo:hi], plan.star[lo:hi], plan.seconds[lo:hi], changed)
        else:
            for i in range(lo, hi):
                self._add_items(plan.combo[i:i + 1], plan.star[i:i + 1], plan.seconds[i:i + 1],
                                changed)

    def _add_items(self, ci: np.ndarray, k: np.ndarray, seconds: np.ndarray,
                   changed: Optional[np.ndarray] = None) -> None:
        """Sherman-Morrison for items on distinct combinations ``ci``, all at once.

        The products of every combination are updated in the stacked arrays; one without an
        item has a rate row of 0 and a growth of 0, so its update adds exactly 0. ``changed``:
        the tracked items of stars ``k`` (`BlockPlan.row_items`; None: looked up).
        """
        arrays = self._arrays
        n_c, width = self._cov_all.shape[:2]
        a = np.zeros(n_c)
        a[ci] = self._increase(ci, k, seconds)
        f = np.zeros((n_c, width))
        f[ci] = arrays.rate[ci, k]
        cov = self._cov_all
        y = np.matmul(cov, f[:, :, None])[:, :, 0]                 # Sigma f
        beta = a / (1.0 + a * np.einsum('ij,ij->i', f, y))
        if self._tracked:
            for e, (entry, F, G) in enumerate(self._tracked):
                if beta[entry.combo] != 0.0:  # F cov' = F cov - beta (F y) y^T: O(K n)
                    yc = y[entry.combo, :F.shape[1]]
                    self._tracked[e] = (entry, F, G - beta[entry.combo]
                                        * np.multiply.outer(F @ yc, yc))
        if self._plan is not None:
            # Sigma' = Sigma - beta y y^T: Sigma' F^T = Sigma F^T - beta y (F y) and
            # v' = v - beta (F y)^2, for every tracked star (u from Sigma F^T on Lambda_f
            # alone: its own update, a quadratic form, cancelled to 1e-4 in a month).
            fy = np.matmul(y[:, None, :], self._plan.rate_t)[:, 0, :]       # (C, S)
            bfy = beta[:, None] * fy
            yc = y[arrays.rows, arrays.crit]                                  # (C, crit)
            self._v -= bfy * fy
        ger = scipy.linalg.blas.dger         # rank-one updates in place, the arrays transposed
        for c in ci:                         # to Fortran order (Sigma is symmetric)
            ger(-beta[c], y[c], y[c], a=cov[c].T, overwrite_a=True)
            if self._plan is not None:
                ger(-1.0, yc[c], bfy[c], a=self._g[c].T, overwrite_a=True)
        self._seconds[ci, k] += seconds
        self._origin = None
        self._stars_changed(k, changed)

    def _stars_changed(self, k: np.ndarray, items: Optional[np.ndarray] = None) -> None:
        """Stars ``k`` have more seconds: the growth of their tracked ``items`` changes."""
        if self._plan is None:
            return
        plan = self._plan
        if items is None:
            items = plan.items_of_stars(np.unique(np.asarray(k, dtype=np.int64)))
        if items.size:
            self._a[items] = self._increase(plan.combo[items], plan.star[items],
                                            plan.seconds[items])
        self._block_drops = None

    def _block_gv(self, combos: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """Return Sigma F^T on Lambda_f and v of every tracked star on ``combos``."""
        F = self._plan.rate[combos]                                 # (m, S, n)
        G = np.matmul(F, self._cov_all[combos])                    # F Sigma
        v = np.einsum('csn,csn->cs', F, G)
        crit = self._arrays.crit[combos]
        return np.take_along_axis(G, crit[:, None, :], axis=2), v

    def track_blocks(self, plan: BlockPlan) -> None:
        """Keep each row of ``plan``'s drop in `a_value()` from now on (`block_drops`)."""
        self._plan = plan
        start = plan._start
        if self._origin is not None and start is not None and start[0] is self._origin:
            self._g, self._v, self._a = (x.copy() for x in start[1:])
        else:
            self._g, self._v = self._block_gv(np.arange(self._cov_all.shape[0]))
            self._a = self._increase(plan.combo, plan.star, plan.seconds)
            if self._origin is not None:
                plan._start = (self._origin, self._g.copy(), self._v.copy(), self._a.copy())
        self._block_drops = None

    def block_drops(self) -> np.ndarray:
        """Drop in `a_value()` each row of the tracked plan would bring now, each alone.

        The same as `drops` summed over a block's combinations (a block's items on different
        combinations add up exactly: their matrices are independent), kept up to date by
        `add_block` and `add_rank_one`: O(stars) per combination and star block.
        """
        if self._block_drops is None:
            plan, a = self._plan, self._a
            u = np.einsum('csk,ck->cs', self._g * self._g, self._arrays.crit_weights)
            u, v = u.ravel()[plan.flat], self._v.ravel()[plan.flat]
            self._block_drops = np.bincount(plan.row, a * u / (1.0 + a * v),
                                            minlength=plan.n_rows)
        return self._block_drops

    def drop_plan(self, items: Sequence[Tuple[int, str, str, str, float]]
                  ) -> List[DropPlanEntry]:
        """Group (row, star target, channel, filter, seconds) items by combination.

        Rows are the caller's (one per star block); blocked combinations and empty items drop
        out, as they do in `add`.
        """
        grouped: Dict[int, List[Tuple[int, int, float]]] = {}
        for row, target, channel, filter, seconds in items:
            if (channel, filter) in self._cost._blocked or seconds <= 0:
                continue
            ci = self._cost._combo(channel, filter).index
            grouped.setdefault(ci, []).append((int(row), self._cost._star(target),
                                               float(seconds)))
        plan = []
        for ci, entries in sorted(grouped.items()):
            rows, k, seconds = (np.array(x) for x in zip(*entries))
            plan.append(DropPlanEntry(ci, rows.astype(np.int64), k.astype(np.int64),
                                      seconds.astype(np.float64)))
        return plan

    def track_drops(self, plan: Sequence[DropPlanEntry]) -> None:
        """Keep F cov for each entry of `plan` from now on, for `drops` (the plan's order).

        `add_rank_one` then updates each product by the same rank-one step as the covariance
        (O(K n) a combination instead of the O(K n^2) product). `track_blocks` keeps less
        (u and v per star) and is what the DRL environment uses; this is its reference.
        """
        self._tracked = []
        for entry in plan:
            F = self._cost._combos[entry.combo].rate[entry.stars]
            self._tracked.append((entry, F, F @ self._cov[entry.combo]))

    def drops(self, e: int) -> np.ndarray:
        """Drop in `a_value()` each item of tracked entry `e` would bring now, each alone.

        Sherman-Morrison for every star of the combination at once (re-scoring the
        candidates with `ScienceCost.score_candidates` took 88 ms a call). A block's items
        on different combinations add up exactly: their matrices are independent.
        """
        entry, F, G = self._tracked[e]
        a = self._fisher_increase(self._cost._combos[entry.combo], entry.stars, entry.seconds)
        fy = np.einsum('ij,ij->i', F, G)
        return a * ((G * G) @ self._weights[entry.combo]) / (1.0 + a * fy)

    def add_observations(self, observations: Observations) -> None:
        for ci, (idx, secs) in self._cost._rows(observations).items():
            self._add_rows(ci, idx, secs)

    def information(self, channel: str, filter: str) -> np.ndarray:
        return self._information(self._cost._combo(channel, filter).index)

    def covariance(self, channel: str, filter: str) -> np.ndarray:
        return np.array(self._cov[self._cost._combo(channel, filter).index])

    def a_value(self) -> float:
        """Sum over combinations of the weighted posterior variance (A-criterion)."""
        return float(np.einsum('cii,ci->', self._cov_all, self._arrays.weights))

    def d_value(self) -> float:
        """Sum over combinations of log det Sigma_post (D-criterion)."""
        return float(sum(-_logdet(self._information(n)) for n in range(len(self._cov))))
