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
r"""Ray's own ``ray`` command, with a loopback node address kept as given (docs/scale.md).

    python -m carruthers_ros.tools.ray_node start --head --node-ip-address=127.0.0.1 \
        --port=6380 --block
    python -m carruthers_ros.tools.ray_node start --address=127.0.0.1:6380 \
        --node-ip-address=127.0.0.1 --block

Every argument is Ray's (``ray start --help``). The one difference: Ray 2.60 replaces a
node address of 127.0.0.1 by the machine's network address and binds to that, so a
"loopback" cluster would listen on the network; here it stays on 127.0.0.1
(`carruthers_ros.drl.cluster.keep_loopback`), and its processes send nothing off the
machine: Ray's dashboard asks the cloud metadata address which cloud it is on, which a
proxy on a dead loopback port turns into an immediate local failure
(`carruthers_ros.drl.cluster.NO_EGRESS_ENV`). On a real cluster use plain ``ray start``
with each machine's own address. With ``--block`` the node runs in the foreground, so
its one process id stops it (SIGTERM), and nothing else on the machine is touched.
"""

from __future__ import annotations

import os
import sys

from carruthers_ros.drl.cluster import NO_EGRESS_ENV, keep_loopback


def main(argv=None) -> int:
    os.environ.setdefault('RAY_USAGE_STATS_ENABLED', '0')
    os.environ.update(NO_EGRESS_ENV)           # inherited by every process of the node
    keep_loopback()
    from ray.scripts.scripts import main as ray_main
    sys.argv = ['ray'] + list(sys.argv[1:] if argv is None else argv)
    try:
        ray_main()
    except SystemExit as exc:
        return int(exc.code or 0) if not isinstance(exc.code, str) else 1
    return 0


if __name__ == '__main__':
    sys.exit(main())

__all__ = ['main']
