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
"""The review's pictures and HTML report: a cycle's timeline, the plan overlay, the page."""

from __future__ import annotations

import base64
import html
import json
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

from carruthers_ros.audit.cycle_record import _iso, _t, Cycle
from carruthers_ros.audit.plan_diff import changes, plan_in_force, PlanDiff, WindowChange
from carruthers_ros.audit.plots import (plan_overlay, PlotBlock, PlotMove, PlotWindow,
                                        schedule_timeline)
from carruthers_ros.audit.review_text import _j, _method_of, LISTED, release_lines, show_lines
from carruthers_ros.audit.signoffs import signoff_state, signoffs, who_asked


def timeline(c: Cycle, path: Path, schedule=None) -> Path:
    """Draw the cycle's schedule alone against time (plots.schedule_timeline).

    With the power regime of the pointed target, rebuilt from the constraint set and blackout
    revision recorded with it.
    """
    import yaml
    # lazy: convert needs the ROS message packages, which reading a recording does not
    from carruthers_ros.interfaces.convert import blackout_set_from_msg, placements_from_msg
    # lazy: loads astropy, which listing and reading cycles does not need
    from carruthers_ros.model.scenario import load_scenario
    cs, bs = c.constraint_set, c.blackout_set
    schedule = schedule if schedule is not None else c.candidate
    if cs is None or schedule is None:
        raise ValueError(f'#{c.index}: the file holds no '
                         f'{"constraint set" if cs is None else "schedule"} to draw')
    iso = '%Y-%m-%dT%H:%M:%SZ'
    scenario = load_scenario(cs.scenario_name or None, config=yaml.safe_load(cs.config_yaml),
                             start_utc=datetime.fromtimestamp(_t(cs.horizon_start),
                                                              timezone.utc).strftime(iso),
                             end_utc=datetime.fromtimestamp(_t(cs.horizon_end),
                                                            timezone.utc).strftime(iso))
    if bs is not None:
        scenario = scenario.with_blackouts(blackout_set_from_msg(scenario, bs))
    return schedule_timeline(scenario, placements_from_msg(scenario, schedule), Path(path),
                             f'planning cycle {c.cycle_id}, blackout revision '
                             f'{schedule.blackout_revision}: {schedule.method}, '
                             f'J = {_j(schedule.cost)}, {len(schedule.blocks)} activity blocks')


def _plot_blocks(schedule, changed: Dict[Tuple[str, float], str]) -> List[PlotBlock]:
    out = []
    for blk in (schedule.blocks if schedule is not None else []):
        images: Dict[str, List[Tuple[float, float]]] = {}
        for img in list(blk.nfi_images) + list(blk.wfi_images):
            images.setdefault(img.channel, []).append((_t(img.start),
                                                       _t(img.start) + img.duration_s))
        out.append(PlotBlock(blk.id, blk.kind, images,
                             changed.get((blk.id, _t(blk.start)), 'kept')))
    return out


