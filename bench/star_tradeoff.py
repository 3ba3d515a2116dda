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
r"""Held-out J against time on stars, one curve per planner (issue #17).

    .venv/bin/python bench/star_tradeoff.py heuristics --budgets 1,0.9,0.8,0.7,0.6,0.5,0.4
    .venv/bin/python bench/star_tradeoff.py cpsat --budgets 1,0.8,0.6 --cpsat-s 60
    .venv/bin/python bench/star_tradeoff.py drl --model runs/exp17/NAME/model.zip --label NAME
    .venv/bin/python bench/star_tradeoff.py floor
    .venv/bin/python bench/star_tradeoff.py render     # bench/star_tradeoff.md and .png
    .venv/bin/python bench/star_tradeoff.py pair KEY_A KEY_B [KEY_C KEY_D ...]
    .venv/bin/python bench/star_tradeoff.py regimes KEY [KEY ...]   # star blocks by regime

Each point is one schedule, written as runs/bench/tradeoff/<key>.json with its placements,
its J on every reporting noise seed (default 1-40: no planner selects on them), its star
count, its % time on stars (each star block from its first image to its last image end, as
bench/paired_j.py and the results table count it) and whether it passes both validator
readings (``validate_readings(...).ok``).

* ``heuristics``: each rule with each star budget (config/planners.yaml's ``star_budget``,
  its fraction swept, pacing ``linear`` and ``none``); the best of ``--variants`` variants on
  seed 0 (default 1: the unperturbed placement, which a 2-core machine shared with a
  training run can afford for every budget).
* ``cpsat``: the CP-SAT planner with ``CpsatConfig.star_budget``, one solve per budget.
* ``drl``: a rollout of ``--episodes`` episodes of a policy; the episode with the lowest mean
  J over the selection seeds (default 100-109) among the feasible ones is the DRL's schedule
  (selection seeds, training seed 0 and reporting seeds are disjoint).
* ``floor``: every candidate star at 10x its SCI-2 time (no schedule; the line under all).

``render`` reads every point and writes the table (mean held-out J, paired difference to
A-optimal without a budget with its 95 % interval, % time on stars) and the picture.
``pair`` prints the paired difference A - B (95 % interval) of two written points, by their
keys (the JSON file names without ``.json``), for each pair given.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
import textwrap
import time
from typing import Dict, List, Sequence

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.common import short_commit  # noqa: E402
from bench.paired_j import interval, parse_seeds  # noqa: E402

OUT = ROOT / 'runs' / 'bench' / 'tradeoff'
REFERENCE = 'a_optimal_b1.00_none'
KEY_WIDTH = 68               # characters a line of the picture's DRL key holds (right margin)
TOP_J = 11.90                # the picture's top: the few points above it sit on its edge
DRL_ABLATION = 'drl_shipped_jprime_1.5M'         # the paper's J' reward, policies/one_month


def horizon_key(key: str, horizon: str) -> str:
    """Return a point's file name: the one-month keys as they were, other horizons suffixed."""
    return key if horizon == 'one_month' else f'{key}_{horizon}'


class Scorer:
    """J on the reporting seeds, star time and feasibility of placements."""

    def __init__(self, horizon: str, seeds: Sequence[int]):
        from carruthers_ros.drl.env import shared_problem
        from carruthers_ros.model.cost import ScienceCost
        self.horizon = horizon
        self.scenario, self.tables = shared_problem(horizon)
        self.seeds = list(seeds)
        self.costs = [ScienceCost(self.scenario.instrument, self.scenario.stars, seed=s)
                      for s in self.seeds]

    def done(self, key: str) -> bool:
        """Whether the point ``key`` of this horizon is written already."""
        return (OUT / f'{horizon_key(key, self.horizon)}.json').exists()

    def point(self, key: str, planner: str, label: str, placements, extra: Dict) -> Dict:
        from carruthers_ros.model.schedule import schedule_of
        from carruthers_ros.model.validator import validate_readings
        from carruthers_ros.planners.star_budget import star_seconds
        key = horizon_key(key, self.horizon)
        sc = self.scenario
        placements = [(int(b), int(s)) for b, s in placements]
        schedule = schedule_of(sc, placements)
        report = validate_readings(schedule, sc.rules)
        stars = {sc.blocks[b].target for b, _ in placements if sc.blocks[b].kind == 'star'}
        star_s = sum(star_seconds(sc.blocks[b]) for b, _ in placements)
        J = [c.J(c.observations_from_images(schedule.images)) for c in self.costs]
        row = {'key': key, 'planner': planner, 'label': label, 'horizon': self.horizon,
               'seeds': self.seeds, 'J': J, 'J_mean': float(np.mean(J)),
               'stars': len(stars), 'star_blocks': sum(sc.blocks[b].kind == 'star'
                                                       for b, _ in placements),
               'pct_time_on_stars': 100.0 * star_s / sc.horizon, 'feasible': report.ok,
               'passes': list(report.passed), 'violations': list(report.constraints),
               'placements': placements, 'commit': short_commit(),
               'command': 'bench/star_tradeoff.py ' + ' '.join(sys.argv[1:])}
        row.update(extra)
        OUT.mkdir(parents=True, exist_ok=True)
        (OUT / f'{key}.json').write_text(json.dumps(row, indent=1))
        print(f'{key}: J {row["J_mean"]:.3f} held out, {row["pct_time_on_stars"]:.1f} % on '
              f'stars, {row["stars"]} stars, feasible {row["feasible"]}', flush=True)
        return row


