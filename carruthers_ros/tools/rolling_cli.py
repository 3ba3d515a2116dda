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
"""``plan --rolling``: consecutive months, each planned from the state the last one left.

    plan --rolling --start 2025-11-10 --months 12 [--method a_optimal ...] [--seeds 40]

Each month is planned a day past its end (config mission.lookahead_days) and executed up to
its end; the next month starts from the state that leaves. Per method and month it writes the
month's schedule and timeline picture; then one table
(stars visible and observed, the mission's J so far, time on stars, feasible in both
readings), the stitched timeline's verdict (every executed block from the chain's start,
validated as one schedule), a summary picture, and with ``--seeds`` the mission's J per
month paired over held-out noise seeds against the baseline. Exit 0 when every month of
every method and each stitched timeline is feasible, 1 otherwise, 2 on bad input.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from datetime import timedelta
from pathlib import Path
from typing import Dict, List, Sequence

import numpy as np

from carruthers_ros.audit.plots import schedule_timeline
from carruthers_ros.model.blackouts import parse_utc
from carruthers_ros.model.mission import MissionStateError, load_dates
from carruthers_ros.model.scenario import ScenarioError, load_config
from carruthers_ros.planners.heuristics import METHOD_NAMES, RULES
from carruthers_ros.planners.rolling import (CPSAT, RollingChain, mission_j, rolling_chain,
                                             stitched_timeline)
from carruthers_ros.tools.plan_cli import schedule_json

HELD_OUT_SEEDS = 5000       # first noise seed of the paired comparison: no planner selects on it


def month_rows(chain: RollingChain, mission_j_at_end: np.ndarray) -> List[Dict[str, object]]:
    """One row per month; ``mission_j_at_end``: the mission's J at each month's end."""
    rows = []
    for m, j_end in zip(chain.months, mission_j_at_end):
        r = m.result
        rows.append({'method': chain.method, 'month': m.index + 1,
                     'start': m.start.strftime('%Y-%m-%d'), 'end': m.end.strftime('%Y-%m-%d'),
                     'stars_visible': m.stars_visible(), 'stars_observed': m.stars_observed(),
                     'mission_j': float(j_end), 'planned_j': r.cost,
                     'pct_time_on_stars': 100 * m.star_time_fraction(),
                     'readings': list(r.report.passed), 'feasible': r.feasible,
                     'violations': [f'{v.constraint} at {v.time} s: {v.message}'
                                    for v in r.report.violations[:10]],
                     'sci4_done_before': len(m.state_before.sci4_done),
                     'fallback': r.fallback,
                     'wall_s': r.wall_s})
    return rows


def format_rows(rows: Sequence[Dict[str, object]]) -> str:
    lines = ['| method | month | start | stars visible | stars observed | mission J so far | '
             '% time on stars | feasible (both readings) | plan s |',
             '|---|---|---|---|---|---|---|---|---|']
    for r in rows:
        feasible = 'yes' if r['feasible'] else (
            f'NO ({" and ".join(r["readings"])} only)' if r['readings'] else 'NO')
        if r.get('fallback'):
            feasible += f' (fallback: {r["fallback"]})'
        lines.append(f'| {r["method"]} | {r["month"]} | {r["start"]} | {r["stars_visible"]} | '
                     f'{r["stars_observed"]} | {r["mission_j"]:.3f} | '
                     f'{r["pct_time_on_stars"]:.1f} | {feasible} | {r["wall_s"]:.1f} |')
    return '\n'.join(lines)


def paired(a: np.ndarray, b: np.ndarray) -> List[Dict[str, float]]:
    """Per month, mean of a - b over the seeds and its 95 % interval half-width (t)."""
    from scipy import stats
    d = a - b
    n = d.shape[1]
    half = stats.t.ppf(0.975, n - 1) * d.std(axis=1, ddof=1) / np.sqrt(n)
    return [{'month': k + 1, 'mean': float(d[k].mean()), 'half_width': float(half[k]),
             'mean_a': float(a[k].mean()), 'mean_b': float(b[k].mean())}
            for k in range(d.shape[0])]


def summary_picture(chains: Sequence[RollingChain], j: Dict[str, np.ndarray], path: Path,
                    title: str) -> None:
    """Draw the mission's J, stars observed and star time per month, infeasible months crossed."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.4))
    for ch in chains:
        label = METHOD_NAMES.get(ch.method, ch.method)
        x = [m.index + 1 for m in ch.months]
        y = (j[ch.method].mean(axis=1) if ch.method in j
             else mission_j(ch, [0])[:, 0])
        axes[0].plot(x, y, marker='o', label=label)
        axes[1].plot(x, [m.stars_observed() for m in ch.months], marker='o', label=label)
        axes[2].plot(x, [100 * m.star_time_fraction() for m in ch.months], marker='o',
                     label=label)
        bad = [m.index + 1 for m in ch.months if not m.result.feasible]
        if bad:
            axes[0].scatter(bad, [y[k - 1] for k in bad], marker='x', s=80, color='red',
                            zorder=5, label=f'{label}: infeasible month')
    if chains:
        months = chains[0].months
        axes[1].plot([m.index + 1 for m in months], [m.stars_visible() for m in months],
                     color='grey', linestyle='--', label='stars visible')
        for ax in axes:
            ax.set_xticks([m.index + 1 for m in months])
            ax.set_xticklabels([f'{m.start:%b %y}' for m in months], rotation=45, fontsize=8)
    axes[0].set_title("mission's J at the month's end (lower is better)"
                      + (f'\nmean of {next(iter(j.values())).shape[1]} noise seeds' if j else ''))
    axes[1].set_title('stars observed in the month')
    axes[2].set_title('% of the month on star images')
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[1].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog='plan --rolling',
        description='Plan consecutive months, each from the state the one before leaves, '
                    'and validate the stitched timeline.')
    parser.add_argument('--rolling', action='store_true', help=argparse.SUPPRESS)
    parser.add_argument('--start', required=True, help='first month start (UTC, 00:00)')
    parser.add_argument('--months', type=int, default=12)
    parser.add_argument('--method', action='append', choices=RULES + (CPSAT,),
                        help='heuristic or cpsat (repeatable; default: the heuristics)')
    parser.add_argument('--variants', type=int, default=1)
    parser.add_argument('--seed', type=int, default=0, help='selection seed of the planners')
    parser.add_argument('--time-limit', type=float, default=60.0, help='cpsat: per month')
    parser.add_argument('--seeds', type=int, default=0,
                        help='paired mission J over this many held-out noise seeds '
                             f'(from {HELD_OUT_SEEDS}); 0: none')
    parser.add_argument('--config', default=None)
    parser.add_argument('--out', default='out/rolling')
    options = parser.parse_args(argv)
    methods = list(dict.fromkeys(options.method or RULES))
    try:
        if options.months < 1 or options.variants < 1 or options.seeds < 0:
            raise ValueError('--months and --variants must be >= 1, --seeds >= 0')
        if 0 < options.seeds < 2:
            raise ValueError('--seeds needs at least 2 seeds for an interval')
        cfg = load_config(options.config)
        dates = load_dates(cfg)
        start = parse_utc(options.start)
        dates.check_horizon(start, start + timedelta(days=dates.month_days * options.months))
    except (ValueError, OSError, ScenarioError, MissionStateError) as exc:
        print(f'plan: {exc}', file=sys.stderr)
        return 2
    out = Path(options.out)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    chains: List[RollingChain] = []
    rows: List[Dict[str, object]] = []
    stitched: Dict[str, Dict[str, object]] = {}
    for method in methods:
        chain = rolling_chain(start, options.months, method, seed=options.seed,
                              variants=options.variants, time_limit_s=options.time_limit,
                              config=cfg, progress=lambda m: print(m, flush=True)
                              if m.startswith('month') else None)
        chains.append(chain)
        rows += month_rows(chain, mission_j(chain, [options.seed])[:, 0])
        for m in chain.months:
            d = out / method / f'month-{m.index + 1:02d}'
            d.mkdir(parents=True, exist_ok=True)
            (d / 'schedule.json').write_text(json.dumps(schedule_json(m.scenario, m.result),
                                                        indent=1))
            (d / 'report.txt').write_text(m.result.report.summary(limit=200) + '\n')
            (d / 'state_after.json').write_text(json.dumps(m.state_after.to_json(), indent=1))
            marks = ([(m.scenario.plan_start_s, 'history | planned')] if m.scenario.history
                     else []) + [(m.end_s, 'month end | lookahead')]
            schedule_timeline(m.scenario, m.result.placements, d / 'timeline.png',
                              f'{METHOD_NAMES.get(method, method)} month {m.index + 1} '
                              f'({m.start:%Y-%m-%d} to {m.end:%Y-%m-%d}): mission J '
                              f'{rows[-len(chain.months) + m.index]["mission_j"]:.3f} at its '
                              f'end, {"feasible" if m.result.feasible else "INFEASIBLE"} in '
                              'both readings', marks=marks)
        t = time.perf_counter()
        timeline = stitched_timeline(chain)
        report = timeline.validate()
        boundary = timeline.boundary_violations(report)
        stitched[method] = {'ok': report.ok, 'readings': list(report.passed),
                            'violations': len(report.violations),
                            'boundary_violations': boundary,
                            'images': len(timeline.schedule.images),
                            'validate_s': time.perf_counter() - t}
        (out / method / 'stitched_report.txt').write_text(report.summary(limit=200) + '\n')
        print(f'{method}: stitched {options.months}-month timeline '
              f'{"passes" if report.ok else "FAILS"} the validator in both readings: '
              f'{len(report.violations)} violation(s), {len(boundary)} within a day of a '
              f'month boundary', flush=True)
    table = format_rows(rows)
    lines = [f'# Rolling chain from {start:%Y-%m-%d}, {options.months} months', '', table, '',
             '## Stitched timelines', '']
    for method, s in stitched.items():
        lines.append(f'- {METHOD_NAMES.get(method, method)}: '
                     f'{"passes" if s["ok"] else "FAILS"} in both readings, '
                     f'{s["violations"]} violation(s), {len(s["boundary_violations"])} at a '
                     f'boundary, {s["images"]} images, validated in {s["validate_s"]:.1f} s')
    j: Dict[str, np.ndarray] = {}
    comparison = []
    if options.seeds:
        seeds = list(range(HELD_OUT_SEEDS, HELD_OUT_SEEDS + options.seeds))
        for ch in chains:
            j[ch.method] = mission_j(ch, seeds)
        if 'baseline' in j:
            lines += ['', f'## Mission J per month, paired over {options.seeds} held-out noise '
                      f'seeds ({seeds[0]}-{seeds[-1]}), against the baseline', '',
                      '| method | month | mean J | baseline mean J | difference | 95 % interval |',
                      '|---|---|---|---|---|---|']
            for method, a in j.items():
                if method == 'baseline':
                    continue
                for p in paired(a, j['baseline']):
                    comparison.append(dict(p, method=method))
                    lines.append(f'| {METHOD_NAMES.get(method, method)} | {p["month"]} | '
                                 f'{p["mean_a"]:.3f} | {p["mean_b"]:.3f} | {p["mean"]:+.3f} | '
                                 f'±{p["half_width"]:.3f} |')
    invalid = [METHOD_NAMES.get(m, m) for m, s in stitched.items() if not s['ok']]
    verdict = ('every stitched timeline valid in both readings' if not invalid else
               'stitched timeline INVALID: ' + ', '.join(invalid))
    summary_picture(chains, j, out / 'summary.png',
                    f'Rolling chain from {start:%Y-%m-%d}, {options.months} months: {verdict}')
    lines += ['', '![summary](summary.png)', '',
              f'Command: `plan --rolling --start {options.start} --months {options.months} '
              + ' '.join(f'--method {m}' for m in methods)
              + (f' --seeds {options.seeds}' if options.seeds else '') + '`']
    (out / 'rolling.md').write_text('\n'.join(lines) + '\n')
    (out / 'rolling.json').write_text(json.dumps(
        {'rows': rows, 'stitched': stitched, 'paired_vs_baseline': comparison}, indent=1))
    print(table)
    print(f'{time.perf_counter() - started:.1f} s; written to {out}/')
    ok = all(ch.feasible for ch in chains) and all(s['ok'] for s in stitched.values())
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())

__all__ = ['format_rows', 'main', 'month_rows', 'paired']
