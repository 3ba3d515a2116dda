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
"""Modules split by responsibility keep their old import paths: the same objects, re-exported."""

import importlib

import pytest

pytestmark = pytest.mark.unit

MOVED = {
    'carruthers_ros.drl.env': {
        'carruthers_ros.drl.env_config': ['EnvConfig', 'EnvConfigError', 'deep_merge',
                                          'env_config', 'load_training_config'],
        'carruthers_ros.drl.problems': ['CHANCE_KINDS', 'n_ground_truths', 'observations_of',
                                        'prepared_problem', 'register_problem',
                                        'shared_chances', 'shared_cost', 'shared_problem',
                                        'shared_rationing', '_CHANCES', '_COSTS', '_RATIONED'],
        'carruthers_ros.drl.reward': ['alpha'],
    },
    'carruthers_ros.drl.training': {
        'carruthers_ros.drl.vec_env': ['GroupedSubprocVecEnv', 'MASK_METHOD',
                                       'default_start_method'],
        'carruthers_ros.drl.callbacks': ['CriticWarmupCallback', 'EpisodeSummaryCallback',
                                         'ThreadsCallback'],
    },
    'carruthers_ros.audit.review': {
        'carruthers_ros.audit.cycle_record': ['Cycle', 'Recorded', 'damage', 'integrity',
                                              'read_cycle', 'read_recording',
                                              'recording_files'],
        'carruthers_ros.audit.plan_diff': ['MOVE_MAX_S', 'NEAR_TERM_DEFAULT_H', 'BlockChange',
                                           'NearTerm', 'PlanDiff', 'WindowChange',
                                           '_frozen_reasons', 'blackout_changes',
                                           'block_changes', 'changes', 'near_term',
                                           'plan_in_force'],
        'carruthers_ros.audit.signoffs': ['Request', 'SignOff', 'operator_requests',
                                          'released_with', 'request_lines', 'signoff_state',
                                          'signoffs', 'who_asked'],
        'carruthers_ros.audit.review_text': ['LISTED', 'change_lines', 'list_lines',
                                             'release_lines', 'show_lines'],
        'carruthers_ros.audit.review_html': ['change_counts', 'html_report', 'overlay',
                                             'timeline'],
    },
}


@pytest.mark.parametrize('old', sorted(MOVED))
def test_an_old_import_path_gives_the_moved_object(old):
    before = importlib.import_module(old)
    for new, names in MOVED[old].items():
        after = importlib.import_module(new)
        for name in names:
            assert getattr(before, name) is getattr(after, name), f'{old}.{name}'


@pytest.mark.parametrize('new', sorted({n for moved in MOVED.values() for n in moved}))
def test_a_part_lists_what_it_defines(new):
    module = importlib.import_module(new)
    public = {name for names in (m.get(new, []) for m in MOVED.values()) for name in names
              if not name.startswith('_')}
    assert public <= set(module.__all__)
