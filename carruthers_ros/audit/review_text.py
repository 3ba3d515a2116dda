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
"""The review's text: the cycle list, one cycle in full, the changes, the release."""

from __future__ import annotations

import json
import math
from typing import Dict, List, Optional, Sequence

from carruthers_ros.audit import bag_format
from carruthers_ros.audit.cycle_record import _iso, Cycle
from carruthers_ros.audit.plan_diff import changes, PlanDiff, WindowChange
from carruthers_ros.audit.signoffs import request_lines, signoff_state
from carruthers_ros.interfaces.content_hash import schedule_content_hash
from carruthers_ros.interfaces.topics import BLACKOUT_UPDATE, BLACKOUT_UPDATE_RESULT


LISTED = 12                    # changes listed per kind without --full


def _method_of(fin, cand, record: Dict[str, str]) -> str:
    """Return a candidate's method: its own, else the cycle's (rollout episodes name none)."""
    return (str(getattr(cand, 'method', '') or '') or str(getattr(fin, 'method', '') or '')
            or record.get('method') or record.get('planner') or '?')


def _j(value) -> str:
    return 'n/a' if value is None or (isinstance(value, float) and math.isnan(value)) \
        else f'{value:.3f}'


def _validation(c: Cycle) -> str:
    reports = c.reports
    if not reports:
        return '-'
    return ', '.join(f'{name} {"ok" if r.ok else f"{len(r.violations)} violations"}'
                     for name, r in sorted(reports.items()))


def list_lines(cycles: Sequence[Cycle]) -> List[str]:
    rows = [('#', 'file', 'kind', 'cycle', 'rev', 'method', 'J', 'feasible', 'validation',
             'outcome', 'plan sha256', 'file status')]
    for c in cycles:
        cand = c.candidate
        plan = c.new_plan
        rows.append((str(c.index), c.path.name, c.kind,
                     str(c.cycle_id) if c.cycle_id is not None else '-',
                     str(c.revision) if c.revision is not None else '-',
                     cand.method if cand is not None else (c.meta.get('planner') or '-'),
                     _j(cand.cost) if cand is not None else '-',
                     ('yes' if cand.feasibility == 1 else 'NO') if cand is not None else '-',
                     _validation(c),
                     (c.outcome + (', no plan' if c.unfinished else '')) if c.kind == 'cycle'
                     else '-',
                     schedule_content_hash(plan)[:12] if plan is not None else '-',
                     'ok' if c.scan.intact else c.scan.status.upper()))
    widths = [max(len(r[k]) for r in rows) for k in range(len(rows[0]))]
    lines = ['  '.join(v.ljust(w) for v, w in zip(r, widths)).rstrip() for r in rows]
    for c in cycles:
        if not c.scan.intact:
            lines.append(f'#{c.index} {c.path.name}: {c.scan.summary_line()}')
            if c.in_progress and c.scan.status == 'truncated':
                lines.append(f'#{c.index} {c.path.name}: metadata.yaml names it as a file '
                             'being written: the recorder is still writing it, or it stopped')
        for err in c.decode_errors[:5]:
            lines.append(f'#{c.index} {c.path.name}: cannot decode {err}')
    return lines


