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
"""The environment's settings: `EnvConfig`, the typed ``env`` section of config/training.yaml.

config/training.yaml's ``env`` section is the one place an env default lives: `EnvConfig`'s
fields have no defaults, and `EnvConfig.from_mapping` refuses a missing key as it refuses an
unknown one. A lever file (``drl train --env-config``), a sweep variant or a policy's
training.json (``env_overrides``) holds overrides, merged key by key onto that section
(`env_config`). The two settings that are off by default and a mapping when on
(``star_budget``, ``slots``) take the defaults of their own types for what they leave out:
`StarBudget`'s and `SlotsConfig`'s.

`EnvConfig.to_mapping` gives the mapping back (what training.json records), so
``EnvConfig.from_mapping(c.to_mapping()) == c``.
"""

from __future__ import annotations

import copy
import math
import typing
from dataclasses import MISSING, dataclass, field, fields, is_dataclass
from pathlib import Path
from typing import Any, Dict, Mapping, Optional, Tuple, Union

import yaml

from carruthers_ros.model.paths import find_data_file
from carruthers_ros.planners.star_budget import StarBudget


class EnvConfigError(ValueError):
    """A setting of the ``env`` section that is missing, unknown or out of range."""


# --------------------------------------------------------------------- field checks

def _choices(*allowed: str) -> Dict[str, Any]:
    return {'choices': allowed}


def _range(lo: Optional[float] = None, hi: Optional[float] = None, *, lo_open: bool = False,
           note: str = '') -> Dict[str, Any]:
    return {'lo': lo, 'hi': hi, 'lo_open': lo_open, 'note': note}


def _allowed(meta: Mapping[str, Any], kind: type) -> str:
    """Return the allowed values of a field, as an error message says them."""
    if 'choices' in meta:
        return ' | '.join(meta['choices'])
    if kind is bool:
        return 'true | false'
    lo, hi = meta.get('lo'), meta.get('hi')
    what = 'an integer' if kind is int else 'a number'
    parts = []
    if lo is not None:
        parts.append(f"{'>' if meta.get('lo_open') else '>='} {lo:g}")
    if hi is not None:
        parts.append(f'<= {hi:g}')
    text = f"{what} {' and '.join(parts)}" if parts else what
    return f"{text}; {meta['note']}" if meta.get('note') else text


def _scalar(value: Any, kind: type, meta: Mapping[str, Any], where: str) -> Any:
    """Check one scalar setting against its type and range; return it typed."""
    raw = value

    def bad() -> EnvConfigError:
        return EnvConfigError(f'training config env: {where}={raw!r} ({_allowed(meta, kind)})')

    if kind is bool:
        if not isinstance(value, bool):
            raise bad()
        return value
    if kind is str:
        if not isinstance(value, str) or value not in meta.get('choices', (value,)):
            raise bad()
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise bad()
    if kind is int:
        if isinstance(value, float):
            if not value.is_integer():
                raise bad()
            value = int(value)
    else:
        if not math.isfinite(value):
            raise bad()
        value = float(value)
    lo, hi = meta.get('lo'), meta.get('hi')
    if lo is not None and (value <= lo if meta.get('lo_open') else value < lo):
        raise bad()
    if hi is not None and value > hi:
        raise bad()
    return value


def _parse(cls: type, cfg: Any, where: str) -> Any:
    """Build dataclass ``cls`` from mapping ``cfg``, key by key, by its fields' types."""
    if not isinstance(cfg, Mapping):
        raise EnvConfigError(f'training config env: {where.rstrip(".") or "the section"} '
                             f'must be a mapping, got {cfg!r}')
    hints = typing.get_type_hints(cls)
    known = [f.name for f in fields(cls)]
    unknown = sorted(set(cfg) - set(known))
    if unknown:
        raise EnvConfigError(f'training config env: unknown key{"s" if len(unknown) > 1 else ""} '
                             f'{", ".join(where + str(k) for k in unknown)} '
                             f'(known at {where.rstrip(".") or "the top"}: {", ".join(known)})')
    values = {}
    for f in fields(cls):
        name = where + f.name
        if f.name not in cfg:
            if f.default is not MISSING:
                values[f.name] = f.default
                continue
            raise EnvConfigError(f'training config env: missing key {name} '
                                 '(config/training.yaml states every env setting)')
        values[f.name] = _value(cfg[f.name], hints[f.name], f.metadata, name)
    return cls(**values)


