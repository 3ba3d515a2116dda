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
"""carruthers_ros: DRL operations scheduling for the Carruthers Geocorona Observatory."""

import os
from glob import glob

from setuptools import find_packages, setup

package_name = 'carruthers_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    # The mission model reads its scenario data at run time.
    package_data={package_name: []},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/data', glob('data/*.csv')),
        ('share/' + package_name + '/launch', glob('launch/*.py')),
        # Policies trained by `drl train` for the default scenario's horizons (policies/README.md).
        *[('share/' + package_name + '/' + d, glob(d + '/*.zip') + glob(d + '/*.json')
           + glob(d + '/*.md')) for d in sorted(glob('policies/*')) if os.path.isdir(d)],
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='carruthers_ros maintainers',
    maintainer_email='carruthers-ros@example.org',
    description='DRL operations scheduling for the Carruthers Geocorona Observatory.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'schedule_publisher = carruthers_ros.nodes.schedule_publisher:main',
            'schedule_listener = carruthers_ros.nodes.schedule_listener:main',
            'plan = carruthers_ros.tools.plan_cli:main',
            'constraint_input_node = carruthers_ros.nodes.constraint_input_node:main',
            'scheduler_node = carruthers_ros.nodes.scheduler_node:main',
            'validator_node = carruthers_ros.nodes.validator_node:main',
            'bringup = carruthers_ros.nodes.bringup:main',
            'blackout_update = carruthers_ros.tools.blackout_update_cli:main',
            'audit_recorder_node = carruthers_ros.nodes.audit_recorder_node:main',
            'review = carruthers_ros.audit.review:main',
            'replay = carruthers_ros.audit.replay:main',
            'drl = carruthers_ros.tools.drl_cli:main',
            'keygen = carruthers_ros.tools.operator_keygen:main',
            'release_node = carruthers_ros.nodes.release_node:main',
            'signoff = carruthers_ros.tools.signoff_cli:main',
            'ops = carruthers_ros.tools.ops_cli:main',
        ],
    },
)
