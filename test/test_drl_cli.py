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
"""The drl command's argument handling (training itself is tested in test_scheduling_env)."""

import argparse

import pytest

from carruthers_ros.tools import drl_cli

pytestmark = pytest.mark.unit


def test_cost_seed_lists():
    assert drl_cli._seed_list('10-13') == [10, 11, 12, 13]
    assert drl_cli._seed_list('10,12, 14') == [10, 12, 14]
    assert drl_cli._seed_list('3,10-11') == [3, 10, 11]
    for bad in ('', 'x', '5-2', '-1', '1-'):
        with pytest.raises(argparse.ArgumentTypeError):
            drl_cli._seed_list(bad)


def test_bad_cost_seeds_are_refused_before_any_training(capsys, tmp_path):
    with pytest.raises(SystemExit) as exc:
        drl_cli.main(['train', '--cost-seeds', 'ten', '--out', str(tmp_path)])
    assert exc.value.code == 2
    assert 'expected seeds like 10-17' in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


def test_a_lever_file_with_a_bad_setting_is_refused_before_any_training(capsys, tmp_path):
    lever = tmp_path / 'lever.yaml'
    lever.write_text('star_visits: 2\nreward:\n  oed_potential:\n    scael: 2000.0\n')
    out = tmp_path / 'run'
    assert drl_cli.main(['train', '--env-config', str(lever), '--out', str(out)]) == 2
    err = capsys.readouterr().err
    assert f'{lever}: training config env: unknown key reward.oed_potential.scael' in err
    assert not out.exists() or not any(out.iterdir())
