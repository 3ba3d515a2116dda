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
"""Every test is in exactly one group: unit, integration or system (setup.cfg declares them).

unit: in this process, no ROS context and no subprocess; integration: an rclpy context in
this process, or a subprocess of one node or tool; system: a node set, several node
processes on loopback. A module names its group in its `pytestmark`; a module of mixed
tests marks each test instead.
"""

import ast
import pathlib

import pytest

pytestmark = pytest.mark.unit

GROUPS = ('unit', 'integration', 'system')
HERE = pathlib.Path(__file__).resolve().parent


def groups_of(item):
    return sorted({m.name for m in item.iter_markers() if m.name in GROUPS})


def test_every_collected_test_has_exactly_one_group(request):
    wrong = [f'{item.nodeid}: {groups_of(item) or "none"}' for item in request.session.items
             if len(groups_of(item)) != 1]
    assert not wrong, 'not in exactly one group:\n' + '\n'.join(wrong)


def _marks(node):
    """The group names among the `pytest.mark.X` in an expression (a list, a call, a name)."""
    return [n.attr for n in ast.walk(node) if isinstance(n, ast.Attribute) and n.attr in GROUPS
            and isinstance(n.value, ast.Attribute) and n.value.attr == 'mark']


def module_groups(path):
    """Each test function of a module, with the groups its module and its decorators give."""
    tree = ast.parse(path.read_text(encoding='utf-8'))
    module = []
    for stmt in tree.body:
        if isinstance(stmt, ast.Assign) and any(getattr(t, 'id', None) == 'pytestmark'
                                                for t in stmt.targets):
            module += _marks(stmt.value)
    found = {}

    def visit(body, inherited, prefix):
        for stmt in body:
            if isinstance(stmt, ast.ClassDef) and stmt.name.startswith('Test'):
                own = [g for d in stmt.decorator_list for g in _marks(d)]
                visit(stmt.body, inherited + own, f'{prefix}{stmt.name}::')
            elif isinstance(stmt, ast.FunctionDef) and stmt.name.startswith('test_'):
                own = [g for d in stmt.decorator_list for g in _marks(d)]
                found[prefix + stmt.name] = inherited + own
    visit(tree.body, module, '')
    return found


def test_every_test_in_every_module_has_exactly_one_group():
    """The same, read from the source: a module left out of this run is checked too."""
    wrong = [f'{path.name}::{name}: {groups or "none"}'
             for path in sorted(HERE.glob('test_*.py'))
             for name, groups in module_groups(path).items() if len(groups) != 1]
    assert not wrong, 'not in exactly one group:\n' + '\n'.join(wrong)


def test_the_check_finds_a_test_without_a_group_and_one_with_two(tmp_path):
    source = tmp_path / 'test_sample.py'
    source.write_text('import pytest\npytestmark = [pytest.mark.slow, pytest.mark.unit]\n\n'
                      'def test_one():\n    pass\n\n'
                      '@pytest.mark.system\ndef test_two():\n    pass\n')
    assert module_groups(source) == {'test_one': ['unit'], 'test_two': ['unit', 'system']}
    source.write_text('import pytest\n\ndef test_one():\n    pass\n\n'
                      'class TestThem:\n    @pytest.mark.integration\n'
                      '    def test_two(self):\n        pass\n')
    assert module_groups(source) == {'test_one': [], 'TestThem::test_two': ['integration']}
