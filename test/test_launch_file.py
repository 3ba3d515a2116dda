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
"""The launch file describes the node set that bringup runs (checked without launch_ros)."""

import ast
import pathlib

import yaml

from test_install_layout import declared_executables  # noqa: I100

ROOT = pathlib.Path(__file__).resolve().parents[1]


def launch_nodes():
    tree = ast.parse((ROOT / 'launch' / 'carruthers_launch.py').read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and any(getattr(t, 'id', '') == 'NODES'
                                                for t in node.targets):
            return ast.literal_eval(node.value)
    raise AssertionError('launch file has no NODES table')


def test_launch_file_starts_installed_executables_with_configured_names():
    nodes = launch_nodes()
    executables = set(declared_executables())
    params = yaml.safe_load((ROOT / 'config' / 'nodes.yaml').read_text())
    assert {e for e, _ in nodes} <= executables
    assert {n for _, n in nodes} == set(params)
    for name in params:
        assert 'ros__parameters' in params[name]


def test_bringup_hosts_the_same_nodes():
    source = (ROOT / 'carruthers_ros' / 'nodes' / 'bringup.py').read_text()
    for _, name in launch_nodes():
        if name.endswith('_validator'):
            assert f"ValidatorNode('{name}')" in source


def test_launch_file_layers_an_overrides_file_on_the_installed_defaults():
    source = (ROOT / 'launch' / 'carruthers_launch.py').read_text()
    assert "DeclareLaunchArgument('overrides_file'" in source
    assert 'parameters=[params, overrides]' in source          # later files win
    demo = yaml.safe_load((ROOT / 'config' / 'demo_nodes.yaml').read_text())
    params = yaml.safe_load((ROOT / 'config' / 'nodes.yaml').read_text())
    for node, values in demo.items():                          # an overlay, not a full set
        assert set(values['ros__parameters']) <= set(params[node]['ros__parameters'])
