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
"""Where the DRL work runs: a Ray instance on this machine, or a Ray cluster (docs/scale.md).

`connect` is the one way the project joins Ray. Without an address (and without
``RAY_ADDRESS``) it starts a private Ray instance on this machine's cores, bound to
127.0.0.1; with one it joins that cluster, after checking within seconds that the
address answers at all (Ray itself waits a minute or more on a dead address).
An address that does not answer raises `ClusterUnreachable` with the reason.

Ray is imported inside these functions: importing it takes about a second, and a
heuristic planning cycle or a local rollout never needs it.
"""

from __future__ import annotations

import contextlib
import os
import socket
from dataclasses import dataclass
from typing import Iterator, Optional, Tuple

LOOPBACK = '127.0.0.1'
DEFAULT_PORT = 6379              # Ray's GCS port when `ray start --head` is given none
CLIENT_PORT = 10001              # Ray Client's (ray://host) default port


# Ray's dashboard process asks the cloud metadata services (169.254.169.254,
# metadata.google.internal) which cloud it runs on, even with usage stats off
# (usage_stats_head -> usage_lib.get_cloud_from_metadata_requests, through `requests`). A
# Ray node started here must send nothing off this machine, so its processes get a proxy
# on a loopback port where nothing listens: those requests fail at once, on loopback, and
# everything addressed to 127.0.0.1 bypasses the proxy.
NO_EGRESS_ENV = {name: 'http://127.0.0.1:9' for name in
                 ('HTTP_PROXY', 'HTTPS_PROXY', 'http_proxy', 'https_proxy')}
NO_EGRESS_ENV.update({name: '127.0.0.1,localhost' for name in ('NO_PROXY', 'no_proxy')})


@contextlib.contextmanager
def no_egress_env() -> Iterator[None]:
    """While Ray starts its processes here: `NO_EGRESS_ENV` in the environment they inherit."""
    saved = {name: os.environ.get(name) for name in NO_EGRESS_ENV}
    os.environ.update(NO_EGRESS_ENV)
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


class ClusterUnreachable(ConnectionError):
    """A Ray address that does not answer (or cannot be parsed)."""


@dataclass(frozen=True)
class Connection:
    """How this process is attached to Ray.

    :param address: the cluster address joined ('' for a local instance started here).
    :param owned: this call started or joined Ray, so `disconnect` leaves it again; False
        when Ray was already initialised (inside a Ray task, or by the caller).
    :param node_id: this process's Ray node.
    :param cpus: the CPUs the whole cluster offers.
    """

    address: str
    owned: bool
    node_id: str
    cpus: float

    @property
    def where(self) -> str:
        """In words: 'local Ray (2 CPUs)' or 'Ray cluster 10.0.0.5:6379 (64 CPUs)'."""
        cpus = f'{self.cpus:g} CPU{"s" if self.cpus != 1 else ""}'
        return f'Ray cluster {self.address} ({cpus})' if self.address else f'local Ray ({cpus})'


def split_address(address: str) -> Tuple[str, str, int]:
    """'host:port', 'ray://host[:port]' or 'host' as (scheme, host, port); ValueError if not."""
    text = address.strip()
    scheme = ''
    if '://' in text:
        scheme, _, text = text.partition('://')
        if scheme != 'ray':
            raise ValueError(f'ray address {address!r}: only ray:// or host:port is understood')
    host, colon, port = text.rpartition(':') if ':' in text else (text, '', '')
    if not colon:
        host, port = text, str(CLIENT_PORT if scheme else DEFAULT_PORT)
    if not host or '/' in host or ' ' in host:
        raise ValueError(f'ray address {address!r}: expected host:port (e.g. 127.0.0.1:6379)')
    try:
        number = int(port)
    except ValueError:
        raise ValueError(f'ray address {address!r}: port {port!r} is not a number') from None
    if not 0 < number < 65536:
        raise ValueError(f'ray address {address!r}: port {number} is out of range')
    return scheme, host, number


