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
"""Idempotent operator requests: RequestBook, without ROS."""

import json

import pytest

from carruthers_ros.interfaces.requests import (RequestBook, content_sha256, fields_json)


def update(**over):
    fields = {'header': {'stamp': {'sec': 1700000000, 'nanosec': 5}, 'frame_id': ''},
              'update_id': 'fd-1', 'base_revision': 1, 'add': [], 'remove': ['w1'],
              'shift_ids': [], 'shift_by_s': [], 'operator_id': 'flight-director',
              'reason': 'maneuver', 'change_frozen': False, 'sequence': 11, 'signature': 'ab'}
    fields.update(over)
    return fields


@pytest.mark.unit
def test_a_new_request_is_new_and_its_first_verdict_is_kept():
    book = RequestBook()
    assert book.lookup(update()) is None
    first = book.remember(update(), True, '', 2, 1700000001.0)
    assert (first.accepted, first.revision, first.request_id) == (True, 2, 'fd-1')
    # A second verdict on the same request does not replace the first.
    again = book.remember(update(), False, 'stale update', 2, 1700000009.0)
    assert again == first and len(book) == 1


@pytest.mark.unit
def test_the_same_request_resent_or_resigned_is_a_repeat_with_its_first_verdict():
    book = RequestBook()
    book.remember(update(), True, '', 2, 1700000001.0)
    # Sent again as it was, and re-signed later (new stamp, sequence and signature).
    for resent in (update(), update(header={'stamp': {'sec': 1700000100, 'nanosec': 0},
                                            'frame_id': ''}, sequence=99, signature='cd')):
        repeat = book.lookup(resent)
        assert repeat is not None and repeat.same_content
        assert repeat.first.accepted and repeat.first.revision == 2
        assert 'repeat of update' in repeat.reason and 'revision 2' in repeat.reason


@pytest.mark.unit
def test_the_same_id_with_other_content_is_a_conflict_with_a_reason():
    book = RequestBook()
    book.remember(update(), True, '', 2, 1700000001.0)
    for other in (update(remove=['w2']), update(base_revision=2), update(change_frozen=True),
                  update(reason='another reason')):
        repeat = book.lookup(other)
        assert repeat is not None and not repeat.same_content
        assert 'different update' in repeat.reason and 'fd-1' in repeat.reason


@pytest.mark.unit
def test_ids_are_per_operator_and_an_empty_id_is_never_a_repeat():
    book = RequestBook()
    book.remember(update(), True, '', 2, 1.0)
    assert book.lookup(update(operator_id='science-lead')) is None
    assert book.remember(update(update_id=''), True, '', 3, 2.0) is None
    assert book.lookup(update(update_id='')) is None and len(book) == 1


@pytest.mark.unit
def test_a_rejected_request_resent_is_rejected_again_with_its_reason():
    book = RequestBook()
    book.remember(update(), False, 'cannot remove unknown window w1', 1, 1.0)
    repeat = book.lookup(update(sequence=12))
    assert repeat.same_content and not repeat.first.accepted
    assert 'cannot remove unknown window w1' in repeat.reason


@pytest.mark.unit
def test_the_book_survives_a_round_trip_through_json_and_forgets_the_oldest():
    book = RequestBook(capacity=3)
    for k in range(5):
        book.remember(update(update_id=f'fd-{k}'), k % 2 == 0, '' if k % 2 == 0 else 'no', k, k)
    assert len(book) == 3 and book.lookup(update(update_id='fd-0')) is None
    state = json.loads(json.dumps(book.to_state()))
    back = RequestBook.from_state(state, capacity=3)
    assert back.to_state() == book.to_state()
    assert back.lookup(update(update_id='fd-4')).first.accepted
    with pytest.raises(ValueError, match='malformed request record'):
        RequestBook.from_state([{'operator_id': 'x'}])


@pytest.mark.unit
def test_fingerprint_ignores_transport_only_and_fields_json_keeps_everything():
    a, b = update(), update(sequence=7, signature='ff', header={'stamp': {'sec': 1}})
    assert content_sha256(a) == content_sha256(b)
    assert content_sha256(a) != content_sha256(update(shift_ids=['w1'], shift_by_s=[60]))
    assert json.loads(fields_json(a)) == a


@pytest.mark.integration
def test_the_constraint_node_answers_a_repeat_with_its_first_verdict_after_a_restart(tmp_path):
    """The node as a thin adapter: repeats by topic and service, a conflict, and a restart."""
    rclpy = pytest.importorskip('rclpy')
    from rclpy.parameter import Parameter
    from carruthers_interfaces.msg import OperatorRequest
    from carruthers_interfaces.srv import ApplyBlackoutUpdate
    from carruthers_ros.interfaces.auth import new_key, write_key_file
    from carruthers_ros.nodes.constraint_input_node import ConstraintInputNode
    from carruthers_ros.tools.operator_client import make_update
    key = new_key()
    keys = write_key_file(tmp_path / 'keys.yaml', {'fd': key})
    params = [Parameter('operator_keys', value=str(keys)),
              Parameter('state_file', value=str(tmp_path / 'state.json')),
              Parameter('start_utc', value='2025-11-10T00:00:00Z'),
              Parameter('end_utc', value='2025-11-12T00:00:00Z')]
    rclpy.init()
    try:
        node = ConstraintInputNode(parameter_overrides=params)
        published = []
        node.request_publisher.publish = published.append     # the audit record, as sent
        window = node.blackouts.windows[0].window_id
        update = make_update(operator_id='fd', key=bytes.fromhex(key),
                             base_revision=node.blackouts.revision, update_id='fd-1',
                             shift=[(window, 60)], reason='restart test')
        first = node.judge(update, OperatorRequest.KIND_BLACKOUT_UPDATE)
        assert first.accepted and first.revision == 2, first.reason
        response = node.on_apply(ApplyBlackoutUpdate.Request(update=update),
                                 ApplyBlackoutUpdate.Response())
        assert response.result.accepted and response.result.revision == 2
        assert node.blackouts.revision == 2                     # changed once
        assert [(r.kind, r.accepted, r.duplicate) for r in published] == [
            ('blackout_update', True, False), ('apply_update', True, True)]
        assert published[0].signature == update.signature and published[0].operator_id == 'fd'
        assert json.loads(published[0].fields_json)['shift_ids'] == [window]
        # A forged copy of the same request is not a repeat: it is refused as forged.
        forged = make_update(operator_id='fd', key=bytes.fromhex(new_key()), base_revision=1,
                             update_id='fd-1', shift=[(window, 60)], reason='restart test')
        assert 'forged' in node.judge(forged).reason and node.blackouts.revision == 2
        node.destroy_node()
        # After a restart from the state file: the same request again is still a repeat.
        node = ConstraintInputNode(parameter_overrides=params)
        node.request_publisher.publish = published.append
        assert node.blackouts.revision == 2
        again = node.judge(update, OperatorRequest.KIND_APPLY_UPDATE)
        assert again.accepted and again.revision == 2 and 'repeat of update' in again.reason
        other = make_update(operator_id='fd', key=bytes.fromhex(key), base_revision=2,
                            update_id='fd-1', shift=[(window, -60)], reason='other')
        refused = node.judge(other)
        assert not refused.accepted and 'different update' in refused.reason
        assert node.blackouts.revision == 2 and published[-1].reason == refused.reason
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
