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
"""Pictures a planner would rather look at than read.

The schedule timeline, and the old and new plan overlaid on one time axis.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

KIND_COLOURS = {'star': '#1f77b4', 'earth': '#2ca02c', 'calibration_target': '#d62728',
                'calibration_sequence': '#9467bd'}
REGIME_COLOURS = ['#444444', '#2ca02c', '#ffbf00', '#ff6a00']   # forbidden, 1, 2, 3


def schedule_timeline(scenario, placements: Sequence[Tuple[int, int]], path: Path,
                      title: str = '', marks: Sequence[Tuple[int, str]] = ()) -> Path:
    """Both channels against time, blocks coloured by kind, blackouts shaded.

    And the power regime of the pointed target as a strip underneath. ``marks``: (seconds
    from t0, label) drawn as dashed lines (where the replayed history ends, a month's end).
    """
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
    for t, label in marks:
        for a in (ax, strip):
            a.axvline(t / day, color='black', linestyle='--', lw=1.2)
        ax.annotate(label, (t / day, 0.5), xytext=(3, 0), textcoords='offset points',
                    fontsize=8, va='center', backgroundcolor='white')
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


# ------------------------------------------------------------------ old and new plan, overlaid

@dataclass
class PlotBlock:
    """One activity block as drawn.

    Its kind, its images per channel (start, end: epoch s) and what the new plan did to it
    ('kept', 'moved', 'added', 'removed').
    """

    block_id: str
    kind: str
    images: Dict[str, List[Tuple[float, float]]]
    change: str = 'kept'


@dataclass
class PlotWindow:
    """One blackout window as drawn (epoch s) and how it changed.

    'same', 'added', 'removed', 'moved_from' (its old place) or 'moved_to' (its new place).
    """

    window_id: str
    reason: str
    start: float
    end: float
    change: str = 'same'


@dataclass
class PlotMove:
    """A changed block, for the change strip: its old and new start (None: not in that plan)."""

    block_id: str
    old_start: Optional[float]
    new_start: Optional[float]
    near_term: bool = False


CHANGE_COLOURS = {'added': '#2ca02c', 'removed': '#d62728', 'moved': '#ff7f0e'}


def plan_overlay(horizon: Tuple[float, float], old: Sequence[PlotBlock],
                 new: Sequence[PlotBlock], windows: Sequence[PlotWindow],
                 moves: Sequence[PlotMove], path: Path, title: str = '',
                 near_term: Optional[Tuple[float, float]] = None,
                 labels: Tuple[str, str] = ('approved plan in force', 'new plan')) -> Path:
    """Draw the old and the new plan on one time axis.

    Per channel the old plan as grey bars behind the new plan's coloured ones (a kept block shows
    colour on grey, a moved or removed one leaves grey alone, an added one is colour alone); a
    change strip above with every added, removed and moved block (a moved one as an arrow from its
    old to its new start); blackouts shaded, the changed ones marked (the new place hatched in
    orange, the old place outlined in red); the near term shaded blue.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    day = 86400.0
    t0, t1 = horizon

    def x(t: float) -> float:
        return (t - t0) / day

    fig, (strip, ax) = plt.subplots(2, 1, figsize=(16, 5.2), sharex=True,
                                    gridspec_kw={'height_ratios': [1.3, 3]})
    rows = {'NFI': 1.0, 'WFI': 0.0}
    if near_term is not None:
        for a in (strip, ax):
            a.axvspan(x(near_term[0]), x(near_term[1]), color='#cfe3ff', alpha=0.7, lw=0,
                      zorder=0)
    for w in windows:
        for a in (strip, ax):
            if w.change == 'same':
                a.axvspan(x(w.start), x(w.end), color='#bbbbbb', alpha=0.6, lw=0, zorder=1)
            elif w.change in ('added', 'moved_to'):
                a.axvspan(x(w.start), x(w.end), facecolor='#ffd8a8', edgecolor='#e8590c',
                          hatch='//', lw=1.2, zorder=1)
            else:   # removed, moved_from: where the window was
                a.axvspan(x(w.start), x(w.end), facecolor='none', edgecolor='#d62728',
                          ls='--', lw=1.2, zorder=1)
        # One label per changed window, at its new place (a moved window's old place is the
        # red outline, which the legend names).
        if w.change in ('added', 'moved_to', 'removed'):
            was = next((o for o in windows if o.window_id == w.window_id
                        and o.change == 'moved_from'), None)
            text = {'added': f'{w.window_id} added', 'removed': f'{w.window_id} removed',
                    'moved_to': f'{w.window_id} moved here'
                    + (f' ({(w.start - was.start) / day:+.1f} d)' if was else '')}[w.change]
            strip.text(x(w.start), 1.02, text, fontsize=7, va='bottom', ha='left',
                       color='#b00020', transform=strip.get_xaxis_transform())
    for plan, height, zorder, grey in ((old, 0.84, 2, True), (new, 0.5, 3, False)):
        for blk in plan:
            colour = '#9e9e9e' if grey else KIND_COLOURS.get(blk.kind, 'k')
            for channel, spans in blk.images.items():
                if channel not in rows or not spans:
                    continue
                s = min(a for a, _ in spans)
                e = max(b for _, b in spans)
                y = rows[channel]
                ax.broken_barh([(x(s), max((e - s) / day, 0.004))], (y - height / 2, height),
                               color=colour, lw=0, zorder=zorder)
    ax.set_yticks(list(rows.values()), list(rows))
    ax.set_ylim(-0.6, 1.6)
    ax.set_xlim(0, x(t1))
    ax.set_xlabel(f'days from {_utc(t0)} UTC')
    # The change strip's marks first, then the plans' and the blackouts' colours.
    handles = [Line2D([], [], color=CHANGE_COLOURS['moved'], marker='>',
                      label='moved: old -> new'),
               Line2D([], [], color=CHANGE_COLOURS['added'], marker='^', ls='', label='added'),
               Line2D([], [], color=CHANGE_COLOURS['removed'], marker='v', ls='',
                      label='removed')]
    if near_term is not None:
        handles.append(Patch(color='#cfe3ff', label=f'near term (until {_utc(near_term[1])})'))
    ax.legend(handles=handles + [Patch(color='#9e9e9e', label=labels[0])]
              + [Patch(color=c, label=f'{labels[1]}: {k.replace("_", " ")}')
                 for k, c in KIND_COLOURS.items()]
              + [Patch(color='#bbbbbb', label='blackout'),
                 Patch(facecolor='#ffd8a8', edgecolor='#e8590c', hatch='//',
                       label='blackout added / moved here'),
                 Patch(facecolor='none', edgecolor='#d62728', ls='--',
                       label='blackout removed / moved from')],
              loc='upper center', bbox_to_anchor=(0.5, -0.28), ncol=6, fontsize=8,
              framealpha=0.9)
    # The change strip: one row per kind of change.
    ys = {'moved': 2.0, 'added': 1.0, 'removed': 0.0}
    counts = {'moved': 0, 'added': 0, 'removed': 0}
    for m in moves:
        if m.old_start is not None and m.new_start is not None:
            kind = 'moved'
            strip.annotate('', xy=(x(m.new_start), ys[kind]), xytext=(x(m.old_start), ys[kind]),
                           arrowprops={'arrowstyle': '->', 'color': CHANGE_COLOURS[kind],
                                       'lw': 1.4 if m.near_term else 0.8})
            strip.plot([x(m.old_start)], [ys[kind]], '|', color=CHANGE_COLOURS[kind], ms=8)
        elif m.new_start is not None:
            kind = 'added'
            strip.plot([x(m.new_start)], [ys[kind]], '^', color=CHANGE_COLOURS[kind],
                       ms=7 if m.near_term else 5)
        else:
            kind = 'removed'
            strip.plot([x(m.old_start)], [ys[kind]], 'v', color=CHANGE_COLOURS[kind],
                       ms=7 if m.near_term else 5)
        counts[kind] += 1
        if m.near_term and sum(1 for n in moves if n.near_term) <= 12:
            # The near term is what the next uplink carries: name each change there.
            at = m.new_start if m.new_start is not None else m.old_start
            strip.text(x(at), ys[kind] + 0.25, m.block_id, fontsize=7, ha='center',
                       va='bottom', color=CHANGE_COLOURS[kind])
    strip.set_yticks(list(ys.values()), [f'{k} ({counts[k]})' for k in ys])
    strip.set_ylim(-0.6, 2.6)
    strip.set_title(title or 'old and new plan', pad=14)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _utc(t: float) -> str:
    from datetime import datetime, timezone
    return datetime.fromtimestamp(t, timezone.utc).strftime('%Y-%m-%d %H:%M')
