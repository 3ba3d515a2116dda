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
"""The node set's executables, one node per module."""

import sys


def read_only(description: str = ''):
    """The descriptor of a parameter fixed at start: `ros2 param set` is refused with a
    reason, rather than reported as set and never applied."""
    from rcl_interfaces.msg import ParameterDescriptor     # lazy: the package imports no ROS
    return ParameterDescriptor(description=description, read_only=True)


def shutdown_or_raise(name: str, exc: BaseException) -> None:
    """In a node's main(): an exception after SIGINT shut the context down is the shutdown.

    rclpy's SIGINT handler shuts the context down under whatever callback is in flight, and
    the executor can then fail inside rclpy ("Unable to convert call argument ..."): that is
    the shutdown asked for, not a crash. With the context still up it is a real failure.
    """
    import rclpy
    if rclpy.ok():
        raise exc
    print(f'{name}: shut down while a callback ran ({exc})', file=sys.stderr, flush=True)
