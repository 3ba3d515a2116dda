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
"""Damaged, foreign and incomplete audit trails: `review` says so, `replay` refuses them.

A two-cycle bag directory is recorded with the recorder's own code path (no DDS), then a
listed file is deleted, metadata.yaml is garbled, or another program's valid MCAP file is
put beside the recording's. Recovery never overwrites the damaged file or any other. Replay
republishes under its own namespace, delivers every message even at --rate 0, and never
publishes on an approval or release topic.
"""

import io
import os
import shutil
import subprocess
import sys
import threading
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import pytest

pytest.importorskip('rclpy')

from rclpy.serialization import serialize_message  # noqa: E402

from carruthers_interfaces.msg import (ActivityBlock, ApprovalDecision, BlackoutSet,  # noqa: E402
                                       ConstraintSet, PlanningCycle, PlanningStatus, Schedule)

from carruthers_ros.audit import bag_format, bag_reader, replay, review  # noqa: E402
from carruthers_ros.interfaces.topics import (APPROVAL_DECISION, APPROVED_SCHEDULE,  # noqa: E402
                                              BLACKOUT_SET, CANDIDATE_SCHEDULE, CONSTRAINT_SET,
                                              PLANNING_CYCLE, PLANNING_STATUS)
from carruthers_ros.nodes.audit_recorder_node import TOPICS, route_of  # noqa: E402

from support.recording import offline_recorder  # noqa: E402
from support.wait import wait_for  # noqa: E402

S = 1_000_000_000
STATUSES = 60                    # planning status messages per cycle: a busy recording


def _record(root: Path, cycles: int = 2) -> Path:
    """Record `cycles` approved planning cycles into root/bag; return the bag directory."""
    now = [1_800_000_000 * S]

    bag, rec = offline_recorder(root, lambda: now[0])

    def send(topic, msg):
        now[0] += S // 10
        data = serialize_message(msg)
        rec.on_message(topic, data, now[0], now[0], 0, route_of(topic, data))
        rec.tick(now[0])

    send(CONSTRAINT_SET, ConstraintSet(revision=1, config_sha256='c' * 64))
    send(BLACKOUT_SET, BlackoutSet(revision=1))
    for cid in range(1, cycles + 1):
        blocks = [ActivityBlock(id=f'star:hip{k}', kind='star', target=f'star:hip{k}')
                  for k in range(6)]
        schedule = Schedule(planning_cycle_id=cid, blackout_revision=1, blocks=blocks,
                            method='test')
        send(PLANNING_CYCLE, PlanningCycle(planning_cycle_id=cid, event='started',
                                           blackout_revision=1, planner='heuristic'))
        for k in range(STATUSES):
            send(PLANNING_STATUS, PlanningStatus(planning_cycle_id=cid, phase='planning',
                                                 progress=k / STATUSES))
        send(CANDIDATE_SCHEDULE, schedule)
        send(APPROVAL_DECISION, ApprovalDecision(planning_cycle_id=cid, blackout_revision=1,
                                                 approved=True, reason='approved'))
        send(APPROVED_SCHEDULE, schedule)
        for _ in range(30):
            now[0] += S // 10
            rec.tick(now[0])
    rec.close()
    return root / 'bag'


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    bag = _record(tmp_path_factory.mktemp('bad_recordings'))
    files = sorted(bag.glob('*.mcap'))
    assert [f.name for f in files] == ['bag_0.mcap', 'bag_1.mcap']
    assert all(bag_reader.scan(f).intact for f in files)
    return bag


@pytest.fixture
def bag(recorded, tmp_path):
    """A fresh copy of the intact recording, to damage."""
    copy = tmp_path / 'bag'
    shutil.copytree(recorded, copy)
    return copy


def _review(*argv):
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        code = review.main([str(a) for a in argv])
    return code, out.getvalue(), err.getvalue()


