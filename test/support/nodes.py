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
"""Node processes on loopback: their environment, the launcher, and the scenario files."""

import copy
import os
import pathlib
import subprocess
import sys

import yaml

ROOT = pathlib.Path(__file__).resolve().parents[2]
#: The four-day horizon the node-set tests plan on.
START, END = '2025-11-10T00:00:00Z', '2025-11-14T00:00:00Z'
#: The hard checks, as the approving validator of a node set runs them.
HARD_CHECKS = ('[INST-1,INST-2,INST-3,INST-4,INST-5,INST-6,INST-7,INST-8,'
               'POWER-1,POWER-2,POWER-3,POWER-4,POWER-5,POWER-6]')
SCIENCE_CHECKS = '[SCI-1,SCI-2,SCI-3,SCI-4,SCI-5]'


def ros_env(**extra):
    """Environment for child processes that join this test run's DDS domain (loopback)."""
    return dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1',
                **extra)


def node(module, *params, env, package='carruthers_ros.nodes', **popen):
    """Start ``package.module`` with ``-p`` parameters, in a session of its own.

    `os.killpg` on its pid then reaches any planning process it starts; its stderr is
    merged into its stdout.
    """
    command = [sys.executable, '-m', f'{package}.{module}', '--ros-args']
    for p in params:
        command += ['-p', p]
    options = dict(stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                   start_new_session=True)
    options.update(popen)
    return subprocess.Popen(command, env=env, **options)


def short_horizon_config(path):
    """Write the shipped scenario config to ``path``, without Jupiter as a calibration target.

    A horizon of days cannot hold Jupiter's SCI-4 sequence (in reach from Nov 29).
    """
    from carruthers_ros.model.scenario import load_config
    cfg = copy.deepcopy(load_config())
    targets = yaml.safe_load((ROOT / 'config' / 'calibration_targets.yaml').read_text())
    cfg['calibration_targets'] = [t['name'] for t in targets['targets']
                                  if t['name'] != 'jupiter']
    path = pathlib.Path(path)
    path.write_text(yaml.safe_dump(cfg))
    return path