def do_heuristics(opt, scorer: Scorer) -> None:
    from carruthers_ros.drl.env import shared_cost
    from carruthers_ros.planners.heuristics import HeuristicPlanner
    from carruthers_ros.planners.star_budget import StarBudget
    from carruthers_ros.model.cost import ScienceCost
    cost0 = shared_cost(scorer.scenario, 0)
    base = StarBudget.from_config()
    sc = scorer.scenario
    select = ([ScienceCost(sc.instrument, sc.stars, seed=s) for s in parse_seeds(opt.select)]
              if opt.variants > 1 else [])
    for rule in opt.rules.split(','):
        for pacing in opt.pacing.split(','):
            for f in [float(x) for x in opt.budgets.split(',')]:
                if f >= 1.0 and pacing != 'none':
                    continue                    # budget 1 is no budget: one point
                for visits in [int(v) for v in opt.visits.split(',')]:
                    key = (f'{rule}_b{f:.2f}_{pacing}' + ('' if opt.rank == 'gain' else
                                                          f'_{opt.rank}')
                           + (f'_v{visits}' if visits else '')
                           + ('_save_regimes' if opt.save_regimes else '')
                           + ('_new_first' if opt.new_first else '')
                           + ('_ration3' if opt.ration_regime3 else '')
                           + (f'_var{opt.variants}' if opt.variants > 1 else ''))
                    if opt.skip_done and scorer.done(key):
                        continue
                    budget = StarBudget(f, pacing, base.slack, opt.rank, visits,
                                        opt.save_regimes, opt.new_first, opt.ration_regime3,
                                        base.ration_slack_min)
                    started = time.perf_counter()
                    planner = HeuristicPlanner(scorer.scenario, rule, cost=cost0,
                                               tables=scorer.tables, star_budget=budget)
                    r, chosen_on = choose_variant(planner, opt.variants, select), {}
                    if opt.variants > 1:
                        chosen_on = {'select_seeds': parse_seeds(opt.select),
                                     'chosen_variant': r.variant}
                    scorer.point(key, rule, f'{rule} budget {f:.2f} ({pacing}'
                                 + ('' if opt.rank == 'gain' else f', {opt.rank}')
                                 + (f', at most {visits} per star' if visits else '')
                                 + (', saving regime budgets' if opt.save_regimes else '')
                                 + (', new stars first' if opt.new_first else '')
                                 + (', Regime 3 rationed' if opt.ration_regime3 else '')
                                 + (f', best of {opt.variants} variants on seeds {opt.select}'
                                    if opt.variants > 1 else '')
                                 + ')', r.placements,
                                 {'budget': f, 'pacing': pacing, 'slack': budget.slack,
                                  'rank': opt.rank, 'visits': visits,
                                  'save_regimes': opt.save_regimes, 'new_first': opt.new_first,
                                  'ration_regime3': opt.ration_regime3,
                                  'variants': opt.variants,
                                  'J_seed0': r.cost, 'plan_s': time.perf_counter() - started,
                                  **chosen_on})


def choose_variant(planner, variants: int, select: Sequence):
    """Return the planner's variant with the lowest mean J on the selection seeds.

    As the DRL's rollouts are chosen (`do_drl`): the seeds are disjoint from the reporting
    ones, so neither planner's choice reads the seeds it is scored on. A feasible variant
    beats an infeasible one. One variant: the planner's own plan.
    """
    from carruthers_ros.model.schedule import schedule_of
    if variants <= 1:
        return planner.plan(1)
    best, best_j = None, float('inf')
    for v in range(variants):
        r = planner.plan_variant(v)
        images = schedule_of(planner.scenario, r.placements).images
        j = float(np.mean([c.J(c.observations_from_images(images)) for c in select]))
        if best is None or (r.feasible, -j) > (best.feasible, -best_j):
            best, best_j = r, j
    return best


def do_cpsat(opt, scorer: Scorer) -> None:
    from carruthers_ros.drl.env import shared_cost
    from carruthers_ros.planners.cpsat import CpsatConfig, plan_cpsat
    cost0 = shared_cost(scorer.scenario, 0)
    for f in [float(x) for x in opt.budgets.split(',')]:
        for visits in [int(v) for v in opt.visits.split(',')]:
            # The time limit is in the key (past the 60 s of the first points), so a longer
            # or quieter solve is a point of its own, not an overwrite of the last one.
            key = (f'cpsat_b{f:.2f}' + (f'_t{opt.cpsat_s:.0f}' if opt.cpsat_s != 60 else '')
                   + (f'_w{opt.workers}' if opt.workers != 1 else '')
                   + (f'_v{visits}' if visits else ''))
            if opt.skip_done and scorer.done(key):
                continue
            r = plan_cpsat(scorer.scenario, cost0, time_limit_s=opt.cpsat_s,
                           workers=opt.workers, tables=scorer.tables,
                           config=CpsatConfig(star_budget=f, star_visits=visits))
            scorer.point(key, 'cpsat', f'CP-SAT budget {f:.2f} ({opt.cpsat_s:.0f} s'
                         + (f', at most {visits} per star' if visits else '') + ')',
                         r.placements, {'budget': f, 'visits': visits, 'status': r.status,
                                        'J_seed0': r.cost, 'plan_s': r.wall_s})


