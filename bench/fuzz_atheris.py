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
"""Coverage-guided fuzzing (atheris).

It fuzzes the blackout-update path, the config loader and the MCAP readers of the audit trail.

    source setup_env.sh
    python bench/fuzz_atheris.py updates -atheris_runs=20000
    python bench/fuzz_atheris.py config -atheris_runs=2000
    python bench/fuzz_atheris.py mcap -atheris_runs=5000   # seeded with a real cycle file

For ``mcap`` anything escaping `bag_reader.scan`, `bag_reader.recover` or the review tool's
decoder is a crash: a damaged recording must be read for what is intact.

An input "crashes" if anything but a ValueError (BlackoutUpdateError, ScenarioError,
AuthError are ValueErrors) escapes: that is what a node callback would not survive.
Needs `pip install atheris` (not a runtime dependency).
"""

import sys

import atheris

with atheris.instrument_imports():
    import yaml
    from builtin_interfaces.msg import Time
    from carruthers_interfaces.msg import Blackout, BlackoutUpdate
    from carruthers_ros.interfaces.auth import UpdateVerifier, sign
    from carruthers_ros.interfaces.convert import blackout_change_from_msg
    from carruthers_ros.model.blackouts import apply_change
    from carruthers_ros.model.scenario import ScenarioError, load_config, load_scenario
    from carruthers_ros.interfaces.msg_json import dict_to_message, message_to_dict

SCENARIO = None
KEY = b'k' * 32


def scenario():
    global SCENARIO
    if SCENARIO is None:
        SCENARIO = load_scenario(start_utc='2025-11-10T00:00:00Z', end_utc='2025-11-14T00:00:00Z')
    return SCENARIO


def fuzz_update(data: bytes) -> None:
    fdp = atheris.FuzzedDataProvider(data)
    s = scenario()
    ids = [w.window_id for w in s.blackouts.windows] + ['', 'x']
    t0 = int(s.t0.timestamp())

    def window():
        return Blackout(id=fdp.PickValueInList(ids) + fdp.ConsumeUnicodeNoSurrogates(3),
                        start=Time(sec=t0 + fdp.ConsumeIntInRange(-10 ** 6, 10 ** 6),
                                   nanosec=fdp.ConsumeIntInRange(0, 999_999_999)),
                        duration_s=fdp.ConsumeIntInRange(0, 2 ** 32 - 1),
                        reason=fdp.ConsumeUnicodeNoSurrogates(8))
    n_shift = fdp.ConsumeIntInRange(0, 3)
    msg = BlackoutUpdate(
        update_id=fdp.ConsumeUnicodeNoSurrogates(8),
        base_revision=fdp.ConsumeIntInRange(0, 3),
        add=[window() for _ in range(fdp.ConsumeIntInRange(0, 3))],
        remove=[fdp.PickValueInList(ids) for _ in range(fdp.ConsumeIntInRange(0, 3))],
        shift_ids=[fdp.PickValueInList(ids) for _ in range(n_shift)],
        shift_by_s=[fdp.ConsumeIntInRange(-10 ** 7, 10 ** 7)
                    for _ in range(n_shift + fdp.ConsumeIntInRange(-1, 1) if n_shift else 0)],
        operator_id=fdp.PickValueInList(['fd', '', 'mallory']),
        sequence=fdp.ConsumeIntInRange(0, 2 ** 40))
    msg.header.stamp.sec = t0
    fields = message_to_dict(msg)
    if fdp.ConsumeBool():
        msg.signature = sign(fields, KEY)
    try:
        UpdateVerifier({'fd': KEY}, max_age_s=10 ** 9).verify(message_to_dict(msg), now=t0)
        apply_change(s.blackouts, blackout_change_from_msg(s, msg), s.blackout_rules)
    except ValueError:
        pass
    # The JSON form the operator tools write must round-trip or fail clearly too.
    try:
        dict_to_message(yaml.safe_load(fdp.ConsumeUnicodeNoSurrogates(64)) or {}, BlackoutUpdate)
    except (ValueError, yaml.YAMLError):
        pass