def _plan_changes_lines(fin) -> List[str]:
    """Return the replan's change report: per region, blocks kept, moved, removed and added."""
    try:
        changes = json.loads(fin.plan_changes_json)
        counts = changes['counts']
    except (ValueError, KeyError, TypeError) as exc:
        return [f'replan: unreadable change report ({exc})']
    out = [f'replan: mission time {_iso(fin.mission_time)} UTC, uplink lead '
           f'{fin.uplink_lead_s / 3600:g} h (blocks before {changes.get("freeze_s", 0)} s '
           f'from t0 frozen); J {changes.get("cost_before", float("nan")):.4f} -> '
           f'{changes.get("cost_after", float("nan")):.4f}']
    for region in ('frozen', 'near_change', 'elsewhere'):
        c = counts.get(region, {})
        approved = c.get('kept', 0) + c.get('moved', 0) + c.get('removed', 0)
        out.append(f'  {region.replace("_", " "):<12} {c.get("kept", 0):4d} of {approved:4d} '
                   f'approved blocks kept, {c.get("moved", 0)} moved, '
                   f'{c.get("removed", 0)} removed, {c.get("added", 0)} added')
        for kind in ('moved', 'removed', 'added'):
            listed = changes.get('blocks', {}).get(region, {}).get(kind, [])
            if listed and region != 'elsewhere' or listed and len(listed) <= LISTED:
                out.append(f'    {kind}: ' + ', '.join(listed))
    return out


def release_lines(cycles: Sequence[Cycle], c: Cycle) -> List[str]:
    """Return the content hash of the cycle's plan and its sign-off state.

    The hash is what a sign-off signs.
    """
    plan = c.new_plan
    if plan is None:
        return ['release: no plan in this file, nothing to sign']
    what = ('the approved schedule' if c.approved is not None
            else 'the candidate, NOT approved: not for sign-off')
    digest = schedule_content_hash(plan)
    return ([f'release: content sha256 {digest} ({what} of planning cycle '
             f'{plan.planning_cycle_id}, {len(plan.blocks)} blocks)']
            + ['  ' + line for line in signoff_state(cycles, digest)])


def change_lines(diff: PlanDiff, full: bool = False) -> List[str]:
    """Return the diff as text: near-term changes first, flagged; then the rest by kind.

    The first LISTED of each unless `full`.
    """
    if diff.against is None:
        return ['changes: nothing earlier to compare with (no approved plan in force)']
    out = [f'changes against {diff.against}:']
    if not diff.new_plan:
        out.append(f'  NO NEW PLAN: the cycle is {diff.outcome or "unfinished"} and this file '
                   f'holds no schedule of it; the plan in force stays planning cycle '
                   f'{diff.base_cycle_id} (J {_j(diff.cost_before)}). Only its inputs changed:')
    if diff.config_changed:
        out.append('  the constraint configuration changed')
    nt = diff.near_term
    if nt is not None:
        near = diff.near
        out.append(f'  NEAR TERM {_iso(nt.start)} .. {_iso(nt.end)} UTC ({nt.source}): '
                   + (f'{len(near)} change(s), listed first' if near else 'no change'))
        for w in near:
            if isinstance(w, WindowChange):
                out.append(f'  ! blackout {w.change}: {w.line()}')
            else:
                out.append(f'  ! {w.change}: {w.line()}')
    if diff.blackouts is None:
        out.append('  blackouts: the revision of the plan in force is not in this recording')
    else:
        for w in diff.blackouts:
            if not w.near_term:
                out.append(f'  blackout {w.change}: {w.line()}')
    if not diff.new_plan:
        return out
    moved_ids = {b.block_id for b in diff.of('moved')}
    out.append(f'  blocks: {len(diff.of("added"))} added, {len(diff.of("removed"))} removed, '
               f'{len(diff.of("moved"))} moved ({len(moved_ids)} distinct activity blocks), '
               f'{diff.kept} kept; J {_j(diff.cost_before)} -> {_j(diff.cost_after)}')
    for kind in ('removed', 'moved', 'added'):
        rest = [b for b in diff.of(kind) if not b.near_term]
        shown = rest if full else rest[:LISTED]
        for b in shown:
            out.append(f'    {kind}: {b.line()}')
        if len(rest) > len(shown):
            out.append(f'    {kind}: ... {len(rest) - len(shown)} more (--full lists them, '
                       '--diff FILE writes every change as JSON)')
    return out


def _file_lines(c: Cycle) -> List[str]:
    """Return the cycle's file, its kind and whether the file is intact."""
    out = [f'#{c.index} {c.path}  ({c.kind}; file {"ok" if c.scan.intact else c.scan.status})']
    if not c.scan.intact:
        out.append(f'  WARNING: {c.scan.summary_line()}')
    return out


