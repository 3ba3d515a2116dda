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
"""Vectorised environments: several envs per worker process (`GroupedSubprocVecEnv`).

SB3's SubprocVecEnv runs one env per process; on a 2-core machine 16 envs in 2 processes
step faster, and each process builds its envs on the problem forked from the parent
(copy-on-write, `carruthers_ros.drl.problems`).
"""

from __future__ import annotations

import multiprocessing as mp
import os
from typing import Any, Callable, Dict, List, Optional, Sequence

import numpy as np
import torch
from sb3_contrib.common.maskable.utils import EXPECTED_METHOD_NAME
from stable_baselines3.common.vec_env import CloudpickleWrapper, VecEnv

# The env method sb3-contrib's MaskablePPO calls for masks (its own name for it, not a copy).
MASK_METHOD = EXPECTED_METHOD_NAME


def default_start_method() -> str:
    """'fork' only while this process runs a single thread; otherwise 'forkserver'.

    Forking shares the scenario tables copy-on-write, but a fork taken while other
    threads hold locks (DDS participants, torch's pools) can leave the child deadlocked
    on a lock no thread will ever release.
    """
    methods = mp.get_all_start_methods()
    try:
        threads = len(os.listdir('/proc/self/task'))
    except OSError:
        threads = 2
    if 'fork' in methods and threads == 1:
        return 'fork'
    return 'forkserver' if 'forkserver' in methods else 'spawn'


def _grouped_worker(remote, parent_remote, fns_wrapper: CloudpickleWrapper) -> None:
    parent_remote.close()
    torch.set_num_threads(1)
    envs = [fn() for fn in fns_wrapper.var]
    try:
        while True:
            try:
                cmd, data = remote.recv()
            except EOFError:
                break
            if cmd == 'step':
                out_obs, rews, dones, infos, masks = [], [], [], [], []
                for env, action in zip(envs, data):
                    obs, reward, terminated, truncated, info = env.step(action)
                    done = terminated or truncated
                    info['TimeLimit.truncated'] = truncated and not terminated
                    reset_info: Dict[str, Any] = {}
                    if done:
                        info['terminal_observation'] = obs
                        obs, reset_info = env.reset()
                    out_obs.append(obs)
                    rews.append(reward)
                    dones.append(done)
                    infos.append((info, reset_info))
                    masks.append(env.action_masks())
                remote.send((np.stack(out_obs), np.array(rews, dtype=np.float32),
                             np.array(dones), infos, np.stack(masks)))
            elif cmd == 'reset':
                out = []
                for env, (seed, options) in zip(envs, data):
                    kw = {'options': options} if options else {}
                    obs, info = env.reset(seed=seed, **kw)
                    out.append((obs, info, env.action_masks()))
                remote.send(out)
            elif cmd == 'env_method':
                name, args, kwargs, local = data
                remote.send([getattr(envs[i], name)(*args, **kwargs) for i in local])
            elif cmd == 'get_attr':
                name, local = data
                remote.send([getattr(envs[i], name) for i in local])
            elif cmd == 'set_attr':
                name, value, local = data
                for i in local:
                    setattr(envs[i], name, value)
                remote.send(None)
            elif cmd == 'get_spaces':
                remote.send((envs[0].observation_space, envs[0].action_space))
            elif cmd == 'close':
                remote.send(None)
                break
            else:
                raise NotImplementedError(f'{cmd!r} is not a GroupedSubprocVecEnv command')
    except KeyboardInterrupt:
        pass
    finally:
        for env in envs:
            env.close()
        remote.close()


