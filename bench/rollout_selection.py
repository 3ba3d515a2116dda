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
r"""How much the Monte Carlo choice among a policy's rollouts is worth (issue #17).

    .venv/bin/python bench/rollout_selection.py --model runs/.../model.zip --label NAME \
        [--horizon one_month] [--episodes 50] [--select 100-139] [--star-cap 61.1]

`bench/star_tradeoff.py drl` keeps, of 50 rollouts, the feasible one with the lowest mean J
on the selection seeds 100-109. This probe scores every rollout on the selection seeds and on
the reporting seeds (1-40) and asks what the choice is worth: the held-out J of the choice made
on the first 10, 20 or all selection seeds, from the first 10, 25 or all rollouts, under a cap
on star time (the choice may look at the schedule, never at the reporting seeds), and the
best rollout by the reporting seeds themselves. That last one is no valid choice (it reads the
seeds it is scored on); it is the headroom a better selector could at most reach.
Output: runs/bench/selection/<label>[_<horizon>].json.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time
from typing import Dict, List, Sequence

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.common import short_commit  # noqa: E402
from bench.paired_j import interval, parse_seeds  # noqa: E402

OUT = ROOT / 'runs' / 'bench' / 'selection'


def score_rollouts(horizon: str, model: str, episodes: int, rollout_seed: int,
                   select: Sequence[int], report: Sequence[int], env_over: Dict) -> Dict:
    """Roll the policy out and return every feasible episode's J per seed and star time."""
    from carruthers_ros.drl.env import shared_problem
    from carruthers_ros.drl.rollout import rollout
    from carruthers_ros.drl.training import ProblemSpec
    from carruthers_ros.model.cost import ScienceCost
    from carruthers_ros.model.schedule import schedule_of
    from carruthers_ros.planners.star_budget import star_seconds
    sc, _ = shared_problem(horizon)
    res = rollout(ProblemSpec(horizon), model, episodes=episodes, workers=1, seed=rollout_seed,
                  env_overrides=env_over, progress=False)
    costs_sel = [ScienceCost(sc.instrument, sc.stars, seed=s) for s in select]
    costs_rep = [ScienceCost(sc.instrument, sc.stars, seed=s) for s in report]
    rows = []
    for e in res.episodes:
        if not e.feasible:
            continue
        images = schedule_of(sc, e.placements).images
        star_s = sum(star_seconds(sc.blocks[b]) for b, _ in e.placements)
        rows.append({'episode': e.episode,
                     'pct_time_on_stars': 100.0 * star_s / sc.horizon,
                     'J_select': [c.J(c.observations_from_images(images)) for c in costs_sel],
                     'J_report': [c.J(c.observations_from_images(images)) for c in costs_rep]})
        print(f'episode {e.episode}: {rows[-1]["pct_time_on_stars"]:.1f} % on stars, '
              f'J {np.mean(rows[-1]["J_report"]):.4f} held out', flush=True)
    return {'episodes': len(res.episodes), 'feasible': rows}


def choices(rows: List[Dict], star_cap: float) -> List[Dict]:
    """Return the held-out J of each way of choosing, paired against today's choice."""
    sel = np.array([r['J_select'] for r in rows])
    rep = np.array([r['J_report'] for r in rows])
    pct = np.array([r['pct_time_on_stars'] for r in rows])
    episode = np.array([r['episode'] for r in rows])

    def pick(n_select: int, n_episodes, cap=None, by_report=False) -> int:
        ok = episode < n_episodes
        if cap is not None:
            ok &= pct <= cap
        if not ok.any():
            return -1
        score = rep.mean(axis=1) if by_report else sel[:, :n_select].mean(axis=1)
        return int(np.argmin(np.where(ok, score, np.inf)))

    n_ep = int(episode.max()) + 1
    today = pick(10, 50)
    ways = [('today: first 10 selection seeds, first 50 rollouts', pick(10, 50))]
    ways += [(f'{n} selection seeds, first {k} rollouts', pick(n, k))
             for n in (10, 20, sel.shape[1]) for k in (10, 25, n_ep) if (n, k) != (10, 50)]
    if star_cap:
        ways += [(f'{n} selection seeds, star time <= {star_cap:.1f} %', pick(n, n_ep, star_cap))
                 for n in (10, sel.shape[1])]
    ways += [('headroom: best by the reporting seeds (not a valid choice)',
              pick(0, n_ep, by_report=True))]
    out = []
    for name, k in ways:
        if k < 0:
            out.append({'way': name, 'episode': None})
            continue
        d = rep[k] - rep[today]
        out.append({'way': name, 'episode': int(episode[k]), 'J': float(rep[k].mean()),
                    'pct_time_on_stars': float(pct[k]), 'vs_today': float(d.mean()),
                    'vs_today_ci': float(interval(d))})
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--model', required=True)
    parser.add_argument('--label', required=True)
    parser.add_argument('--horizon', default='one_month')
    parser.add_argument('--episodes', type=int, default=50)
    parser.add_argument('--rollout-seed', type=int, default=1000)
    parser.add_argument('--select', default='100-139')
    parser.add_argument('--seeds', default='1-40', help='reporting noise seeds')
    parser.add_argument('--star-cap', type=float, default=0.0,
                        help='also choose among rollouts at most this %% of time on stars')
    opt = parser.parse_args(argv)
    select, report = parse_seeds(opt.select), parse_seeds(opt.seeds)
    if set(select) & set(report):
        parser.error('selection and reporting seeds overlap')
    model = pathlib.Path(opt.model)
    metas = [d / 'training.json' for d in (model.parent, model.parent.parent)]
    meta = next((json.loads(p.read_text()) for p in metas if p.exists()), None)
    if meta is None:
        parser.error(f'no training.json beside {model} or above it')
    started = time.perf_counter()
    scored = score_rollouts(opt.horizon, str(model), opt.episodes, opt.rollout_seed, select,
                            report, dict(meta.get('env_overrides') or {}))
    if not scored['feasible']:
        print(f'{opt.label}: no feasible rollout of {scored["episodes"]}', file=sys.stderr)
        return 1
    result = {'label': opt.label, 'horizon': opt.horizon, 'model': str(model),
              'select_seeds': select, 'seeds': report, 'rollout_seed': opt.rollout_seed,
              'commit': short_commit(), 'wall_s': time.perf_counter() - started,
              'command': 'bench/rollout_selection.py ' + ' '.join(sys.argv[1:]), **scored,
              'choices': choices(scored['feasible'], opt.star_cap)}
    sel = np.array([np.mean(r['J_select']) for r in scored['feasible']])
    rep = np.array([np.mean(r['J_report']) for r in scored['feasible']])
    result['corr_select_report'] = float(np.corrcoef(sel, rep)[0, 1]) if len(sel) > 2 else None
    OUT.mkdir(parents=True, exist_ok=True)
    name = opt.label if opt.horizon == 'one_month' else f'{opt.label}_{opt.horizon}'
    (OUT / f'{name}.json').write_text(json.dumps(result, indent=1))
    print(f'{len(rep)} feasible of {scored["episodes"]}; held-out J {rep.min():.4f}..'
          f'{rep.max():.4f} (sd {rep.std():.4f}); corr(selection, held out) '
          f'{result["corr_select_report"]:.2f}')
    for c in result['choices']:
        if c['episode'] is None:
            print(f'  {c["way"]}: no rollout')
            continue
        print(f'  {c["way"]}: J {c["J"]:.4f} at {c["pct_time_on_stars"]:.1f} % '
              f'({c["vs_today"]:+.4f} ± {c["vs_today_ci"]:.4f} vs today)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
