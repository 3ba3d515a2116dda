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
"""The planning scenario: horizon, targets, power regimes, activity blocks, blackouts.

`load_scenario()` with no argument gives the embedded default (config/scenario.yaml,
one month from 2025-11-10). Everything a planner, the environment or the validator
needs hangs off the returned Scenario; nothing here knows about ROS.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import datetime, timedelta
from pathlib import Path
from typing import TYPE_CHECKING, Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import yaml

from . import sky
from .blackouts import BlackoutRules, BlackoutSet, cadence_windows, check_windows, parse_utc
from .blocks import (CALIBRATION_SEQUENCE, CALIBRATION_TARGET, EARTH_KIND, ActivityBlock,
                     sequence_from_steps, star_block, static_block)
from .instrument import Instrument, load_instrument
from .regimes import PowerRegimeTable
from .rules import (CAMPAIGN_EVERY_RANGE_S, Campaign, HorizonStart, Limits, MissionRules,
                    StaticSequence)
from .schedule import EARTH
from .paths import find_data_file
from .stars import Star, load_stars, required_integration

if TYPE_CHECKING:
    from .mission import MissionDates

SCI5_BLOCK = 'calibration'
EARTH_BLOCK = 'earth'


class ScenarioError(ValueError):
    """A broken scenario configuration; the message names the key."""


@dataclass
class Scenario:
    """One planning problem, ready for planners, the environment and the validator."""

    name: str
    t0: datetime
    horizon: int                       # seconds, t_f - t_0
    step: int
    instrument: Instrument
    stars: List[Star]                  # candidates whose block fits somewhere in the horizon
    blocks: List[ActivityBlock]        # the activity-block library (action space order)
    regimes: PowerRegimeTable          # every target the blocks point at
    blackouts: BlackoutSet
    blackout_rules: BlackoutRules
    rules: MissionRules
    config: Dict[str, Any]
    # The executed history replayed at the start of the scenario (model/mission.py): (block
    # index, start s) of each block executed before the planned horizon, frozen, and where the
    # planned horizon starts (seconds from t0; no new block starts before it). Empty and 0:
    # the horizon is the whole scenario (the mission's start, the paper's months).
    history: Tuple[Tuple[int, int], ...] = ()
    plan_start_s: int = 0
    # SCI-4 is a mission requirement: a calibration target is due in this scenario only if its
    # sequence fits a non-forbidden stretch of [t0, t_end) (and it was not done earlier). The
    # targets of the SCI-4 set left out because they are not visible here (each is visible in
    # some other horizon of the mission; one that no horizon sees is a ScenarioError).
    sci4_not_visible: Tuple[str, ...] = ()

    @property
    def plan_start(self) -> datetime:
        """The start of the planned horizon (t0 when no history is replayed)."""
        return self.t0 + timedelta(seconds=self.plan_start_s)

    @property
    def t_end(self) -> datetime:
        return self.t0 + timedelta(seconds=self.horizon)

    def block(self, block_id: str) -> ActivityBlock:
        for b in self.blocks:
            if b.block_id == block_id:
                return b
        raise KeyError(f'no activity block {block_id!r} in scenario {self.name}')

    def with_blackouts(self, blackouts: BlackoutSet) -> 'Scenario':
        """Return the same scenario planned against another blackout revision."""
        check_windows(blackouts.windows, self.blackout_rules)
        return dataclasses.replace(self, blackouts=blackouts)

    def fingerprint(self) -> str:
        """Hash of the configuration, block library and blackout revision.

        The block library is what a policy acts on, and it is made by code (blocks.py) as well
        as by configuration, so a change to how blocks are laid out changes the fingerprint too.
        The mission's calendar (config ``mission``) is not part of it: it says which horizons
        may be planned, not what this one is (its blackouts and blocks are in the hash).
        """
        config = {k: v for k, v in self.config.items() if k != 'mission'}
        blob = json.dumps({'config': config, 'blackouts': [
            dataclasses.astuple(w) for w in self.blackouts.windows],
            'blocks': [(b.block_id, b.kind, b.target, [dataclasses.astuple(i) for i in b.images])
                       for b in self.blocks]}, sort_keys=True, default=str)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


def load_config(path: Union[str, Path, None] = None) -> Dict[str, Any]:
    """config/scenario.yaml (or `path`) as a dict, with a clear error when unreadable."""
    path = Path(path) if path is not None else find_data_file('config/scenario.yaml')
    try:
        with open(path, encoding='utf-8') as f:
            cfg = yaml.safe_load(f)
    except (OSError, yaml.YAMLError) as exc:
        raise ScenarioError(f'cannot read scenario config {path}: {exc}') from None
    if not isinstance(cfg, dict):
        raise ScenarioError(f'{path}: expected a mapping at the top level')
    return cfg


def _need(cfg: Mapping[str, Any], dotted: str) -> Any:
    node: Any = cfg
    for key in dotted.split('.'):
        if not isinstance(node, Mapping) or key not in node:
            raise ScenarioError(f'scenario config: missing key {dotted!r}')
        node = node[key]
    return node


@contextmanager
def _section(name: str):
    """Turn a wrong-typed or missing config value into a ScenarioError naming the section."""
    try:
        yield
    except ScenarioError:
        raise
    except (TypeError, KeyError, AttributeError, ValueError, IndexError) as exc:
        detail = f'missing key {exc}' if isinstance(exc, KeyError) else str(exc)
        raise ScenarioError(f'scenario config {name}: {detail}') from None


def load_scenario(horizon: Optional[str] = None,
                  config: Union[str, Path, Mapping[str, Any], None] = None,
                  start_utc: Optional[str] = None, end_utc: Optional[str] = None,
                  cache_dir: Union[str, Path, None] = 'default',
                  max_stars: Optional[int] = None,
                  include_stars: Sequence[str] = (),
                  start: Optional[HorizonStart] = None,
                  plan_from_s: int = 0) -> Scenario:
    """Build a scenario: a named horizon of the config, or explicit start/end times.

    cache_dir: where the regime arrays are cached ('default': sky.default_cache_dir(),
    None: no cache). max_stars caps the candidate list (brightest-needed first is not
    implied: the first visible stars in catalog order), for small tests.
    plan_from_s: where the planned horizon starts (seconds from t0; before it lies replayed
    history): a SCI-4 target is due only if its sequence fits a visible stretch after it.
    include_stars: star targets kept as candidates even when their block fits no visible
    stretch of this span (the replayed history executed them: their blocks must exist).
    start: what the mission's history leaves at t0 (rules.HorizonStart); its SCI-4
    sequences done are left out of the blocks and the rules.
    SCI-4 targets whose sequence fits no non-forbidden stretch of the span are not due in it
    (Scenario.sci4_not_visible); one that fits none in the whole mission (config mission:
    launch to end) is a ScenarioError. The blackout cadences count from mission.epoch_utc.
    """
    start = start or HorizonStart()
    cfg = dict(config) if isinstance(config, Mapping) else load_config(config)
    name = horizon or str(cfg.get('default', 'one_month'))
    if start_utc is None or end_utc is None:
        horizons = _need(cfg, 'horizons')
        if name not in horizons:
            raise ScenarioError(f'scenario config: unknown horizon {name!r} '
                                f'(known: {", ".join(sorted(horizons))})')
        start_utc = start_utc or _need(cfg, f'horizons.{name}.start_utc')
        end_utc = end_utc or _need(cfg, f'horizons.{name}.end_utc')
        cfg_used = dict(cfg)
    else:
        # Times that are a named horizon's are that horizon (same name and fingerprint): a
        # planning cycle rebuilds the scenario from the constraint set's times, and must find
        # the policy shipped and trained for it.
        horizons = cfg.get('horizons') if isinstance(cfg.get('horizons'), Mapping) else {}
        named = [n for n, h in horizons.items() if isinstance(h, Mapping)
                 and h.get('start_utc') == start_utc and h.get('end_utc') == end_utc]
        if named and (horizon is None or horizon in named):
            name = horizon if horizon in named else sorted(named)[0]
            cfg_used = dict(cfg)
        else:
            name = f'{start_utc}..{end_utc}'
            cfg_used = dict(cfg, horizons={name: {'start_utc': start_utc, 'end_utc': end_utc}})
    t0, t_end = parse_utc(start_utc), parse_utc(end_utc)
    dates = _mission_dates(cfg)
    with _section('step_s'):
        step = int(cfg.get('step_s', 30))
        if step <= 0:
            raise ValueError(f'must be positive, got {step}')
    horizon_s = int((t_end - t0).total_seconds())
    if horizon_s <= 0 or horizon_s % step:
        raise ScenarioError(f'scenario {name}: horizon must be a positive multiple of {step} s, '
                            f'got {horizon_s} s')
    with _section('limits'):
        # The paper's limits, with the changes a signed constraint update made (optional).
        changes = cfg.get('limits') or {}
        if not isinstance(changes, Mapping):
            raise ValueError(f'must be a mapping of limit: seconds, got {changes!r}')
        limits = Limits(step=step).with_changes(changes)
    instrument = load_instrument()
    stars = load_stars()
    required = required_integration(stars, instrument)
    per_star: Dict[str, Dict[Tuple[str, str], int]] = {}
    for (target, channel, filter_name), seconds in required.items():
        per_star.setdefault(target, {})[(channel, filter_name)] = seconds
    candidates = [s for s in stars if s.target in per_star]
    wheel = {c.name: {f.name: f.position for f in c.filters} for c in instrument.channels}
    blocked = instrument.blocked_names()
    star_blocks = {s.target: star_block(s.target, per_star[s.target], wheel, blocked, limits)
                   for s in candidates}

    cal_targets = sky.load_calibration_targets()
    chosen = cfg.get('calibration_targets')
    if chosen and not isinstance(chosen, list):
        raise ScenarioError('scenario config calibration_targets: expected a list of names')
    if chosen:
        # A planning horizon may name the SCI-4 set it must meet (e.g. a short test horizon).
        names = [str(n) if str(n).startswith('cal:') else f'cal:{n}' for n in chosen]
        unknown = sorted(set(names) - set(cal_targets))
        if unknown:
            raise ScenarioError(f'scenario config calibration_targets: unknown {unknown}')
        cal_targets = {n: cal_targets[n] for n in names}
    done = set(start.calibrations_done)
    done_targets = {n: spec for n, spec in cal_targets.items() if n in done}
    cal_targets = {n: spec for n, spec in cal_targets.items() if n not in done}
    star_specs = sky.load_star_targets(find_data_file('data/stars.csv'))
    targets = dict(sky.earth_target())
    targets.update({s.target: star_specs[s.target] for s in candidates})
    targets.update(cal_targets)
    cache = sky.default_cache_dir() if cache_dir == 'default' else cache_dir
    full = sky.build_regime_table(_iso(t0), _iso(t_end), targets, step=step, cache_dir=cache)

    # A star stays a candidate only if its whole block fits one non-forbidden stretch.
    longest = dict(zip(full.targets, sky.longest_visible_run(full)))
    sequences = _need(cfg, 'sequences')
    cal_steps = _need(cfg, 'sequences.calibration_target.steps')
    with _section('sequences.calibration_target'):
        sci4_all = {t: sequence_from_steps(t, t, cal_steps, limits) for t in cal_targets}
    # SCI-4 over the mission: due here only where the sequence fits a visible stretch.
    if plan_from_s:
        ahead = PowerRegimeTable(full.targets, full.regime[:, plan_from_s // step:], step=step)
        longest_ahead = dict(zip(full.targets, sky.longest_visible_run(ahead)))
    else:
        longest_ahead = longest
    unseen = tuple(t for t, seq in sci4_all.items()
                   if longest_ahead[t] < static_block(t, CALIBRATION_TARGET, seq, limits).duration)
    _check_sci4_mission(unseen, sci4_all, dates, limits, cache)
    cal_targets = {t: spec for t, spec in cal_targets.items() if t not in unseen}
    forced = set(include_stars)
    unknown_forced = sorted(forced - set(star_blocks))
    if unknown_forced:
        raise ScenarioError(f'history names stars that are not candidates: {unknown_forced}')
    visible = [s for s in candidates if longest[s.target] >= star_blocks[s.target].duration
               or s.target in forced]
    if max_stars is not None:
        visible = visible[:max_stars]
    with _section('stars.max_candidates'):
        cap = int(_need(cfg, 'stars').get('max_candidates', 0) or 0)
    if cap:
        visible = visible[:cap]
    # A cap never drops a star the replayed history executed (its block must exist).
    visible += [s for s in candidates if s.target in forced and s not in visible]

    earth = _sequence(sequences, 'earth', EARTH_BLOCK, limits)
    sci5 = _sequence(sequences, 'calibration', SCI5_BLOCK, limits)
    with _section('sequences.calibration_target'):
        sci4 = tuple(sci4_all[t] for t in cal_targets)
        sci4_done = tuple(sequence_from_steps(t, t, cal_steps, limits) for t in done_targets)
    _check_filters(instrument, (earth, sci5) + sci4)

    blocks: List[ActivityBlock] = [star_blocks[s.target] for s in visible]
    blocks += [static_block(seq.name, CALIBRATION_TARGET, seq, limits) for seq in sci4]
    blocks.append(static_block(EARTH_BLOCK, EARTH_KIND, earth, limits))
    blocks.append(static_block(SCI5_BLOCK, CALIBRATION_SEQUENCE, sci5, limits))

    kept = [EARTH] + [s.target for s in visible] + list(cal_targets)
    rows = np.array([full.index[t] for t in kept])
    regimes = PowerRegimeTable(kept, full.regime[rows], step=step)

    with _section('blackouts'):
        blackout_rules = BlackoutRules(horizon=horizon_s, step=step,
                                       allow_overlap=bool(_need(cfg, 'blackouts').get(
                                       'allow_overlap', False)))
    with _section('blackouts.cadence'):
        windows = cadence_windows(t0, horizon_s, _need(cfg, 'blackouts.cadence'), step,
                                  epoch=dates.epoch)
    try:
        check_windows(windows, blackout_rules)
    except ValueError as exc:
        raise ScenarioError(f'scenario config blackouts: {exc}') from None
    blackouts = BlackoutSet(1, tuple(windows), 'scenario configuration')

    with _section('campaigns'):
        campaigns = _campaigns(cfg.get('campaigns') or [], t0, horizon_s, step)
    visible_targets = {s.target for s in visible}
    rules = MissionRules(
        horizon=horizon_s, regimes=regimes, filters=instrument.filter_names(),
        blocked_filter=blocked, earth_sequence=earth, calibration_sequences=sci4,
        cal_sequence=sci5,
        star_required={k: v for k, v in required.items() if k[0] in visible_targets},
        limits=limits, start=start, calibration_done_sequences=sci4_done,
        campaigns=campaigns)
    return Scenario(name, t0, horizon_s, step, instrument, visible, blocks, regimes,
                    blackouts, blackout_rules, rules, cfg_used, sci4_not_visible=unseen)


def _campaigns(spec: Any, t0: datetime, horizon_s: int, step: int) -> Tuple[Campaign, ...]:
    """The storm campaigns of the config (id, start_utc, end_utc, every_h) inside the horizon.

    Each is cut to the horizon (one outside it is left out); its slots count from its own
    start, so a horizon that cuts it keeps the cadence. ValueError names a malformed one.
    """
    if not isinstance(spec, list):
        raise ValueError(f'expected a list of campaigns, got {spec!r}')
    out, ids = [], set()
    low, high = CAMPAIGN_EVERY_RANGE_S
    for c in spec:
        campaign_id = str(c['id'])
        if campaign_id in ids:
            raise ValueError(f'campaign {campaign_id!r} is named twice')
        ids.add(campaign_id)
        a = int((parse_utc(str(c['start_utc'])) - t0).total_seconds())
        b = int((parse_utc(str(c['end_utc'])) - t0).total_seconds())
        every = int(round(float(c['every_h']) * 3600))
        if b <= a:
            raise ValueError(f'campaign {campaign_id!r} ends before it starts')
        if not low <= every <= high or every % step or a % step:
            raise ValueError(f'campaign {campaign_id!r}: every_h {c["every_h"]} must be '
                             f'{low // 3600}-{high // 3600} h, and its start on the '
                             f'{step} s grid')
        if b <= 0 or a >= horizon_s:
            continue
        # Cut to the horizon at a slot boundary, so its slots stay those of the campaign.
        start = a + (-(a // every)) * every if a < 0 else a    # the first boundary >= 0
        if start < horizon_s:
            out.append(Campaign(campaign_id, start, min(b, horizon_s), every))
    return tuple(out)


def _mission_dates(cfg: Mapping[str, Any]) -> 'MissionDates':
    """Return the config's mission calendar (model/mission.py MissionDates), or raise."""
    from .mission import MissionDates  # lazy: mission.py imports this module
    return MissionDates.from_config(cfg)


