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
"""scheduler_node's main(): a callback cut off by SIGINT's shutdown is a clean exit, a real
failure is not. (CI caught the first: exit code 1 when SIGINT landed during a cycle.)

Each case runs in its own process: main() initialises and shuts down rclpy's default context.
"""

import subprocess
import sys
import textwrap

import pytest

pytestmark = pytest.mark.integration

SCRIPT = textwrap.dedent('''
    import sys
    import rclpy
    import rclpy.executors
    from carruthers_ros.nodes import scheduler_node as sn

    class Node:
        def destroy_node(self):
            print('destroyed', flush=True)

    class Executor:
        # The shared main() spins whatever executor it makes: this one fails in spin().
        def __init__(self, *args, **kwargs):
            pass

        def add_node(self, node):
            pass

        def spin_once(self, timeout_sec=None):
            if sys.argv[1] == 'shutdown':
                rclpy.shutdown()                 # what rclpy's SIGINT handler does
                raise RuntimeError('Unable to convert call argument 0 to Python object')
            raise RuntimeError('a real bug')

        def shutdown(self):
            pass

    sn.SchedulerNode = Node
    rclpy.executors.MultiThreadedExecutor = Executor
    sn.main([])
''')


@pytest.mark.slow
@pytest.mark.parametrize('case, code, says', [
    ('shutdown', 0, 'shut down while a callback ran'),
    ('failure', 1, 'a real bug'),
])
def test_scheduler_main_tells_shutdown_from_failure(case, code, says, ros_env):
    done = subprocess.run([sys.executable, '-c', SCRIPT, case], env=ros_env,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == code, done.stderr[-2000:]
    assert says in done.stderr
    assert 'destroyed' in done.stdout            # the node is destroyed either way
