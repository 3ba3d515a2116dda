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
"""Ship a trained policy with the package: policies/<horizon>/{model.zip, training.json}.

    .venv/bin/python scripts/ship_policy.py RUN_DIR [--rollout ROLLOUT_JSON]

RUN_DIR is a `drl train` (or bench/results.py) run folder. The policy must have been
trained on the default scenario of its horizon (the fingerprint in its training.json is
checked against the scenario built now), so `scheduler_node` can plan that horizon without
training. policies/README.md gets a row: command, commit, config hash, measured rollout.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import pathlib
import shutil
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _span(seeds) -> str:
    return f'{seeds[0]}-{seeds[-1]}' if list(seeds) == list(range(seeds[0], seeds[-1] + 1)) \
        else ','.join(map(str, seeds))


def _commands(meta) -> str:
    """Each training segment's command (training.json ``segments``), in order, for the row.

    A run from before segments were recorded has only its last command (``argv``).
    """
    segments = meta.get('segments') or []
    if not segments:
        return f'`{" ".join(meta.get("argv") or []) or "(not recorded)"}`'
    return '; '.join(f'{s["timesteps_from"]:,} -> {s["timesteps_to"]:,}: '
                     f'`{" ".join(s.get("argv") or []) or "(not recorded)"}`'
                     for s in segments)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('run_dir')
    parser.add_argument('--rollout', default=None,
                        help='a JSON with feasible/episodes/best_J (bench step or rollout.json) '
                             'or a bench/star_tradeoff.py point (runs/bench/tradeoff/*.json)')
    options = parser.parse_args(argv)
    from carruthers_ros.model.scenario import load_scenario
    run = pathlib.Path(options.run_dir)
    meta = json.loads((run / 'training.json').read_text())
    horizon = meta['scenario']
    scenario = load_scenario(horizon)
    if meta.get('fingerprint') != scenario.fingerprint():
        print(f'{run}: trained on scenario {meta.get("fingerprint")}, the default {horizon} is '
              f'{scenario.fingerprint()}: retrain it', file=sys.stderr)
        return 2
    if meta.get('spec', {}).get('prepared'):
        print(f'{run}: trained on a prepared (changed) scenario, not the default', file=sys.stderr)
        return 2
    out = ROOT / 'policies' / horizon
    out.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(run / 'model.zip', out / 'model.zip')
    (out / 'training.json').write_text(json.dumps(meta, indent=1))
    sha = hashlib.sha256((out / 'model.zip').read_bytes()).hexdigest()
    result = meta['result']
    sys.path.insert(0, str(ROOT / 'bench'))
    from results import _training_wall       # every segment of a resumed run
    wall = max(float(result['wall_s']), _training_wall(run))
    segments = len(list(run.glob('logs*')))
    measured = ''
    if options.rollout:
        r = json.loads(pathlib.Path(options.rollout).read_text())
        feasible = r.get('feasible', None)
        if 'feasible_episodes' in r and 'pct_time_on_stars' in r:
            # A bench/star_tradeoff.py point: what issue #17's page says of this policy.
            measured = (f'{r["feasible_episodes"]}/{r["episodes"]} rollouts feasible; '
                        f'held-out J {r["J_mean"]:.3f} at {r["pct_time_on_stars"]:.1f} % of '
                        f'the horizon on stars (seeds {_span(r["seeds"])}, rollout chosen on '
                        f'{_span(r["select_seeds"])}'
                        + (f', rollout gain prior beta {r["gain_prior"]:g}'
                           if r.get('gain_prior') else '')
                        + (', held pointing in the mask' if r.get('hold_to_next_event')
                           else '') + f'; `{r["key"]}`)')
        elif isinstance(feasible, (int, float)) and not isinstance(feasible, bool) \
                and 'episodes' in r:
            measured = (f'{int(feasible)}/{r["episodes"]} rollouts feasible, best J '
                        f'{r.get("best_J"):.3f}')
        elif 'feasible_rate' in r:
            measured = f'{r["feasible_rate"] * 100:.0f} % of {r["episodes"]} rollouts feasible'
    command = _commands(meta)
    readme = ROOT / 'policies' / 'README.md'
    rows = {}
    if readme.exists():
        for line in readme.read_text().splitlines():
            if line.startswith('| `') and '` |' in line:
                rows[line.split('`')[1]] = line
    rows[horizon] = (f'| `{horizon}` | {result["timesteps"]:,} steps, profile '
                     f'`{result["profile"]}`, seed {meta["seed"]}, {wall:.0f} s at '
                     f'{result["timesteps"] / wall:.0f} steps/s'
                     + (f' ({segments} segments: resumed from a checkpoint)' if segments > 1
                        else '') + f' | {command} | '
                     f'`{(meta.get("commit") or "")[:10]}` | '
                     f'`{(meta.get("training_config_sha256") or "")[:12]}` | '
                     f'`{meta["fingerprint"]}` | `{sha[:12]}` | {measured} |')
    readme.write_text(
        '# Shipped policies\n\n'
        'MaskablePPO policies trained by the project\'s own training code for the default '
        'scenario of each horizon, so `scheduler_node` (planner `drl`) plans without first '
        'training for an hour. Each folder holds `model.zip` and the `training.json` the run '
        'wrote (profile, env settings, seed, scenario fingerprint, commit). A policy is used '
        'only for the scenario whose block library it acts on; after a blackout change the '
        'scheduler warm-starts from it (docs/drl.md). `test/test_shipped_policy.py` fails '
        'when the default scenario changes under a shipped policy: then retrain and re-ship '
        'with `scripts/ship_policy.py`.\n\n'
        '| horizon | training | command | commit | training.yaml sha256 | scenario fingerprint | '
        'model.zip sha256 | measured (rollout seeds 1000-1049) |\n'
        '|---|---|---|---|---|---|---|---|\n' + '\n'.join(rows[k] for k in sorted(rows)) + '\n')
    print(f'shipped {out / "model.zip"} ({(out / "model.zip").stat().st_size / 1e6:.1f} MB)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
