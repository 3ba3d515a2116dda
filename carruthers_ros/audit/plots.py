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
"""Pictures a planner would rather look at than read: the schedule timeline."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence, Tuple

import numpy as np

KIND_COLOURS = {'star': '#1f77b4', 'earth': '#2ca02c', 'calibration_target': '#d62728',
                'calibration_sequence': '#9467bd'}
REGIME_COLOURS = ['#444444', '#2ca02c', '#ffbf00', '#ff6a00']   # forbidden, 1, 2, 3


def schedule_timeline(scenario, placements: Sequence[Tuple[int, int]], path: Path,
                      title: str = '') -> Path:
    """Both channels against time, blocks coloured by kind, blackouts shaded, and the
    power regime of the pointed target as a strip underneath."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    day = 86400.0
    horizon_days = scenario.horizon / day
    fig, (ax, strip) = plt.subplots(2, 1, figsize=(16, 3.8), sharex=True,
                                    gridspec_kw={'height_ratios': [3, 1]})
    rows = {'NFI': 1.0, 'WFI': 0.0}
    for w in scenario.blackouts.windows:
        for a in (ax, strip):
            a.axvspan(w.start / day, w.end / day, color='#bbbbbb', alpha=0.6, lw=0)
    regime_of_time = np.ones(scenario.horizon // scenario.step, dtype=np.int8)
    for b, start in placements:
        block = scenario.blocks[b]
        colour = KIND_COLOURS.get(block.kind, 'k')
        for channel, y in rows.items():
            images = block.images_on(channel)
            if not images:
                continue
            s = start + images[0].offset
            e = start + max(i.offset + i.duration for i in images)
            ax.broken_barh([(s / day, (e - s) / day)], (y - 0.4, 0.8), color=colour, lw=0)
        row = scenario.regimes.index[block.target]
        a = (start + block.first_image_offset) // scenario.step
        e = (start + block.duration) // scenario.step
        regime_of_time[a:e] = scenario.regimes.regime[row, a:e]
    ax.set_yticks(list(rows.values()), list(rows))
    ax.set_xlim(0, horizon_days)
    ax.set_title(title or f'{scenario.name}: {len(placements)} activity blocks')
    ax.legend(handles=[Patch(color=c, label=k.replace('_', ' ')) for k, c in KIND_COLOURS.items()]
              + [Patch(color='#bbbbbb', label='blackout')], loc='upper right', ncol=5,
              fontsize=8, framealpha=0.9)
    cmap = matplotlib.colors.ListedColormap(REGIME_COLOURS)
    strip.imshow(regime_of_time[None, :], aspect='auto', cmap=cmap, vmin=-0.5, vmax=3.5,
                 extent=(0, horizon_days, 0, 1), interpolation='nearest')
    strip.set_yticks([0.5], ['power\nregime'])
    strip.set_xlabel(f'days from {scenario.t0:%Y-%m-%d %H:%M} UTC')
    strip.legend(handles=[Patch(color=c, label=l) for c, l in zip(
        REGIME_COLOURS[1:], ('regime 1', 'regime 2', 'regime 3'))], loc='upper right', ncol=3,
        fontsize=8, framealpha=0.9)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