def check_address(address: str, timeout_s: float = 3.0) -> None:
    """Raise ClusterUnreachable unless something accepts a TCP connection at ``address``."""
    try:
        _, host, port = split_address(address)
    except ValueError as exc:
        raise ClusterUnreachable(str(exc)) from None
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            pass
    except socket.timeout:
        raise ClusterUnreachable(f'ray address {address} does not answer (no reply to a TCP '
                                 f'connection within {timeout_s:g} s)') from None
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise ClusterUnreachable(f'ray address {address} does not answer ({reason.lower()}); '
                                 'is `ray start --head` running there?') from None


def resolve_address(address: Optional[str]) -> str:
    """Return the address to join: ``address``, else ``RAY_ADDRESS``, else ''.

    '': a local instance.
    """
    return (address if address is not None else os.environ.get('RAY_ADDRESS', '')).strip()


def keep_loopback() -> None:
    """Make Ray keep a loopback node address as given (call before starting a Ray node).

    Ray 2.60 rewrites a node address of 127.0.0.1 to the machine's network address
    (``ray._private.services.resolve_ip_for_localhost``) and then binds its gRPC servers to
    every interface and its agents to that address. A node started here must stay on
    loopback (nothing may reach it from outside, and it talks to nothing outside), so
    the address it is given is the one it uses; `ss -tlnp` then lists every Ray socket on
    127.0.0.1. A non-loopback address is left as it is.
    """
    from ray._private import services
    if not getattr(services.resolve_ip_for_localhost, 'keeps_loopback', False):
        def resolve(host: str) -> str:
            if not host:
                raise ValueError(f'Malformed host: {host}')
            return LOOPBACK if host in (LOOPBACK, 'localhost') else host
        resolve.keeps_loopback = True
        services.resolve_ip_for_localhost = resolve


def connect(address: Optional[str] = None, *, num_cpus: Optional[int] = None,
            temp_dir: Optional[str] = None, timeout_s: float = 3.0) -> Connection:
    """Join the Ray cluster at ``address`` (or ``RAY_ADDRESS``), else start Ray here.

    A local instance gets ``num_cpus`` (default: this machine's cores), no dashboard, binds
    127.0.0.1 only and sends nothing off the machine (`no_egress_env`). Joining a cluster
    whose head is on this machine's loopback binds the driver to loopback too.
    ``temp_dir``: Ray's session folder for a local instance (keep it short: Ray's socket
    paths must fit in about 107 characters).

    :raises ClusterUnreachable: the address does not answer.
    """
    os.environ.setdefault('RAY_USAGE_STATS_ENABLED', '0')
    import ray
    keep_loopback()
    if ray.is_initialized():
        return Connection(resolve_address(address), False,
                          ray.get_runtime_context().get_node_id(),
                          float(ray.cluster_resources().get('CPU', 0)))
    target = resolve_address(address)
    kwargs = dict(include_dashboard=False, log_to_driver=False, configure_logging=False)
    if target:
        check_address(target, timeout_s)
        _, host, _ = split_address(target)
        if host in (LOOPBACK, 'localhost'):
            kwargs['_node_ip_address'] = LOOPBACK
        kwargs.pop('include_dashboard')     # a cluster's head decides that
        ray.init(address=target, **kwargs)
    else:
        with no_egress_env():
            ray.init(num_cpus=num_cpus or os.cpu_count() or 1, _node_ip_address=LOOPBACK,
                     _temp_dir=temp_dir, **kwargs)
    return Connection(target, True, ray.get_runtime_context().get_node_id(),
                      float(ray.cluster_resources().get('CPU', 0)))


def disconnect(connection: Optional[Connection]) -> None:
    """Leave Ray if `connect` joined it (a local instance started there stops)."""
    if connection is not None and connection.owned:
        import ray
        ray.shutdown()


__all__ = ['ClusterUnreachable', 'Connection', 'NO_EGRESS_ENV', 'check_address', 'connect',
           'disconnect', 'keep_loopback', 'no_egress_env', 'resolve_address', 'split_address']
