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
"""Review an audit recording: which cycles ran, what each planned against and decided.

    ros2 run carruthers_ros review PATH                  # list the cycles
    ros2 run carruthers_ros review PATH 3                # cycle #3 of the list ('last' works)
    ros2 run carruthers_ros review PATH 3 --png t.png --html report.html --diff diff.json
    ros2 run carruthers_ros review PATH 3 --full         # every change, not the first 12
    ros2 run carruthers_ros review --recover FILE [-o OUT]

PATH is a recording (a bag directory the audit recorder wrote), one of its MCAP
files, or the directory above recordings (out/audit: the newest one is used).
Messages are decoded with the definitions stored in the recording itself, so an old
recording reads even after the message definitions changed. Truncated or damaged
files are reported as such and what is intact of them is used.

A bag directory is also held against its metadata.yaml: a file it lists that is missing,
or one it does not list (or that the audit recorder did not write), is reported. Recovery
writes a new file and never over the damaged one, nor over any existing file without
--force.

Exit status: 0 every file read is intact; 1 part of the recording is damaged (a file
truncated or corrupt, a listed file missing, metadata.yaml unreadable: what is intact is
still shown; stderr says what is wrong); 2 a file is not an MCAP file, or not one of this
recording, or PATH is no recording, or bad usage (--recover refused); 3 an output file
(--png, --timeline, --html, --diff) could not be written.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Sequence

from carruthers_ros.audit import bag_reader
# The review in parts, each re-exported here where callers found it: reading a recording
# (cycle_record), what a cycle changed (plan_diff), sign-offs and operator requests
# (signoffs), the text (review_text), the pictures and the HTML report (review_html).
from carruthers_ros.audit.cycle_record import (  # noqa: F401
    Cycle, Recorded, damage, integrity, read_cycle, read_recording, recording_files)
from carruthers_ros.audit.plan_diff import (  # noqa: F401
    MOVE_MAX_S, NEAR_TERM_DEFAULT_H, BlockChange, NearTerm, PlanDiff, WindowChange,
    _frozen_reasons, blackout_changes, block_changes, changes, near_term, plan_in_force)
from carruthers_ros.audit.review_html import (  # noqa: F401
    change_counts, html_report, overlay, timeline)
from carruthers_ros.audit.review_text import (  # noqa: F401
    LISTED, change_lines, list_lines, release_lines, show_lines)
from carruthers_ros.audit.signoffs import (  # noqa: F401
    Request, SignOff, operator_requests, released_with, request_lines, signoff_state,
    signoffs, who_asked)


# ------------------------------------------------------------------ command line

def pick(cycles: Sequence[Cycle], which: str) -> Cycle:
    if which == 'last':
        found = [c for c in cycles if c.kind == 'cycle']
        if not found:
            raise SystemExit('review: no planning cycle in this recording')
        return found[-1]
    try:
        k = int(which)
    except ValueError:
        raise SystemExit(f'review: cycle {which!r}: give its # from the list, or "last"')
    if not 1 <= k <= len(cycles):
        raise SystemExit(f'review: no #{k}: the recording has {len(cycles)} files')
    return cycles[k - 1]


EXIT_OK, EXIT_DAMAGED, EXIT_FOREIGN, EXIT_OUTPUT = 0, 1, 2, 3


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='review', description=__doc__.splitlines()[0],
                                     epilog='exit status: 0 intact; 1 part of the recording is '
                                     'damaged or missing; 2 a file is not MCAP or not this '
                                     'recording\'s, PATH is no recording, or bad usage; 3 an '
                                     'output could not be written')
    parser.add_argument('path', help='a recording (bag directory), one of its files, or out/audit')
    parser.add_argument('cycle', nargs='?', help='# of the cycle in the list, or "last"')
    parser.add_argument('--png', help='write the old and the new plan, overlaid on one '
                        'timeline, here')
    parser.add_argument('--timeline', help='write the cycle\'s plan alone (with the power '
                        'regime strip) here')
    parser.add_argument('--html', help='write a self-contained HTML report of the cycle here')
    parser.add_argument('--diff', help='write every change against the plan in force here, '
                        'as JSON')
    parser.add_argument('--full', action='store_true',
                        help='list every change (default: the near term, then '
                        f'{LISTED} of each kind)')
    parser.add_argument('--near-term-h', type=float, default=None,
                        help='the near term, hours from mission time (default: until the '
                        f'freeze the cycle recorded, else {NEAR_TERM_DEFAULT_H:g} h)')
    parser.add_argument('--recover', action='store_true',
                        help='write what is intact of PATH (an MCAP file) to a new file')
    parser.add_argument('-o', '--output', help='--recover: output file '
                        '(default: <name>.recovered.mcap beside it; never PATH itself)')
    parser.add_argument('--force', action='store_true',
                        help='--recover: replace the output file if it exists')
    options = parser.parse_args(argv)
    if options.recover:
        return _recover(options)
    outputs = [p for p in (options.png, options.timeline, options.html, options.diff) if p]
    if options.cycle is None and outputs:
        parser.error('--png/--html/--diff/--timeline need a cycle (its # from the '
                     'list, or "last")')
    for out in outputs:
        why = _unwritable(Path(out))
        if why:
            print(f'review: cannot write {out}: {why}; nothing written', file=sys.stderr)
            return EXIT_OUTPUT
    try:
        cycles = read_recording(options.path)
    except FileNotFoundError as exc:
        print(f'review: {exc}', file=sys.stderr)
        return EXIT_FOREIGN
    status, problems = integrity(options.path, cycles)
    try:
        if options.cycle is None:
            print('\n'.join(list_lines(cycles)))
            return status
        c = pick(cycles, options.cycle)
        print('\n'.join(show_lines(cycles, c, options.full, options.near_term_h)))
        if c.kind == 'foreign':
            return status
        return max(status, _write_outputs(options, cycles, c))
    finally:
        # After the listing, so the reason is the last thing an operator sees.
        for line in problems:
            print(f'review: {line}', file=sys.stderr)


def _recover(options) -> int:
    """--recover: write what is intact of PATH to a new file; refuse what would lose data."""
    try:
        out, found = bag_reader.recover(options.path, options.output, overwrite=options.force)
    except bag_reader.RecoveryRefused as exc:
        print(f'review: not recovered: {exc}', file=sys.stderr)
        return EXIT_FOREIGN
    except OSError as exc:
        print(f'review: not recovered: cannot write {exc.filename or options.output}: '
              f'{exc.strerror or exc}; nothing written', file=sys.stderr)
        return EXIT_OUTPUT
    print(f'{options.path}: {found.summary_line()}')
    print(f'wrote {out}: {len(found.messages)} messages')
    return EXIT_OK if found.messages or found.intact else EXIT_DAMAGED


def _unwritable(path: Path) -> str:
    """Why a file cannot be written at `path` ('' if it can), found before writing anything."""
    if path.is_dir():
        return 'it is a directory'
    parent = path.parent if str(path.parent) else Path('.')
    if not parent.exists():
        return f'no such directory {parent}'
    if not parent.is_dir():
        return f'{parent} is not a directory'
    if path.exists() and not os.access(path, os.W_OK):
        return 'permission denied'
    if not path.exists() and not os.access(parent, os.W_OK | os.X_OK):
        return f'permission denied in {parent}'
    return ''


def _write_outputs(options, cycles: Sequence[Cycle], c: Cycle) -> int:
    """Write the files asked for; return 1 where a picture could not be drawn, 3 not written."""
    status = EXIT_OK
    diff = changes(cycles, c, options.near_term_h)

    def failed(what: str, path, exc: OSError) -> None:
        nonlocal status
        print(f'review: cannot write {path} ({what}): {exc.strerror or exc}', file=sys.stderr)
        status = max(status, EXIT_OUTPUT)

    if options.diff:
        try:
            Path(options.diff).write_text(json.dumps(diff.as_dict(), indent=1) + '\n')
            print(f'diff: {options.diff} ({len(diff.blocks)} block and '
                  f'{len(diff.blackouts or [])} blackout changes)')
        except OSError as exc:
            failed('the diff', options.diff, exc)
    png = Path(options.png) if options.png else None
    if options.html and png is None:
        png = Path(options.html).with_suffix('.png')
    if png is not None:
        try:
            overlay(cycles, c, png, diff)
            print(f'overlay: {png}')
        except (ValueError, KeyError) as exc:
            print(f'review: no overlay picture: {exc}', file=sys.stderr)
            status = max(status, EXIT_DAMAGED)
            png = None
        except OSError as exc:
            failed('the overlay picture', png, exc)
            png = None
    if options.timeline:
        try:
            timeline(c, Path(options.timeline))
            print(f'timeline: {options.timeline}')
        except (ValueError, KeyError) as exc:
            print(f'review: no timeline: {exc}', file=sys.stderr)
            status = max(status, EXIT_DAMAGED)
        except OSError as exc:
            failed('the timeline', options.timeline, exc)
    if options.html:
        try:
            print(f'report: {html_report(cycles, c, Path(options.html), png, diff)}')
        except OSError as exc:
            failed('the report', options.html, exc)
    return status


if __name__ == '__main__':
    sys.exit(main())