def do_drl(opt, scorer: Scorer) -> None:
    from carruthers_ros.drl.env import env_config
    from carruthers_ros.drl.rollout import rollout
    from carruthers_ros.drl.training import ProblemSpec
    from carruthers_ros.model.cost import ScienceCost
    from carruthers_ros.model.schedule import schedule_of
    model = pathlib.Path(opt.model)
    # training.json beside the model, or one folder up for a checkpoint.
    metas = [d / 'training.json' for d in (model.parent, model.parent.parent)]
    meta = next((json.loads(p.read_text()) for p in metas if p.exists()), {})
    env_over = dict(meta.get('env_overrides') or {})
    if opt.env_config:
        # A checkpoint of a run still training has no training.json yet: its lever file.
        import yaml
        from carruthers_ros.drl.env import deep_merge
        env_over = deep_merge(env_over, yaml.safe_load(pathlib.Path(opt.env_config)
                                                       .read_text()) or {})
    elif not meta:
        print(f'drl {opt.label}: no training.json beside {model} or above it, and no '
              '--env-config: the rollout uses the default env', file=sys.stderr)
    started = time.perf_counter()
    res = rollout(ProblemSpec(scorer.horizon), str(model), episodes=opt.episodes,
                  workers=opt.workers, seed=opt.rollout_seed, deterministic=opt.deterministic,
                  env_overrides=env_over, progress=False, gain_prior=opt.gain_prior)
    rollout_s = time.perf_counter() - started
    sc = scorer.scenario
    select = [ScienceCost(sc.instrument, sc.stars, seed=s) for s in parse_seeds(opt.select)]
    sel_j = []
    for e in res.episodes:
        images = schedule_of(sc, e.placements).images
        sel_j.append(float(np.mean([c.J(c.observations_from_images(images)) for c in select]))
                     if e.feasible else float('inf'))
    if not any(e.feasible for e in res.episodes):
        print(f'drl {opt.label}: no feasible episode of {len(res.episodes)}', file=sys.stderr)
        return
    if opt.star_cap:
        # The choice may read the schedule itself: the rollouts over the cap are not chosen.
        from carruthers_ros.planners.star_budget import star_seconds
        pct = [100.0 * sum(star_seconds(sc.blocks[b]) for b, _ in e.placements) / sc.horizon
               for e in res.episodes]
        sel_j = [j if p <= opt.star_cap else float('inf') for j, p in zip(sel_j, pct)]
        if not np.isfinite(sel_j).any():
            print(f'drl {opt.label}: no feasible episode at most {opt.star_cap} % on stars',
                  file=sys.stderr)
            return
    k = int(np.argmin(sel_j))
    chosen = res.episodes[k]
    trained = meta.get('result') or {}
    scorer.point(f'drl_{opt.label}', 'drl', f'DRL {opt.label}', chosen.placements, {
        'model': str(model), 'episodes': len(res.episodes), 'deterministic': opt.deterministic,
        'gain_prior': opt.gain_prior,
        # The mask's reading of the held pointing (config/training.yaml env unless the
        # levers say): points before session 15 had the mission reading's 600 s only.
        'hold_to_next_event': env_config(env_over).hold_to_next_event,
        'infeasible_by': sorted({c for e in res.episodes for c in e.constraints}),
        'feasible_episodes': sum(e.feasible for e in res.episodes),
        'select_seeds': parse_seeds(opt.select), 'select_J': sel_j[k],
        'star_cap_pct': opt.star_cap or None,
        'select_J_all': [j if np.isfinite(j) else None for j in sel_j],
        'chosen_episode': chosen.episode, 'J_seed0': chosen.cost,
        'rollout_s': rollout_s, 'training_timesteps': (
            trained.get('timesteps') if model.name == 'model.zip' else model.stem),
        'training_wall_s': trained.get('wall_s') if model.name == 'model.zip' else None,
        'training_steps_per_s': trained.get('steps_per_s'),
        'env_overrides': env_over})


def do_floor(opt, scorer: Scorer) -> None:
    from carruthers_ros.model.stars import required_integration
    sc = scorer.scenario
    req = required_integration(sc.stars, sc.instrument)
    combos = set(scorer.costs[0].combinations)
    obs: Dict = {}
    for (target, ch, flt), s in req.items():
        if (ch, flt) in combos and s > 0:
            obs.setdefault((ch, flt), []).append((target, 10 * int(s)))
    J = [c.J(obs) for c in scorer.costs]
    key = horizon_key('floor', scorer.horizon)
    row = {'key': key, 'planner': 'floor', 'label': 'every candidate star at 10x SCI-2',
           'horizon': scorer.horizon, 'seeds': scorer.seeds, 'J': J,
           'J_mean': float(np.mean(J)), 'stars': len({t for t, _, _ in req}),
           'commit': short_commit(), 'command': 'bench/star_tradeoff.py ' + ' '.join(sys.argv[1:])}
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / f'{key}.json').write_text(json.dumps(row, indent=1))
    print(f'floor: J {row["J_mean"]:.3f} held out ({row["stars"]} stars)')


