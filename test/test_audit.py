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
"""The audit trail on a real node set (separate processes, loopback).

One module-scoped run on a two-day horizon: two audit recorders (A and B), the
constraint inputs, the scheduler and an approving validator; a watcher in this
process subscribes raw to every topic. Two planning cycles run (the second after a
blackout update); B is killed with SIGKILL while the second is in flight. Then:
rosbags (an independent reader) reads A's recording and every message decodes to the
bytes and values that were published; B's first cycle is intact; a fresh validator
fed by `replay` reproduces the recorded report; review lists, shows and draws.
"""

import io
import os
import signal
import subprocess
import sys
import threading
import time

import pytest
import yaml

rclpy = pytest.importorskip('rclpy')

from carruthers_ros.audit import bag_format, bag_reader  # noqa: E402

from support.nodes import node as start, ros_env, short_horizon_config  # noqa: E402
from support.wait import wait_for  # noqa: E402

# Every test here starts ROS processes, trains or solves for seconds: not in `make test-fast`.
pytestmark = [pytest.mark.slow, pytest.mark.system]

START, END = '2025-11-10T00:00:00Z', '2025-11-12T00:00:00Z'
CYCLE = 180.0


class Watcher:
    """Raw subscriptions to every recorded topic, in a thread: what was published."""

    def __init__(self):
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from carruthers_ros.nodes.audit_recorder_node import TOPICS
        self.node = Node('audit_test_watcher')
        self.lock = threading.Lock()
        self.raw = {t: [] for t in TOPICS}
        for topic, (cls, qos) in TOPICS.items():
            self.node.create_subscription(cls, topic, self._store(topic), qos, raw=True)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        try:
            self.executor.spin()
        except Exception:
            pass

    def _store(self, topic):
        def callback(data):
            with self.lock:
                self.raw[topic].append(bytes(data))
        return callback

    def decoded(self, topic):
        from rclpy.serialization import deserialize_message
        from carruthers_ros.nodes.audit_recorder_node import TOPICS
        with self.lock:
            items = list(self.raw[topic])
        return [deserialize_message(d, TOPICS[topic][0]) for d in items]

    def close(self):
        self.executor.shutdown(timeout_sec=2)
        self.node.destroy_node()


def cycle_files(directory):
    """The closed planning-cycle files metadata.yaml lists (custom_data names the kind)."""
    import json
    meta = directory / 'metadata.yaml'
    if not meta.exists():
        return []
    info = yaml.safe_load(meta.read_text())['rosbag2_bagfile_information']
    segments = json.loads(info['custom_data']['carruthers_ros.segments'])
    kinds = {s['file']: s['kind'] for s in segments}
    return [p for p in info['relative_file_paths'] if kinds.get(p) == 'cycle']


def cycle_file(directory, cycle_id):
    """The file of a planning cycle (closed or still being written), by its metadata."""
    for path in sorted(directory.glob('*.mcap')):
        meta = bag_reader.scan(path).meta(bag_format.CYCLE_METADATA)
        if meta.get('kind') == 'cycle' and meta.get('planning_cycle_id') == str(cycle_id):
            return path
    return None


