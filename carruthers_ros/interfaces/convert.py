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
"""Mission model <-> carruthers_interfaces messages. The one place times become UTC stamps."""

from __future__ import annotations

import math
from dataclasses import replace
from datetime import datetime, timezone
from typing import TYPE_CHECKING, Dict, List, Sequence, Tuple

from builtin_interfaces.msg import Time
from carruthers_interfaces.msg import ActivityBlock as ActivityBlockMsg
from carruthers_interfaces.msg import Image as ImageMsg
from carruthers_interfaces.msg import Schedule as ScheduleMsg

from carruthers_ros.interfaces.msg_json import message_to_dict
from carruthers_ros.model.blackouts import BlackoutChange, BlackoutSet
from carruthers_ros.model.schedule import Blackout, Image

if TYPE_CHECKING:  # only for annotations: blackout_set_to_msg imports it when run
    from carruthers_interfaces.msg import BlackoutSet as BlackoutSetMsg


def iso_utc(t: Time) -> str:
    """Return a message time as ISO 8601 UTC to the second.

    The form configs and parameters take.
    """
    return datetime.fromtimestamp(t.sec + t.nanosec * 1e-9, timezone.utc).strftime(
        '%Y-%m-%dT%H:%M:%SZ')


def stamp(scenario, seconds: int) -> Time:
    """Seconds from the horizon start as a UTC builtin_interfaces/Time."""
    total = scenario.t0.timestamp() + seconds
    sec = math.floor(total)
    return Time(sec=int(sec), nanosec=int(round((total - sec) * 1e9)))


def seconds_from(scenario, t: Time) -> float:
    return t.sec + t.nanosec * 1e-9 - scenario.t0.timestamp()


def schedule_to_msg(scenario, placements: Sequence[Tuple[int, int]], method: str,
                    cost: float, feasible: bool, cycle: int = 0) -> ScheduleMsg:
    """Return the schedule of the planned span as a message (a replayed history left out)."""
    msg = ScheduleMsg(planning_cycle_id=int(cycle),
                      blackout_revision=int(scenario.blackouts.revision),
                      horizon_start=stamp(scenario, scenario.plan_start_s),
                      horizon_end=stamp(scenario, scenario.horizon),
                      cost=float(cost), method=method,
                      feasibility=(ScheduleMsg.FEASIBILITY_FEASIBLE if feasible
                                   else ScheduleMsg.FEASIBILITY_INFEASIBLE))
    for b, start in placements:
        if start < scenario.plan_start_s:
            continue        # the replayed history: executed, not this schedule's to uplink
        block = scenario.blocks[b]
        out = ActivityBlockMsg(id=block.block_id, kind=block.kind, target=block.target,
                               start=stamp(scenario, start), duration_s=int(block.duration))
        for image in sorted(block.place(start), key=lambda i: i.start):
            m = ImageMsg(start=stamp(scenario, image.start), duration_s=int(image.duration),
                         channel=image.channel, filter=image.filter, target=image.target)
            (out.nfi_images if image.channel == 'NFI' else out.wfi_images).append(m)
        msg.blocks.append(out)
    return msg


def schedule_message_dict(scenario, placements, method, cost, feasible,
                          cycle: int = 0) -> Dict[str, object]:
    return message_to_dict(schedule_to_msg(scenario, placements, method, cost, feasible, cycle))


# ------------------------------------------------------------------ blackouts

def blackout_set_to_msg(scenario, blackouts) -> 'BlackoutSetMsg':
    from carruthers_interfaces.msg import Blackout as BlackoutMsg
    from carruthers_interfaces.msg import BlackoutSet as BlackoutSetMsg
    msg = BlackoutSetMsg(revision=int(blackouts.revision), reason=blackouts.reason,
                         change_frozen=bool(blackouts.change_frozen))
    for w in blackouts.windows:
        msg.windows.append(BlackoutMsg(id=w.window_id, start=stamp(scenario, w.start),
                                       duration_s=int(w.duration), reason=w.reason))
    return msg


