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
"""`drl sweep` (issue 21): the sweep YAML, Ray tasks against the sequential run, faults.

The Ray tests start a local Ray instance of 2 CPUs on loopback (carruthers_ros.drl.cluster)
with its own session folder, and run the 4-day horizon with the smoke profile and no J'
rewards, so a training takes a fraction of a second and a run a few seconds.
"""

import hashlib
import importlib.util
import json
import os
import shutil
import signal
import socket
import tempfile
import threading
import time
import zipfile
from dataclasses import replace
from pathlib import Path

import pytest
import yaml

from carruthers_ros.cycle.request import PlannerSettings
from carruthers_ros.drl.cluster import ClusterUnreachable, check_address, split_address
from carruthers_ros.drl.sweep import (STATUS, SweepConfigError, load_sweep, parse_sweep,
                                      run_sweep, score_run, train_run)
from carruthers_ros.tools import drl_cli

from support.wait import wait_for

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / 'config' / 'sweeps' / 'smoke.yaml'


def _tiny(where, **over):
    return parse_sweep({'sweep': _tiny_data(where, **over)})


def _tiny_data(where, **over):
    data = {'name': 'tiny', 'storage': str(where),
            'problem': {'start_utc': '2025-11-10T00:00:00Z', 'end_utc': '2025-11-14T00:00:00Z'},
            'profile': 'smoke', 'seeds': [0], 'budgets': [128],
            'variants': {'paper': {}, 'no_penalty': {'reward': {'do_nothing': 0.0}}},
            'jprime': False, 'rollout': {'episodes': 2, 'seed': 1000},
            'scoring': {'select_seeds': [100], 'report_seeds': [1, 2]},
            'resources': {'num_cpus': 1}, 'max_retries': 3}
    data.update(over)
    return data


def _dead_port() -> int:
    """A loopback port nothing listens on (bound, then closed)."""
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def _policy_digest(folder: Path) -> str:
    with zipfile.ZipFile(folder / 'model.zip') as z:
        return hashlib.sha256(z.read('policy.pth')).hexdigest()


@pytest.fixture
def ray_tmp():
    """A factory of Ray session folders, short (Ray's socket paths) and removed after."""
    made = []

    def make() -> str:
        made.append(tempfile.mkdtemp(prefix='r21-', dir='/tmp'))
        return made[-1]
    yield make
    for folder in made:
        shutil.rmtree(folder, ignore_errors=True)


# ------------------------------------------------------------------ config (fast)

@pytest.mark.unit
def test_the_shipped_smoke_sweep_is_a_grid_of_seeds_variants_and_budgets():
    config = load_sweep(SMOKE)
    runs = config.runs()
    assert len(runs) == len(config.seeds) * len(config.variants) * len(config.budgets) == 4
    assert len({r.key for r in runs}) == 4
    assert {r.env_overrides.get('reward', {}).get('do_nothing') for r in runs} == {None, 0.0}
    assert config.profile == 'smoke' and config.jprime is False


@pytest.mark.unit
@pytest.mark.parametrize('change, reason', [
    ({'seeds': []}, 'seeds: expected a non-empty list'),
    ({'seeds': '3-1'}, 'range \'3-1\' is empty'),
    ({'seeds': [0, 0]}, 'listed twice'),
    ({'budgets': [0]}, 'budgets: expected an integer >= 1'),
    ({'profile': 'nope'}, "unknown training profile 'nope'"),
    ({'variants': {'x': {'reward': {'do_nothin': 0.0}}}}, 'unknown key reward.do_nothin'),
    ({'variants': {'x': {'invalid_action': 'explode'}}}, "invalid_action='explode' (wait | "),
    ({'variants': {'x': {'file': 'no/such/file.yaml'}}}, 'cannot read'),
    ({'scoring': {'select_seeds': [1], 'report_seeds': [1, 2]}}, 'overlap: [1]'),
    ({'resources': {'num_cpus': 0}}, 'num_cpus: expected a number > 0'),
    ({'budget': [5]}, 'unknown key(s) budget'),
    ({'storage': ''}, 'storage: expected a folder path'),
])
def test_a_bad_sweep_is_refused_with_its_reason(tmp_path, change, reason):
    with pytest.raises(SweepConfigError) as exc:
        _tiny(tmp_path, **change)
    assert reason in str(exc.value)


@pytest.mark.unit
def test_a_variant_can_name_a_lever_file():
    config = _tiny('/tmp/unused', variants={
        'oed': {'file': str(ROOT / 'config' / 'drl_levers' / 'oed_objective.yaml')}})
    assert config.variants[0].env_overrides['reward']['oed_potential']['scale'] == 200.0


