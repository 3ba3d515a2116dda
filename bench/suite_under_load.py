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
"""The suite's wall time from a fresh clone, quiet or beside a CPU load, several runs in a row.

    python bench/suite_under_load.py [--runs 3] [--load 2] [--target-s 300] [--write]

Clones the repository's HEAD into a temporary folder, sets it up once (`make setup`, not
timed), then runs `make test` there ``--runs`` times, each beside ``--load`` busy processes
(one per core they would take from the suite; 0: quiet), and prints one line per run: its
outcome, its wall time, the failed tests and pytest's summary line (the whole output is kept
in the temporary folder's suite_under_load-COMMIT-RUN.log). Exit 0 when every run passed within
``--target-s``, else 1. ``--write`` appends the rows to bench/suite_under_load.md.
"""

import argparse
import datetime
import multiprocessing
import pathlib
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
TABLE = ROOT / 'bench' / 'suite_under_load.md'


def busy() -> None:
    """Spin on one core until killed: the CPU load beside the suite."""
    while True:
        pass


def run_suite(clone: pathlib.Path, log: pathlib.Path) -> tuple:
    """Run `make test` in `clone`, its output to `log`: (passed, wall s, pytest's last line)."""
    start = time.monotonic()
    done = subprocess.run(['make', 'test'], cwd=clone, capture_output=True, text=True)
    wall = time.monotonic() - start
    log.write_text(done.stdout + done.stderr)
    lines = [ln for ln in done.stdout.splitlines() if ln.strip()]
    failed = [ln for ln in lines if ln.startswith(('FAILED', 'ERROR'))]
    summary = lines[-1] if lines else done.stderr[-300:]
    return done.returncode == 0, wall, '; '.join(failed + [summary])


def main(argv=None) -> int:
    """Clone, set up, and time the suite's runs beside the load."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--runs', type=int, default=3)
    parser.add_argument('--load', type=int, default=2, help='busy processes beside the suite')
    parser.add_argument('--target-s', type=float, default=300.0)
    parser.add_argument('--write', action='store_true')
    options = parser.parse_args(argv)
    if options.runs < 1 or options.load < 0:
        print('suite_under_load: --runs >= 1 and --load >= 0', file=sys.stderr)
        return 2
    commit = subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], cwd=ROOT,
                            capture_output=True, text=True, check=True).stdout.strip()
    rows = []
    with tempfile.TemporaryDirectory(prefix='carruthers-suite-') as where:
        clone = pathlib.Path(where) / 'clone'
        subprocess.run(['git', 'clone', '-q', str(ROOT), str(clone)], check=True)
        setup = subprocess.run(['make', 'setup'], cwd=clone, capture_output=True, text=True)
        if setup.returncode != 0:
            print('suite_under_load: make setup failed:\n' + setup.stdout[-2000:]
                  + setup.stderr[-2000:], file=sys.stderr)
            return 1
        for run in range(options.runs):
            load = [multiprocessing.Process(target=busy, daemon=True)
                    for _ in range(options.load)]
            for p in load:
                p.start()
            try:
                log = pathlib.Path(tempfile.gettempdir()) / (
                    f'suite_under_load-{commit}-{run + 1}.log')
                passed, wall, summary = run_suite(clone, log)
            finally:
                for p in load:
                    p.terminate()
                    p.join()
            rows.append((passed, wall, summary))
            print(f'run {run + 1}/{options.runs} ({options.load} busy processes beside): '
                  f'{"passed" if passed else "FAILED"} in {wall:.0f} s: {summary} '
                  f'(output: {log})', flush=True)
    ok = all(passed and wall <= options.target_s for passed, wall, _ in rows)
    if options.write:
        day = datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d')
        with TABLE.open('a') as table:
            for n, (passed, wall, summary) in enumerate(rows, 1):
                table.write(f'| {commit} | {day} | {options.load} | {n}/{options.runs} | '
                            f'{"passed" if passed else "FAILED"} | {wall:.0f} s | '
                            f'{summary.strip("= ")} |\n')
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