def load_points(horizon: str) -> List[Dict]:
    rows = [json.loads(p.read_text()) for p in sorted(OUT.glob('*.json'))]
    return [r for r in rows if r.get('horizon') == horizon]


def do_render(opt) -> None:
    rows = load_points(opt.horizon)
    by = {r['key']: r for r in rows}
    ref = by.get(horizon_key(REFERENCE, opt.horizon))
    floor = by.get(horizon_key('floor', opt.horizon))
    pts = [r for r in rows if r['planner'] != 'floor']
    order = {'a_optimal': 0, 'd_optimal': 1, 'baseline': 2, 'cpsat': 3, 'drl': 4}
    pts.sort(key=lambda r: (order.get(r['planner'], 9), r.get('budget', 0) < 1,
                            r.get('pacing', ''), -r.get('budget', 0), r['key']))
    lines = [f'# Held-out J against time on stars ({opt.horizon})', '',
             'Generated by `bench/star_tradeoff.py render` from runs/bench/tradeoff/*.json; '
             'each row\'s own command is in its JSON. J: mean over noise seeds '
             f'{_seeds_text(ref or (pts[0] if pts else {}))} (no planner selects on them); '
             'paired difference to A-optimal without a budget, with its 95 % interval '
             '(Student t). % time on stars: each star block from its first image to its '
             'last image end, as docs/RESULTS.md counts it. Feasible: both validator readings.',
             '']
    if floor:
        lines += [f'Floor (every candidate star at 10x its SCI-2 time, {floor["stars"]} stars): '
                  f'J {floor["J_mean"]:.3f}.', '']
    lines += ['| schedule | budget | pacing | visits | held-out J | J - A-optimal | '
              '95 % interval | % time on stars | # stars | feasible | J seed 0 |',
              '|---|---|---|---|---|---|---|---|---|---|---|']
    for r in pts:
        if ref is not None and r is not ref and r['seeds'] == ref['seeds']:
            d = np.asarray(r['J']) - np.asarray(ref['J'])
            diff, ci = f'{d.mean():+.3f}', f'±{interval(d):.3f}'
        else:
            diff, ci = '-', '-'
        feas = (f'{r["feasible_episodes"]}/{r["episodes"]} episodes; chosen '
                f'{"yes" if r["feasible"] else "NO"}' if r['planner'] == 'drl'
                else ('yes' if r['feasible'] else 'NO ' + ','.join(r['violations'])))
        visits = (r.get('visits') or (r.get('env_overrides') or {}).get('star_visits')
                  or '-')
        if r.get('new_first') or (r.get('env_overrides') or {}).get('new_stars_first'):
            visits = f'{visits}, new first'
        if r.get('ration_regime3') or (r.get('env_overrides') or {}).get('ration_regime3'):
            visits = f'{visits}, Regime 3 rationed'
        if r.get('gain_prior'):
            visits = f'{visits}, star choice x A-drop^{r["gain_prior"]:g} at rollout'
        lines.append(f'| {r["label"]} | {r.get("budget", "-")} | {r.get("pacing", "-")} | '
                     f'{visits} | {r["J_mean"]:.3f} | {diff} | {ci} | '
                     f'{r["pct_time_on_stars"]:.1f} | '
                     f'{r["stars"]} | {feas} | {r.get("J_seed0", float("nan")):.3f} |')
    best = best_other(pts)
    if best is not None:
        x0 = 0.85 * best['pct_time_on_stars']
        lines += ['', f'**Target** (issue #17): held-out J at most the best other planner\'s, '
                  f'{best["J_mean"]:.3f} ({best["label"]}), at most 0.85x its time on stars, '
                  f'{x0:.2f} %. DRL points against it, paired:', '',
                  '| DRL point | J - best other | 95 % interval | % time on stars | meets it |',
                  '|---|---|---|---|---|']
        for r in (r for r in pts if r['planner'] == 'drl'):
            d = np.asarray(r['J']) - np.asarray(best['J'])
            meets = r['J_mean'] <= best['J_mean'] and r['pct_time_on_stars'] <= x0
            lines.append(f'| {r["label"]} | {d.mean():+.3f} | ±{interval(d):.3f} | '
                         f'{r["pct_time_on_stars"]:.1f} | {"yes" if meets else "no"} |')
    ablation = by.get(horizon_key(DRL_ABLATION, opt.horizon))
    drl = [r for r in pts if r['planner'] == 'drl' and r is not ablation]
    if ablation is not None and drl:
        lines += ['', f'DRL rows against the paper\'s J\' reward ({ablation["label"]}), '
                  'paired over the same seeds:', '',
                  '| schedule | J - J\' policy | 95 % interval | % time on stars | '
                  'training steps | training wall s |', '|---|---|---|---|---|---|']
        for r in drl:
            d = np.asarray(r['J']) - np.asarray(ablation['J'])
            wall = r.get('training_wall_s')
            lines.append(f'| {r["label"]} | {d.mean():+.3f} | ±{interval(d):.3f} | '
                         f'{r["pct_time_on_stars"]:.1f} | {r.get("training_timesteps")} | '
                         f'{"-" if wall is None else f"{wall:.0f}"} |')
    md = ROOT / 'bench' / f'star_tradeoff{"" if opt.horizon == "one_month" else "_two_month"}.md'
    png = md.with_suffix('.png')
    lines += ['', f'![held-out J against time on stars]({png.name})', '']
    md.write_text('\n'.join(lines))
    _plot(pts, floor, png, opt.horizon)
    print(f'wrote {md.relative_to(ROOT)} and {png.relative_to(ROOT)} ({len(pts)} points)')


