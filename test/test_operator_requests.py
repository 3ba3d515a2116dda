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


def test_a_new_request_is_new_and_its_first_verdict_is_kept():
    book = RequestBook()
    assert book.lookup(update()) is None
    first = book.remember(update(), True, '', 2, 1700000001.0)
    assert (first.accepted, first.revision, first.request_id) == (True, 2, 'fd-1')
    # A second verdict on the same request does not replace the first.
    again = book.remember(update(), False, 'stale update', 2, 1700000009.0)
    assert again == first and len(book) == 1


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


def test_the_same_id_with_other_content_is_a_conflict_with_a_reason():
    book = RequestBook()
    book.remember(update(), True, '', 2, 1700000001.0)
    for other in (update(remove=['w2']), update(base_revision=2), update(change_frozen=True),
                  update(reason='another reason')):
        repeat = book.lookup(other)
        assert repeat is not None and not repeat.same_content
        assert 'different update' in repeat.reason and 'fd-1' in repeat.reason


def test_ids_are_per_operator_and_an_empty_id_is_never_a_repeat():
    book = RequestBook()
    book.remember(update(), True, '', 2, 1.0)
    assert book.lookup(update(operator_id='science-lead')) is None
    assert book.remember(update(update_id=''), True, '', 3, 2.0) is None
    assert book.lookup(update(update_id='')) is None and len(book) == 1


def test_a_rejected_request_resent_is_rejected_again_with_its_reason():
    book = RequestBook()
    book.remember(update(), False, 'cannot remove unknown window w1', 1, 1.0)
    repeat = book.lookup(update(sequence=12))
    assert repeat.same_content and not repeat.first.accepted
    assert 'cannot remove unknown window w1' in repeat.reason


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


def test_fingerprint_ignores_transport_only_and_fields_json_keeps_everything():
    a, b = update(), update(sequence=7, signature='ff', header={'stamp': {'sec': 1}})
    assert content_sha256(a) == content_sha256(b)
    assert content_sha256(a) != content_sha256(update(shift_ids=['w1'], shift_by_s=[60]))
    assert json.loads(fields_json(a)) == a
