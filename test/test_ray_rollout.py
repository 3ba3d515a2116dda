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
"""Monte Carlo rollouts on a Ray cluster (issue 21), and the fallback when it does not answer.

A one-node cluster is started with `ray start --head` on loopback
(carruthers_ros.tools.ray_node, in the foreground, stopped by its pid); the rollout runs in
a `drl rollout --ray-address` child process, so this test process never joins Ray. The
policy is a 128-step smoke training on the 4-day horizon.
"""

import json
import os
import secrets
import shutil
import socket
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from carruthers_ros.cycle.drl_cycle import plan_cycle
from carruthers_ros.cycle.request import PlannerSettings
from carruthers_ros.drl.env import shared_problem
from carruthers_ros.drl.rollout import rollout
from carruthers_ros.drl.training import ProblemSpec, train

from support.wait import wait_for

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from bench.common import process_tree  # noqa: E402

pytestmark = [pytest.mark.slow, pytest.mark.integration]

START, END = '2025-11-10T00:00:00Z', '2025-11-14T00:00:00Z'
EPISODES = 4


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


@pytest.fixture(scope='module')
def policy(tmp_path_factory):
    out = tmp_path_factory.mktemp('policy')
    train(ProblemSpec(None, START, END), profile='smoke', out=out, total_timesteps=128,
          cost=False, progress_bar=False, verbose=0)
    return out / 'model.zip'


@pytest.fixture(scope='module')
def ray_env(tmp_path_factory):
    """Environment of the cluster's nodes and drivers: one token, usage stats off."""
    token = tmp_path_factory.mktemp('auth') / 'token'
    token.write_text(secrets.token_hex(32))
    token.chmod(0o600)
    env = dict(os.environ, RAY_USAGE_STATS_ENABLED='0', RAY_AUTH_MODE='token',
               RAY_AUTH_TOKEN_PATH=str(token), PYTHONUNBUFFERED='1')
    env['PYTHONPATH'] = os.pathsep.join(filter(None, [str(Path(__file__).resolve().parents[1]),
                                                      env.get('PYTHONPATH')]))
    return env


@pytest.fixture(scope='module')
def head(ray_env):
    """A one-node Ray cluster (2 CPUs) on 127.0.0.1: its address and its process."""
    port = _free_port()
    temp = tempfile.mkdtemp(prefix='r21h-', dir='/tmp')
    proc = subprocess.Popen(
        [sys.executable, '-m', 'carruthers_ros.tools.ray_node', 'start', '--head',
         '--node-ip-address=127.0.0.1', f'--port={port}', '--num-cpus=2',
         f'--temp-dir={temp}', '--include-dashboard=false', '--block'],
        env=ray_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    def listening():
        assert proc.poll() is None, proc.communicate()[0][-3000:]
        try:
            socket.create_connection(('127.0.0.1', port), timeout=1).close()
            return True
        except OSError:
            return False

    try:
        wait_for(listening, 90, 'the Ray head to listen', interval=0.5)
        yield f'127.0.0.1:{port}', proc
    finally:
        proc.terminate()                  # SIGTERM to the one foreground pid: the node stops
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)
        shutil.rmtree(temp, ignore_errors=True)


def _sockets_off_loopback(pids):
    """`ss` lines of these processes' TCP sockets with an end that is not 127.0.0.1."""
    ss = subprocess.run(['ss', '-tanpH'], capture_output=True, text=True).stdout
    wrong = []
    for line in ss.splitlines():
        if not any(f'pid={p},' in line for p in pids):
            continue
        ends = line.split()[3:5]
        if any(not (e.startswith('127.0.0.1:') or e.startswith('[::ffff:127.0.0.1]:'))
               for e in ends if e not in ('*:*', '0.0.0.0:*')):
            wrong.append(line)
    return wrong


def _drl_rollout(args, env, timeout=240):
    return subprocess.run([sys.executable, '-m', 'carruthers_ros.tools.drl_cli', 'rollout',
                           '--no-progress', '--episodes', str(EPISODES), *args],
                          env=env, capture_output=True, text=True, timeout=timeout)