def _whole_seconds(value: float, what: str) -> int:
    if not math.isfinite(value):
        raise ValueError(f'{what} is not a finite time')
    if abs(value - round(value)) > 1e-6:
        raise ValueError(f'{what} is not a whole second ({value:.3f} s from t0)')
    return int(round(value))


def blackout_set_from_msg(scenario, msg):
    windows = tuple(Blackout(_whole_seconds(seconds_from(scenario, w.start),
                                            f'window {w.id} start'),
                             int(w.duration_s), w.reason, w.id) for w in msg.windows)
    return BlackoutSet(int(msg.revision), windows, msg.reason, bool(msg.change_frozen))


def blackout_change_from_msg(scenario, msg):
    """Return a BlackoutUpdate message as a model BlackoutChange.

    ValueError says what is malformed.
    """
    if len(msg.shift_ids) != len(msg.shift_by_s):
        raise ValueError(f'{len(msg.shift_ids)} shift ids but {len(msg.shift_by_s)} shift amounts')
    add = []
    for w in msg.add:
        start = seconds_from(scenario, w.start)
        add.append(Blackout(_whole_seconds(start, f'window {w.id!r} start'), int(w.duration_s),
                            w.reason, w.id))
    return BlackoutChange(base_revision=int(msg.base_revision), add=tuple(add),
                          remove=tuple(msg.remove),
                          shift=tuple(zip(msg.shift_ids, (int(s) for s in msg.shift_by_s))),
                          reason=msg.reason, operator_id=msg.operator_id,
                          change_frozen=bool(msg.change_frozen))


# ------------------------------------------------------------------ schedules

def placements_from_msg(scenario, msg) -> List[Tuple[int, int]]:
    """Return the (block index, start s) of a Schedule message.

    Checked against the block library.

    The images must be exactly the library block's images at that start: a validator judges
    the images, and a message whose images disagree with its block ids is malformed.
    """
    index = {b.block_id: n for n, b in enumerate(scenario.blocks)}
    out = []
    for k, block in enumerate(msg.blocks):
        if block.id not in index:
            raise ValueError(f'block {k}: unknown activity block {block.id!r}')
        start = _whole_seconds(seconds_from(scenario, block.start), f'block {k} start')
        out.append((index[block.id], start))
    return out


def images_from_msg(scenario, msg):
    """Every image of a Schedule message as model Images (seconds from t0).

    With a replayed history (``scenario.history``: a week planned from the mission state) its
    executed blocks' images follow the message's, numbered as blocks after the message's: the
    schedule judged is the executed history and the plan, so every rule that looks back is
    judged across the boundary.
    """
    images = []
    for k, block in enumerate(msg.blocks):
        for m in list(block.nfi_images) + list(block.wfi_images):
            start = _whole_seconds(seconds_from(scenario, m.start), f'block {k} image start')
            images.append(Image(start, int(m.duration_s), m.channel, m.filter, m.target, k))
    for n, (b, start) in enumerate(scenario.history):
        images += [replace(i, block_id=len(msg.blocks) + n)
                   for i in scenario.blocks[b].place(start)]
    return images


def report_to_msg(scenario, report, validator: str, cycle: int, revision: int,
                  elapsed: float, blackouts: Sequence = ()):
    from carruthers_interfaces.msg import ConstraintViolation, ValidationReport
    msg = ValidationReport(validator=validator, planning_cycle_id=int(cycle),
                           blackout_revision=int(revision), ok=bool(report.ok),
                           checks_run=list(report.checks_run), elapsed_s=float(elapsed),
                           readings=report.readings)
    for v in report.violations:
        msg.violations.append(ConstraintViolation(
            constraint=v.constraint, message=v.message,
            image_indices=[int(i) for i in v.images],
            blackout_ids=[blackouts[i].window_id if i < len(blackouts) else str(i)
                          for i in v.windows], time=stamp(scenario, int(v.time)),
            amount=float(v.amount)))
    return msg