def _foreign_mcap(path: Path) -> None:
    """A valid MCAP file another program wrote: same topic names, not our recorder's."""
    from mcap.writer import Writer
    with open(path, 'wb') as stream:
        writer = Writer(stream)
        writer.start(profile='ros2', library='someone-else 1.0')
        schema = writer.register_schema(
            'carruthers_interfaces/msg/Schedule', 'ros2msg',
            bag_format.message_definition('carruthers_interfaces/msg/Schedule').encode())
        channel = writer.register_channel(APPROVED_SCHEDULE, 'cdr', schema)
        forged = Schedule(planning_cycle_id=9, blackout_revision=1, method='forged')
        writer.add_message(channel, log_time=1_900_000_000 * S, publish_time=1_900_000_000 * S,
                           data=serialize_message(forged))
        writer.finish()


@pytest.mark.unit
def test_the_intact_recording_passes(recorded):
    code, out, err = _review(recorded)
    assert code == 0, err
    assert err == ''


@pytest.mark.unit
def test_a_listed_file_deleted_fails_the_review(bag):
    (bag / 'bag_0.mcap').unlink()
    code, _, err = _review(bag)
    assert code == review.EXIT_DAMAGED
    assert 'bag_0.mcap: listed in metadata.yaml but missing' in err
    assert 'Traceback' not in err


@pytest.mark.unit
def test_a_garbage_metadata_yaml_fails_the_review(bag):
    (bag / 'metadata.yaml').write_bytes(b'\x00\xff: [unclosed\n  - {')
    code, _, err = _review(bag)
    assert code == review.EXIT_DAMAGED
    assert 'metadata.yaml: unreadable' in err and 'Traceback' not in err
    (bag / 'metadata.yaml').write_text('just: a mapping\n')
    code, _, err = _review(bag)
    assert code == review.EXIT_DAMAGED and 'metadata.yaml: unreadable' in err


@pytest.mark.unit
def test_a_foreign_mcap_in_the_bag_directory_fails_the_review(bag):
    _foreign_mcap(bag / 'bag_2.mcap')
    assert bag_reader.scan(bag / 'bag_2.mcap').intact          # a valid MCAP file
    code, _, err = _review(bag)
    assert code == review.EXIT_FOREIGN
    assert 'bag_2.mcap: not written by the audit recorder' in err
    assert 'bag_2.mcap: not a file of this recording' in err
    # Alone, too: the file is not an audit recording.
    code, _, err = _review(bag / 'bag_2.mcap')
    assert code == review.EXIT_FOREIGN and 'not written by the audit recorder' in err
    # Nor does a restarted node restore its state from it.
    from rclpy.serialization import deserialize_message
    restored = deserialize_message(bag_reader.latest_message(bag, APPROVED_SCHEDULE), Schedule)
    assert restored.method == 'test'