def _record_lines(c: Cycle) -> List[str]:
    """Return the cycle's ids, when it was recorded, its outcome and the files before it."""
    meta = c.record
    out = [f'  planning cycle {c.cycle_id}, scheduler run '
           f'{meta.get("scheduler_run_id") or "?"}'
           f'; recorded {meta.get("opened_utc", "?")} .. {c.end.get("closed_utc", "(open)")};'
           f' outcome: {c.outcome}'
           + (f': {c.end["reason"]}' if c.end.get('reason') else '')
           + (' — UNFINISHED: no plan of this cycle in the file' if c.unfinished else '')]
    if meta.get('previous_file') or meta.get('previous_cycle_file'):
        out.append(f'  previous file {meta.get("previous_file") or "-"}'
                   + (f', previous cycle {meta.get("previous_cycle_id")} in '
                      f'{meta["previous_cycle_file"]}' if meta.get('previous_cycle_file') else ''))
    if c.carried:
        out.append('  carried from before the file opened: ' + ', '.join(
            f'{x.get("topic")} (received {bag_format.utc(int(x.get("received_ns") or 0))})'
            for x in c.carried))
    return out


def _inputs_lines(c: Cycle) -> List[str]:
    """Return the constraint set and blackout revision planned on, and the blackout updates."""
    cs, bs = c.constraint_set, c.blackout_set
    out = ['inputs:']
    if cs is not None:
        out.append(f'  constraint set revision {cs.revision}: {cs.scenario_name}, '
                   f'{_iso(cs.horizon_start)} .. {_iso(cs.horizon_end)} UTC, '
                   f'config sha256 {cs.config_sha256[:16]}')
    else:
        out.append('  constraint set: not in this file')
    if bs is not None:
        out.append(f'  blackout revision {bs.revision} ({bs.reason}): {len(bs.windows)} windows')
        for w in bs.windows:
            out.append(f'    {w.id:<28} {w.reason:<14} {_iso(w.start)} UTC  '
                       f'{w.duration_s / 3600:5.1f} h')
    for m in c.on(BLACKOUT_UPDATE):
        u = m.msg
        out.append(f'  blackout update {u.update_id} by {u.operator_id} against revision '
                   f'{u.base_revision}: {u.reason}')
    for m in c.on(BLACKOUT_UPDATE_RESULT):
        r = m.msg
        out.append(f'    -> {"accepted" if r.accepted else "REJECTED"}, revision {r.revision}'
                   f'{": " + r.reason if r.reason else ""}')
    return out


def _planner_lines(c: Cycle) -> List[str]:
    """Return the planner and its settings, the policy and training config it used."""
    meta = c.record
    st = c.started or c.finished
    out = ['planner:']
    if st is not None:
        out.append(f'  {st.planner} (heuristic {st.heuristic}, variants {st.variants}, '
                   f'rollouts {st.rollouts}, seed {st.seed}, '
                   f'warm-start steps {st.warm_start_steps})')
    else:
        out.append(f'  {meta.get("planner", "?")} (no PlanningCycle record in this file)')
    if meta.get('policy_path') or meta.get('policy_sha256'):
        out.append(f'  policy {meta.get("policy_path") or "(shipped)"} '
                   f'sha256 {meta.get("policy_sha256") or "?"}')
    if meta.get('training_config_sha256'):
        out.append(f'  training config sha256 {meta["training_config_sha256"]}')
    return out


def _progress_lines(c: Cycle) -> List[str]:
    """Return the planner's status messages in order, or nothing when it sent none."""
    phases = [m.msg for m in c.statuses]
    if not phases:
        return []
    out = ['progress:']
    for s in phases:
        out.append(f'  {_iso(s.header.stamp)}  {s.phase:<10} {100 * s.progress:3.0f}%  '
                   f'{s.message}')
    return out