def best_other(pts: List[Dict]) -> Dict:
    """Return the feasible non-DRL point with the lowest held-out J."""
    others = [r for r in pts if r['planner'] not in ('drl', 'floor') and r.get('feasible')]
    return min(others, key=lambda r: r['J_mean']) if others else None


def _seeds_text(r: Dict) -> str:
    s = r.get('seeds') or []
    return f'{s[0]}-{s[-1]} ({len(s)})' if s and s == list(range(s[0], s[-1] + 1)) else str(s)


LISTED = 16            # DRL points named beside the picture (two lines each at most)


def _plot(pts: List[Dict], floor, png: pathlib.Path, horizon: str) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(12, 8), dpi=110)
    styles = {'a_optimal': ('tab:blue', 'A-optimal'), 'd_optimal': ('tab:orange', 'D-optimal'),
              'baseline': ('tab:gray', 'baseline'), 'cpsat': ('tab:green', 'CP-SAT')}
    every = pts                                  # the target is the best of every point
    variant = [r for r in pts if r.get('new_first') or r.get('save_regimes')]
    pts = [r for r in pts if r not in variant]   # the rules' own curves first
    for planner, (color, name) in styles.items():
        for rule, marker, what in (('new_first', 'P', 'new stars first'),
                                   ('save_regimes', 'X', 'saving regime budgets')):
            sel = sorted((r for r in variant if r['planner'] == planner and r.get(rule)
                          and r.get('budget', 1.0) == 1.0),
                         key=lambda r: r['pct_time_on_stars'])
            if sel:
                ax.plot([r['pct_time_on_stars'] for r in sel], [r['J_mean'] for r in sel],
                        '-.', marker=marker, color=color, ms=7,
                        label=f'{name}, {what} (at most v visits a star; no budget)')
                for r in sel:
                    ax.annotate(f'v{r.get("visits") or "-"}',
                                (r['pct_time_on_stars'], r['J_mean']),
                                textcoords='offset points', xytext=(4, -9), fontsize=7,
                                color=color)
        # A rule's variants under a star budget: points of their own, not on the v-curve.
        budgeted = [r for r in variant if r['planner'] == planner
                    and r.get('budget', 1.0) < 1.0]
        if budgeted:
            ax.plot([r['pct_time_on_stars'] for r in budgeted],
                    [r['J_mean'] for r in budgeted], 'p', color=color, ms=8, linestyle='none',
                    label=f'{name}, new stars first, under a star budget (linear pacing)')
            for r in budgeted:
                ax.annotate(f'b{r["budget"]:.3g}', (r['pct_time_on_stars'], r['J_mean']),
                            textcoords='offset points', xytext=(4, 4), fontsize=7,
                            color=color)
        for pacing, ls in (('linear', '-'), ('none', '--'), (None, '-')):
            sel = [r for r in pts if r['planner'] == planner and r.get('pacing') == pacing
                   and r.get('rank', 'gain') == 'gain' and not r.get('visits')]
            full = [r for r in pts if r['planner'] == planner and r.get('budget') == 1.0
                    and not r.get('visits')]
            if not sel:
                continue
            if pacing == 'linear':
                sel = sel + full                 # the curve starts at the unbudgeted point
            sel = sorted(sel, key=lambda r: r['pct_time_on_stars'])
            x = [r['pct_time_on_stars'] for r in sel]
            y = [r['J_mean'] for r in sel]
            ax.plot(x, y, ls, marker='o', color=color, ms=4,
                    label=f'{name}' + ({'linear': ' (linear pacing)', 'none': ' (no pacing)'}
                                       .get(pacing, '')))
            bad = [r for r in sel if not r['feasible']]
            ax.plot([r['pct_time_on_stars'] for r in bad], [r['J_mean'] for r in bad], 'x',
                    color='black', ms=8, linestyle='none')
        # The visit caps without a budget: one curve from one visit a star to no cap.
        capped = [r for r in pts if r['planner'] == planner and r.get('visits')
                  and r.get('budget') == 1.0]
        if capped:
            sel = sorted(capped + [r for r in pts if r['planner'] == planner
                                   and r.get('budget') == 1.0 and not r.get('visits')],
                         key=lambda r: r['pct_time_on_stars'])
            ax.plot([r['pct_time_on_stars'] for r in sel], [r['J_mean'] for r in sel], ':',
                    marker='D', color=color, ms=5, label=f'{name} (at most 1, 2, ... visits '
                    'a star; no budget)')
            for r in capped:
                ax.annotate(f'v{r["visits"]}', (r['pct_time_on_stars'], r['J_mean']),
                            textcoords='offset points', xytext=(4, -9), fontsize=6,
                            color=color)
            bad = [r for r in capped if not r['feasible']]
            ax.plot([r['pct_time_on_stars'] for r in bad], [r['J_mean'] for r in bad], 'x',
                    color='black', ms=8, linestyle='none')
    per_s = [r for r in pts if r.get('rank') == 'gain_per_s']
    if per_s:
        ax.plot([r['pct_time_on_stars'] for r in per_s], [r['J_mean'] for r in per_s], 's',
                mfc='none', color='tab:blue', ms=7, linestyle='none',
                label='A-optimal (linear pacing, gain per second)')
    drl = sorted((r for r in pts if r['planner'] == 'drl'), key=lambda r: r['label'])
    key = []                                     # numbered: the labels crowd at 68-72 %
    top = TOP_J                                  # points above it sit on the top edge
    for n, r in enumerate(drl, 1):
        y = min(r['J_mean'], top)
        ax.plot(r['pct_time_on_stars'], y, marker='*' if y == r['J_mean'] else '^', ms=12,
                color='tab:red', linestyle='none')
        ax.annotate(str(n), (r['pct_time_on_stars'], y), textcoords='offset points',
                    xytext=(5, 4 if n % 2 else -10), fontsize=7, color='tab:red')
        name = r['label'].replace('DRL ', '').replace('oed_objective_x10+', 'x10+')
        # The numbers first, the name wrapped under them: a long name ran off the page.
        key.append(textwrap.fill(f'{n:2d}  {r["J_mean"]:.3f}, {r["pct_time_on_stars"]:4.1f} %  '
                                 f'{name}', width=KEY_WIDTH, subsequent_indent=' ' * 4,
                                 break_on_hyphens=False))
    best = best_other(every)
    ins = None
    if best is not None:
        # The target's corner, enlarged: the points that decide it crowd there.
        x0, jb = 0.85 * best['pct_time_on_stars'], best['J_mean']
        xlim = (x0 - 8, best['pct_time_on_stars'] + 2)
        ylim = (jb - 0.04, jb + 0.06)
        ins = ax.inset_axes([0.56, 0.58, 0.42, 0.40])
        for planner, color in (('a_optimal', 'tab:blue'), ('d_optimal', 'tab:orange'),
                               ('cpsat', 'tab:green')):
            sel = sorted((r for r in every if r['planner'] == planner
                          and xlim[0] <= r['pct_time_on_stars'] <= xlim[1]
                          and ylim[0] <= r['J_mean'] <= ylim[1]),
                         key=lambda r: r['pct_time_on_stars'])
            for ok, marker in ((True, 'o'), (False, 'x')):   # as the main plot marks them
                part = [r for r in sel if bool(r['feasible']) == ok]
                ins.plot([r['pct_time_on_stars'] for r in part], [r['J_mean'] for r in part],
                         marker, color=color, ms=3 if ok else 5, linestyle='none')
        ins.fill_between([xlim[0], x0], ylim[0], jb, color='tab:green', alpha=0.12, lw=0)
        ins.plot(best['pct_time_on_stars'], jb, 'o', mfc='none', mec='black', ms=9)
        ins.annotate('best other', (best['pct_time_on_stars'], jb), fontsize=6,
                     textcoords='offset points', xytext=(-30, -12))
        for n, r in enumerate(drl, 1):
            if xlim[0] <= r['pct_time_on_stars'] <= xlim[1] and ylim[0] <= r['J_mean'] <= ylim[1]:
                ins.plot(r['pct_time_on_stars'], r['J_mean'], marker='*', ms=9,
                         color='tab:red', linestyle='none')
                ins.annotate(str(n), (r['pct_time_on_stars'], r['J_mean']), fontsize=6,
                             textcoords='offset points', xytext=(3, 3), color='tab:red')
                if r['J_mean'] <= jb and r['pct_time_on_stars'] <= x0:
                    ins.plot(r['pct_time_on_stars'], r['J_mean'], 'o', mfc='none',
                             mec='tab:green', ms=14, mew=2)
        ins.set_xlim(*xlim)
        ins.set_ylim(*ylim)
        ins.set_title('the target corner (green: the target; ringed: a DRL point in it)',
                      fontsize=6.5)
        ins.tick_params(labelsize=6)
        ins.grid(alpha=0.3)
        ax.indicate_inset_zoom(ins, edgecolor='gray')
        # The list names the points near the target; the table has every one.
        near = [(k, r) for k, r in zip(key, drl) if r['J_mean'] <= jb + 0.06]
        # As many as fit above the legend (two months: 30 near points ran into it): the
        # lowest J, in their numbered order.
        keep = {id(r) for _, r in sorted(near, key=lambda kr: kr[1]['J_mean'])[:LISTED]}
        key = [k for k, r in near if id(r) in keep]
        key.append(f'({len(drl) - len(key)} more, above J '
                   f'{max((r["J_mean"] for _, r in near if id(r) in keep), default=jb):.3f}'
                   ': bench/star_tradeoff*.md)')
    if key:
        fig.text(0.66, 0.93, f'DRL points (J, % on stars; a triangle: J above {top:.2f})\n'
                 + '\n'.join(key), fontsize=6.5, va='top', ha='left', family='monospace',
                 color='tab:red')
    if drl:
        ax.plot([], [], marker='*', ms=10, color='tab:red', linestyle='none',
                label='DRL (best of 50 on selection seeds)')
    if any(not r['feasible'] for r in pts):
        ax.plot([], [], 'x', color='black', ms=8, linestyle='none', label='infeasible')
    if best is not None:                         # issue #17's must-show: J <= the best other
        x0 = 0.85 * best['pct_time_on_stars']    # planner's at <= 0.85x its time on stars
        lo = floor['J_mean'] if floor else best['J_mean'] - 0.2
        ax.fill_between([ax.get_xlim()[0], x0], lo, best['J_mean'], color='tab:green',
                        alpha=0.08, lw=0, label=f'target: J <= {best["J_mean"]:.3f} at '
                        f'<= {x0:.1f} %\n(0.85x {best["key"]})')
    if floor:
        ax.axhline(floor['J_mean'], color='black', lw=0.8, ls=':',
                   label=f'floor: every star at 10x SCI-2 ({floor["J_mean"]:.3f})')
    ax.set_ylim(top=min(TOP_J, max(r['J_mean'] for r in pts)) + 0.03)
    ax.set_xlabel('% of the horizon on stars (first image to last image end per block)')
    ax.set_ylabel('held-out J (mean over noise seeds 1-40)')
    title = ('Held-out J against time on stars, '
             + {'one_month': 'one month', 'two_month': 'two months'}.get(horizon, horizon))
    if best is not None:
        x0, jb = 0.85 * best['pct_time_on_stars'], best['J_mean']
        # Every rollout feasible too (the 100 %), as the results page counts them.
        met = [n for n, r in enumerate(drl, 1)
               if r['J_mean'] <= jb and r['pct_time_on_stars'] <= x0
               and r.get('feasible_episodes', 0) == r.get('episodes', -1)]
        title += (f': target met by DRL point {", ".join(map(str, met))} (every rollout '
                  'feasible)' if met else ': target not met')
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc='lower left', bbox_to_anchor=(1.02, 0.0))
    fig.subplots_adjust(left=0.06, right=0.64, top=0.93, bottom=0.1)
    if ins is not None:
        # Where the inset hides the fewest points, now that the limits are final: in the
        # upper right it covered the heuristics' budget points of two months.
        _move_to_quiet_corner(ax, ins, [(r['pct_time_on_stars'], min(r['J_mean'], top))
                                        for r in every if r['planner'] != 'floor'])
    fig.savefig(png)
    plt.close(fig)