@pytest.mark.unit
def test_drl_sweep_exits_2_with_the_reason_for_a_bad_yaml(tmp_path, capsys):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('sweep:\n  storage: x\n  seeds: [0]\n  budgets: [10]\n  variants: 3\n')
    assert drl_cli.main(['sweep', str(bad)]) == 2
    err = capsys.readouterr().err
    assert f'{bad}: variants: expected a mapping' in err
    missing = tmp_path / 'missing.yaml'
    assert drl_cli.main(['sweep', str(missing)]) == 2
    assert 'No such file' in capsys.readouterr().err


@pytest.mark.unit
def test_an_address_that_does_not_answer_is_a_clear_error_within_seconds(tmp_path, capsys):
    port = _dead_port()
    started = time.monotonic()
    with pytest.raises(ClusterUnreachable) as exc:
        check_address(f'127.0.0.1:{port}')
    assert 'does not answer' in str(exc.value) and str(port) in str(exc.value)
    rc = drl_cli.main(['sweep', str(SMOKE), '--address', f'127.0.0.1:{port}',
                       '--storage', str(tmp_path / 's')])
    assert rc == 2
    assert f'ray address 127.0.0.1:{port} does not answer' in capsys.readouterr().err
    assert time.monotonic() - started < 20
    assert not list((tmp_path / 's').glob('*/model.zip')), 'nothing may train'


@pytest.mark.unit
def test_ray_addresses_are_parsed_and_a_bad_one_refused_by_the_planner_settings():
    assert split_address('127.0.0.1:6380') == ('', '127.0.0.1', 6380)
    assert split_address('head.example') == ('', 'head.example', 6379)
    assert split_address('ray://head:10002') == ('ray', 'head', 10002)
    for bad in ('http://x:1', 'host:port', 'h:70000', ':5'):
        with pytest.raises(ValueError):
            split_address(bad)
    PlannerSettings(ray_address='127.0.0.1:6380').check()
    with pytest.raises(ValueError, match='port'):
        PlannerSettings(ray_address='127.0.0.1:sixty').check()


@pytest.mark.unit
def test_a_stored_result_of_another_sweep_definition_is_not_taken_as_done(tmp_path):
    config = _tiny(tmp_path, variants={'paper': {}})
    run = config.runs()[0]
    folder = run.folder(config.with_storage(tmp_path).storage)
    folder.mkdir(parents=True)
    other = config.identity(replace(run, env_overrides={'reward': {'do_nothing': 0.0}}))
    (folder / 'result.json').write_text(json.dumps({'identity': other}))
    with pytest.raises(SweepConfigError, match='another sweep definition'):
        run_sweep(config, sequential=True, out=lambda line: None)


# ---------------------------------------------------------------------- Ray (slow)

@pytest.mark.integration
@pytest.mark.slow
def test_a_ray_sweep_gives_what_the_runs_give_one_after_the_other(tmp_path, capsys,
                                                                   ray_tmp):
    config = _tiny(tmp_path / 'ray')
    lines = []
    report = run_sweep(config, num_cpus=2, temp_dir=ray_tmp(), out=lines.append)
    assert not report.failed, report.table()
    assert report.where.startswith('local Ray (2 CPUs)')
    # The same runs, one after the other in this process, with the same seeds.
    seq = config.with_storage(tmp_path / 'seq')
    for run in seq.runs():
        alone = score_run(seq, run, train_run(seq, run))
        on_ray = next(r for r in report.results if r.key == run.key)
        assert on_ray.train_node not in ('', 'local'), 'the training ran as a Ray task'
        assert on_ray.timesteps == alone['timesteps'] == 128
        assert on_ray.episode_J == alone['episode_J']
        assert on_ray.episode_feasible == alone['episode_feasible']
        assert on_ray.held_out_J == alone['held_out_J']
        assert (_policy_digest(run.folder(report.config.storage))
                == _policy_digest(run.folder(seq.storage)))
    # One line per run when it starts and when it is done, then the table.
    for run in config.runs():
        assert any('running' in ln and run.key in ln for ln in lines), lines
        assert any(' done ' in ln and run.key in ln for ln in lines), lines
    assert (Path(report.config.storage) / 'summary.md').read_text().count('| done |') == 2

    # Run again, from the command line: every run is done, nothing trains, no Ray starts.
    stamps = {r.key: (Path(report.config.storage) / r.key / 'model.zip').stat().st_mtime_ns
              for r in report.results}
    yaml_file = tmp_path / 'tiny.yaml'
    yaml_file.write_text(yaml.safe_dump({'sweep': _tiny_data(report.config.storage)}))
    assert drl_cli.main(['sweep', str(yaml_file)]) == 0
    printed = capsys.readouterr().out
    for key in stamps:
        assert f'{key}: finished earlier, skipped' in printed, printed
        assert f'| {key} | 0 |' in printed, 'the summary table has the run'
    assert '2 runs on this process' not in printed and '2 done earlier' in printed, printed
    assert {k: (Path(report.config.storage) / k / 'model.zip').stat().st_mtime_ns
            for k in stamps} == stamps


