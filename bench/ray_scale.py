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
r"""Sweeps on Ray, measured (issue 21, docs/scale.md).

    .venv/bin/python bench/ray_scale.py two-node     # docs/scale-two-node.md
    .venv/bin/python bench/ray_scale.py overhead     # runs/bench/scale/overhead-*.json

* ``two-node``: a Ray cluster of two nodes on this host, a head and a worker, each started
  with `ray start` on 127.0.0.1 (carruthers_ros.tools.ray_node, in the foreground, stopped
  by its pid), runs config/sweeps/smoke.yaml through `drl sweep`'s code; Ray's own task
  list (ray.util.state.list_tasks) says which node ran each task, and `ss` that every
  socket of both nodes is on loopback. The report goes to docs/scale-two-node.md.
* ``overhead``: the results page's quick-profile trainings (config/sweeps/quick.yaml: one
  month, profile small, 40,000 steps, seeds 0 and 1) run once one after the other in one
  process (``--sequential``) and once as Ray tasks on a local 2-CPU instance, each in a
  fresh process of its own (``--order`` says which first); the wall times and their
  ratio go to runs/bench/scale/overhead-<time>.json.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import pathlib
import secrets
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from typing import Dict, List

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.common import process_tree, short_commit  # noqa: E402

OUT = ROOT / 'runs' / 'bench' / 'scale'
DOC = ROOT / 'docs' / 'scale-two-node.md'


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def _wait_port(port: int, proc: subprocess.Popen, log: pathlib.Path, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f'the Ray node exited: {log.read_text()[-2000:]}')
        try:
            socket.create_connection(('127.0.0.1', port), timeout=1).close()
            return
        except OSError:
            time.sleep(0.5)
    raise TimeoutError(f'nothing listened on 127.0.0.1:{port} within {timeout:.0f} s')


def _sockets(pids: List[int]) -> List[str]:
    ss = subprocess.run(['ss', '-tanpH'], capture_output=True, text=True).stdout
    return [line for line in ss.splitlines() if any(f'pid={p},' in line for p in pids)]


def _off_loopback(lines: List[str]) -> List[str]:
    wrong = []
    for line in lines:
        ends = [e for e in line.split()[3:5] if e not in ('*:*', '0.0.0.0:*')]
        if any(not (e.startswith('127.0.0.1:') or e.startswith('[::ffff:127.0.0.1]:'))
               for e in ends):
            wrong.append(line)
    return wrong


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()                       # the node's one foreground pid
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)


def two_node(opt) -> int:
    from carruthers_ros.drl.cluster import connect, disconnect
    from carruthers_ros.drl.sweep import load_sweep, run_sweep, task_nodes
    tmp = pathlib.Path(tempfile.mkdtemp(prefix='r21c-', dir='/tmp'))
    token = tmp / 'token'
    token.write_text(secrets.token_hex(32))
    token.chmod(0o600)
    auth = {'RAY_AUTH_MODE': 'token', 'RAY_AUTH_TOKEN_PATH': str(token),
            'RAY_USAGE_STATS_ENABLED': '0'}
    env = dict(os.environ, **auth, PYTHONPATH=str(ROOT))
    os.environ.update(auth)                    # this driver joins with the same token
    port, dash = _free_port(), _free_port()
    address = f'127.0.0.1:{port}'
    node = [sys.executable, '-m', 'carruthers_ros.tools.ray_node', 'start',
            '--node-ip-address=127.0.0.1', '--num-cpus=1', '--block']
    head_cmd = node + ['--head', f'--port={port}', f'--temp-dir={tmp / "session"}',
                       '--include-dashboard=true', '--dashboard-host=127.0.0.1',
                       f'--dashboard-port={dash}']
    worker_cmd = node + [f'--address={address}']
    head_log, worker_log = tmp / 'head.log', tmp / 'worker.log'
    lines: List[str] = []
    started = time.perf_counter()
    with open(head_log, 'w') as hl:
        head = subprocess.Popen(head_cmd, env=env, stdout=hl, stderr=subprocess.STDOUT)
    worker = None
    connection = None
    try:
        _wait_port(port, head, head_log, 90)
        with open(worker_log, 'w') as wl:
            worker = subprocess.Popen(worker_cmd, env=env, stdout=wl, stderr=subprocess.STDOUT)
        connection = connect(address)
        import ray
        deadline = time.monotonic() + 90
        while len([n for n in ray.nodes() if n['Alive']]) < 2:
            if time.monotonic() > deadline or worker.poll() is not None:
                raise RuntimeError(f'the worker node did not join: '
                                   f'{worker_log.read_text()[-2000:]}')
            time.sleep(0.5)
        nodes = {n['NodeID']: ('head' if n['Resources'].get('node:__internal_head__')
                               else 'worker') for n in ray.nodes() if n['Alive']}
        config = load_sweep(ROOT / 'config' / 'sweeps' / 'smoke.yaml').with_storage(
            tmp / 'storage')
        report = run_sweep(config, address, out=lambda ln: (lines.append(ln), print(ln)))
        time.sleep(3)                           # task events reach the state API in ~1 s
        tasks = [t for t in task_nodes() if t['name'].startswith(('train:', 'score:'))]
        sockets = _sockets(process_tree(head.pid) + process_tree(worker.pid))
        wrong = _off_loopback(sockets)
        wall = time.perf_counter() - started
    finally:
        disconnect(connection)
        if worker is not None:
            _stop(worker)
        _stop(head)
    by_node: Dict[str, int] = {}
    for t in tasks:
        by_node[nodes.get(t['node_id'], '?')] = by_node.get(nodes.get(t['node_id'], '?'), 0) + 1
    doc = [
        '# A two-node Ray cluster on one host: where a sweep\'s tasks ran',
        '',
        f'Generated by `.venv/bin/python bench/ray_scale.py two-node` on '
        f'{datetime.date.today().isoformat()} at commit {short_commit()} ({wall:.0f} s in all). '
        'Head and worker were each started with `ray start` on 127.0.0.1 through '
        '`python -m carruthers_ros.tools.ray_node` (1 CPU each), the sweep was '
        '`config/sweeps/smoke.yaml` (4 runs: 2 seeds x 2 reward variants, each a training '
        'task and a scoring task), and the task table is Ray\'s own '
        '(`ray.util.state.list_tasks`).', '',
        '## Nodes', '', '| node id | role |', '|---|---|',
        *[f'| {nid[:12]} | {role} |' for nid, role in sorted(nodes.items(), key=lambda x: x[1])],
        '', '## The sweep\'s progress lines', '', '```', *lines, '```', '',
        '## Ray\'s task list', '', '| task | state | node | role | attempt | worker pid |',
        '|---|---|---|---|---|---|',
        *[f'| {t["name"]} | {t["state"]} | {str(t["node_id"])[:12]} | '
          f'{nodes.get(t["node_id"], "?")} | {t["attempt"]} | {t["worker_pid"]} |'
          for t in tasks],
        '', f'Tasks per node: {", ".join(f"{k} {v}" for k, v in sorted(by_node.items()))}.', '',
        '## Summary table', '', report.table(), '',
        '## Sockets', '',
        f'{len(sockets)} TCP sockets of the two nodes\' processes (`ss -tanp`, taken before '
        f'they stopped); off loopback: {len(wrong)}.',
        *(['', '```', *wrong, '```'] if wrong else []), '']
    DOC.write_text('\n'.join(doc))
    print(f'wrote {DOC.relative_to(ROOT)}: tasks per node {by_node}, '
          f'{len(wrong)} sockets off loopback')
    shutil.rmtree(tmp, ignore_errors=True)
    ok = len(by_node) == 2 and '?' not in by_node and not wrong and not report.failed
    return 0 if ok else 1


def overhead_one(opt) -> int:
    """One timed sweep in this (fresh) process; its numbers as JSON on the last line."""
    from carruthers_ros.drl.sweep import load_sweep, run_sweep
    config = load_sweep(opt.config).with_storage(opt.storage)
    session = tempfile.mkdtemp(prefix='r21o-', dir='/tmp')      # Ray's socket paths: short
    started = time.perf_counter()
    try:
        report = run_sweep(config, sequential=opt.mode == 'sequential', num_cpus=2,
                           temp_dir=session)
        wall = time.perf_counter() - started
    finally:
        shutil.rmtree(session, ignore_errors=True)
    print(json.dumps({'mode': opt.mode, 'wall_s': wall, 'where': report.where,
                      'failed': len(report.failed),
                      'runs': [{'key': r.key, 'train_wall_s': r.train_wall_s,
                                'steps_per_s': r.steps_per_s, 'timesteps': r.timesteps,
                                'rollout_wall_s': r.rollout_wall_s,
                                'held_out_J': r.held_out_J} for r in report.results]}))
    return 0 if not report.failed else 1


def overhead(opt) -> int:
    OUT.mkdir(parents=True, exist_ok=True)
    stamp = time.strftime('%Y%m%d-%H%M%S')
    rows = []
    for mode in opt.order.split(','):
        storage = OUT / f'{mode}-{stamp}'
        cmd = [sys.executable, str(pathlib.Path(__file__).resolve()), 'overhead-one',
               '--mode', mode, '--config', opt.config, '--storage', str(storage)]
        print('$', ' '.join(cmd), flush=True)
        proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True,
                              env=dict(os.environ, RAY_USAGE_STATS_ENABLED='0'))
        if proc.returncode != 0:
            print(proc.stdout[-3000:], proc.stderr[-3000:], file=sys.stderr)
            return 1
        rows.append(json.loads(proc.stdout.strip().splitlines()[-1]))
        print(json.dumps(rows[-1]), flush=True)
        shutil.rmtree(storage, ignore_errors=True)
    seq = next(r for r in rows if r['mode'] == 'sequential')
    ray_ = next(r for r in rows if r['mode'] == 'ray')
    train_seq = sum(r['train_wall_s'] for r in seq['runs'])
    train_ray = sum(r['train_wall_s'] for r in ray_['runs'])
    summary = {'command': 'bench/ray_scale.py overhead ' + ' '.join(sys.argv[2:]),
               'commit': short_commit(),
               'date': datetime.datetime.now().isoformat(timespec='seconds'),
               'config': opt.config, 'runs': rows,
               'wall_overhead': ray_['wall_s'] / seq['wall_s'] - 1.0,
               'training_overhead': train_ray / train_seq - 1.0,
               'load_1min_after': os.getloadavg()[0]}
    (OUT / f'overhead-{stamp}.json').write_text(json.dumps(summary, indent=1))
    print(f'sweep wall: sequential {seq["wall_s"]:.1f} s, Ray {ray_["wall_s"]:.1f} s '
          f'({100 * summary["wall_overhead"]:+.1f} %); training inside the tasks: '
          f'{train_seq:.1f} s vs {train_ray:.1f} s ({100 * summary["training_overhead"]:+.1f} %)')
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    sub = parser.add_subparsers(dest='what', required=True)
    sub.add_parser('two-node', help='a head and a worker node on loopback run a sweep')
    p_over = sub.add_parser('overhead', help='Ray against the sequential run')
    p_over.add_argument('--config', default=str(ROOT / 'config' / 'sweeps' / 'quick.yaml'))
    p_over.add_argument('--order', default='sequential,ray')
    p_one = sub.add_parser('overhead-one', help=argparse.SUPPRESS)
    p_one.add_argument('--mode', choices=('sequential', 'ray'), required=True)
    p_one.add_argument('--config', required=True)
    p_one.add_argument('--storage', required=True)
    opt = parser.parse_args(argv)
    return {'two-node': two_node, 'overhead': overhead, 'overhead-one': overhead_one}[
        opt.what](opt)


if __name__ == '__main__':
    sys.exit(main())