def _value(value: Any, hint: Any, meta: Mapping[str, Any], where: str) -> Any:
    if 'parse' in meta:
        return meta['parse'](value, where)
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin is Union and type(None) in args:            # Optional[X]: null turns it off
        if value is None:
            return None
        hint = next(a for a in args if a is not type(None))
        origin, args = typing.get_origin(hint), typing.get_args(hint)
    if is_dataclass(hint):
        return _parse(hint, value, where + '.')
    if origin is tuple:                                   # Tuple[X, ...]
        if not isinstance(value, (list, tuple)):
            raise EnvConfigError(f'training config env: {where}={value!r} (a list of '
                                 f'{_allowed(meta, args[0])})')
        return tuple(_scalar(v, args[0], meta, f'{where}[{n}]') for n, v in enumerate(value))
    return _scalar(value, hint, meta, where)


def _star_budget(value: Any, where: str) -> Optional[StarBudget]:
    """Read the env's ``star_budget``: null or {fraction, pacing, slack}, as `StarBudget` does."""
    if value is None:
        return None
    known = ('fraction', 'pacing', 'slack')
    if not isinstance(value, Mapping) or set(value) - set(known):
        raise EnvConfigError(f'training config env: {where}={value!r} (null or a mapping of '
                             f'{", ".join(known)})')
    try:
        return StarBudget.from_mapping(value)
    except (TypeError, ValueError) as exc:
        raise EnvConfigError(f'training config env: {where}: {exc}') from None


def _draws(value: Any, where: str) -> Optional[Dict[str, Any]]:
    """Read ``slots.draws``: null or a mapping (the slot env's MissionDraws checks its keys)."""
    if value is None:
        return None
    if not isinstance(value, Mapping):
        raise EnvConfigError(f'training config env: {where}={value!r} (null or a mapping: '
                             'see MissionDraws in carruthers_ros/drl/slots.py)')
    return copy.deepcopy(dict(value))


# ------------------------------------------------------------------------ the sections

@dataclass(frozen=True)
class GuardConfig:
    """``env.guard``: the required-sequence guard (`RequiredSequenceGuard`)."""

    sci3: bool
    sci3_slack_min: float = field(metadata=_range(0))
    sci5: bool
    sci4_urgent_remaining: float = field(metadata=_range(0, 1))


@dataclass(frozen=True)
class ObservationConfig:
    """``env.observation``: the optional observation entries."""

    extras: bool
    star_count_scale: float = field(metadata=_range(0, note='0: the number of stars'))
    chances: bool
    chance_grid_s: int = field(metadata=_range(0, lo_open=True,
                                               note='a multiple of the 30 s grid'))
    gains: bool
    gain_decades: float = field(metadata=_range(0, lo_open=True))


@dataclass(frozen=True)
class OEDPotentialConfig:
    """``env.reward.oed_potential``: shaping by the OED state's criterion (scale 0: off)."""

    scale: float = field(metadata=_range(0))
    gamma: float = field(metadata=_range(0, 1, lo_open=True))
    criterion: str = field(metadata=_choices('log_a', 'a'))
    a_cap: float = field(metadata=_range(0, note='0: no cap'))


@dataclass(frozen=True)
class PartialConfig:
    """``env.reward.partial``: the paper's partial validation J'."""

    every_days: float = field(metadata=_range(0, lo_open=True))
    alpha_min: float
    alpha_max: float
    scale: float
    first_scale: float
    ground_truth: str = field(metadata=_choices('per_episode', 'per_evaluation'))
    before_first_star: str = field(metadata=_choices('unobserved', 'skip'))
    final: bool


@dataclass(frozen=True)
class RewardConfig:
    """``env.reward``: every reward constant (the env docstring's Rewards)."""

    do_nothing: float
    invalid_action: float
    star_second: float = field(metadata=_range(0))
    oed_potential: OEDPotentialConfig
    sci3_done: float
    sci4_done: float
    sci5_done: float
    sci3_missing: float
    sci3_missing_at: str = field(metadata=_choices('episode_end', 'day_end'))
    sci4_missing: float
    sci4_missing_at: str = field(metadata=_choices('episode_end', 'last_chance'))
    sci5_violation: float
    partial: PartialConfig