@pytest.mark.integration
@pytest.mark.slow
def test_a_worker_killed_mid_training_is_retried_and_resumes_from_its_checkpoint(tmp_path,
                                                                                 ray_tmp):
    # Checkpoints every 512 steps, killed after two: 4096 leaves the first attempt most of its
    # budget to go, for the second to resume.
    config = _tiny(tmp_path, variants={'paper': {}}, budgets=[4096],
                   profile_overrides={'checkpoint_every': 512})
    run = config.runs()[0]
    folder = run.folder(config.with_storage(tmp_path).storage)
    killed = {}

    def kill_once_it_has_two_checkpoints():
        try:
            status = json.loads((folder / STATUS).read_text())
        except (OSError, ValueError):
            status = {}
        ckpts = list((folder / 'checkpoints').glob('model_*_steps.zip'))
        if status.get('phase') == 'training' and len(ckpts) >= 2:
            os.kill(int(status['pid']), signal.SIGKILL)
            killed.update(pid=int(status['pid']), checkpoints=len(ckpts))
        return killed

    def kill_after_a_checkpoint():
        try:
            wait_for(kill_once_it_has_two_checkpoints, 240, 'two checkpoints', interval=0.1)
        except TimeoutError:
            pass                       # `killed` stays empty: asserted below

    killer = threading.Thread(target=kill_after_a_checkpoint, daemon=True)
    killer.start()
    lines = []
    report = run_sweep(config, num_cpus=2, temp_dir=ray_tmp(), out=lines.append)
    killer.join(timeout=5)
    assert killed, 'the training never reached two checkpoints'
    result = report.results[0]
    assert result.state == 'done', report.table()
    assert result.attempts == 2, 'Ray ran the training a second time'
    assert result.resumed_from and 'checkpoints/model_' in result.resumed_from
    assert result.timesteps >= 4096
    assert any('attempt 2' in ln for ln in lines), lines
    # The second attempt went on from a checkpoint: the resumed segment's logs are there.
    assert (folder / 'logs_1').is_dir() and (folder / 'resume1.monitor.csv').exists()


@pytest.mark.integration
@pytest.mark.slow
def test_a_run_that_raises_fails_alone_and_the_sweep_goes_on(tmp_path, ray_tmp):
    # A variant the env rejects only when it is built (the chances' grid is not on the
    # scenario's 30 s grid): the training raises, once.
    broken = {'observation': {'chances': True, 'chance_grid_s': 45}}
    config = _tiny(tmp_path, variants={'paper': {}, 'broken': broken})
    lines = []
    report = run_sweep(config, num_cpus=2, temp_dir=ray_tmp(), out=lines.append)
    states = {r.variant: r for r in report.results}
    assert states['paper'].state == 'done'
    assert states['broken'].state == 'failed' and 'chance_grid_s' in states['broken'].error
    assert states['broken'].attempts == 1, 'an exception that is not an OSError is not retried'
    assert any('failed' in ln and 'broken' in ln for ln in lines)


# ------------------------------------------- bench/results.py --ray (slow, Ray)

FOUR_DAYS = {'start_utc': '2025-11-10T00:00:00Z', 'end_utc': '2025-11-14T00:00:00Z'}


