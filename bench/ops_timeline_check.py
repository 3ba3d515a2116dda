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
"""Judge an ``ops simulate`` run's executed timeline again, from its files.

    python bench/ops_timeline_check.py OUT_DIR

Reads ``timeline.json`` (the blocks executed whole, the blocks cut short with where each
was cut, and the blackouts as in force) and ``simulation.json`` (how many weeks), and runs
the validator in both readings on the mission's calendar, as ``ops simulate`` does
(``judge_executed``: a cut block's images that ended by its cut count, for every check but
SCI-2). A record written before timeline.json had ``cut_short`` lists its cut blocks in
simulation.json only; they are judged as that version did, dropped whole when a safe mode
overlaps one of their images. Prints the verdict; exit 0 when it is valid.
"""

import json
import sys
from datetime import datetime, timedelta
from pathlib import Path

from carruthers_ros.model.blackouts import BlackoutSet
from carruthers_ros.model.mission import MissionState, horizon_scenario
from carruthers_ros.model.scenario import load_config
from carruthers_ros.model.schedule import Blackout
from carruthers_ros.tools.ops_cli import judge_executed


def main(out: Path) -> int:
    timeline = json.loads((out / 'timeline.json').read_text())
    summary = json.loads((out / 'simulation.json').read_text())['summary']
    t0 = datetime.fromisoformat(timeline['t0'])
    # As ops simulate judges it: its weeks from the first plan, and the next day of the plan
    # in force.
    end = t0 + timedelta(days=7 * int(summary['weeks']) + 1)
    scenario = horizon_scenario(MissionState.mission_start(t0), end, load_config())
    index = {b.block_id: n for n, b in enumerate(scenario.blocks)}
    whole = [(index[i], s) for i, s in timeline['blocks']]
    cut = [(index[i], s, c) for i, s, c in timeline.get('cut_short', [])]
    old = ([] if 'cut_short' in timeline
           else summary.get('blocks_cut_short_by_a_safe_mode', []))
    for line in old:
        block_id, at = line.split(' at ')
        start = datetime.fromisoformat(at.replace('Z', '+00:00'))
        whole.append((index[block_id], int((start - t0).total_seconds())))
    windows = tuple(Blackout(a, d, why, i) for i, a, d, why in timeline['blackouts']
                    if a < scenario.horizon)
    scenario = scenario.with_blackouts(BlackoutSet(1, tuple(
        Blackout(w.start, min(w.duration, scenario.horizon - w.start), w.reason, w.window_id)
        for w in windows), 'as in force'))
    safe = [w for w in scenario.blackouts.windows if w.reason == 'safe mode']
    dropped = [(b, s) for b, s in whole[len(whole) - len(old):] if any(
        w.start < i.end and i.start < w.end for i in scenario.blocks[b].place(s) for w in safe)]
    whole = [p for p in whole if p not in dropped]
    report = judge_executed(scenario, whole, cut)
    print(f'{len(whole)} blocks executed whole, {len(cut) + len(dropped)} cut short: '
          + ', '.join([f'{scenario.blocks[b].block_id} at {s} s, to {c} s' for b, s, c in cut]
                      + [f'{scenario.blocks[b].block_id} at {s} s, dropped' for b, s in dropped]))
    print('valid in both readings' if report.ok else 'INVALID: ' + '; '.join(
        f'{v.constraint}: {v.message}' for v in report.violations[:5]))
    return 0 if report.ok else 1


if __name__ == '__main__':
    sys.exit(main(Path(sys.argv[1])))