@pytest.fixture(scope='module')
def run(tmp_path_factory):
    from carruthers_ros.tools.operator_client import OperatorClient
    from carruthers_ros.interfaces.topics import PLANNING_CYCLE
    root = tmp_path_factory.mktemp('audit')
    short_horizon_config(root / 'scenario.yaml')
    env = ros_env()
    fast = ['linger_s:=0.5', 'flush_s:=0.5', 'idle_s:=3.0', 'fsync:=false']
    procs = {
        'recorder_a': start('audit_recorder_node', f'directory:={root}', 'session:=a', *fast,
                            env=env),
        'recorder_b': start('audit_recorder_node', f'directory:={root}', 'session:=b', *fast,
                            env=env),
    }
    rclpy.init()
    watcher = Watcher()
    client = OperatorClient('audit_test_operator', operator_id='audit-test')
    try:
        # The recorders and the watcher listen before any node set publisher exists.
        wait_for(lambda: watcher.node.count_subscribers(PLANNING_CYCLE) >= 3, 60,
                 'the recorders to subscribe')
        procs['constraint_input_node'] = start(
            'constraint_input_node', f'scenario_config:={root / "scenario.yaml"}',
            f'start_utc:={START}', f'end_utc:={END}', 'authentication:=false', env=env)
        # Mission time from /clock (none: time 0, before the horizon, nothing frozen).
        procs['scheduler_node'] = start('scheduler_node', 'variants:=2', 'heuristic:=baseline',
                                        'use_sim_time:=true', env=env)
        procs['validator'] = start('validator_node', 'validator_name:=mission_ops',
                                   'approver:=true', 'required_validators:=[mission_ops]',
                                   env=env)
        first = client.approved_for(client.current_blackouts(timeout=90).revision, CYCLE)
        wait_for(lambda: cycle_files(root / 'b'), 30, "recorder B to close cycle 1's file")
        window = client.current_blackouts().windows[0]
        result = client.send_update(shift=[(window.id, 6 * 3600)], reason='audit test shift')
        assert result.accepted, result.reason

        # Kill B while cycle 2 is in flight: as soon as its file has a chunk on disk.
        def cycle2_on_disk():
            path = cycle_file(root / 'b', 2)
            return path is not None and bag_reader.scan(path).messages and path
        killed_file = wait_for(cycle2_on_disk, CYCLE, "recorder B's cycle 2 file")
        os.killpg(procs['recorder_b'].pid, signal.SIGKILL)
        procs['recorder_b'].wait(timeout=10)

        second = client.approved_for(result.revision, CYCLE)
        wait_for(lambda: len(cycle_files(root / 'a')) >= 2, 30, "recorder A's cycle 2 file")
        for name in ('constraint_input_node', 'scheduler_node', 'validator'):
            os.killpg(procs[name].pid, signal.SIGINT)
        for name in ('constraint_input_node', 'scheduler_node', 'validator'):
            procs[name].wait(timeout=30)
        # The publishers are gone; what they sent last may still be on its way to recorder
        # A. It writes a chunk each flush_s: stop it once its files hold all the watcher heard.
        def a_holds_all_that_was_heard():
            with watcher.lock:
                heard = {_pad(raw) for v in watcher.raw.values() for raw in v}
            on_disk = {_pad(m.data) for path in (root / 'a').glob('*.mcap')
                       for m in bag_reader.scan(path).messages}
            return heard <= on_disk
        wait_for(a_holds_all_that_was_heard, 30, "recorder A's files to hold all it heard",
                 interval=0.2)
        os.killpg(procs['recorder_a'].pid, signal.SIGINT)
        out = procs['recorder_a'].communicate(timeout=30)[0]
        assert procs['recorder_a'].returncode in (0, -signal.SIGINT, 130), out[-2000:]
        assert 'Traceback' not in out, out[-3000:]
        with watcher.lock:       # what the node set published, before the replay adds more
            published = {t: set(v) for t, v in watcher.raw.items()}
        yield {'a': root / 'a', 'b': root / 'b', 'watcher': watcher, 'published': published,
               'first': first, 'second': second, 'window': window,
               'killed_file': killed_file, 'env': env, 'root': root}
    finally:
        client.close()
        watcher.close()
        rclpy.try_shutdown()
        for p in procs.values():
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)


def _pad(raw: bytes) -> bytes:
    return bytes(raw) + b'\0' * (-len(raw) % 4)


def _plain(value):
    """A rosbags or rclpy message as plain Python values, for comparison."""
    import numpy as np
    import dataclasses
    if dataclasses.is_dataclass(value):
        # rosbags' classes carry the constants as fields too (upper case): not values.
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)
                if f.name != '__msgtype__' and not f.name.isupper()}
    if hasattr(type(value), 'get_fields_and_field_types'):
        return {k: _plain(getattr(value, k)) for k in value.get_fields_and_field_types()}
    if isinstance(value, np.ndarray) or type(value).__name__ == 'array':
        return [_plain(v) for v in value.tolist()]
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and value != value:
        return 'NaN'
    return value


