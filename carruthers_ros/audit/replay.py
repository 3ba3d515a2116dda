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
"""Republish an audit recording on its topics, with its original timing.

    ros2 run carruthers_ros replay PATH [CYCLE] [--rate 2] [--topics T ...]

PATH and CYCLE as for `review` (no CYCLE: every file of the recording, in order). The
recorded bytes are published as they are, each topic with the QoS its publishers
offered (from the channel's offered_qos_profiles: latched topics replay latched, so a
node started later still gets the constraint set, blackouts and schedules). Messages
keep their recorded spacing, divided by --rate (0: as fast as possible). A fresh
validator node re-checks a recorded schedule this way (docs/audit.md).

One cycle's file replays with the latched state it was carried from before it opened
(constraint set, blackout revision, plan in force), on their own topics, first: what the
cycle started from. The whole recording replays without those carried copies: each value
is republished once, when it was first recorded, never again as if it were new.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time
from typing import Dict, Iterable, List, Optional, Sequence, Tuple

import yaml

from carruthers_ros.audit import bag_format
from carruthers_ros.audit.review import pick, read_cycle, recording_files


def plan(messages: Sequence[Tuple[int, object]], rate: float) -> List[float]:
    """Seconds after the start at which each message (log time ns, ...) is published."""
    if not messages:
        return []
    t0 = messages[0][0]
    if rate <= 0:
        return [0.0] * len(messages)
    return [max(0.0, (t - t0) / 1e9 / rate) for t, _ in messages]


def qos_from_metadata(metadata: Dict[str, str]):
    """Return the QoS to republish a channel with: the offered profile it was recorded with."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    profiles = yaml.safe_load(metadata.get('offered_qos_profiles') or '[]') or []
    durable = any(str(p.get('durability', '')).lower() == 'transient_local' for p in profiles)
    reliable = all(str(p.get('reliability', 'reliable')).lower() != 'best_effort'
                   for p in profiles)
    depths = [int(p.get('depth') or 0) for p in profiles
              if str(p.get('history', '')).lower() == 'keep_last']
    depth = max(depths) if depths and max(depths) > 0 else (1 if durable else 100)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=(ReliabilityPolicy.RELIABLE if reliable
                                   else ReliabilityPolicy.BEST_EFFORT),
                      durability=(DurabilityPolicy.TRANSIENT_LOCAL if durable
                                  else DurabilityPolicy.VOLATILE))


def to_replay(cycles: Sequence, which: Optional[str] = None,
              topics: Optional[Sequence[str]] = None) -> List:
    """Return the recorded messages to republish, in order.

    One file's (`which`, as for review) with the state carried into it first, or every file's
    without the carried copies.
    """
    chosen = [pick(cycles, which)] if which is not None else list(cycles)
    records = []
    for c in chosen:
        if not c.scan.intact:
            print(f'replay: {c.path.name}: {c.scan.summary_line()}; replaying what is intact',
                  file=sys.stderr)
        records += [m for m in c.messages
                    if (topics is None or m.topic in topics)
                    and (which is not None or not m.carried)]
    # Within a file the carried latched state comes first; across files, log time order.
    records.sort(key=lambda m: m.log_time)
    return records


def message_class(type_name: str):
    package, _, name = type_name.split('/')
    return getattr(importlib.import_module(f'{package}.msg'), name)


def main(argv: Optional[Iterable[str]] = None) -> int:
    parser = argparse.ArgumentParser(prog='replay', description=__doc__.splitlines()[0])
    parser.add_argument('path', help='a recording (bag directory), one of its files, or out/audit')
    parser.add_argument('cycle', nargs='?', help='# of the file in `review PATH`, or "last"; '
                        'default: all files')
    parser.add_argument('--rate', type=float, default=1.0,
                        help='speed factor (2: twice as fast; 0: no waiting)')
    parser.add_argument('--topics', nargs='+', help='republish only these topics')
    parser.add_argument('--delay', type=float, default=1.0,
                        help='seconds between creating the publishers and the first message '
                        '(discovery)')
    parser.add_argument('--wait', type=float, default=0.0,
                        help='then wait up to this many seconds more until every topic has a '
                        'subscriber')
    parser.add_argument('--hold', type=float, default=3.0,
                        help='seconds to keep the latched topics offered after the last message')
    parser.add_argument('--force', action='store_true',
                        help='republish topics whose recorded type hash differs from the '
                        'installed definition')
    options, ros_args = parser.parse_known_args(list(argv) if argv is not None else sys.argv[1:])

    try:
        files = recording_files(options.path)
    except FileNotFoundError as exc:
        print(f'replay: {exc}', file=sys.stderr)
        return 2
    records = to_replay([read_cycle(p, k + 1) for k, p in enumerate(files)], options.cycle,
                        options.topics)
    if not records:
        print('replay: nothing to republish', file=sys.stderr)
        return 1

    import rclpy
    from rclpy.node import Node
    rclpy.init(args=['replay', '--ros-args'] + [a for a in ros_args if a != '--ros-args'])
    node = Node('audit_replay')
    publishers: Dict[str, object] = {}
    skipped = set()
    try:
        for m in records:
            if m.topic in publishers or m.topic in skipped:
                continue
            type_name = m.schema.name if m.schema is not None else ''
            try:
                cls = message_class(type_name)
            except (ImportError, AttributeError, ValueError):
                print(f'replay: {m.topic}: type {type_name!r} is not installed; skipped',
                      file=sys.stderr)
                skipped.add(m.topic)
                continue
            recorded = dict(m.channel.metadata).get('topic_type_hash', '')
            installed = bag_format.type_hash(type_name)
            if recorded and installed and recorded != installed and not options.force:
                print(f'replay: {m.topic}: recorded with another definition of {type_name} '
                      f'({recorded[:18]}.., installed {installed[:18]}..); skipped '
                      '(--force republishes it anyway)', file=sys.stderr)
                skipped.add(m.topic)
                continue
            publishers[m.topic] = node.create_publisher(
                cls, m.topic, qos_from_metadata(dict(m.channel.metadata)))
        records = [m for m in records if m.topic in publishers]
        when = plan([(m.log_time, m) for m in records], options.rate)
        print(f'replay: {len(records)} messages on {len(publishers)} topics over '
              f'{(when[-1] if when else 0):.1f} s (rate {options.rate:g})', flush=True)
        time.sleep(max(0.0, options.delay))
        deadline = time.monotonic() + max(0.0, options.wait)
        while time.monotonic() < deadline and any(p.get_subscription_count() == 0
                                                  for p in publishers.values()):
            time.sleep(0.05)
        start = time.monotonic()
        for m, at in zip(records, when):
            wait = start + at - time.monotonic()
            if wait > 0:
                time.sleep(wait)
            publishers[m.topic].publish(m.data)
        print(f'replay: done; offering the latched topics for {options.hold:g} s more',
              flush=True)
        time.sleep(max(0.0, options.hold))
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
