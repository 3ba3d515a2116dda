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
"""The layers of docs/architecture.md, enforced: who may import whom, read from the source.

Every import statement counts, also those inside functions, so a lazy import cannot hide
a dependency the layering forbids.
"""

import ast
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGE = ROOT / 'carruthers_ros'

# Layer -> the project layers it may import (itself included).
ALLOWED = {
    'model': {'model'},
    'planners': {'model', 'planners'},
    'drl': {'model', 'planners', 'drl'},
    'interfaces': {'model', 'interfaces'},
    'cycle': {'model', 'planners', 'drl', 'interfaces', 'cycle'},
    'audit': {'model', 'interfaces', 'audit'},
    'nodes': {'model', 'interfaces', 'cycle', 'audit', 'nodes'},
    'tools': {'model', 'planners', 'drl', 'interfaces', 'cycle', 'audit', 'nodes', 'tools'},
}
ROS = {'rclpy', 'rosidl_runtime_py', 'rosbag2_py', 'launch', 'launch_ros', 'carruthers_interfaces'}
LEARNING = {'gymnasium', 'torch', 'stable_baselines3', 'sb3_contrib'}
# Layer (or module) -> third-party top-level packages it must not import.
FORBIDDEN = {
    'model': ROS | LEARNING | {'ortools', 'mcap', 'mcap_ros2'},
    'planners': ROS | LEARNING | {'mcap', 'mcap_ros2'},
    'drl': ROS | {'ortools', 'mcap', 'mcap_ros2'},
    # A cycle runs in a child process of the scheduler node and never joins the ROS graph.
    'cycle': {'rclpy'},
    'interfaces.topics': ROS,
    'audit.bag_format': ROS,
    'audit.bag_recorder': ROS,
    'audit.bag_reader': ROS,
}


def _modules():
    for path in sorted(PACKAGE.rglob('*.py')):
        parts = path.relative_to(ROOT).with_suffix('').parts
        name = '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)
        yield name, path


def _imports(name: str, path: pathlib.Path):
    """(line, absolute module name) of every import in a module, at any depth."""
    package = name if path.name == '__init__.py' else name.rpartition('.')[0]
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split('.')
                base = base[:len(base) - node.level + 1]
                module = '.'.join(base + ([node.module] if node.module else []))
            else:
                module = node.module
            yield node.lineno, module
            # `from carruthers_ros import audit` names a package of the project.
            if module == 'carruthers_ros':
                for alias in node.names:
                    yield node.lineno, f'carruthers_ros.{alias.name}'


MODULES = dict(_modules())
IMPORTS = {name: list(_imports(name, path)) for name, path in MODULES.items()}


def _layer(module: str) -> str:
    parts = module.split('.')
    return parts[1] if len(parts) > 1 and parts[0] == 'carruthers_ros' else ''


@pytest.mark.unit
def test_every_module_belongs_to_a_layer():
    loose = [n for n in MODULES if n != 'carruthers_ros' and _layer(n) not in ALLOWED]
    assert not loose, f'modules outside the layers of docs/architecture.md: {loose}'


@pytest.mark.unit
@pytest.mark.parametrize('layer', sorted(ALLOWED))
def test_a_layer_imports_only_the_layers_below_it(layer):
    wrong = [f'{MODULES[n].relative_to(ROOT)}:{line} imports {m}'
             for n, found in IMPORTS.items() if _layer(n) == layer
             for line, m in found
             if m.split('.')[0] == 'carruthers_ros' and m != 'carruthers_ros'
             and _layer(m) not in ALLOWED[layer]]
    assert not wrong, f'{layer} may import only {sorted(ALLOWED[layer])}:\n' + '\n'.join(wrong)


@pytest.mark.unit
@pytest.mark.parametrize('scope', sorted(FORBIDDEN))
def test_pure_layers_import_no_ros_or_learning_stack(scope):
    prefix = f'carruthers_ros.{scope}'
    wrong = [f'{MODULES[n].relative_to(ROOT)}:{line} imports {m}'
             for n, found in IMPORTS.items() if n == prefix or n.startswith(prefix + '.')
             for line, m in found if m.split('.')[0] in FORBIDDEN[scope]]
    assert not wrong, f'{scope} must not import {sorted(FORBIDDEN[scope])}:\n' + '\n'.join(wrong)


@pytest.mark.unit
def test_the_topic_names_import_nothing():
    """Tools that only read recordings take the names from here, without ROS."""
    assert IMPORTS['carruthers_ros.interfaces.topics'] == []


@pytest.mark.unit
def test_no_mock_outside_the_tests():
    wrong = [f'{MODULES[n].relative_to(ROOT)}:{line} imports {m}'
             for n, found in IMPORTS.items() for line, m in found
             if m in ('mock', 'unittest.mock') or m.startswith('unittest')]
    assert not wrong, 'production code must not patch itself:\n' + '\n'.join(wrong)


@pytest.mark.unit
def test_every_project_import_resolves():
    """A module moved without its importers updated fails here, not in a node at run time."""
    names = set(MODULES)
    wrong = [f'{MODULES[n].relative_to(ROOT)}:{line} imports {m}'
             for n, found in IMPORTS.items() for line, m in found
             if m.split('.')[0] == 'carruthers_ros' and m not in names]
    assert not wrong, '\n'.join(wrong)


def _imports_in_functions(path: pathlib.Path):
    """(line number, source line) of every import of the project inside a function."""
    lines = path.read_text().splitlines()

    def visit(node, in_function):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.Import, ast.ImportFrom)) and in_function:
                if isinstance(child, ast.ImportFrom):
                    top = (child.module or '').split('.')[0]
                    ours = child.level > 0 or top == 'carruthers_ros'
                else:
                    ours = any(a.name.split('.')[0] == 'carruthers_ros' for a in child.names)
                if ours:
                    yield child, lines
            yield from visit(child, in_function
                             or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)))

    yield from visit(ast.parse('\n'.join(lines), str(path)), False)


@pytest.mark.unit
def test_a_lazy_project_import_says_why():
    """A module of the project is imported at the top unless a comment says why not
    (docs/architecture.md): on the line above the import or on the import itself."""
    wrong = []
    for name, path in MODULES.items():
        for node, lines in _imports_in_functions(path):
            above = lines[node.lineno - 2].strip() if node.lineno > 1 else ''
            own = lines[node.lineno - 1:node.end_lineno]
            if not above.startswith('#') and not any('#' in line for line in own):
                wrong.append(f'{path.relative_to(ROOT)}:{node.lineno}: {own[0].strip()}')
    assert not wrong, ('import these at the top, or say on the line above why not '
                       '(e.g. "# lazy: loads torch"):\n' + '\n'.join(wrong))


@pytest.mark.integration
@pytest.mark.slow
def test_importing_the_drl_layer_leaves_torch_settings_alone():
    """Issue #16: process-wide settings are applied by entry points, not by imports."""
    code = ('import torch, carruthers_ros.drl.training, carruthers_ros.drl.rollout, '
            'carruthers_ros.drl.imitation\n'
            'assert torch.distributions.Distribution._validate_args, "changed at import"\n'
            'from carruthers_ros.drl.process import use_policy_settings\n'
            'use_policy_settings()\n'
            'assert not torch.distributions.Distribution._validate_args\n')
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=120, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