def overlay(cycles: Sequence[Cycle], c: Cycle, path: Path,
            diff: Optional[PlanDiff] = None) -> Path:
    """Draw the plan in force and the cycle's new plan on one timeline (plots.plan_overlay).

    Drawn from the recorded messages alone, with the changed blackout windows and the near term
    marked.
    """
    diff = diff if diff is not None else changes(cycles, c)
    base, found_in = plan_in_force(cycles, c)
    new = c.new_plan
    if base is None and new is None:
        raise ValueError(f'#{c.index}: no plan in force and no new plan to draw')
    old_changed = {(b.block_id, b.old_start): b.change for b in diff.blocks
                   if b.old_start is not None}
    new_changed = {(b.block_id, b.new_start): b.change for b in diff.blocks
                   if b.new_start is not None}
    ref = new if new is not None else base
    horizon = (_t(ref.horizon_start), _t(ref.horizon_end))
    windows: List[PlotWindow] = []
    changed = {w.window_id: w for w in diff.blackouts or []}
    for w in (c.blackout_set.windows if c.blackout_set is not None else []):
        kind = changed[w.id].change if w.id in changed else 'same'
        windows.append(PlotWindow(w.id, w.reason, _t(w.start), _t(w.start) + w.duration_s,
                                  {'same': 'same', 'added': 'added', 'moved': 'moved_to'}[kind]))
    for w in changed.values():
        if w.change in ('moved', 'removed'):
            windows.append(PlotWindow(w.window_id, w.reason, w.old_start,
                                      w.old_start + w.old_duration_s,
                                      'moved_from' if w.change == 'moved' else 'removed'))
    moves = [PlotMove(b.block_id, b.old_start, b.new_start, b.near_term) for b in diff.blocks]
    nt = diff.near_term
    counts = ', '.join(f'{len(diff.of(k))} {k}' for k in ('added', 'removed', 'moved'))
    if new is None:
        title = (f'planning cycle {c.cycle_id} is {c.outcome} (no new plan): the plan in force, '
                 f'planning cycle {base.planning_cycle_id}, J = {_j(base.cost)}')
    elif base is None:
        title = (f'planning cycle {c.cycle_id}: {new.method}, J = {_j(new.cost)}, '
                 f'{len(new.blocks)} blocks (no plan in force to compare with)')
    else:
        title = (f'planning cycle {base.planning_cycle_id} (revision {base.blackout_revision}, '
                 f'J = {_j(base.cost)}) -> planning cycle {c.cycle_id} (revision '
                 f'{new.blackout_revision}, J = {_j(new.cost)}): {counts}, {diff.kept} kept; '
                 f'sha256 {diff.content_sha256[:12]}')
    return plan_overlay(horizon, _plot_blocks(base, old_changed), _plot_blocks(new, new_changed),
                        windows, moves, Path(path), title,
                        (nt.start, nt.end) if nt is not None else None,
                        labels=(f'plan in force (cycle {base.planning_cycle_id})'
                                if base is not None else 'no plan in force',
                                f'cycle {c.cycle_id}' if new is not None else 'no new plan'))


_CSS = """body{font-family:system-ui,sans-serif;margin:1.2em 2em;max-width:1200px;color:#222}
h1{font-size:1.3em;margin:.2em 0 .5em}h2{font-size:1.1em;margin-top:1.6em;
border-bottom:1px solid #ccc}table{border-collapse:collapse;font-size:.9em}
td,th{border:1px solid #ddd;padding:2px 8px;text-align:left}th{background:#f3f3f3}
.bad{color:#b00020;font-weight:bold}.ok{color:#1b5e20}.near{background:#fff3e0}
pre{background:#f7f7f7;padding:.6em;overflow-x:auto}img{max-width:100%}
.summary{display:grid;grid-template-columns:1fr 1fr;gap:.4em 1.6em;font-size:.92em}
.summary h2{margin:.4em 0 .3em;font-size:1em}.summary p{margin:.2em 0}
.summary ul{margin:.2em 0;padding-left:1.2em}.summary .wide{grid-column:1 / 3}"""