def test_rosbags_reads_the_recording_and_every_message_is_what_was_published(run):
    from rclpy.serialization import deserialize_message
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore, get_types_from_msg
    from carruthers_ros.nodes.audit_recorder_node import LATCHED_TOPICS, STATE_TOPICS, TOPICS
    store = get_typestore(Stores.EMPTY)       # only the definitions stored in the bag
    recorded = {}
    with Reader(run['a']) as reader:
        assert len(cycle_files(run['a'])) == 2
        for c in reader.connections:
            assert c.msgdef.data.count('=' * 80) >= 1 and 'MSG: ' in c.msgdef.data
            store.register(get_types_from_msg(c.msgdef.data, c.msgtype))
            assert c.digest == bag_format.type_hash(c.msgtype) and c.digest.startswith('RIHS01_')
            durability = {q.durability.name for q in c.ext.offered_qos_profiles}
            # A carried copy keeps the QoS its source topic was offered with.
            source = bag_format.source_topic(c.topic)
            assert source in TOPICS and (c.topic == source or source in LATCHED_TOPICS)
            latched = source in LATCHED_TOPICS or source in STATE_TOPICS
            assert durability == ({'TRANSIENT_LOCAL'} if latched else {'VOLATILE'}), (
                c.topic, durability)
        for c, _, raw in reader.messages():
            decoded = store.deserialize_cdr(raw, c.msgtype)
            recorded.setdefault(c.topic, []).append((bytes(raw), decoded))
    for topic, (cls, _) in TOPICS.items():
        published = run['published'][topic]
        # The recorder wrote the bytes as sent: everything the watcher saw is in the bag, on
        # its topic once (a latched value carried into a later cycle's file is on the
        # carried topic there, checked below). The bag may hold more: a volatile event
        # published before DDS discovery had matched the watcher (the scheduler's first
        # 'started' can be) reached the recorder only. Over the wire DDS pads a payload to 4
        # bytes; this process's own updates reach the watcher unpadded, hence the padding in
        # the comparison.
        in_bag = {_pad(raw) for raw, _ in recorded.get(topic, [])}
        seen = {_pad(raw) for raw in published}
        assert seen <= in_bag, topic
        if topic in LATCHED_TOPICS:
            assert in_bag == seen, topic
        for raw, decoded in recorded.get(topic, []):
            assert _plain(decoded) == _plain(deserialize_message(raw, cls)), topic
        # What was carried is a copy of what was received live, decoded the same way.
        for raw, decoded in recorded.get(bag_format.carried_topic(topic), []):
            assert _pad(raw) in seen, topic
            assert _plain(decoded) == _plain(deserialize_message(raw, cls)), topic
    assert recorded.get(bag_format.carried_topic('/carruthers/constraint_set')), \
        'cycle 2 carries the constraint set it started from'
    # Values the test itself knows: the update it sent and the two approved schedules.
    updates = [_plain(d) for _, d in recorded['/carruthers/blackouts/update']]
    assert len(updates) == 1 and updates[0]['shift_ids'] == [run['window'].id]
    assert updates[0]['shift_by_s'] == [6 * 3600] and updates[0]['reason'] == 'audit test shift'
    approved = {d.planning_cycle_id: d for _, d in recorded['/carruthers/schedule/approved']}
    for ros in (run['first'], run['second']):
        assert _plain(approved[ros.planning_cycle_id]) == _plain(ros)
    finished = [d for _, d in recorded['/carruthers/planning_cycle'] if d.event == 'finished']
    assert [len(d.candidates) for d in finished] == [2, 2]
    for d in finished:
        chosen = d.candidates[d.chosen_candidate]
        assert chosen.cost == d.cost and chosen.feasible == d.feasible


def test_files_follow_the_ros2_mcap_conventions(run):
    from mcap.reader import make_reader
    from mcap.records import DataEnd
    from mcap.stream_reader import StreamReader
    names = sorted(p.name for p in run['a'].glob('*.mcap'))
    # rosbag2's split-file names, from index 0 (what `ros2 bag reindex` finds).
    assert names == sorted(f'a_{k}.mcap' for k in range(len(names)))
    assert all(bag_format.ROSBAG2_FILE_PATTERN.fullmatch(n) for n in names)
    for path in sorted(run['a'].glob('*.mcap')):
        with open(path, 'rb') as f:
            reader = make_reader(f, validate_crcs=True)
            assert reader.get_header().profile == 'ros2'
            summary = reader.get_summary()
            assert summary.statistics.message_count == sum(1 for _ in reader.iter_messages())
            for schema in summary.schemas.values():
                assert schema.encoding == 'ros2msg'
            for channel in summary.channels.values():
                assert channel.message_encoding == 'cdr'
                assert {'offered_qos_profiles', 'topic_type_hash'} <= set(channel.metadata)
        # Data CRCs on (and right), and the cycle's metadata first after the header.
        records = list(StreamReader(str(path), validate_crcs=True, emit_chunks=True).records)
        assert [r for r in records if isinstance(r, DataEnd)][0].data_section_crc != 0
        assert type(records[1]).__name__ == 'Metadata'
        assert records[1].name == bag_format.CYCLE_METADATA
    second = cycle_file(run['a'], 2)
    meta = bag_reader.scan(second).meta(bag_format.CYCLE_METADATA)
    assert meta['planning_cycle_id'] == '2' and meta['planner'] == 'heuristic'
    assert meta['blackout_revision'] == str(run['second'].blackout_revision)
    assert len(meta['config_sha256']) == 64
    assert meta['previous_cycle_file'] == cycle_file(run['a'], 1).name
    # Each carried channel names its source; no live channel is marked.
    channels = bag_reader.scan(second).channels.values()
    carried = {c.topic: dict(c.metadata).get(bag_format.CARRIED_FROM) for c in channels
               if c.topic.startswith(bag_format.CARRIED_PREFIX)}
    assert carried and all(bag_format.carried_topic(v) == k for k, v in carried.items())
    assert not any(bag_format.CARRIED_FROM in c.metadata for c in channels
                   if c.topic not in carried)