@dataclass(frozen=True)
class SlotsConfig:
    """``env.slots``: the slot env's own settings (carruthers_ros/drl/slots.py).

    Null in config/training.yaml (`ScheduleEnv`); a lever file's mapping turns the slot env
    on, and what it leaves out is as here.

    :param k: star slots.
    :param gain_decades: a slot's gain maps ``10**-gain_decades`` of A to 0, all of A to 1.
    :param draws: the training's horizon draws (`MissionDraws`'s keys), or None.
    """

    k: int = field(default=16, metadata=_range(1))
    gain_decades: float = field(default=6.0, metadata=_range(0, lo_open=True))
    draws: Optional[Dict[str, Any]] = field(default=None, metadata={'parse': _draws})


@dataclass(frozen=True)
class EnvConfig:
    """The ``env`` section of config/training.yaml, typed; the section states every value.

    Each field is the key of the same name; its comment in config/training.yaml says what it
    does and where its value comes from.
    """

    skip_idle: bool
    auto_wait_forced: bool
    masking: bool
    invalid_action: str = field(metadata=_choices('wait', 'raise'))
    cost_seeds: Tuple[int, ...] = field(metadata=_range(0))
    star_visits: int = field(metadata=_range(0, note='0: no cap'))
    new_stars_first: bool
    ration_regime3: bool
    ration_regime3_slack_min: float = field(metadata=_range(0, note='minutes'))
    hold_to_next_event: bool
    star_budget: Optional[StarBudget] = field(metadata={'parse': _star_budget})
    slots: Optional[SlotsConfig]
    guard: GuardConfig
    observation: ObservationConfig
    reward: RewardConfig

    @classmethod
    def from_mapping(cls, cfg: Mapping[str, Any]) -> 'EnvConfig':
        """Check a whole ``env`` section; EnvConfigError names the key and what it allows."""
        return _parse(cls, cfg, '')

    def to_mapping(self) -> Dict[str, Any]:
        """Return the section as plain YAML/JSON values (what training.json records)."""
        return _plain(self)

    def replace(self, overrides: Optional[Mapping[str, Any]]) -> 'EnvConfig':
        """Return this config with ``overrides`` merged onto it key by key, and checked."""
        return EnvConfig.from_mapping(deep_merge(self.to_mapping(), overrides))


def _plain(value: Any) -> Any:
    if isinstance(value, StarBudget):
        return {'fraction': value.fraction, 'pacing': value.pacing, 'slack': value.slack}
    if is_dataclass(value):
        return {f.name: _plain(getattr(value, f.name)) for f in fields(value)}
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    return value


def field_names(cls: type = EnvConfig, where: str = '') -> Tuple[str, ...]:
    """Return every setting's dotted name (nested sections' keys under theirs)."""
    hints = typing.get_type_hints(cls)
    out = []
    for f in fields(cls):
        hint = hints[f.name]
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        inner = args[0] if typing.get_origin(hint) is Union and len(args) == 1 else hint
        out.append(where + f.name)
        if is_dataclass(inner) and 'parse' not in f.metadata and inner is not SlotsConfig:
            out += field_names(inner, f'{where}{f.name}.')
    return tuple(out)


# ------------------------------------------------------------------------ loading

def load_training_config(path: Union[str, Path, None] = None) -> Dict[str, Any]:
    """config/training.yaml (or ``path``) as a dict."""
    path = Path(path) if path is not None else find_data_file('config/training.yaml')
    with open(path, encoding='utf-8') as f:
        cfg = yaml.safe_load(f)
    if not isinstance(cfg, dict):
        raise ValueError(f'{path}: expected a mapping at the top level')
    return cfg


def deep_merge(base: Mapping[str, Any], over: Optional[Mapping[str, Any]]) -> Dict[str, Any]:
    """Return ``base`` with ``over``'s keys replaced recursively (neither is modified)."""
    out = copy.deepcopy(dict(base))
    for key, value in (over or {}).items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def env_config(overrides: Union[Mapping[str, Any], EnvConfig, None] = None,
               path: Union[str, Path, None] = None) -> EnvConfig:
    """Return the ``env`` section of the training config with ``overrides`` merged, checked.

    ``overrides`` may be an `EnvConfig` already (then it is returned as it is).
    """
    if isinstance(overrides, EnvConfig):
        return overrides
    return EnvConfig.from_mapping(deep_merge(load_training_config(path)['env'], overrides))


__all__ = ['EnvConfig', 'EnvConfigError', 'GuardConfig', 'OEDPotentialConfig',
           'ObservationConfig', 'PartialConfig', 'RewardConfig', 'SlotsConfig', 'deep_merge',
           'env_config', 'field_names', 'load_training_config']