def _check_sci4_mission(unseen: Sequence[str], sequences: Mapping[str, StaticSequence],
                        dates: 'MissionDates', limits: Limits,
                        cache_dir: Union[str, Path, None]) -> None:
    """Raise ScenarioError for an SCI-4 target that no horizon of the mission can see.

    Judged on sky.mission_visibility's hourly grid over launch..end (cached): the target's
    longest non-forbidden stretch there must hold its sequence.
    """
    if not unseen:
        return
    every = sky.load_calibration_targets()
    runs = sky.mission_visibility(_iso(dates.launch), _iso(dates.end), every,
                                  cache_dir=cache_dir)
    need = {t: static_block(t, CALIBRATION_TARGET, sequences[t], limits).duration
            for t in unseen}
    never = [t for t in unseen if runs[t] < need[t]]
    if never:
        d = need[never[0]]
        raise ScenarioError(
            f'calibration target {never[0]} can never meet SCI-4: its {d} s sequence fits no '
            f'stretch outside the forbidden zone (panel angle beyond regime 3) anywhere from '
            f'launch {_iso(dates.launch)} to mission end {_iso(dates.end)} (longest '
            f'{runs[never[0]]} s); move or drop it in config/calibration_targets.yaml'
            + (f' (also never visible: {", ".join(never[1:])})' if len(never) > 1 else ''))


def _iso(t: datetime) -> str:
    return t.strftime('%Y-%m-%dT%H:%M:%S')


def _sequence(sequences: Mapping[str, Any], key: str, name: str,
              limits: Limits) -> StaticSequence:
    spec = sequences.get(key)
    if not isinstance(spec, Mapping) or 'steps' not in spec or 'target' not in spec:
        raise ScenarioError(f'scenario config: sequences.{key} needs target and steps')
    with _section(f'sequences.{key}'):
        return sequence_from_steps(name, str(spec['target']), spec['steps'], limits)


def _check_filters(instrument: Instrument, sequences: Tuple[StaticSequence, ...]) -> None:
    names = instrument.filter_names()
    for seq in sequences:
        for image in seq.images:
            if image.filter not in names.get(image.channel, ()):
                raise ScenarioError(
                    f'sequence {seq.name}: channel {image.channel} has no filter '
                    f'{image.filter!r} (wheel: {", ".join(names.get(image.channel, ()))})')
