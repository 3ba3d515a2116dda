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
"""Fuzzed audit recordings: every damaged MCAP file is read for what is intact, never a crash.

One real cycle file is recorded (the recorder's own code path, without DDS); hypothesis
flips, cuts and splices its bytes. Every reader the project has must cope: the scanner
(`bag_reader.scan`), the recovery writer, the review tool (decode, list, show) and the
restore path of a restarted validator (`bag_reader.latest_message` then deserialization).
"""

import shutil

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

pytest.importorskip('rclpy')

from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

from carruthers_interfaces.msg import (ActivityBlock, ApprovalDecision, BlackoutSet,  # noqa: E402
                                       ConstraintSet, PlanningCycle, Schedule)

from carruthers_ros.audit import bag_reader, review  # noqa: E402
from carruthers_ros.nodes.audit_recorder_node import route_of  # noqa: E402
from carruthers_ros.interfaces.topics import (APPROVAL_DECISION, APPROVED_SCHEDULE,  # noqa: E402
                                              BLACKOUT_SET, CANDIDATE_SCHEDULE, CONSTRAINT_SET,
                                              PLANNING_CYCLE)

from support.recording import offline_recorder  # noqa: E402

pytestmark = pytest.mark.unit

S = 1_000_000_000


@pytest.fixture(scope='module')
def recording(tmp_path_factory):
    """One closed cycle file: constraints, blackouts, cycle record, candidate, approval."""
    root = tmp_path_factory.mktemp('mcap_fuzz')
    now = [1_800_000_000 * S]

    bag, rec = offline_recorder(root, lambda: now[0])
    blocks = [ActivityBlock(id=f'star:hip{k}', kind='star', target=f'star:hip{k}')
              for k in range(6)]
    schedule = Schedule(planning_cycle_id=1, blackout_revision=1, blocks=blocks, method='fuzz')
    for topic, msg in [
            (CONSTRAINT_SET, ConstraintSet(revision=1, config_sha256='c' * 64)),
            (BLACKOUT_SET, BlackoutSet(revision=1)),
            (PLANNING_CYCLE, PlanningCycle(planning_cycle_id=1, event='started',
                                           blackout_revision=1, planner='heuristic', seed=3)),
            (CANDIDATE_SCHEDULE, schedule),
            (APPROVAL_DECISION, ApprovalDecision(planning_cycle_id=1, blackout_revision=1,
                                                 approved=True, reason='approved')),
            (APPROVED_SCHEDULE, schedule)]:
        now[0] += S // 10
        data = serialize_message(msg)
        rec.on_message(topic, data, now[0], now[0], 0, route_of(topic, data))
        rec.tick(now[0])
    for _ in range(30):
        now[0] += S // 10
        rec.tick(now[0])
    files = sorted((root / 'bag').glob('*.mcap'))
    assert len(files) == 1 and bag_reader.scan(files[0]).intact
    return files[0].read_bytes(), schedule


def _check_readers(path, directory):
    found = bag_reader.scan(path)
    assert found.status in ('ok', 'truncated', 'corrupt', 'foreign')
    assert found.status == 'ok' or found.problems           # a damaged file says what is wrong
    cycle = review.read_cycle(path)
    review.list_lines([cycle])
    review.show_lines([cycle], cycle)
    data = bag_reader.latest_message(directory, APPROVED_SCHEDULE)
    if data is not None:
        try:
            deserialize_message(data, Schedule)
        except Exception as exc:      # what validator_node.restore catches and reports
            assert str(exc)
    output, _ = bag_reader.recover(path, directory / 'out.recovered.mcap')
    again = bag_reader.scan(output)
    assert again.intact and len(again.messages) <= len(found.messages)
    # Never over an existing file (the one just written), nor over the damaged one itself.
    for target in (output, path):
        with pytest.raises(bag_reader.RecoveryRefused):
            bag_reader.recover(path, target)
    assert bag_reader.scan(output).sha256 == again.sha256
    return found


def test_the_intact_file_reads_back_whole(recording, tmp_path):
    data, schedule = recording
    path = tmp_path / 'cycle.mcap'
    path.write_bytes(data)
    found = _check_readers(path, tmp_path)
    assert found.intact and len(found.messages) == 6
    restored = deserialize_message(bag_reader.latest_message(tmp_path, APPROVED_SCHEDULE),
                                   Schedule)
    assert [b.id for b in restored.blocks] == [b.id for b in schedule.blocks]


@settings(max_examples=120, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(flips=st.lists(st.tuples(st.floats(0, 1, exclude_max=True), st.integers(0, 255)),
                      max_size=6),
       cut=st.one_of(st.none(), st.floats(0, 1)),
       splice=st.one_of(st.none(), st.tuples(st.floats(0, 1), st.binary(max_size=40))))
@pytest.mark.slow
def test_damaged_recordings_are_read_for_what_is_intact(recording, tmp_path_factory, flips,
                                                         cut, splice):
    data, _ = recording
    raw = bytearray(data)
    for where, value in flips:
        raw[int(where * len(raw))] = value
    if splice is not None:
        at = int(splice[0] * len(raw))
        raw[at:at] = splice[1]
    if cut is not None:
        del raw[int(cut * len(raw)):]
    directory = tmp_path_factory.mktemp('damaged')
    path = directory / 'cycle.mcap'
    path.write_bytes(bytes(raw))
    try:
        found = _check_readers(path, directory)
        if bytes(raw) == data:
            assert found.intact
    finally:
        shutil.rmtree(directory, ignore_errors=True)


@given(junk=st.binary(max_size=200))
@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
def test_arbitrary_bytes_are_not_an_mcap_file(tmp_path_factory, junk):
    directory = tmp_path_factory.mktemp('junk')
    path = directory / 'junk.mcap'
    path.write_bytes(bag_reader.MAGIC + junk if junk[:1] == b'\x01' else junk)
    try:
        found = bag_reader.scan(path)
        assert not found.intact and found.problems
        review.read_cycle(path)
        assert bag_reader.latest_message(directory, APPROVED_SCHEDULE) is None
    finally:
        shutil.rmtree(directory, ignore_errors=True)


def test_damaged_cycle_metadata_is_reported_not_raised(recording, tmp_path):
    """Found by atheris (bench/fuzz_atheris.py mcap): a metadata record lies outside the
    CRC'd chunks, so one changed byte in its JSON reached json.loads in the review tool."""
    data, _ = recording
    key = b'carried\x02\x00\x00\x00[]'            # MCAP map entry: key, then u32 length + value
    at = data.find(key)
    assert at > 0, 'the cycle metadata lists the carried topics'
    path = tmp_path / 'cycle.mcap'
    path.write_bytes(data.replace(key, key[:-1] + b'x', 1))
    found = bag_reader.scan(path)
    assert found.status == 'corrupt'                   # the data-section CRC says so
    cycle = review.read_cycle(path)
    assert any('carried' in e for e in cycle.decode_errors), cycle.decode_errors
    assert len(cycle.messages) == len(found.messages)  # every message still decodes
    review.show_lines([cycle], cycle)
