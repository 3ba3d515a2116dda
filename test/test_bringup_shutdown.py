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
"""bringup stopped in the middle of a replan: SIGINT ends it within seconds, SIGKILL too, and no
process of its tree is left either way.

A small, fast configuration: the node-set tests' four days, planned by the general policy with
4 rollout episodes, so a first cycle is approved in seconds; the replan (a repair, 50 episodes
by default) rolls out for longer than the test needs to interrupt it. Mission time from /clock
(noon on the first day), as in `make run`.
"""

import os
import signal
import subprocess
import sys
import time

import pytest
import yaml
from support.nodes import END, START, short_horizon_config
from support.wait import wait_for

rclpy = pytest.importorskip('rclpy')

pytestmark = [pytest.mark.slow, pytest.mark.system]

# SIGINTs, each during a replan's rollout: one in the suite (about 30 s, most of it the first
# plan); the soak, bench/soak.py, runs 10 in a row (CARRUTHERS_SIGINT_RUNS) and records them.
RUNS = int(os.environ.get('CARRUTHERS_SIGINT_RUNS', '1'))
EXIT_S = 10.0             # the most a SIGINTed node set may take to exit
CYCLE_S = 300.0           # one planning cycle on a loaded 2-core machine
DAY = 86400


def small_params(tmp_path):
    from carruthers_ros.interfaces.auth import new_key, write_key_file
    keys = write_key_file(tmp_path / 'keys.yaml', {'a': new_key(), 'b': new_key()},
                          {'mission_ops': ['a'], 'science_ops': ['b']})
    scenario = short_horizon_config(tmp_path / 'scenario.yaml')
    path = tmp_path / 'small.yaml'
    path.write_text(yaml.safe_dump({
        'constraint_input_node': {'ros__parameters': {'authentication': False,
                                                      'operator_keys': str(keys),
                                                      'scenario_config': str(scenario),
                                                      'start_utc': START, 'end_utc': END}},
        'scheduler_node': {'ros__parameters': {
            'planner': 'drl', 'rollouts': 4, 'warm_start_steps': 0, 'settle_s': 0.2,
            'policy_dir': str(tmp_path / 'drl'), 'use_sim_time': True}},
        'audit_recorder_node': {'ros__parameters': {'directory': str(tmp_path / 'audit')}},
        'release_node': {'ros__parameters': {'uplink_dir': str(tmp_path / 'uplink'),
                                             'operator_keys': str(keys)}}}))
    return path


def start_bringup(params, env, log):
    return subprocess.Popen([sys.executable, '-m', 'carruthers_ros.nodes.bringup', '--ros-args',
                             '--params-file', str(params)],
                            env=env, stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)


def process_tree(root: int):
    """Return {pid: process group} of `root` and every descendant, from /proc."""
    children, groups = {}, {}
    for entry in os.listdir('/proc'):
        if not entry.isdigit():
            continue
        try:
            with open(f'/proc/{entry}/stat') as f:
                fields = f.read().rsplit(')', 1)[1].split()
        except OSError:
            continue
        children.setdefault(int(fields[1]), []).append(int(entry))
        groups[int(entry)] = int(fields[2])
    tree, todo = {}, [root]
    while todo:
        pid = todo.pop()
        tree[pid] = groups.get(pid)
        todo += children.get(pid, [])
    return tree


def running(pid: int) -> bool:
    """Whether `pid` runs (a zombie awaiting its reaper does not)."""
    try:
        with open(f'/proc/{pid}/stat') as f:
            return f.read().rsplit(')', 1)[1].split()[0] != 'Z'
    except OSError:
        return False


def in_groups(groups):
    """Pids of running processes whose process group is one of `groups`."""
    found = []
    for entry in os.listdir('/proc'):
        if entry.isdigit() and running(int(entry)):
            try:
                with open(f'/proc/{entry}/stat') as f:
                    if int(f.read().rsplit(')', 1)[1].split()[2]) in groups:
                        found.append(int(entry))
            except OSError:
                pass
    return found


