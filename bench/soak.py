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
"""The soaks: the suite's in-a-row tests, run many times in a row, their results written down.

The suite runs a few repetitions of each (enough for every kind of step to happen); a soak
runs the same test with its repetition count raised through the environment variable the
test reads, so what the soak claims is exactly what the test asserts, 20 (or 10) times
over:

- `operator`: test_node_set's operator command, 20 runs in a row on one node set, each
  exiting by its outcome (1 rejected, 0 replanned and approved).
- `replans`: test_planning_cycle's quiet replans, 20 DRL repairs in a row, each of the last
  one's plan, none moving a block.
- `sigint`: test_bringup_shutdown's SIGINT during a replan's rollout, 10 bringups in a row,
  each exiting within 10 s and leaving no process.

Each soak is one pytest run (through scripts/with_env.sh: DDS on loopback, a domain of its
own); the script prints its outcome and wall time and, with ``--write``, replaces its row in
bench/soak.md.

    bash scripts/with_env.sh python bench/soak.py [operator replans sigint] [--write]
"""

from __future__ import annotations

import argparse
import datetime
import os
import pathlib
import re
import subprocess
import sys
import time
from dataclasses import dataclass

ROOT = pathlib.Path(__file__).resolve().parents[1]
RESULTS = ROOT / 'bench' / 'soak.md'


@dataclass(frozen=True)
class Soak:
    """One soak: the test it repeats, the variable that sets its count, and the count."""

    test: str
    variable: str
    runs: int


SOAKS = {
    'operator': Soak('test/test_node_set.py::'
                     'test_the_operator_command_exits_by_the_outcome_runs_in_a_row',
                     'CARRUTHERS_OPERATOR_RUNS', 20),
    'replans': Soak('test/test_planning_cycle.py::'
                    'test_quiet_replans_in_a_row_all_succeed[drl]',
                    'CARRUTHERS_QUIET_REPLANS', 20),
    'sigint': Soak('test/test_bringup_shutdown.py::'
                   'test_sigint_during_a_replans_rollout_exits_within_10_s_leaving_no_process',
                   'CARRUTHERS_SIGINT_RUNS', 10),
}


def run(name: str) -> str:
    """Run one soak; return its row of bench/soak.md."""
    soak = SOAKS[name]
    env = dict(os.environ, **{soak.variable: str(soak.runs)})
    started = time.monotonic()
    proc = subprocess.run([sys.executable, '-m', 'pytest', '-q', '-s', '-p', 'no:cacheprovider',
                           soak.test], cwd=ROOT, env=env, capture_output=True, text=True)
    took = time.monotonic() - started
    out = proc.stdout + proc.stderr
    summary = next((line.strip('= ') for line in reversed(out.splitlines())
                    if re.search(r'\d+ (passed|failed|error)', line)), f'exit {proc.returncode}')
    detail = next((line.strip() for line in out.splitlines()
                   if line.startswith('SIGINT to exit')), '')
    print(out[-3000:] if proc.returncode else summary)
    outcome = 'passed' if proc.returncode == 0 else f'FAILED ({summary})'
    day = datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d')
    return (f'| {name} | {soak.runs} | {outcome} | {took:.0f} s | {day} | {detail} |')


def write(rows: dict) -> None:
    """Replace the named soaks' rows of bench/soak.md's table, keeping the others."""
    lines = RESULTS.read_text().splitlines()
    for name, row in rows.items():
        at = [k for k, line in enumerate(lines) if line.startswith(f'| {name} |')]
        if at:
            lines[at[0]] = row
        else:
            lines.append(row)
    RESULTS.write_text('\n'.join(lines) + '\n')


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('soaks', nargs='*', help=f'of {", ".join(SOAKS)} (default: all)')
    parser.add_argument('--write', action='store_true', help='record the rows in bench/soak.md')
    args = parser.parse_args(argv)
    unknown = [name for name in args.soaks if name not in SOAKS]
    if unknown:
        parser.error(f'unknown soak(s) {unknown}: choose from {", ".join(SOAKS)}')
    rows = {}
    for name in args.soaks or list(SOAKS):
        rows[name] = run(name)
        print(rows[name])
    if args.write:
        write(rows)
    return 0 if all('| passed |' in r for r in rows.values()) else 1


if __name__ == '__main__':
    sys.exit(main())
