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
"""A crash during training (SIGKILL, no chance to save) loses at most one checkpoint interval.

Training runs in its own process on the 4-day horizon (smoke networks, no J' so it is
fast); it is killed once two checkpoints are on disk, then resumed here: the run goes on
from the newest checkpoint, its step count continues, the earlier logs stay, and the
resumed policy rolls out schedules the mask allowed.
"""

import json
import os
import signal
import subprocess
import sys
import textwrap

import pytest

from carruthers_ros.drl.training import ProblemSpec, latest_checkpoint, train

from support.wait import wait_for

# Every test here starts ROS processes, trains or solves for seconds: not in `make test-fast`.
pytestmark = pytest.mark.slow

START, END = '2025-11-10T00:00:00Z', '2025-11-14T00:00:00Z'
EVERY = 256

SCRIPT = textwrap.dedent('''
    import sys
    from carruthers_ros.drl.training import ProblemSpec, train
    if __name__ == '__main__':
        train(ProblemSpec(None, sys.argv[2], sys.argv[3]), profile='smoke', out=sys.argv[1],
              total_timesteps=10 ** 7, cost=False, progress_bar=False, verbose=0,
              profile_overrides={'checkpoint_every': %d})
''' % EVERY)


def _checkpoints(out):
    return sorted((out / 'checkpoints').glob('model_*_steps.zip'))


def _episodes(out):
    """Rows of the run's monitor.csv: one per finished episode (two header lines)."""
    try:
        return max(0, len((out / 'monitor.csv').read_text().splitlines()) - 2)
    except OSError:
        return 0


def _past(out, episodes, proc):
    """Wait until the run has finished an episode more than ``episodes``: it is past the
    checkpoint it had then, inside the next interval."""
    wait_for(lambda: proc.poll() is not None or _episodes(out) > episodes, 120,
             'an episode past the checkpoint')


@pytest.mark.integration
def test_training_killed_mid_run_resumes_from_its_newest_checkpoint(tmp_path):
    out = tmp_path / 'run'
    script = tmp_path / 'train_forever.py'
    script.write_text(SCRIPT)
    proc = subprocess.Popen([sys.executable, str(script), str(out), START, END],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)
    try:
        wait_for(lambda: len(_checkpoints(out)) >= 2 or proc.poll() is not None, 120,
                 'two checkpoints')
        _past(out, _episodes(out), proc)   # somewhere inside the next interval
        assert proc.poll() is None, proc.communicate()[0][-3000:]
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert not (out / 'model.zip').exists(), 'a SIGKILLed run cannot have saved its model'
    # The kill can land while a checkpoint is being written: resume skips that torn zip
    # (test_a_torn_newest_checkpoint_... below), so the one to expect is the newest intact one.
    newest = latest_checkpoint(out, intact_only=True)
    steps = int(newest.stem.split('_')[1])
    assert steps >= EVERY
    monitor = (out / 'monitor.csv').read_text()

    # Resume: 2 more checkpoint intervals on top of the newest checkpoint.
    result = train(ProblemSpec(None, START, END), profile='smoke', out=out, resume=True,
                   total_timesteps=steps + 2 * EVERY, cost=False, progress_bar=False,
                   verbose=0, profile_overrides={'checkpoint_every': EVERY})
    assert result.resumed_from == str(newest)
    assert result.timesteps >= steps + 2 * EVERY
    assert result.new_timesteps <= 2 * EVERY + 64      # it went on, it did not start over
    meta = json.loads((out / 'training.json').read_text())
    assert meta['result']['resumed_from'] == str(newest)
    assert (out / 'monitor.csv').read_text() == monitor  # the killed segment's log is kept
    assert (out / 'resume1.monitor.csv').exists()        # the resumed segment logs beside it

    from carruthers_ros.drl.rollout import rollout
    ro = rollout(ProblemSpec(None, START, END), result.model_path, episodes=2, workers=1,
                 progress=False)
    for e in ro.episodes:
        assert not any(c.startswith(('INST', 'POWER')) for c in e.constraints), e.constraints


@pytest.mark.unit
def test_a_torn_newest_checkpoint_falls_back_and_all_torn_is_a_clear_error(tmp_path):
    from carruthers_ros.drl.training import _resume_source
    out = tmp_path / 'run'
    spec = ProblemSpec(None, START, END)
    train(spec, profile='smoke', out=out, total_timesteps=2 * EVERY, cost=False,
          progress_bar=False, verbose=0, profile_overrides={'checkpoint_every': EVERY})
    (out / 'model.zip').unlink()                  # as after a kill
    good = latest_checkpoint(out)
    # A kill while SB3 writes the next checkpoint leaves it torn.
    torn = good.with_name('model_99999_steps.zip')
    torn.write_bytes(good.read_bytes()[:300])
    assert _resume_source(out)[0] == good
    for p in (out / 'checkpoints').glob('model_*_steps.zip'):
        p.write_bytes(b'PK\x03\x04 not a zip at all')
    with pytest.raises(ValueError, match='damaged'):
        train(spec, profile='smoke', out=out, resume=True, total_timesteps=4 * EVERY,
              cost=False, progress_bar=False, verbose=0)


@pytest.mark.integration
def test_drl_train_stopped_by_sigterm_saves_where_it_stopped(tmp_path):
    # A background job ignores SIGINT, so SIGTERM is how it gets stopped: it
    # must save the model and training.json at that step, as Ctrl-C does, not lose the steps
    # since the last checkpoint.
    out = tmp_path / 'run'
    proc = subprocess.Popen(
        [sys.executable, '-m', 'carruthers_ros.tools.drl_cli', 'train', '--start', START,
         '--end', END, '--profile', 'smoke', '--timesteps', str(10 ** 7),
         '--checkpoint-every', str(EVERY), '--no-progress', '--out', str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        wait_for(lambda: _checkpoints(out) or proc.poll() is not None, 180, 'a checkpoint')
        _past(out, _episodes(out), proc)   # past the checkpoint, inside the next interval
        assert proc.poll() is None, proc.communicate()[1][-3000:]
        proc.send_signal(signal.SIGTERM)   # the main process only, as `kill PID` does
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 128 + signal.SIGTERM, err[-3000:]
    assert 'stopped by SIGTERM; saved at' in err, err[-3000:]
    meta = json.loads((out / 'training.json').read_text())
    steps = meta['result']['timesteps']
    assert f'saved at {steps} steps' in err
    assert steps >= EVERY and (out / 'model.zip').exists()
    checkpointed = max(int(p.stem.split('_')[1])
                       for p in (out / 'checkpoints').glob('model_*_steps.zip'))
    assert steps >= checkpointed