def _results_module():
    spec = importlib.util.spec_from_file_location('bench_results_on_ray',
                                                  ROOT / 'bench' / 'results.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.integration
@pytest.mark.slow
def test_the_results_page_trains_its_independent_trainings_on_ray_and_its_steps_reuse_them(
        tmp_path, monkeypatch, ray_tmp):
    results = _results_module()
    # A page profile of 128-step smoke trainings on four days; the page's one-month steps
    # (ablation, reward variants) run on the same four days. Horizons without one_month:
    # no agility steps (the shifted maneuver is not in four days).
    monkeypatch.setitem(results.PROFILES, 'tiny', {
        'horizons': ['two_month'], 'training_profile': 'smoke',
        'problems': {'one_month': FOUR_DAYS, 'two_month': FOUR_DAYS},
        'drl_steps': {'one_month': 128, 'two_month': 128}, 'episodes': 2, 'extra_seeds': [],
        'ablation_steps': 128, 'cost_pool': [], 'long_steps': {'two_month': 256}})
    over = {'reward': {'sci5_done': 0.0}}
    monkeypatch.setattr(results, 'REWARD_VARIANTS', {
        'drl_one_month_no_sci5_reward': ('no SCI-5 reward', over, ''),
        'drl_one_month_broken': ('broken', {'invalid_action': 'explode'}, '')})
    on_ray = results.Bench('tiny', tmp_path / 'ray', fresh=False)
    jobs, _ = results.training_jobs(on_ray)
    assert [j.key for j in jobs] == ['drl_two_month_s0', 'ablation_one_month',
                                     'drl_one_month_no_sci5_reward', 'drl_one_month_broken',
                                     'drl_two_month_long']
    assert jobs[-1].after == ('drl_two_month_s0',), 'the long run goes on from its base run'
    assert jobs[1].train_kwargs == dict(
        profile='smoke', total_timesteps=128, seed=0, masking=False, init_model=None,
        env_overrides=None, resume=True)

    summary = results.pretrain(on_ray, num_cpus=2, temp_dir=ray_tmp())
    states = {k: r['state'] for k, r in summary['jobs'].items()}
    assert states == {j.key: 'failed' if j.key == 'drl_one_month_broken' else 'done'
                      for j in jobs}, summary
    assert 'explode' in summary['jobs']['drl_one_month_broken']['error']
    assert all(r['node'] not in ('', 'local') for r in summary['jobs'].values()
               if r['state'] == 'done'), 'each training ran as a Ray task'
    assert on_ray.pretrained == set(states) - {'drl_one_month_broken'}
    assert json.loads((tmp_path / 'ray' / 'pretrain.json').read_text())['jobs'].keys() == \
        set(states)

    # The same steps without Ray, one after the other: their own trainings, same seeds.
    from carruthers_ros.drl import training
    real_train, trained = training.train, []

    def counting_train(spec, **kwargs):
        trained.append(Path(kwargs['out']).name)
        return real_train(spec, **kwargs)
    monkeypatch.setattr(training, 'train', counting_train)

    def steps(bench):
        return {'drl_two_month_s0': bench.drl('drl_two_month_s0', 'two_month', 128),
                'ablation_one_month': bench.drl('ablation_one_month', 'one_month', 128,
                                                masking=False),
                'drl_one_month_no_sci5_reward': bench.drl(
                    'drl_one_month_no_sci5_reward', 'one_month', 128, env_overrides=over),
                'drl_two_month_long': bench.longer('two_month', 256)}
    alone = results.Bench('tiny', tmp_path / 'seq', fresh=False)
    reference = steps(alone)
    assert sorted(trained) == sorted(reference), 'each step trained, without Ray'

    # The page's steps after the Ray trainings: each reuses its training, none trains again.
    trained.clear()
    stamps = {k: (tmp_path / 'ray' / k / 'model.zip').stat().st_mtime_ns for k in reference}
    after_ray = steps(on_ray)
    assert trained == [], f'a step trained again: {trained}'
    assert {k: (tmp_path / 'ray' / k / 'model.zip').stat().st_mtime_ns
            for k in reference} == stamps
    for key, ref in reference.items():
        got = after_ray[key]
        assert got['training']['timesteps'] == ref['training']['timesteps'], key
        assert _policy_digest(tmp_path / 'ray' / key) == _policy_digest(tmp_path / 'seq' / key)
        assert got['row']['cost'] == ref['row']['cost'] and got['feasible'] == ref['feasible']
        assert got['placements'] == ref['placements'], key
        meta_ray, meta_seq = (json.loads((tmp_path / side / key / 'training.json').read_text())
                              for side in ('ray', 'seq'))
        for field_ in ('spec', 'seed', 'masking', 'env_overrides', 'profile_config'):
            assert meta_ray[field_] == meta_seq[field_], (key, field_)
    assert after_ray['drl_two_month_long']['training']['timesteps'] == 256

    # The training that failed on Ray: its step trains it here, and fails as it would alone.
    with pytest.raises(ValueError, match='explode'):
        on_ray.drl('drl_one_month_broken', 'one_month', 128,
                   env_overrides={'invalid_action': 'explode'})
    assert trained == ['drl_one_month_broken']