@pytest.mark.unit
def test_recover_refuses_to_write_over_the_damaged_file(bag):
    source = bag / 'bag_1.mcap'
    data = source.read_bytes()
    source.write_bytes(data[:len(data) // 2])                 # truncated
    damaged = source.read_bytes()
    os.link(source, bag / 'same.mcap')
    for output in (source, bag / '..' / 'bag' / 'bag_1.mcap', bag / 'same.mcap'):
        code, _, err = _review('--recover', source, '-o', output)
        assert code == review.EXIT_FOREIGN
        assert 'the output is the damaged file itself' in err and 'Traceback' not in err
        assert source.read_bytes() == damaged
    code, _, err = _review('--recover', source, '-o', output, '--force')
    assert code == review.EXIT_FOREIGN and source.read_bytes() == damaged


@pytest.mark.unit
def test_recover_keeps_an_existing_output_without_force(bag):
    source = bag / 'bag_1.mcap'
    data = source.read_bytes()
    source.write_bytes(data[:len(data) // 2])
    other = bag / 'notes.mcap'
    other.write_bytes(b'keep me')
    code, _, err = _review('--recover', source, '-o', other)
    assert code == review.EXIT_FOREIGN and 'exists; not overwritten (--force' in err
    assert other.read_bytes() == b'keep me'
    code, out, err = _review('--recover', source, '-o', other, '--force')
    assert code == 0, err
    assert bag_reader.scan(other).intact and f'wrote {other}' in out
    assert not [p for p in bag.iterdir() if p.name.endswith('.part')]


@pytest.mark.unit
def test_recover_of_a_missing_path_writes_nothing(tmp_path):
    before = sorted(tmp_path.iterdir())
    code, out, err = _review('--recover', tmp_path / 'gone.mcap')
    assert code == review.EXIT_FOREIGN
    assert 'gone.mcap: no such file: nothing to recover' in err and 'Traceback' not in err
    assert sorted(tmp_path.iterdir()) == before and out == ''


def _replay_in_process(*argv):
    """Replay's refusals come before it touches DDS: run it here and check it did not."""
    import rclpy
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        code = replay.main([str(a) for a in argv])
    assert not rclpy.ok(), 'the replay started ROS before refusing'
    return code, out.getvalue(), err.getvalue()


@pytest.mark.unit
def test_replay_refuses_a_truncated_recording(bag):
    source = bag / 'bag_1.mcap'
    source.write_bytes(source.read_bytes()[:-300])
    code, out, err = _replay_in_process(bag, '--rate', '0')
    assert code == replay.EXIT_REFUSED
    assert 'bag_1.mcap: truncated' in err and 'nothing published' in err
    assert 'messages on' not in out
    code, _, err = _replay_in_process(source, '--rate', '0')
    assert code == replay.EXIT_REFUSED and 'truncated' in err


@pytest.mark.unit
def test_replay_refuses_a_foreign_recording(bag, tmp_path):
    _foreign_mcap(bag / 'bag_2.mcap')
    code, out, err = _replay_in_process(bag, '--rate', '0')
    assert code == replay.EXIT_REFUSED and 'not written by the audit recorder' in err
    assert 'messages on' not in out
    alone = tmp_path / 'other.mcap'
    _foreign_mcap(alone)
    code, _, err = _replay_in_process(alone, '--rate', '0')
    assert code == replay.EXIT_REFUSED and 'not written by the audit recorder' in err


@pytest.mark.integration
def test_a_replay_of_only_the_approval_topic_publishes_nothing(recorded):
    """The issue's repro: `replay out/audit 3 --topics /carruthers/schedule/approved --rate 0`
    released another run's schedule. Now there is nothing to republish."""
    code, out, err = _replay_in_process(recorded, '2', '--live', '--rate', '0', '--topics',
                                        APPROVED_SCHEDULE)
    assert code == replay.EXIT_UNDELIVERED
    assert f'{APPROVED_SCHEDULE}: 2 message(s) skipped' in err and 'never republished' in err
    assert 'nothing to republish' in err and out == ''


class _Listener:
    """Raw subscriptions to every recorded topic under a prefix, counted."""

    def __init__(self, prefix: str):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = Node('bad_recordings_listener', context=self.context)
        self.lock = threading.Lock()
        from rclpy.qos import HistoryPolicy, QoSProfile
        self.count = {t: 0 for t in TOPICS}
        for topic, (cls, qos) in TOPICS.items():
            # The recorder's QoS with a deep reader history: a state topic's is 1 deep, and
            # a burst replayed at rate 0 is acknowledged sample by sample by the DDS reader
            # but taken by this listener's executor only when its thread runs; on a loaded
            # machine, a newer sample replaced an acknowledged one not yet taken (4 of 120
            # statuses lost). This listener counts every message, so it keeps them all.
            deep = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=max(qos.depth, 1000),
                              reliability=qos.reliability, durability=qos.durability)
            self.node.create_subscription(cls, prefix + topic, self._store(topic), deep,
                                          raw=True)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        try:
            self.executor.spin()
        except Exception:
            pass

    def _store(self, topic):
        def callback(_):
            with self.lock:
                self.count[topic] += 1
        return callback

    def close(self):
        import rclpy
        self.executor.shutdown(timeout_sec=2)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def _replay(ros_env, *argv):
    return subprocess.run([sys.executable, '-m', 'carruthers_ros.audit.replay']
                          + [str(a) for a in argv], env=ros_env, capture_output=True,
                          text=True, timeout=180)


@pytest.mark.integration
@pytest.mark.slow
def test_replay_at_rate_0_delivers_every_message_under_its_namespace(recorded, ros_env):
    whole = replay.to_replay(review.read_recording(recorded))
    sent = [m for m in whole if not replay.protected(m.topic)]
    assert len(sent) > 120
    listener = _Listener(replay.DEFAULT_NAMESPACE)
    try:
        done = _replay(ros_env, recorded, '--rate', '0', '--delay', '0.2', '--wait', '60',
                       '--hold', '0.5')
        assert done.returncode == 0, done.stdout + done.stderr
        assert f'{len(sent)} messages delivered' in done.stdout
        expected = {t: sum(1 for m in sent if m.topic == t) for t in TOPICS}
        wait_for(lambda: listener.count == expected, 30,
                 f'every replayed message (got {listener.count}, sent {expected})')
    finally:
        listener.close()


@pytest.mark.integration
@pytest.mark.slow
def test_replay_reports_the_messages_nobody_received(recorded, ros_env):
    done = _replay(ros_env, recorded, '--rate', '0', '--delay', '0', '--hold', '0',
                   '--topics', PLANNING_STATUS)
    assert done.returncode == replay.EXIT_UNDELIVERED, done.stdout + done.stderr
    assert f'{2 * STATUSES} of {2 * STATUSES} messages undelivered' in done.stderr
    assert 'Traceback' not in done.stderr


@pytest.mark.integration
@pytest.mark.slow
def test_replay_never_publishes_approval_or_release_topics(recorded, ros_env):
    listener = _Listener('')
    try:
        done = _replay(ros_env, recorded, '2', '--live', '--rate', '0', '--delay', '0.2',
                       '--wait', '60', '--hold', '0.5', '--topics', APPROVED_SCHEDULE,
                       APPROVAL_DECISION, CANDIDATE_SCHEDULE)
        assert done.returncode == 0, done.stdout + done.stderr
        assert f'{APPROVED_SCHEDULE}: ' in done.stderr and 'never republished' in done.stderr
        assert f'{APPROVAL_DECISION}: ' in done.stderr
        wait_for(lambda: listener.count[CANDIDATE_SCHEDULE] == 1, 30, 'the candidate')
        # A remapping rule cannot lead a replay onto them either.
        done = _replay(ros_env, recorded, '2', '--rate', '0', '--delay', '0', '--hold', '0',
                       '--topics', CANDIDATE_SCHEDULE, '--ros-args', '-r',
                       f'{replay.DEFAULT_NAMESPACE}{CANDIDATE_SCHEDULE}:={APPROVED_SCHEDULE}')
        assert done.returncode == replay.EXIT_UNDELIVERED, done.stdout + done.stderr
        assert f'remapped to {APPROVED_SCHEDULE}, an approval or release topic' in done.stderr
        assert listener.count[APPROVED_SCHEDULE] == 0
        assert listener.count[APPROVAL_DECISION] == 0
    finally:
        listener.close()


@pytest.mark.unit
def test_protected_topics_are_the_approval_and_release_ones():
    for topic in (APPROVED_SCHEDULE, APPROVAL_DECISION, '/carruthers/signoff',
                  '/carruthers/release/status', '/carruthers/release/anything',
                  '/carruthers/schedule/released', 'carruthers/schedule/approved'):
        assert replay.protected(topic), topic
    for topic in (CANDIDATE_SCHEDULE, CONSTRAINT_SET, BLACKOUT_SET, PLANNING_STATUS,
                  '/replay/carruthers/schedule/approved'):
        assert not replay.protected(topic), topic
    assert replay.replay_topic(CANDIDATE_SCHEDULE, '/replay', False) == \
        '/replay/carruthers/schedule/candidate'
    assert replay.replay_topic(CANDIDATE_SCHEDULE, 'replay/', True) == CANDIDATE_SCHEDULE


@pytest.mark.unit
def test_png_to_an_unwritable_path_is_refused_before_anything_is_written(recorded, tmp_path):
    target = tmp_path / 'no' / 'such' / 'dir' / 't.png'
    code, _, err = _review(recorded, '1', '--png', target)
    assert code == review.EXIT_OUTPUT
    assert f'cannot write {target}: no such directory' in err and 'Traceback' not in err
    locked = tmp_path / 'locked'
    locked.mkdir()
    os.chmod(locked, 0o500)
    try:
        target = locked / 't.png'
        if os.access(locked, os.W_OK):             # root: permissions do not stop it
            target = Path('/sys/carruthers-review-test.png')
        code, _, err = _review(recorded, '1', '--png', target, '--diff', tmp_path / 'd.json')
        assert code == review.EXIT_OUTPUT, err
        assert f'cannot write {target}' in err and 'Traceback' not in err
    finally:
        os.chmod(locked, 0o700)
