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
"""A planning cycle in a child process, so the scheduler node keeps answering.

The node hands a request to a PlanningWorker; the worker's process runs
`planning_cycle.run_planning_cycle` and sends back typed messages: `CycleProgress` while it
plans, then one `CycleDone` (with the `CycleResult`) or `CycleFailed`. Cancelling a cycle
terminates the process, so a newer blackout revision never waits for an old one.

Each cycle's process is forked by a forkserver, which imported the cycle's modules (the
mission model, astropy, torch) once: a process spawned per cycle imported them again each
time, 1.6 s of CPU for a heuristic cycle and 3.1 s for a DRL one on the 2-core machine. The
forkserver is a fresh interpreter, never a fork of the node (whose DDS threads a fork would
copy half-way). It exits once the node and every process it forked have ended (each holds
its pipe); a forked cycle ends with the node (`die_with_node`).

No process of a cycle outlives the node: the child and every process it forks (the
rollout's pool, the training's environment workers) ask the kernel for SIGKILL when their
parent dies (`die_with_parent`), so even a SIGKILLed node leaves nothing computing; and
cancelling signals the child's whole process group.
"""

from __future__ import annotations

import ctypes
import functools
import multiprocessing as mp
import os
import queue
import select
import signal
import threading
import traceback
from dataclasses import dataclass
from typing import List, Optional, Union

from carruthers_ros.cycle.outcome import CycleResult
from carruthers_ros.cycle.request import CycleRequest


@dataclass(frozen=True)
class CycleProgress:
    """The cycle is under way: its phase, how far (0..1), what it does, its best J so far."""

    phase: str
    fraction: float
    message: str
    best_cost: float = float('nan')


@dataclass(frozen=True)
class CycleDone:
    """The cycle planned: its result (the cycle's last message)."""

    result: CycleResult


@dataclass(frozen=True)
class CycleFailed:
    """The cycle failed: why, in one line, and where (a short traceback; '' if none)."""

    why: str
    trace: str = ''


# What the planning process sends the node.
WorkerMessage = Union[CycleProgress, CycleDone, CycleFailed]


_PR_SET_PDEATHSIG = 1            # linux/prctl.h
_forking_pid = [0]               # set just before a fork: the pid of the forked child's parent


@functools.lru_cache(maxsize=None)
def _prctl():
    """Return libc's prctl, looked up once: a fork finds it in the cache, loads no library."""
    try:
        return ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None


def die_with_parent(parent_pid: int) -> bool:
    """Have the kernel SIGKILL this process when its parent dies; exit now if it already has.

    Linux's PR_SET_PDEATHSIG, through libc: it fires when the thread that started this process
    ends, so start a worker from a thread that lives as long as its process (the node's
    executor threads, a cycle's main thread). A parent that died before the request was made
    left this process orphaned already (its parent is no longer ``parent_pid``): it exits.

    :return: True if the request was made, False where prctl is not available (not Linux).
    """
    prctl = _prctl()
    if prctl is None or prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) != 0:
        return False
    if os.getppid() != parent_pid:
        os._exit(1)
    return True


def _before_fork() -> None:
    _forking_pid[0] = os.getpid()


def _after_fork_in_child() -> None:
    die_with_parent(_forking_pid[0])


def die_with_parents(parent_pid: int) -> None:
    """Make this process die with its parent, and every process it forks from now on with its own.

    The fork hooks are inherited by the forks, so a rollout pool's workers die with the
    cycle's process, and that with the node.
    """
    die_with_parent(parent_pid)
    os.register_at_fork(before=_before_fork, after_in_child=_after_fork_in_child)


#: What a cycle's process imports, preloaded by the forkserver that forks it.
CYCLE_MODULES = ('carruthers_ros.cycle.planning_cycle', 'carruthers_ros.drl.rollout')


def cycle_context() -> mp.context.BaseContext:
    """Return the multiprocessing context a cycle's process starts from: the forkserver.

    The preload applies to the forkserver this process starts first (one per process).
    """
    ctx = mp.get_context('forkserver')
    ctx.set_forkserver_preload(list(CYCLE_MODULES))
    return ctx