# Axes fractions (x0, y0, w, h), in order of preference; the left and lower ones leave room
# for the inset's own tick labels.
INSET_CORNERS = ([0.56, 0.58, 0.42, 0.40], [0.56, 0.08, 0.42, 0.40], [0.56, 0.08, 0.42, 0.26],
                 [0.08, 0.58, 0.40, 0.38], [0.08, 0.08, 0.40, 0.38])


def _move_to_quiet_corner(ax, ins, points) -> None:
    """Put the inset in the corner of `ax` that covers the fewest points and not its own zoom."""
    to_axes = ax.transData + ax.transAxes.inverted()
    frac = to_axes.transform(np.asarray(points, dtype=float).reshape(-1, 2))
    (zx0, zx1), (zy0, zy1) = ins.get_xlim(), ins.get_ylim()
    z = to_axes.transform([[zx0, zy0], [zx1, zy1]])

    def cost(b):
        x0, y0, w, h = b
        inside = int(((frac[:, 0] >= x0) & (frac[:, 0] <= x0 + w)
                      & (frac[:, 1] >= y0) & (frac[:, 1] <= y0 + h)).sum())
        covers_zoom = not (z[1, 0] < x0 or z[0, 0] > x0 + w or z[1, 1] < y0 or z[0, 1] > y0 + h)
        return (covers_zoom, inside)

    x0, y0, w, h = min(INSET_CORNERS, key=cost)
    p = ax.get_position()
    ins.set_axes_locator(None)
    ins.set_position([p.x0 + x0 * p.width, p.y0 + y0 * p.height, w * p.width, h * p.height])