def test_sigkill_mid_cycle_leaves_the_earlier_cycles_intact(run):
    from rosbags.rosbag2 import Reader
    b = run['b']
    closed = cycle_files(b)
    assert len(closed) == 1 and b / closed[0] == cycle_file(b, 1), closed
    assert bag_reader.scan(b / closed[0]).status == 'ok'
    with Reader(b) as reader:                 # the bag as metadata.yaml describes it reads
        assert sum(1 for _ in reader.messages()) == reader.message_count > 0
    cut = bag_reader.scan(run['killed_file'])
    assert cut.status == 'truncated', cut.problems
    assert 'not closed' in cut.summary_line()
    assert cut.messages and cut.meta(bag_format.CYCLE_METADATA)['planning_cycle_id'] == '2'
    from carruthers_ros.audit.review import main as review
    buf, err = io.StringIO(), io.StringIO()
    from contextlib import redirect_stderr, redirect_stdout
    with redirect_stdout(buf), redirect_stderr(err):
        assert review([str(b)]) == 1                 # a damaged file: not a clean bill
    text = buf.getvalue()
    assert 'TRUNCATED' in text and 'recorder stopped while writing it' in text
    assert f'{run["killed_file"]}: truncated' in err.getvalue()
    out, _ = bag_reader.recover(run['killed_file'])
    again = bag_reader.scan(out)
    assert again.status == 'ok' and len(again.messages) == len(cut.messages)


def test_replay_into_a_fresh_validator_reproduces_the_recorded_report(run):
    from carruthers_ros.interfaces.topics import CANDIDATE_SCHEDULE
    from carruthers_ros.audit.review import read_recording
    cycles = read_recording(run['a'])
    recorded = next(c for c in cycles if c.cycle_id == 2)
    from rclpy.serialization import deserialize_message
    from carruthers_interfaces.msg import ValidationReport
    original = next(deserialize_message(m.data, ValidationReport)
                    for m in recorded.mine('/carruthers/validation_report'))
    watcher = run['watcher']
    before = len(watcher.raw['/carruthers/validation_report'])
    fresh = start('validator_node', 'validator_name:=mission_ops', env=run['env'])
    try:
        wait_for(lambda: watcher.node.count_subscribers(CANDIDATE_SCHEDULE) >= 2, 60,
                 'the fresh validator')
        # And its report publisher known to the watcher: a report is volatile, and one sent
        # before discovery matched the watcher's reader would never reach it.
        wait_for(lambda: watcher.node.count_publishers('/carruthers/validation_report') >= 1,
                 60, "the fresh validator's report publisher")
        # Both ends see the match; the validator's own reader of the replayed inputs may still
        # be completing discovery (no API shows the remote side's view): a settle window.
        time.sleep(1.0)
        replay = subprocess.run(
            [sys.executable, '-m', 'carruthers_ros.audit.replay', str(run['a']),
             str(recorded.index), '--live', '--rate', '4', '--delay', '0.2', '--wait', '30',
             '--hold', '2',
             '--topics', '/carruthers/constraint_set', '/carruthers/blackouts',
             CANDIDATE_SCHEDULE],
            env=run['env'], capture_output=True, text=True, timeout=120)
        assert replay.returncode == 0, replay.stdout + replay.stderr
        report = wait_for(lambda: watcher.decoded('/carruthers/validation_report')[before:], 60,
                          "the fresh validator's report")[0]
    finally:
        os.killpg(fresh.pid, signal.SIGINT)
        fresh.wait(timeout=30)
    again, then = _plain(report), _plain(original)
    for key in ('header', 'elapsed_s'):
        again.pop(key), then.pop(key)
    assert again == then
    assert report.planning_cycle_id == 2 and report.ok == original.ok