def _table(head: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    e = html.escape
    return ('<table><tr>' + ''.join(f'<th>{e(str(h))}</th>' for h in head) + '</tr>'
            + ''.join('<tr>' + ''.join(f'<td>{e(str(v))}</td>' for v in r) + '</tr>'
                      for r in rows) + '</table>')


def change_counts(c: Cycle, diff: PlanDiff) -> List[Tuple[str, int, int, int, int]]:
    """(region, kept, moved, removed, added) per region of the replan, the frozen day first.

    From the cycle's own change report; without one, the diff against the plan in force.
    """
    fin = c.finished
    try:
        counts = json.loads(getattr(fin, 'plan_changes_json', '') or '{}')['counts']
        rows = [(region.replace('_', ' '), *(int(counts.get(region, {}).get(k, 0))
                                             for k in ('kept', 'moved', 'removed', 'added')))
                for region in ('frozen', 'near_change', 'elsewhere')]
        return rows
    except (ValueError, KeyError, TypeError, AttributeError):
        pass
    if diff.against is None or not diff.new_plan:
        return []
    near = [b for b in diff.blocks if b.near_term]
    far = [b for b in diff.blocks if not b.near_term]

    def row(name, items, kept):
        return (name, kept, *(sum(b.change == k for b in items)
                              for k in ('moved', 'removed', 'added')))
    return [row('near term', near, 0), row('all', far + near, diff.kept)]


def _summary_html(cycles: Sequence[Cycle], c: Cycle, diff: PlanDiff) -> str:
    """Return the first screen: what changed, who asked, approved and signed, the near term."""
    e = html.escape
    out = ['<div class="summary">']
    # What changed.
    out.append('<div><h2>What changed</h2>')
    if diff.against is None:
        out.append('<p>Nothing earlier to compare with: no approved plan in force.</p>')
    else:
        out.append(f'<p>Against {e(diff.against)}; J {_j(diff.cost_before)} &rarr; '
                   f'{_j(diff.cost_after)}.'
                   + ('' if diff.new_plan else ' <span class="bad">No new plan: the plan in '
                      'force stays.</span>') + '</p>')
        rows = change_counts(c, diff)
        if rows:
            out.append(_table(('region', 'kept', 'moved', 'removed', 'added'), rows))
        windows = diff.blackouts or []
        if windows:
            out.append('<p>Blackouts: ' + '; '.join(
                e(f'{w.change} {w.window_id} ({w.reason})') for w in windows[:6])
                + (f'; {len(windows) - 6} more' if len(windows) > 6 else '') + '</p>')
    out.append('</div>')
    # Who asked.
    asked, refused = who_asked(cycles, c, diff)
    out.append('<div><h2>Who asked</h2>')
    if not asked:
        out.append(f'<p>No recorded operator request made blackout revision '
                   f'{e(str(c.revision))}: the configured blackouts.</p>')
    else:
        out.append(_table(('operator', 'request id', 'via', 'asked for', 'reason', 'verdict',
                           'signature'),
                          [(q.operator_id, q.request_id, ', '.join(q.via)
                            + (f' (+{q.repeats} repeat)' if q.repeats else ''), q.change(),
                            q.reason or '-', f'accepted: revision {q.revision}'
                            + ('; goal cancelled' if q.cancelled else ''), q.signature_state)
                           for q in asked]))
        for q in refused:
            out.append(f'<p class="bad">Refused meanwhile: {e(q.operator_id)} request '
                       f'{e(q.request_id)}: {e(q.verdict)}</p>')
    out.append('</div>')
    # Who approved.
    d = c.decision
    out.append('<div><h2>Who approved</h2>')
    if d is None:
        out.append('<p class="bad">No approval decision in this file.</p>')
    else:
        out.append(f'<p class="{"ok" if d.approved else "bad"}">'
                   f'{"APPROVED" if d.approved else "NOT APPROVED"}: {e(str(d.reason))}</p>')
        approval = getattr(d, 'approval', None)
        signer = str(getattr(approval, 'approver_id', '') or '')
        if signer:
            sig = str(getattr(approval, 'signature', '') or '')
            out.append(f'<p>Signed by the approver {e(signer)}'
                       + (f' (HMAC-SHA256 {e(sig[:12])}...)' if sig else ' (unsigned)')
                       + f' for content sha256 {e(str(approval.content_sha256)[:12])}, blackout '
                       f'revision {e(str(approval.blackout_revision))}.</p>')
        reports = c.reports
        out.append(_table(('validator', 'verdict', 'violations'), [
            (n, 'ok' if v else 'rejected',
             len(reports[n].violations) if n in reports else '-')
            for n, v in zip(d.validators, d.verdicts)]))
    out.append('</div>')
    # Who signed.
    out.append('<div><h2>Who signed</h2>')
    if c.approved is None:
        out.append('<p>Nothing to sign: the cycle has no approved schedule.</p>')
    else:
        found = [x for x in signoffs(cycles, diff.content_sha256) if x.for_this_plan]
        state = signoff_state(cycles, diff.content_sha256)
        out.append(f'<p>{e(state[0].replace("sign-off: ", ""))}</p>')
        if found:
            out.append(_table(('operator', 'team', 'verdict', 'reason'), [
                (x.fields.get('operator_id', ''), x.fields.get('team', ''),
                 x.fields.get('verdict', ''), x.fields.get('reason', '')) for x in found]))
    out.append('</div>')
    # The near term.
    nt = diff.near_term
    out.append('<div class="wide"><h2>Near term (frozen)</h2>')
    if nt is None:
        out.append('<p>No near term to flag (no plan in force, or no mission time).</p>')
    else:
        near = diff.near
        out.append(f'<p>{e(_iso(nt.start))} .. {e(_iso(nt.end))} UTC ({e(nt.source)}): '
                   + (f'<span class="bad">{len(near)} change(s)</span>' if near
                      else '<span class="ok">no change</span>') + '</p>')
        if near:
            out.append('<ul>' + ''.join(
                f'<li class="near">{"blackout " if isinstance(x, WindowChange) else ""}'
                f'{e(x.change)}: {e(x.line())}</li>' for x in near[:LISTED]) + '</ul>'
                + (f'<p>{len(near) - LISTED} more in the table below.</p>'
                   if len(near) > LISTED else ''))
    out.append('</div></div>')
    return '\n'.join(out)


def html_report(cycles: Sequence[Cycle], c: Cycle, path: Path, png: Optional[Path] = None,
                diff: Optional[PlanDiff] = None) -> Path:
    """Write a self-contained HTML page of one cycle.

    The text review, tables (every change, the near term first), and the overlay picture embedded
    as data.
    """
    e = html.escape
    diff = diff if diff is not None else changes(cycles, c)
    parts = [f'<!DOCTYPE html><html><head><meta charset="utf-8"><title>Planning cycle '
             f'{c.cycle_id} — audit review</title><style>{_CSS}</style></head><body>',
             f'<h1>Planning cycle {c.cycle_id} (#{c.index}, {e(c.path.name)}): '
             f'{e(c.outcome)}{" — unfinished, no plan" if c.unfinished else ""}</h1>']
    if not c.scan.intact:
        parts.append(f'<p class="bad">File {e(c.scan.status)}: {e(c.scan.summary_line())}</p>')
    if c.kind == 'cycle':
        parts.append(_summary_html(cycles, c, diff))
    parts.append('<h2>Release</h2><pre>' + e('\n'.join(release_lines(cycles, c))) + '</pre>')
    if png is not None and Path(png).is_file():
        data = base64.b64encode(Path(png).read_bytes()).decode()
        parts.append(f'<h2>Old and new plan</h2><img alt="old and new plan on one timeline" '
                     f'src="data:image/png;base64,{data}">')
    if diff.against is not None:
        nt = diff.near_term
        parts.append(f'<h2>Changes against {e(diff.against)}</h2>')
        if nt is not None:
            parts.append(f'<p>Near term: {e(_iso(nt.start))} .. {e(_iso(nt.end))} UTC '
                         f'({e(nt.source)}); near-term changes first, marked.</p>')
        rows = [('NEAR' if w.near_term else '', 'blackout ' + w.change, w.window_id, w.reason,
                 _iso(w.old_start) if w.old_start is not None else '',
                 _iso(w.new_start) if w.new_start is not None else '')
                for w in diff.blackouts or []]
        rows += [('NEAR' if b.near_term else '', b.change, b.block_id, b.kind,
                  _iso(b.old_start) if b.old_start is not None else '',
                  _iso(b.new_start) if b.new_start is not None else '')
                 for b in diff.blocks]
        parts.append(_table(('', 'change', 'id', 'kind / reason', 'old start UTC',
                             'new start UTC'), rows))
    fin = c.finished
    if fin is not None and fin.candidates:
        record = c.record
        parts.append('<h2>Candidates</h2>' + _table(
            ('', 'index', 'seed', 'method', 'J', 'feasible', 'violations', 'blocks', 'wall s'),
            [('chosen' if k == fin.chosen_candidate else '', x.index, x.seed,
              _method_of(fin, x, record), _j(x.cost),
              'yes' if x.feasible else 'no',
              f'{x.n_violations} {", ".join(x.violated_constraints)}'.strip(), x.n_blocks,
              f'{x.wall_s:.1f}') for k, x in enumerate(fin.candidates)]))
    reports = c.reports
    if reports:
        rows = []
        for name, r in sorted(reports.items()):
            rows += [(name, v.constraint, v.message, _iso(v.time), f'{v.amount:g}')
                     for v in r.violations] or [(name, '-', 'no violation', '', '')]
        parts.append('<h2>Validation</h2>' + _table(('validator', 'constraint', 'message',
                                                      'time UTC', 'amount'), rows))
    bs = c.blackout_set
    if bs is not None:
        parts.append(f'<h2>Blackout revision {bs.revision}</h2>' + _table(
            ('id', 'reason', 'start UTC', 'hours'),
            [(w.id, w.reason, _iso(w.start), f'{w.duration_s / 3600:.1f}') for w in bs.windows]))
    parts.append('<h2>Record</h2>' + _table(('key', 'value'), sorted(c.record.items())))
    parts.append('<h2>Review</h2><pre>' + e('\n'.join(show_lines(cycles, c, full=True)))
                 + '</pre>')
    parts.append('</body></html>')
    path = Path(path)
    path.write_text('\n'.join(parts))
    return path


__all__ = ['change_counts', 'html_report', 'overlay', 'timeline']