def die_with_node(node_pid: int) -> None:
    """SIGKILL this process when the node ``node_pid`` ends; exit now if it already has.

    A process the forkserver forked cannot die with its parent alone: the forkserver lives
    as long as any process it forked holds its pipe, so it would outlive the node as long as
    this one does. A thread waits on the node's pidfd instead (Linux 5.3).
    """
    try:
        node = os.pidfd_open(node_pid)
    except ProcessLookupError:
        os._exit(1)
    except (AttributeError, OSError):     # no pidfd here: the parent's death signal only
        return

    def watch() -> None:
        select.select([node], [], [])
        os.kill(os.getpid(), signal.SIGKILL)   # its forks follow (die_with_parents)
    threading.Thread(target=watch, name='die-with-node', daemon=True).start()


def _child(request: CycleRequest, out: 'mp.Queue', node_pid: int) -> None:
    # No planning process outlives the node: this one dies with it, and every process it
    # forks with its own parent.
    die_with_parents(os.getppid())
    die_with_node(node_pid)
    # Its own process group, so cancelling the cycle stops the training workers and the
    # rollout pool it starts too; and no longer daemonic, so it may start them at all (the
    # parent still treats it as its daemon child: cancelled with the node, see cancel()).
    try:
        os.setpgid(0, 0)
    except OSError:
        pass
    mp.current_process().daemon = False

    def progress(phase: str, fraction: float, message: str,
                 best_cost: float = float('nan')) -> None:
        out.put(CycleProgress(phase, float(fraction), message, float(best_cost)))
    try:
        # Imported here, in the child only: the cycle loads the mission model (astropy) and
        # maybe torch, which the node's own process never needs.
        from carruthers_ros.cycle.planning_cycle import run_planning_cycle
        out.put(CycleDone(run_planning_cycle(request, progress)))
    except Exception as exc:  # reported to the node, which publishes it as a failed cycle
        out.put(CycleFailed(f'{type(exc).__name__}: {exc}', traceback.format_exc(limit=8)))


class PlanningWorker:
    """A planning cycle in a child process (`cycle_context`), with progress and cancellation."""

    def __init__(self):
        self._ctx = cycle_context()           # never a fork of a process that runs DDS threads
        self._process: Optional[mp.Process] = None
        self._queue: Optional[mp.Queue] = None
        self.request: Optional[CycleRequest] = None

    @property
    def busy(self) -> bool:
        return self._process is not None and self._process.is_alive()

    def start(self, request: CycleRequest) -> None:
        self.cancel()
        self.request = request
        self._queue = self._ctx.Queue()
        self._process = self._ctx.Process(target=_child,
                                          args=(request, self._queue, os.getpid()),
                                          name=f'planning-cycle-{request.cycle}',
                                          daemon=True)
        self._process.start()

    def poll(self) -> List[WorkerMessage]:
        """Messages from the child since the last poll; a CycleFailed if it died silently."""
        out: List[WorkerMessage] = []
        if self._queue is None:
            return out
        while True:
            try:
                out.append(self._queue.get_nowait())
            except queue.Empty:
                break
        finished = any(isinstance(m, (CycleDone, CycleFailed)) for m in out)
        if not finished and self._process is not None and not self._process.is_alive():
            code = self._process.exitcode
            out.append(CycleFailed(f'planning process exited with code {code}'))
            finished = True
        if finished:
            if self._process is not None:
                self._process.join(timeout=10)   # it has said its last word
            self._reap()
        return out

    def cancel(self) -> bool:
        """Stop the cycle in flight, if any, with every process it started; True if one ran."""
        was = self.busy
        if self._process is not None:
            pid = self._process.pid
            if self._process.is_alive():
                self._signal_group(pid, signal.SIGTERM)
                self._process.terminate()
            self._process.join(timeout=10)
            if self._process.is_alive():
                self._process.kill()
                self._process.join(timeout=5)
            self._signal_group(pid, signal.SIGKILL)     # workers left behind, if any
        self._reap()
        return was

    @staticmethod
    def _signal_group(pid: Optional[int], sig) -> None:
        if not pid:
            return
        try:
            # The child's own group (pgid = its pid): while any member lives, Linux does not
            # reuse that id, so this never reaches another group; ESRCH once all are gone.
            os.killpg(pid, sig)
        except (ProcessLookupError, PermissionError, OSError):
            pass

    def _reap(self) -> None:
        if self._process is not None and not self._process.is_alive():
            self._process.join(timeout=1)
            self._process = None
        if self._process is None and self._queue is not None:
            self._queue.close()
            self._queue = None
