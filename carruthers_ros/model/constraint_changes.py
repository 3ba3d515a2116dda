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
"""A change of the mission's constraints at runtime, as the scenario configuration sees it.

The paper's constraint volatility: power budgets and exposure limits that changed within
weeks of delivery. A `ConstraintChange` (from a signed ConstraintUpdate) sets limits of
``rules.ADJUSTABLE_LIMITS`` (the config's ``limits`` section) and adds or removes SCI-4
targets (``calibration_targets``); `apply_constraint_change` returns the next configuration,
or a `ConstraintUpdateError` that says why the change is refused (the configuration in force
then stays as it was).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any, Dict, List, Mapping, Tuple

from .rules import ADJUSTABLE_LIMITS, Limits
from .sky import load_calibration_targets


class ConstraintUpdateError(ValueError):
    """A constraint change that cannot be applied; the message says why."""


@dataclass(frozen=True)
class ConstraintChange:
    """One operator's change of the constraints of ``base_revision``."""

    base_revision: int
    limits: Tuple[Tuple[str, int], ...] = ()
    add_calibration_targets: Tuple[str, ...] = ()
    remove_calibration_targets: Tuple[str, ...] = ()
    reason: str = ''
    operator_id: str = ''
    change_frozen: bool = False

    def summary(self) -> str:
        """Say the change in words, for the result and the log."""
        parts = [f'{name} ({ADJUSTABLE_LIMITS[name][0]}) {value} s'
                 if name in ADJUSTABLE_LIMITS else f'{name} {value} s'
                 for name, value in self.limits]
        parts += [f'SCI-4 target {t} added' for t in self.add_calibration_targets]
        parts += [f'SCI-4 target {t} removed' for t in self.remove_calibration_targets]
        return ', '.join(parts) or 'nothing'


def _target(name: str) -> str:
    return name if name.startswith('cal:') else f'cal:{name}'


def apply_constraint_change(config: Mapping[str, Any], change: ConstraintChange,
                            revision: int) -> Dict[str, Any]:
    """Return the scenario configuration with ``change`` applied to revision ``revision``.

    ConstraintUpdateError when it changes another revision, changes nothing, names a limit
    that may not change or a value outside its physical range, or an SCI-4 target that is
    unknown, already in the set (added) or not in it (removed).
    """
    if int(change.base_revision) != int(revision):
        raise ConstraintUpdateError(
            f'stale constraint update: it changes constraint revision {change.base_revision}, '
            f'revision {revision} is in force')
    if not (change.limits or change.add_calibration_targets
            or change.remove_calibration_targets):
        raise ConstraintUpdateError('the constraint update changes nothing')
    names = [name for name, _ in change.limits]
    if len(set(names)) != len(names):
        raise ConstraintUpdateError(f'a limit is set twice: {names}')
    cfg = copy.deepcopy(dict(config))
    step = int(cfg.get('step_s', 30))
    current = dict(cfg.get('limits') or {})
    try:
        Limits(step=step).with_changes(dict(current, **dict(change.limits)))
    except ValueError as exc:
        raise ConstraintUpdateError(f'constraint update refused: {exc}') from None
    if change.limits:
        cfg['limits'] = dict(current, **{n: int(v) for n, v in change.limits})
    if change.add_calibration_targets or change.remove_calibration_targets:
        every = list(load_calibration_targets())
        chosen = [_target(str(n)) for n in (cfg.get('calibration_targets') or [])] or every
        bad: List[str] = []
        for name in map(_target, change.add_calibration_targets):
            if name not in every:
                bad.append(f'{name}: not a calibration target (config/calibration_targets.yaml)')
            elif name in chosen:
                bad.append(f'{name}: already in the SCI-4 set')
            else:
                chosen.append(name)
        for name in map(_target, change.remove_calibration_targets):
            if name not in chosen:
                bad.append(f'{name}: not in the SCI-4 set')
            else:
                chosen.remove(name)
        if not chosen and not bad:
            bad.append('the SCI-4 set would be empty (an empty list means every target)')
        if bad:
            raise ConstraintUpdateError('constraint update refused: ' + '; '.join(bad))
        cfg['calibration_targets'] = [n[len('cal:'):] for n in chosen]
    return cfg


__all__ = ['ConstraintChange', 'ConstraintUpdateError', 'apply_constraint_change']
