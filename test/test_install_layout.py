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
"""What `ros2 run carruthers_ros <exe>` resolves on a real ROS 2 install exists here too."""

import ast
import os
import pathlib
import subprocess

import pytest
from ament_index_python.packages import get_package_prefix, get_packages_with_prefixes

ROOT = pathlib.Path(__file__).resolve().parents[1]


def declared_executables():
    """console_scripts names declared in setup.py, read without running it."""
    tree = ast.parse((ROOT / 'setup.py').read_text())
    names = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values):
                if isinstance(key, ast.Constant) and key.value == 'console_scripts':
                    names += [e.value.split('=')[0].strip() for e in value.elts]
    return names


@pytest.mark.unit
def test_ament_index_lists_both_packages():
    packages = get_packages_with_prefixes()
    assert 'carruthers_ros' in packages
    assert 'carruthers_interfaces' in packages
    prefix = pathlib.Path(get_package_prefix('carruthers_ros'))
    assert (prefix / 'share' / 'carruthers_ros' / 'package.xml').is_file()
    # Installed data beside it: config, launch file and the shipped policies with provenance.
    share = prefix / 'share' / 'carruthers_ros'
    assert (share / 'config' / 'training.yaml').is_file()
    assert (share / 'launch' / 'carruthers_launch.py').is_file()
    for folder in sorted((ROOT / 'policies').glob('*/model.zip')):
        installed = share / 'policies' / folder.parent.name
        assert (installed / 'model.zip').read_bytes() == folder.read_bytes()
        assert (installed / 'training.json').is_file()


@pytest.mark.unit
def test_every_declared_executable_is_where_ros2_run_looks():
    names = declared_executables()
    assert names, 'setup.py declares no console_scripts'
    lib = pathlib.Path(get_package_prefix('carruthers_ros')) / 'lib' / 'carruthers_ros'
    for name in names:
        exe = lib / name
        assert exe.is_file(), f'{exe} missing'
        assert os.access(exe, os.X_OK), f'{exe} not executable'


@pytest.mark.integration
def test_executable_runs_from_its_ros2_run_path(ros_env):
    exe = (pathlib.Path(get_package_prefix('carruthers_ros'))
           / 'lib/carruthers_ros/schedule_listener')
    out = subprocess.run([str(exe), '--help'], env=ros_env, capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    assert '--count' in out.stdout


# Imports that are not ROS packages but need an exec_depend all the same (rosdep keys).
PYPI_EXEC_DEPENDS = {'ray': 'python3-ray-pip', 'ortools': 'python3-ortools-pip',
                     'torch': 'python3-torch', 'mcap': 'python3-mcap-pip',
                     'mcap_ros2': 'python3-mcap-ros2-support-pip',
                     'gymnasium': 'python3-gymnasium-pip',
                     'stable_baselines3': 'python3-stable-baselines3-pip',
                     'sb3_contrib': 'python3-sb3-contrib-pip', 'tqdm': 'python3-tqdm'}
# Imported by the launch file only, on a real ROS 2 install (the wheels have neither).
LAUNCH_PACKAGES = {'launch', 'launch_ros'}


def imported_top_levels():
    """Every top-level module imported anywhere in the package and the launch file."""
    names = set()
    for path in [*(ROOT / 'carruthers_ros').rglob('*.py'), *(ROOT / 'launch').glob('*.py')]:
        for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
            if isinstance(node, ast.Import):
                names |= {a.name.split('.')[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                names.add(node.module.split('.')[0])
    return names


@pytest.mark.unit
@pytest.mark.slow
def test_package_xml_lists_every_ros_package_and_heavy_dependency_it_imports():
    """`rosdep install` on a real install gets everything the code imports."""
    import xml.etree.ElementTree as ET
    declared = {e.text for e in ET.parse(ROOT / 'package.xml').getroot().iter('exec_depend')}
    ros_packages = set(get_packages_with_prefixes()) | LAUNCH_PACKAGES
    needed = set()
    for name in imported_top_levels() - {'carruthers_ros'}:
        if name in ros_packages:
            needed.add(name)
        elif name in PYPI_EXEC_DEPENDS:
            needed.add(PYPI_EXEC_DEPENDS[name])
    missing = sorted(needed - declared)
    assert not missing, f'package.xml has no exec_depend for: {", ".join(missing)}'