def _rows(out: Path):
    rows = json.loads((out / 'rollout.json').read_text())['rows']
    return [(r['episode'], r['seed'], r['feasible'], r['cost'], r['blocks']) for r in rows]


@pytest.fixture(scope='module')
def local_rows(policy):
    """The rollout's episodes on this machine, in this process, as `_rows` reads a record:
    what the command gives wherever it rolls out (its default seed, 1000)."""
    local = rollout(ProblemSpec(None, START, END), str(policy), EPISODES, workers=1,
                    seed=1000, progress=False)
    return [(e.episode, e.seed, e.feasible, e.cost, len(e.placements)) for e in local.episodes]


def test_a_rollout_on_the_cluster_gives_the_local_episodes(policy, local_rows, head, ray_env,
                                                           tmp_path):
    address, proc = head
    done = _drl_rollout(['--model', str(policy), '--out', str(tmp_path / 'ray'),
                         '--ray-address', address], ray_env)
    assert done.returncode in (0, 1), done.stdout[-2000:] + done.stderr[-3000:]
    assert f'(Ray cluster {address} (2 CPUs))' in done.stdout, done.stdout
    assert _rows(tmp_path / 'ray') == local_rows
    # Every socket of the cluster's processes is on loopback (listening and connected), and
    # each of them has the dead loopback proxy that stops the dashboard's cloud metadata
    # requests (NO_EGRESS_ENV).
    tree = process_tree(proc.pid)
    assert not _sockets_off_loopback(tree)
    # Ray workers write their title over their environment, so the processes checked are the
    # GCS, the raylet and the dashboard process (which sends the metadata probe).
    checked = set()
    for pid in tree[1:]:                  # the node's processes (the first set it in-process)
        try:
            cmdline = Path(f'/proc/{pid}/cmdline').read_bytes()
            environ = Path(f'/proc/{pid}/environ').read_bytes().split(b'\0')
        except OSError:
            continue                      # a process that ended meanwhile
        kind = next((k for k in ('gcs_server', 'raylet', 'dashboard/dashboard.py')
                     if k.encode() in cmdline), None)
        if kind is None or not any(environ):
            continue
        assert b'HTTP_PROXY=http://127.0.0.1:9' in environ, (pid, kind)
        checked.add(kind)
    assert checked == {'gcs_server', 'raylet', 'dashboard/dashboard.py'}, checked


def test_an_unreachable_cluster_leaves_the_rollout_here_and_says_so(policy, local_rows, ray_env,
                                                                     tmp_path):
    dead = f'127.0.0.1:{_free_port()}'
    fallback = _drl_rollout(['--model', str(policy), '--out', str(tmp_path / 'fb'),
                             '--ray-address', dead], ray_env)
    # The command's exit: 0 with a feasible episode, 1 without (as rolled out here).
    assert fallback.returncode == (0 if any(r[2] for r in local_rows) else 1), \
        fallback.stderr[-3000:]
    assert f'ray address {dead} does not answer' in fallback.stderr
    assert 'rolling out locally instead' in fallback.stderr
    assert '(this machine)' in fallback.stdout
    assert _rows(tmp_path / 'fb') == local_rows


def test_a_planning_cycle_with_an_unreachable_cluster_says_so_in_its_status(policy):
    scenario, _ = shared_problem(None, START, END)
    dead = f'127.0.0.1:{_free_port()}'
    messages = []

    def progress(phase, fraction, message, *best):
        messages.append((phase, message))

    plan = plan_cycle(scenario, PlannerSettings(planner='drl', policy_path=str(policy),
                                                rollouts=2, ray_address=dead), progress)
    said = [m for phase, m in messages if 'does not answer' in m]
    assert said and dead in said[0] and 'rolling out locally' in said[0], messages
    assert any('does not answer' in n for n in plan.notes), plan.notes
    assert len(plan.episodes) == 2