class GroupedSubprocVecEnv(VecEnv):
    """Several environments per worker process, masks sent with every step.

    SB3's SubprocVecEnv runs one process per environment and MaskablePPO asks each
    of them for ``action_masks`` in an extra round trip; on a few cores both cost
    more than the environments. Here ``n_workers`` processes host ``len(env_fns)``
    environments between them, and ``env_method('action_masks')`` is answered from
    the masks that came back with the last step or reset.

    :param env_fns: one environment factory per environment.
    :param n_workers: worker processes (>= 1).
    :param start_method: multiprocessing start method; 'fork' (default where available)
        shares the parent's scenario tables copy-on-write.
    """

    def __init__(self, env_fns: Sequence[Callable[[], Any]], n_workers: int,
                 start_method: Optional[str] = None):
        n = len(env_fns)
        n_workers = max(1, min(int(n_workers), n))
        if start_method is None:
            start_method = default_start_method()
        ctx = mp.get_context(start_method)
        self.groups: List[List[int]] = [list(g) for g in np.array_split(np.arange(n), n_workers)]
        self.remotes, self.processes = [], []
        for group in self.groups:
            remote, work_remote = ctx.Pipe()
            fns = CloudpickleWrapper([env_fns[i] for i in group])
            proc = ctx.Process(target=_grouped_worker, args=(work_remote, remote, fns),
                               daemon=True)
            proc.start()
            work_remote.close()
            self.remotes.append(remote)
            self.processes.append(proc)
        self.where = {i: (w, k) for w, g in enumerate(self.groups) for k, i in enumerate(g)}
        self.remotes[0].send(('get_spaces', None))
        observation_space, action_space = self.remotes[0].recv()
        super().__init__(n, observation_space, action_space)
        self._masks: Optional[np.ndarray] = None
        self._actions: Optional[np.ndarray] = None
        self.closed = False

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)
        for remote, group in zip(self.remotes, self.groups):
            remote.send(('step', [self._actions[i] for i in group]))

    def step_wait(self):
        parts = [remote.recv() for remote in self.remotes]
        obs = np.concatenate([p[0] for p in parts])
        rews = np.concatenate([p[1] for p in parts])
        dones = np.concatenate([p[2] for p in parts])
        infos, k = [], 0
        for p in parts:
            for info, reset_info in p[3]:
                infos.append(info)
                self.reset_infos[k] = reset_info
                k += 1
        self._masks = np.concatenate([p[4] for p in parts])
        return obs, rews, dones, infos

    def reset(self):
        for remote, group in zip(self.remotes, self.groups):
            remote.send(('reset', [(self._seeds[i], self._options[i]) for i in group]))
        obs, masks, k = [], [], 0
        for remote in self.remotes:
            for o, info, m in remote.recv():
                obs.append(o)
                self.reset_infos[k] = info
                masks.append(m)
                k += 1
        self._masks = np.stack(masks)
        self._reset_seeds()
        self._reset_options()
        return np.stack(obs)

    def close(self) -> None:
        if self.closed:
            return
        for remote in self.remotes:
            try:
                remote.send(('close', None))
                remote.recv()
            except (BrokenPipeError, EOFError):
                pass
        for proc in self.processes:
            proc.join(timeout=5)
        self.closed = True

    def _by_worker(self, indices) -> Dict[int, List[int]]:
        out: Dict[int, List[int]] = {}
        for i in self._get_indices(indices):
            w, k = self.where[i]
            out.setdefault(w, []).append(k)
        return out

    def _gather(self, cmd: str, payload: Callable[[List[int]], Any], indices) -> List[Any]:
        order = list(self._get_indices(indices))
        by_worker = self._by_worker(indices)
        for w, local in by_worker.items():
            self.remotes[w].send((cmd, payload(local)))
        got: Dict[int, Any] = {}
        for w, local in by_worker.items():
            for k, value in zip(local, self.remotes[w].recv()):
                got[self.groups[w][k]] = value
        return [got[i] for i in order]

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs):
        if method_name == MASK_METHOD and not method_args and not method_kwargs \
                and self._masks is not None:
            return [self._masks[i].copy() for i in self._get_indices(indices)]
        return self._gather('env_method',
                            lambda local: (method_name, method_args, method_kwargs, local),
                            indices)

    def get_attr(self, attr_name: str, indices=None) -> List[Any]:
        return self._gather('get_attr', lambda local: (attr_name, local), indices)

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        for w, local in self._by_worker(indices).items():
            self.remotes[w].send(('set_attr', (attr_name, value, local)))
            self.remotes[w].recv()

    def has_attr(self, attr_name: str) -> bool:
        if attr_name == MASK_METHOD:
            return True
        try:
            self.get_attr(attr_name, indices=[0])
            return True
        except AttributeError:
            return False

    def env_is_wrapped(self, wrapper_class, indices=None) -> List[bool]:
        return [False for _ in self._get_indices(indices)]   # the envs are never wrapped

    def get_images(self):
        return [None for _ in range(self.num_envs)]


__all__ = ['GroupedSubprocVecEnv', 'MASK_METHOD', 'default_start_method']
