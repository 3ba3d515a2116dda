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
"""Time J, J' and the OED scores on one core; --sweep prints the gamma table of docs/cost.md.

    .venv/bin/python bench/bench_cost.py [--sweep]

Observations are fake but shaped like schedules: catalog stars that SCI-2 can
reach, each observed for its SCI-2 time (at least one 300 s exposure).
"""

import os

# One core, as the targets are stated: set before numpy loads its BLAS.
for _var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from carruthers_ros.model.cost import ScienceCost, load_cost_config  # noqa: E402
from carruthers_ros.model.instrument import load_instrument  # noqa: E402
from carruthers_ros.model.stars import load_stars, required_integration  # noqa: E402


def timed(fn, repeat=10):
    """Median wall time in ms (after one warm-up call that fills the draw cache)."""
    fn()
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return 1e3 * float(np.median(times))


def observations(stars, combos, required, per_star):
    """Return the observations: stars -> per_star(star) combos, each for its SCI-2 time."""
    obs = {}
    for s in stars:
        for cf in per_star(s, combos):
            obs.setdefault(cf, []).append((s, max(300, required[(s,) + cf])))
    return obs


def rows(obs):
    return sum(len(v) for v in obs.values())


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--sweep', action='store_true', help='print J per term vs gamma')
    args = ap.parse_args()

    inst, stars = load_instrument(), load_stars()
    # Cold: includes the first import of the extinction law (astropy) by the flux model.
    t = time.perf_counter()
    cost = ScienceCost(inst, stars, seed=0)
    init_ms = 1e3 * (time.perf_counter() - t)
    required = required_integration(stars, inst)
    targets = sorted({k[0] for k in required})
    combos = cost.combinations
    rng = np.random.default_rng(2026)
    order = list(rng.permutation(targets))

    if args.sweep:
        sweep(inst, stars, required, order, combos)
        return

    # Spread: each star on 2 random combinations (the brief's "several hundred rows").
    pick = {s: [combos[i] for i in rng.choice(len(combos), 2, replace=False)] for s in order}
    spread = observations(order[:200], combos, required, lambda s, c: pick[s])
    # Star blocks: every star on all 10 combinations, as blocks.star_block observes it.
    blocks = observations(order[:200], combos, required, lambda s, c: c)
    mid = observations(order[:60], combos, required, lambda s, c: c)

    print(f'ScienceCost init, cold (flux of {len(stars)} stars, 10 combinations): '
          f'{init_ms:.0f} ms')
    print(f'{"case":44s} {"rows":>5s} {"J ms":>7s} {"Jp ms":>7s} {"J":>8s}')
    for name, obs in (('200 stars x 2 combinations', spread),
                      ('200 stars x 10 combinations (star blocks)', blocks),
                      ('60 stars x 10 combinations (mid-episode)', mid)):
        j_ms = timed(lambda: cost.J(obs))
        jp_ms = timed(lambda: cost.J_partial(obs, 1))
        print(f'{name:44s} {rows(obs):5d} {j_ms:7.1f} {jp_ms:7.1f} {cost.J(obs):8.3f}')

    slow = ScienceCost(inst, stars, dataclasses.replace(cost.config, apply_to='retrieval'), seed=0)
    for name, obs in (('apply_to=retrieval, 200 x 2', spread),
                      ('apply_to=retrieval, 200 x 10', blocks)):
        j_ms = timed(lambda: slow.J(obs), repeat=3)
        jp_ms = timed(lambda: slow.J_partial(obs, 1), repeat=3)
        print(f'{name:44s} {rows(obs):5d} {j_ms:7.1f} {jp_ms:7.1f} {slow.J(obs):8.3f}')

    state = cost.oed_state(mid)
    cands = [(s, {cf: required[(s,) + cf] for cf in combos}) for s in order[60:360]]
    build_ms = timed(lambda: cost.oed_state(mid), repeat=5)
    for rule in 'AD':
        ms = timed(lambda: cost.score_candidates(state, cands, rule))
        print(f'score_candidates {rule}: {len(cands)} candidates x 10 combinations: {ms:.2f} ms')
    print(f'oed_state from 60 stars x 10 combinations: {build_ms:.2f} ms')


def sweep(inst, stars, required, order, combos):
    base = load_cost_config()
    counts = (1, 3, 10, 30, 100, 200)
    terms = len(combos) * len(base.ground_truths) * 4
    print('J / number of terms (10 combos x 5 g x 4 lambda), star-block observations')
    print(f'{"gamma":>8s} ' + ' '.join(f'{n:>6d}' for n in counts))
    for gamma in (1.0, 10.0, 100.0, 1e3, 3e3, 1e4, 3e4, 1e5):
        cost = ScienceCost(inst, stars, dataclasses.replace(base, gamma=gamma), seed=0)
        vals = [cost.J(observations(order[:n], combos, required, lambda s, c: c)) / terms
                for n in counts]
        print(f'{gamma:8.0f} ' + ' '.join(f'{v:6.3f}' for v in vals))


if __name__ == '__main__':
    main()