def _result_lines(c: Cycle) -> List[str]:
    """Return what the planner finished with: plan changes, notes, and its candidates."""
    fin = c.finished
    if fin is None:
        return []
    out = []
    if fin.plan_changes_json:
        out += _plan_changes_lines(fin)
    if list(fin.notes):
        out.append('planner notes:')               # warm start, fallback, plan stability
        out += [f'  {n}' for n in fin.notes]
    if fin.candidates:
        out.append(f'candidates ({len(fin.candidates)}; chosen: '
                   f'{fin.chosen_candidate if fin.chosen_candidate >= 0 else "none"}):')
        for k, cand in enumerate(fin.candidates):
            mark = '*' if k == fin.chosen_candidate else ' '
            out.append(f' {mark} {cand.index:>3}  seed {cand.seed:<6} '
                       f'{_method_of(fin, cand, c.record):<22} '
                       f'J {_j(cand.cost):>8}  {"feasible" if cand.feasible else "infeasible"}'
                       + (f' ({cand.n_violations}: {", ".join(cand.violated_constraints)})'
                          if cand.n_violations else '') + f'  {cand.n_blocks} blocks')
    else:
        out.append(f'cycle {fin.event}: {fin.message}')
    return out


def _schedule_lines(c: Cycle) -> List[str]:
    """Return the chosen schedule in one line, or why the file has none."""
    cand = c.candidate
    if cand is not None:
        images = sum(len(b.nfi_images) + len(b.wfi_images) for b in cand.blocks)
        return [f'schedule: {cand.method}, J = {_j(cand.cost)}, {len(cand.blocks)} blocks, '
                f'{images} images, scheduler check: '
                f'{"feasible" if cand.feasibility == 1 else "INFEASIBLE"}']
    return ['schedule: none in this file'
            + (f' (the cycle is {c.outcome})' if c.kind == 'cycle' else '')]


def _validation_lines(c: Cycle) -> List[str]:
    """Return each validator's verdict with its first violations."""
    out = ['validation:']
    for name, r in sorted(c.reports.items()):
        out.append(f'  {name}: {"ok" if r.ok else "REJECTED"}, {len(r.checks_run)} checks, '
                   f'{len(r.violations)} violations ({r.elapsed_s:.1f} s)')
        for v in r.violations[:10]:
            out.append(f'    {v.constraint}: {v.message}')
        if len(r.violations) > 10:
            out.append(f'    ... {len(r.violations) - 10} more')
    if not c.reports:
        out.append('  no report in this file')
    return out


def _approval_lines(c: Cycle) -> List[str]:
    """Return the approval decision and each validator's verdict in it."""
    d = c.decision
    return ['approval: ' + (f'{"APPROVED" if d.approved else "not approved"} ({d.reason}); '
                            + ', '.join(f'{n} {"ok" if v else "rejected"}'
                                        for n, v in zip(d.validators, d.verdicts))
                            if d is not None else 'no decision in this file')]


def show_lines(cycles: Sequence[Cycle], c: Cycle, full: bool = False,
               near_term_h: Optional[float] = None) -> List[str]:
    """Return the review of one cycle: its record, inputs, planner, schedule and verdicts."""
    out = _file_lines(c)
    if c.kind == 'foreign':
        return out
    diff = changes(cycles, c, near_term_h) if c.kind == 'cycle' else None
    out += (_record_lines(c) + (request_lines(cycles, c, diff) if diff is not None else [])
            + _inputs_lines(c) + _planner_lines(c) + _progress_lines(c)
            + _result_lines(c) + _schedule_lines(c) + _validation_lines(c)
            + _approval_lines(c))
    if diff is not None:
        out += release_lines(cycles, c)
        out += change_lines(diff, full)
    return out


__all__ = ['LISTED', 'change_lines', 'list_lines', 'release_lines', 'show_lines']
