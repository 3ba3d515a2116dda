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
"""Lint: flake8 (syntax errors, pyflakes, lines over 99 characters), pep257 docstrings, headers."""

import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
PATHS = ['carruthers_ros', 'bench', 'scripts', 'test', 'launch', 'setup.py']
# Both linters read their options from setup.cfg ([flake8], [pydocstyle]), as `make lint` does.
FLAKE8_OPTIONS: list = []
PEP257_OPTIONS = ['--config=setup.cfg']
HEADER = '# Copyright 2026 The carruthers_ros authors'


def python_files():
    for name in PATHS:
        path = ROOT / name
        if path.is_file():
            yield path
        else:
            yield from sorted(p for p in path.rglob('*.py') if '__pycache__' not in p.parts)


@pytest.mark.integration
@pytest.mark.slow
@pytest.mark.parametrize('tool, options', [('flake8', FLAKE8_OPTIONS),
                                           ('pydocstyle', PEP257_OPTIONS)])
def test_linter_reports_nothing(tool, options):
    """flake8 (syntax, pyflakes, line length) and pydocstyle (pep257) find nothing."""
    pytest.importorskip(tool)
    out = subprocess.run([sys.executable, '-m', tool, *options, *PATHS],
                         cwd=ROOT, capture_output=True, text=True, timeout=300)
    report = out.stdout + out.stderr
    assert out.returncode == 0 and not report.strip(), f'{tool} found:\n{report}'


@pytest.mark.unit
def test_every_python_file_starts_with_the_licence_header():
    missing = []
    for path in python_files():
        lines = path.read_text(encoding='utf-8').splitlines()
        if not lines:
            continue                                   # an empty file (a bare __init__.py)
        if lines[0].startswith('#!'):
            lines = lines[1:]                          # a script's shebang comes first
        if not lines or lines[0] != HEADER:
            missing.append(str(path.relative_to(ROOT)))
    assert not missing, f'no licence header ({HEADER!r}) in: {", ".join(missing)}'