def fuzz_config(data: bytes) -> None:
    text = data.decode('utf-8', errors='replace')
    try:
        cfg = yaml.safe_load(text)
    except yaml.YAMLError:
        return
    base = load_config()
    if isinstance(cfg, dict):
        merged = dict(base)
        merged.update(cfg)
        try:
            load_scenario(config=merged, start_utc='2025-11-10T00:00:00Z',
                          end_utc='2025-11-11T00:00:00Z')
        except ScenarioError:
            pass
        except ValueError:
            pass


_MCAP_DIR = None


def fuzz_mcap(data: bytes) -> None:
    import os
    global _MCAP_DIR
    if _MCAP_DIR is None:
        import tempfile
        _MCAP_DIR = tempfile.mkdtemp(prefix='fuzz-mcap-')
    path = os.path.join(_MCAP_DIR, 'input.mcap')
    with open(path, 'wb') as f:
        f.write(data)
    bag_reader.scan(path)
    review.read_cycle(path)
    bag_reader.recover(path, os.path.join(_MCAP_DIR, 'out.mcap'), overwrite=True)


def mcap_seed_corpus() -> str:
    """Make a folder with one real cycle file, recorded by the recorder's own code (no DDS)."""
    import tempfile
    from pathlib import Path
    from rclpy.serialization import serialize_message
    from carruthers_interfaces.msg import BlackoutSet, ConstraintSet, PlanningCycle, Schedule
    from carruthers_ros.nodes.audit_recorder_node import (LATCHED_TOPICS, TOPICS, qos_to_dict,
                                                          route_of, type_name)
    from carruthers_ros.interfaces.topics import (APPROVED_SCHEDULE, BLACKOUT_SET, CONSTRAINT_SET,
                                                  PLANNING_CYCLE)
    root = Path(tempfile.mkdtemp(prefix='fuzz-mcap-seed-'))
    now = [1_800_000_000 * 10 ** 9]

    def info(topic):
        cls, qos = TOPICS[topic]
        return bag_recorder.Topic(topic, type_name(cls), [qos_to_dict(qos)],
                           bag_format.type_hash(type_name(cls)))
    rec = bag_recorder.CycleRecorder(bag_recorder.BagDirectory(root / 'bag', info, fsync=False),
                              LATCHED_TOPICS, list(TOPICS), linger_s=0.5, idle_s=1.0,
                              open_wait_s=0.2, clock=lambda: now[0], log=lambda _: None)
    for topic, msg in [(CONSTRAINT_SET, ConstraintSet(revision=1)),
                       (BLACKOUT_SET, BlackoutSet(revision=1)),
                       (PLANNING_CYCLE, PlanningCycle(planning_cycle_id=1, event='started')),
                       (APPROVED_SCHEDULE, Schedule(planning_cycle_id=1, blackout_revision=1))]:
        now[0] += 10 ** 8
        data = serialize_message(msg)
        rec.on_message(topic, data, now[0], now[0], 0, route_of(topic, data))
    for _ in range(30):
        now[0] += 10 ** 8
        rec.tick(now[0])
    corpus = root / 'corpus'
    corpus.mkdir()
    for k, p in enumerate(sorted((root / 'bag').glob('*.mcap'))):
        (corpus / f'seed{k}').write_bytes(p.read_bytes())
    return str(corpus)


if __name__ == '__main__':
    mode = sys.argv.pop(1)
    target = {'updates': fuzz_update, 'config': fuzz_config, 'mcap': fuzz_mcap}[mode]
    if mode == 'mcap':
        with atheris.instrument_imports():
            from carruthers_ros.audit import bag_format, bag_reader, bag_recorder, review
        sys.argv.append(mcap_seed_corpus())
    atheris.Setup(sys.argv, target)
    atheris.Fuzz()
