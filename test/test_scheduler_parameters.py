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
"""One source of every planner default: PlannerSettings, the node's parameters, nodes.yaml."""

from dataclasses import fields
import pathlib

import pytest
import yaml

rclpy = pytest.importorskip('rclpy')

from rclpy.parameter import Parameter  # noqa: E402

from carruthers_ros.cycle.request import NODE_PARAMETERS, PlannerSettings  # noqa: E402

pytestmark = pytest.mark.integration

ROOT = pathlib.Path(__file__).resolve().parents[1]


@pytest.fixture(scope='module')
def scheduler():
    """An unconfigured scheduler node in this process: its declared parameters, no planning."""
    from carruthers_ros.nodes.scheduler_node import SchedulerNode
    context = rclpy.Context()
    rclpy.init(context=context)
    node = SchedulerNode(context=context,
                         parameter_overrides=[Parameter('autostart', value=False)])
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)


def test_every_node_parameter_is_a_planner_setting_with_its_default(scheduler):
    defaults = PlannerSettings()
    settings = {f.name for f in fields(PlannerSettings)}
    assert set(NODE_PARAMETERS) <= settings
    for name in NODE_PARAMETERS:
        assert scheduler.get_parameter(name).value == getattr(defaults, name), name
    assert scheduler.settings == defaults


def test_nodes_yaml_sets_only_parameters_the_scheduler_declares_and_values_it_accepts(
        scheduler):
    params = yaml.safe_load((ROOT / 'config' / 'nodes.yaml').read_text())
    given = params['scheduler_node']['ros__parameters']
    declared = {name for name in scheduler._parameters}
    assert not set(given) - declared, f'unknown in nodes.yaml: {set(given) - declared}'
    planner = {k: v for k, v in given.items() if k in NODE_PARAMETERS}
    for name, value in planner.items():
        default = getattr(PlannerSettings(), name)
        assert type(value) is type(default), f'{name}: {value!r} is not a {type(default)}'
    PlannerSettings(**planner).check()
