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
"""Every relative link of the README, the changelog and docs/ resolves: the file, and the anchor.

Anchors are GitHub's heading ids: the heading's text in lower case, without punctuation, spaces
as hyphens, a repeated heading numbered -1, -2, ... Links inside code are not links.
"""

import pathlib
import re
from typing import Dict, Iterator, List, Set, Tuple

import pytest

pytestmark = pytest.mark.unit

ROOT = pathlib.Path(__file__).resolve().parents[1]
PAGES = sorted([ROOT / 'README.md', ROOT / 'CHANGELOG.md', ROOT / 'policies' / 'README.md']
               + list((ROOT / 'docs').rglob('*.md')))

FENCE = re.compile(r'^\s*(```|~~~)')
INLINE_CODE = re.compile(r'`[^`\n]*`')
LINK = re.compile(r'!?\[(?:[^\[\]]|\[[^\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+"[^"]*")?\s*\)')
HEADING = re.compile(r'^(#{1,6})\s+(.*?)\s*#*\s*$')


def _prose_lines(text: str) -> Iterator[Tuple[int, str]]:
    """Yield (line number, line) outside fenced code blocks."""
    fenced = False
    for number, line in enumerate(text.splitlines(), 1):
        if FENCE.match(line):
            fenced = not fenced
            continue
        if not fenced:
            yield number, line


def slug(heading: str) -> str:
    """Return GitHub's id of a heading (before numbering repeats)."""
    text = re.sub(r'\[([^\]]*)\]\([^)]*\)', r'\1', heading)      # a link: its text
    text = text.replace('`', '').strip().lower()
    text = re.sub(r'[^\w\- ]', '', text)
    return text.replace(' ', '-')


def anchors(page: pathlib.Path) -> Set[str]:
    """Return the ids of a page's headings."""
    seen: Dict[str, int] = {}
    ids = set()
    for _, line in _prose_lines(page.read_text(encoding='utf-8')):
        m = HEADING.match(line)
        if not m:
            continue
        base = slug(m.group(2))
        n = seen.get(base, 0)
        seen[base] = n + 1
        ids.add(base if n == 0 else f'{base}-{n}')
    return ids


def links(page: pathlib.Path) -> List[Tuple[int, str]]:
    """Return (line, target) of each relative link in a page's prose."""
    found = []
    for number, line in _prose_lines(page.read_text(encoding='utf-8')):
        for m in LINK.finditer(INLINE_CODE.sub('', line)):
            target = m.group(1)
            if re.match(r'^[a-z][a-z0-9+.-]*:', target):       # http:, https:, mailto:
                continue
            found.append((number, target))
    return found


def broken(page: pathlib.Path, root: pathlib.Path = ROOT) -> List[str]:
    """Return the page's links that do not resolve, each with its line and why."""
    bad = []
    for number, target in links(page):
        path, _, anchor = target.partition('#')
        dest = (page.parent / path).resolve() if path else page
        where = f'{page.relative_to(root)}:{number}: {target}'
        if not dest.exists():
            bad.append(f'{where} (no such file)')
        elif anchor and dest.suffix == '.md' and anchor not in anchors(dest):
            bad.append(f'{where} (no heading with that id in {dest.name})')
    return bad


def test_the_slug_is_githubs():
    assert slug('Two readings: `mission` and `paper`') == 'two-readings-mission-and-paper'
    assert slug('2026-12-14 · The guard (`686a012`)') == '2026-12-14--the-guard-686a012'
    assert slug('Profiles (`config/training.yaml`, `profiles`)') == \
        'profiles-configtrainingyaml-profiles'


def test_a_broken_link_is_found(tmp_path):
    page = tmp_path / 'page.md'
    (tmp_path / 'there.md').write_text('# Here it is\n')
    page.write_text('[ok](there.md#here-it-is) [gone](missing.md) [bad](there.md#nowhere)\n'
                    '`[code](missing.md)`\n```\n[fenced](missing.md)\n```\n'
                    '[web](https://example.org/x) [self](#top)\n# Top\n')
    found = [t for _, t in links(page)]
    assert found == ['there.md#here-it-is', 'missing.md', 'there.md#nowhere', '#top']
    assert broken(page, tmp_path) == [
        'page.md:1: missing.md (no such file)',
        'page.md:1: there.md#nowhere (no heading with that id in there.md)']


@pytest.mark.parametrize('page', [p for p in PAGES if p.exists()],
                         ids=[str(p.relative_to(ROOT)) for p in PAGES if p.exists()])
def test_every_relative_link_resolves(page):
    assert not broken(page), '\n'.join(broken(page))
