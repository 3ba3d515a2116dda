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
"""The node set's executables, one node per module, and the main() they share."""

import os
import sys
import threading
import time
from typing import Callable, Iterable, Optional, Tuple, Type

# After shutdown, callbacks still running get this long before the process exits without
# them: SIGINT stops the node set within seconds, whatever a callback waits on.
EXIT_GRACE_S = 3.0


def read_only(description: str = ''):
    """Return the descriptor of a parameter fixed at start.

    `ros2 param set` is refused with a reason, rather than reported as set and never applied.
    """
    from rcl_interfaces.msg import ParameterDescriptor     # lazy: the package imports no ROS
    return ParameterDescriptor(description=description, read_only=True)


def shutdown_or_raise(name: str, exc: BaseException, during: str = 'a callback ran') -> None:
    """In a node's main(): an exception after SIGINT shut the context down is the shutdown.

    rclpy's SIGINT handler shuts the context down under whatever callback is in flight, and
    the executor can then fail inside rclpy ("Unable to convert call argument ..."): that is
    the shutdown asked for, not a crash. With the context still up it is a real failure.
    """
    import rclpy
    if rclpy.ok():
        raise exc
    print(f'{name}: shut down while {during} ({exc})', file=sys.stderr, flush=True)


def start_managed(node) -> None:
    """Configure and activate a lifecycle node whose ``autostart`` parameter is true.

    What launch_ros's LifecycleNode with autostart does from outside, done in the process
    (bringup, ``ros2 run``); ``autostart:=false`` leaves it unconfigured for
    ``ros2 lifecycle set``. A failed transition raises ValueError with the node's reason
    (its ``transition_error``), which `spin_nodes` reports as bad input.
    """
    from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
    if not (isinstance(node, LifecycleNode) and node.has_parameter('autostart')
            and node.get_parameter('autostart').value):
        return
    for transition in ('configure', 'activate'):
        if getattr(node, f'trigger_{transition}')() != TransitionCallbackReturn.SUCCESS:
            why = getattr(node, 'transition_error', '') or 'see its log'
            raise ValueError(f'{node.get_name()}: {transition} failed: {why}')


def leave_no_callback_behind(name: str, executor, grace_s: float = EXIT_GRACE_S) -> None:
    """After the nodes are destroyed: wait `grace_s` for callbacks still running, then exit.

    Python waits for every non-daemon thread at exit, so one callback blocked in a wait (a
    goal following its cycle, a service call) would keep a SIGINTed node set alive for as
    long as it waits. The executor's idle threads are let go, the busy ones get `grace_s`, and
    if any is still running the process exits at once (code 1), naming them. For the end of
    an executable's main() only.
    """
    pool = getattr(executor, '_executor', None)      # MultiThreadedExecutor's thread pool
    if pool is not None:
        pool.shutdown(wait=False, cancel_futures=True)
    deadline = time.monotonic() + grace_s

    def running():
        return [t for t in threading.enumerate()
                if t is not threading.current_thread() and not t.daemon and t.is_alive()]
    for thread in running():
        thread.join(max(0.0, deadline - time.monotonic()))
    stuck = running()
    if stuck:
        print(f'{name}: {len(stuck)} callbacks still running {grace_s:.0f} s after shutdown '
              f'({", ".join(t.name for t in stuck)}): exiting without them',
              file=sys.stderr, flush=True)
        sys.stdout.flush()
        os._exit(1)


# The longest a node's main thread waits in the executor before it looks at SIGTERM's flag.
SPIN_STEP_S = 0.25


def spin_nodes(name: str, make_nodes: Callable[[], Iterable], args=None, threads: int = 1,
               bad_input: Tuple[Type[BaseException], ...] = (ValueError,),
               bad_input_exit: int = 2, context_args: Optional[list] = None) -> None:
    """Run the body of every node executable's main(): init, make the nodes, spin, shut down.

    `make_nodes` yields the nodes (one for most executables, the whole set for bringup); each
    is added to the executor as it comes, so a failure half-way still destroys the ones made.
    A lifecycle node is configured and activated as it comes unless its ``autostart``
    parameter says otherwise (`start_managed`). A bad parameter or input (`bad_input`, raised
    while making them) exits `bad_input_exit` with the reason on stderr; SIGINT's shutdown is a
    clean exit; anything else is re-raised. No callback keeps the process alive after the
    shutdown for more than `EXIT_GRACE_S` (`leave_no_callback_behind`).
    `threads` > 1 spins a MultiThreadedExecutor (actions and validation beside the inputs).
    """
    import signal
    import threading
    import rclpy                                # lazy: the package imports no ROS
    from rclpy.executors import (ExternalShutdownException, MultiThreadedExecutor,
                                 SingleThreadedExecutor)
    from rclpy.signals import SignalHandlerOptions
    # SIGTERM is ours: rclpy's handler only trips a guard condition, and a wait that missed it
    # kept a node spinning past SIGTERM under load. A flag the spin loop reads every
    # SPIN_STEP_S cannot be missed. SIGINT stays rclpy's (it shuts the context down).
    rclpy.init(args=context_args if context_args is not None else args,
               signal_handler_options=SignalHandlerOptions.SIGINT)
    terminated = threading.Event()
    signal.signal(signal.SIGTERM, lambda signum, frame: terminated.set())
    nodes = []
    executor = (MultiThreadedExecutor(num_threads=threads) if threads > 1
                else SingleThreadedExecutor())
    try:
        try:
            for node in make_nodes():
                nodes.append(node)
                executor.add_node(node)
                start_managed(node)
        except bad_input as exc:        # only while making them: a callback's error is a bug
            print(f'{name}: {exc}', file=sys.stderr, flush=True)
            raise SystemExit(bad_input_exit)
        while rclpy.ok() and not terminated.is_set():
            executor.spin_once(timeout_sec=SPIN_STEP_S)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as exc:
        shutdown_or_raise(name, exc)
    finally:
        executor.shutdown()
        for node in reversed(nodes):
            try:
                node.destroy_node()
            except Exception as exc:        # after SIGINT: the others still go down
                shutdown_or_raise(name, exc, f'{type(node).__name__} was being destroyed')
        rclpy.try_shutdown()
        leave_no_callback_behind(name, executor)
