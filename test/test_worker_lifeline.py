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
"""No planning process outlives its parent: a SIGKILLed node takes its cycle's processes along.

The cycle's process, forked by the forkserver, is SIGKILLed when the node ends (`die_with_node`)
and asks for SIGKILL on its parent's death (`die_with_parents`); every process it forks (a
rollout pool, training workers) does the same with its own parent. Here a stand-in node starts
a child as the PlanningWorker does, the child forks a grandchild, and the stand-in is
SIGKILLed: the child, the grandchild and the forkserver must be gone within seconds. No ROS.
"""

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest
from support.wait import wait_for

pytestmark = pytest.mark.integration

NODE = textwrap.dedent('''
    import os
    import sys
    import time

    from carruthers_ros.cycle.worker import cycle_context, die_with_node, die_with_parents

    def child(node, out):
        die_with_parents(os.getppid())
        die_with_node(node)
        pid = os.fork()
        if pid == 0:                       # the grandchild: a rollout worker, say
            time.sleep(600)
            os._exit(0)
        with open(out, 'w') as f:
            f.write(f'{os.getpid()} {pid} {os.getppid()}')
        time.sleep(600)

    if __name__ == '__main__':
        p = cycle_context().Process(target=child, args=(os.getpid(), sys.argv[1]), daemon=True)
        p.start()
        time.sleep(600)
''')


def alive(pid: int) -> bool:
    """Whether the process runs (a zombie awaiting its reaper does not)."""
    try:
        with open(f'/proc/{pid}/stat') as f:
            return f.read().rsplit(')', 1)[1].split()[0] != 'Z'
    except OSError:
        return False


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith('linux'), reason='PR_SET_PDEATHSIG is Linux')
def test_a_sigkilled_parent_takes_the_cycle_process_and_its_forks_along(tmp_path):
    script, out = tmp_path / 'node.py', tmp_path / 'pids'
    script.write_text(NODE)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    node = subprocess.Popen([sys.executable, str(script), str(out)], env=env)
    try:
        pids = wait_for(lambda: out.exists() and out.read_text().split(), 60,
                        'the child and the grandchild')
        child, grandchild, forkserver = (int(x) for x in pids)
        assert alive(child) and alive(grandchild) and alive(forkserver)
        assert forkserver != node.pid           # the child's parent is the forkserver
        os.kill(node.pid, signal.SIGKILL)
        node.wait(timeout=10)
        start = time.monotonic()
        wait_for(lambda: not any(alive(p) for p in (child, grandchild, forkserver)), 5,
                 'the cycle process, its fork and the forkserver to end with the node')
        assert time.monotonic() - start < 5
    finally:
        if node.poll() is None:
            node.kill()
        for pid in (int(x) for x in (out.read_text().split() if out.exists() else [])):
            if alive(pid):
                os.kill(pid, signal.SIGKILL)