def test_review_lists_shows_draws_and_reports(run, tmp_path):
    from contextlib import redirect_stdout
    from carruthers_ros.audit.review import main as review
    buf = io.StringIO()
    with redirect_stdout(buf):
        assert review([str(run['root'] / 'a')]) == 0
    listing = buf.getvalue()
    assert listing.count('approved') >= 2
    rows = [line.split() for line in listing.splitlines()[1:]]
    index = next(r[0] for r in rows if r[2:4] == ['cycle', '2'])
    buf = io.StringIO()
    png, page, diff = tmp_path / 't.png', tmp_path / 'r.html', tmp_path / 'd.json'
    with redirect_stdout(buf):
        assert review([str(run['a']), index, '--png', str(png), '--html', str(page),
                       '--diff', str(diff), '--timeline', str(tmp_path / 'alone.png')]) == 0
    shown = buf.getvalue()
    assert f'blackout moved: {run["window"].id}' in shown or \
        f'! blackout moved: {run["window"].id}' in shown
    assert 'candidates (2; chosen:' in shown and 'approval: APPROVED' in shown
    assert 'blocks:' in shown and 'mission_ops: ok' in shown
    assert 'NEAR TERM' in shown and 'sign-off: not signed' in shown
    from carruthers_ros.interfaces.content_hash import schedule_content_hash
    digest = schedule_content_hash(run['second'])
    assert f'release: content sha256 {digest} (the approved schedule' in shown
    import json
    data = json.loads(diff.read_text())
    assert data['content_sha256'] == digest
    assert data['base_content_sha256'] == schedule_content_hash(run['first'])
    assert [w['window_id'] for w in data['blackouts']] == [run['window'].id]
    assert data['counts']['kept'] + data['counts']['moved'] + data['counts']['removed'] == \
        len(run['first'].blocks)
    assert png.stat().st_size > 10000 and (tmp_path / 'alone.png').stat().st_size > 10000
    text = page.read_text()
    assert 'data:image/png;base64,' in text and '<script' not in text and 'http' not in text


def test_damaged_files_say_what_is_wrong_and_keep_what_is_intact(run, tmp_path):
    from carruthers_ros.audit.review import list_lines, read_cycle
    source = cycle_file(run['a'], 2)
    data = source.read_bytes()
    whole = bag_reader.scan(source)
    # Cut short: everything before the cut is kept.
    cut = tmp_path / 'cut.mcap'
    chunk_at = _chunk_offsets(data)
    assert len(chunk_at) >= 2
    cut.write_bytes(data[:chunk_at[-1] + 40])          # inside the last chunk
    short = bag_reader.scan(cut)
    assert short.status == 'truncated' and 'cut off' in short.summary_line()
    assert 0 < len(short.messages) < len(whole.messages)
    kept = len(short.messages)
    assert [m.data for m in short.messages] == [m.data for m in whole.messages[:kept]]
    # A flipped byte inside one chunk: that chunk is lost, the others are read.
    flipped = bytearray(data)
    flipped[chunk_at[1] + 60] ^= 0xFF
    bad = tmp_path / 'bad.mcap'
    bad.write_bytes(bytes(flipped))
    broken = bag_reader.scan(bad)
    assert broken.status == 'corrupt' and broken.chunks_lost == 1
    assert any('chunk at byte' in p for p in broken.problems)
    assert 0 < len(broken.messages) < len(whole.messages)
    lines = list_lines([read_cycle(bad, 1)])
    assert any('CORRUPT' in line for line in lines) and any('lost' in line for line in lines)
    out, _ = bag_reader.recover(bad, tmp_path / 'fixed.mcap')
    assert bag_reader.scan(out).status == 'ok'
    # Not an MCAP file at all.
    junk = tmp_path / 'junk.mcap'
    junk.write_bytes(b'PK\x03\x04 not a recording')
    assert 'not an MCAP file' in bag_reader.scan(junk).summary_line()


def _chunk_offsets(data):
    import struct
    pos, out = 8, []
    while pos + 9 <= len(data):
        opcode = data[pos]
        (length,) = struct.unpack_from('<Q', data, pos + 1)
        if opcode == 0x06:
            out.append(pos)
        if opcode == 0x02:     # footer
            break
        pos += 9 + length
    return out