def do_pair(keys: Sequence[str]) -> None:
    if len(keys) < 2 or len(keys) % 2:
        raise SystemExit('pair needs KEY_A KEY_B [KEY_C KEY_D ...]')
    for a, b in zip(keys[0::2], keys[1::2]):
        ra, rb = (json.loads((OUT / f'{k}.json').read_text()) for k in (a, b))
        if ra['seeds'] != rb['seeds']:
            raise SystemExit(f'{a} and {b} were scored on different seeds')
        d = np.asarray(ra['J']) - np.asarray(rb['J'])
        print(f'{a} - {b}: {d.mean():+.3f} ± {interval(d):.3f} '
              f'({len(d)} seeds; {ra["pct_time_on_stars"]:.1f} % against '
              f'{rb["pct_time_on_stars"]:.1f} % on stars)')


def do_regimes(keys: Sequence[str], horizon: str) -> None:
    """Print each point's star blocks by the worst regime of their span, and what it missed.

    The candidates' classes too: the lowest regime in which a whole star block can start
    (MaskTables.span_regime_starts). Issue #17: the regime budgets and which stars use them.
    """
    from collections import Counter
    from carruthers_ros.drl.env import shared_problem
    sc, t = shared_problem(horizon)
    best, at = {}, {}           # star -> lowest class of its blocks; block -> class per cell
    for b, block in enumerate(sc.blocks):
        if block.kind != 'star':
            continue
        r1, r12, ok = t.span_regime_starts(b)
        cls = np.where(r1, 1, np.where(r12, 2, np.where(ok, 3, 0)))
        at[b] = cls
        have = cls[cls > 0]
        if len(have):
            best[block.target] = min(best.get(block.target, 9), int(have.min()))
    print(f'{horizon}: {len(best)} candidate stars; lowest regime of a whole block: '
          + ', '.join(f'R{k} {n}' for k, n in sorted(Counter(best.values()).items())))
    for key in keys:
        r = json.loads((OUT / f'{key}.json').read_text())
        used = Counter()
        seen = set()
        for b, start in r['placements']:
            if b in at:
                used[int(at[b][start // t.step])] += 1
                seen.add(sc.blocks[b].target)
        missed = Counter(best[s] for s in best if s not in seen)
        print(f'{key}: star blocks by the worst regime of their span: '
              + ', '.join(f'R{k} {n}' for k, n in sorted(used.items()))
              + f'; {len(seen)} stars; {sum(missed.values())} unobserved, by their lowest: '
              + ', '.join(f'R{k} {n}' for k, n in sorted(missed.items())))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('what', choices=('heuristics', 'cpsat', 'drl', 'floor', 'render', 'pair',
                                         'regimes'))
    parser.add_argument('keys', nargs='*', help='pair: point keys, A B [A B ...]; regimes: keys')
    parser.add_argument('--horizon', default='one_month')
    parser.add_argument('--seeds', default='1-40', help='reporting noise seeds')
    parser.add_argument('--rules', default='a_optimal,d_optimal,baseline')
    parser.add_argument('--budgets', default='1,0.9,0.8,0.7,0.6,0.5,0.4')
    parser.add_argument('--pacing', default='linear,none')
    parser.add_argument('--rank', default='gain', help="heuristics: gain | gain_per_s")
    parser.add_argument('--visits', default='0',
                        help='heuristics, cpsat: caps on star blocks per star, swept '
                             '(0: no cap; e.g. 0,1)')
    parser.add_argument('--save-regimes', action='store_true',
                        help='heuristics: defer a star block that costs Regime-2/3 budget '
                             'while the star has a cheaper start later (StarBudget)')
    parser.add_argument('--new-first', action='store_true',
                        help='heuristics: a repeat only where no new star is a candidate')
    parser.add_argument('--ration-regime3', action='store_true',
                        help='heuristics: Regime 3 only for the stars that have no start '
                             'outside it, near their cheapest (StarBudget)')
    parser.add_argument('--variants', type=int, default=1)
    parser.add_argument('--cpsat-s', type=float, default=60.0)
    parser.add_argument('--workers', type=int, default=1)
    parser.add_argument('--model', default=None, help='drl: model.zip')
    parser.add_argument('--label', default=None, help='drl: the point\'s name')
    parser.add_argument('--env-config', default=None,
                        help="drl: the run's lever file (for a checkpoint without training.json)")
    parser.add_argument('--episodes', type=int, default=50)
    parser.add_argument('--rollout-seed', type=int, default=1000)
    parser.add_argument('--select', default='100-109',
                        help='selection noise seeds: the DRL chooses its rollout on them, a '
                             'heuristic its variant (with --variants > 1)')
    parser.add_argument('--star-cap', type=float, default=0.0,
                        help='drl: choose only among rollouts at most this %% of time on stars')
    parser.add_argument('--deterministic', action='store_true',
                        help="drl: the policy's most likely actions (one episode is enough)")
    parser.add_argument('--gain-prior', type=float, default=0.0, metavar='BETA',
                        help="drl: re-weight the policy's star choice by each star block's "
                             "drop in the A-criterion to the power BETA (0: the paper's "
                             'rollout)')
    parser.add_argument('--skip-done', action='store_true', help='keep points already written')
    opt = parser.parse_intermixed_args(argv)    # keys may follow the options
    if opt.what == 'render':
        do_render(opt)
        return 0
    if opt.what == 'pair':
        do_pair(opt.keys)
        return 0
    if opt.what == 'regimes':
        do_regimes(opt.keys, opt.horizon)
        return 0
    if opt.what == 'drl' and not (opt.model and opt.label):
        parser.error('drl needs --model and --label')
    overlap = set(parse_seeds(opt.select)) & set(parse_seeds(opt.seeds))
    if overlap:
        parser.error(f'selection and reporting seeds overlap: {sorted(overlap)}')
    scorer = Scorer(opt.horizon, parse_seeds(opt.seeds))
    {'heuristics': do_heuristics, 'cpsat': do_cpsat, 'drl': do_drl,
     'floor': do_floor}[opt.what](opt, scorer)
    return 0


if __name__ == '__main__':
    sys.exit(main())
