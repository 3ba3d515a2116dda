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
"""A training run's learning curve, every segment, as a CSV and a picture.

    .venv/bin/python bench/learning_curve.py RUN_DIR --out DIR [--title TEXT]

Reads SB3's ``logs*/progress.csv`` of every segment (a resumed run writes ``logs_1`` ...)
and writes ``DIR/learning_curve.csv`` (one row per PPO update: steps, SB3's 100-episode
mean return and length, the episode summaries' star blocks, required-sequences-kept share
and J', the steps per second) and ``DIR/learning_curve.png``.
"""

from __future__ import annotations

import argparse
import csv
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

COLUMNS = (('steps', 'time/total_timesteps'), ('ep_rew_mean', 'rollout/ep_rew_mean'),
           ('ep_len_mean', 'rollout/ep_len_mean'), ('star_blocks', 'schedule/star_blocks'),
           ('required_ok', 'schedule/required_ok'), ('j_partial', 'schedule/j_partial'),
           ('steps_per_s', 'time/fps'))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('run', type=pathlib.Path)
    p.add_argument('--out', type=pathlib.Path, required=True)
    p.add_argument('--title', default=None)
    o = p.parse_args(argv)
    from bench.results import _progress_rows
    rows = _progress_rows(o.run)
    if not rows:
        print(f'learning_curve: no progress.csv rows under {o.run}', file=sys.stderr)
        return 2
    rows.sort(key=lambda r: r['time/total_timesteps'])
    o.out.mkdir(parents=True, exist_ok=True)
    with open(o.out / 'learning_curve.csv', 'w', newline='') as f:
        w = csv.writer(f)
        w.writerow([name for name, _ in COLUMNS])
        for r in rows:
            w.writerow([('' if key not in r else int(r[key]) if name == 'steps' else
                         f'{r[key]:.6g}') for name, key in COLUMNS])
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    steps = [r['time/total_timesteps'] / 1e6 for r in rows]
    for ax, key, label in zip(axes, ('rollout/ep_rew_mean', 'schedule/star_blocks',
                                     'schedule/required_ok'),
                              ('mean return (100 episodes)', 'star blocks per episode',
                               'episodes keeping every required sequence')):
        xs = [s for s, r in zip(steps, rows) if key in r]
        ax.plot(xs, [r[key] for r in rows if key in r], lw=1)
        ax.set_xlabel('training steps (millions)')
        ax.set_title(label, fontsize=10)
        ax.grid(alpha=0.3)
    fig.suptitle(o.title or str(o.run), fontsize=10)
    fig.tight_layout()
    fig.savefig(o.out / 'learning_curve.png', dpi=110)
    print(f'{len(rows)} updates, to {int(rows[-1]["time/total_timesteps"]):,} steps; '
          f'written to {o.out}/learning_curve.csv and .png')
    return 0


if __name__ == '__main__':
    sys.exit(main())