def into_replan_rollout(client, timeout=CYCLE_S):
    """Wait for a first approved plan, then send a replan and wait until its rollout runs."""
    from carruthers_ros.tools.readiness_demo import _epoch
    blackouts = client.current_blackouts(timeout=120)
    # The first plan before the horizon (no /clock yet) covers all of it; the replan is at
    # noon on the first day, and moves the last pass 3 h earlier, past the frozen day.
    first = client.approved_for(blackouts.revision, timeout)
    now = _epoch(START) + DAY // 2
    client.mission_clock(now)
    last = max(blackouts.windows, key=lambda w: w.start.sec)
    assert last.start.sec - 3 * 3600 > now + DAY, 'the moved pass would be in the frozen day'
    update = client.make_update(sign=False, shift=[(last.id, -3 * 3600)],
                                reason='moved while the test interrupts the replan')
    client.send_replan(update)
    return client.wait(lambda: next((s for s in client.statuses
                                     if s.planning_cycle_id > first.planning_cycle_id
                                     and s.phase == 'rollout'
                                     and s.message.startswith('episode 1/')), None),
                       timeout, "the replan's rollout")


def stop_and_check(proc, sig, tree, grace_s):
    """Send `sig`: (exit code, seconds to exit, processes of `tree` running `grace_s` after)."""
    sent = time.monotonic()
    os.kill(proc.pid, sig)
    code = proc.wait(timeout=60)
    took = time.monotonic() - sent

    def left():
        return sorted({p for p in tree if running(p)} | set(in_groups(set(tree.values()))))
    try:
        wait_for(lambda: not left(), grace_s, 'the tree to end', interval=0.1)
    except TimeoutError:
        pass                            # the caller asserts on what is left
    return code, took, left()


@pytest.fixture
def client_factory():
    rclpy.init()
    from carruthers_ros.tools.operator_client import OperatorClient
    made = []

    def make(name):
        # One client at a time, made before its node set: an earlier run's client would go on
        # publishing its /clock, and the next first plan would be made at that mission time.
        while made:
            made.pop().close()
        made.append(OperatorClient(name))
        return made[-1]
    yield make
    for client in made:
        client.close()
    rclpy.try_shutdown()


def test_sigint_during_a_replans_rollout_exits_within_10_s_leaving_no_process(
        tmp_path, ros_env, client_factory):
    params = small_params(tmp_path)
    took = []
    for run in range(RUNS):
        log_path = tmp_path / f'bringup-{run}.log'
        with open(log_path, 'w') as log:
            client = client_factory(f'sigint_test_{run}')     # before the run's node set
            proc = start_bringup(params, ros_env, log)
            try:
                status = into_replan_rollout(client)
                tree = process_tree(proc.pid)
                assert len(tree) >= 2, f'run {run}: no planning process in {tree}'
                code, seconds, left = stop_and_check(proc, signal.SIGINT, tree, 2.0)
            finally:
                if proc.poll() is None:
                    os.killpg(proc.pid, signal.SIGKILL)
        out = log_path.read_text()
        assert seconds < EXIT_S, (run, seconds, status.message, out[-3000:])
        assert code == 0, (run, code, out[-3000:])
        assert not left, (run, left, tree)
        assert 'Traceback' not in out, (run, out[-3000:])
        took.append(seconds)
    print(f'SIGINT to exit during a replan\'s rollout, {RUNS} runs: '
          + ', '.join(f'{s:.2f}' for s in took) + ' s')


def test_sigkill_during_a_replans_rollout_leaves_no_process(tmp_path, ros_env, client_factory):
    params = small_params(tmp_path)
    with open(tmp_path / 'bringup.log', 'w') as log:
        proc = start_bringup(params, ros_env, log)
        try:
            into_replan_rollout(client_factory('sigkill_test'))
            tree = process_tree(proc.pid)
            assert len(tree) >= 2, f'no planning process in {tree}'
            code, _, left = stop_and_check(proc, signal.SIGKILL, tree, 5.0)
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
    assert code == -signal.SIGKILL
    assert not left, (left, tree)
