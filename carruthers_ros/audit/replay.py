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
"""Republish an audit recording, with its original timing, under a namespace of its own.

    ros2 run carruthers_ros replay PATH [CYCLE] [--rate 2] [--topics T ...] [--live]

PATH and CYCLE as for `review` (no CYCLE: every file of the recording, in order). The
recorded bytes are published as they are, each topic with the QoS its publishers
offered (from the channel's offered_qos_profiles: latched topics replay latched, so a
node started later still gets the constraint set, blackouts and schedules). Messages
keep their recorded spacing, divided by --rate (0: as fast as delivery allows).

By default every topic is republished under --namespace (/replay/carruthers/...), where
no node of a live node set listens. `--live` republishes on the recorded names, for a
fresh node to re-check a recording (a validator re-checking a recorded schedule,
docs/audit.md). The approval and release topics (the approved schedule, the approval
decision, sign-offs, release status, the released schedule) are never republished, with
or without --live: a replay must not approve or release anything. They are skipped and
named on stderr.

Only an intact recording is replayed: a truncated, corrupt or foreign file, a file of
the bag directory missing or not listed in its metadata.yaml, and nothing is published
(`review PATH` says what is wrong; `review --recover FILE` writes an intact copy of what
survived, which can be replayed). Every message on a reliable topic is published only
once the previous one was acknowledged by every matched subscriber; one not acknowledged
within --ack-timeout, or published while its topic had no subscriber, is counted and
reported as undelivered.

One cycle's file replays with the latched state it was carried from before it opened
(constraint set, blackout revision, plan in force), on their own topics, first: what the
cycle started from. The whole recording replays without those carried copies: each value
is republished once, when it was first recorded, never again as if it were new.

Exit status: 0 every message published and delivered; 1 nothing to republish, or some
messages undelivered (counted on stderr); 2 PATH is no recording, or the recording is
damaged or foreign (nothing published), or bad usage.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time
from typing import Dict, Iterable, List, Optional, Sequence, Tuple

import yaml

from carruthers_ros.audit import bag_format
from carruthers_ros.audit.review import integrity, pick, read_cycle, recording_files
from carruthers_ros.interfaces.topics import (APPROVAL_DECISION, APPROVED_SCHEDULE,
                                              RELEASE_STATUS, RELEASED_SCHEDULE, SIGN_SCHEDULE,
                                              SIGNOFF)

DEFAULT_NAMESPACE = '/replay'
# What a replay never publishes on, --live or not: approving or releasing is the validators'
# and the operators' alone, never a recording's.
PROTECTED_TOPICS = (APPROVED_SCHEDULE, APPROVAL_DECISION, SIGNOFF, RELEASE_STATUS,
                    RELEASED_SCHEDULE)
PROTECTED_PREFIXES = (SIGN_SCHEDULE.rsplit('/', 1)[0] + '/',)      # /carruthers/release/...
EXIT_OK, EXIT_UNDELIVERED, EXIT_REFUSED = 0, 1, 2


def protected(topic: str) -> bool:
    """Whether a topic is an approval or release topic (never republished)."""
    name = '/' + topic.strip('/')
    return name in PROTECTED_TOPICS or any(name.startswith(p) for p in PROTECTED_PREFIXES)


def replay_topic(topic: str, namespace: str, live: bool) -> str:
    """Return the name a recorded topic is republished on: its own (--live) or namespaced."""
    if live:
        return topic
    return '/' + namespace.strip('/') + '/' + topic.lstrip('/')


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
                        help='speed factor (2: twice as fast; 0: no waiting but for delivery)')
    parser.add_argument('--topics', nargs='+', help='republish only these (recorded) topics')
    parser.add_argument('--namespace', default=DEFAULT_NAMESPACE,
                        help=f'republish under this namespace (default {DEFAULT_NAMESPACE})')
    parser.add_argument('--live', action='store_true',
                        help='republish on the recorded topic names, into the live domain '
                        '(never the approval and release topics)')
    parser.add_argument('--delay', type=float, default=1.0,
                        help='seconds between creating the publishers and the first message '
                        '(discovery)')
    parser.add_argument('--wait', type=float, default=0.0,
                        help='then wait up to this many seconds more until every topic has a '
                        'subscriber')
    parser.add_argument('--ack-timeout', type=float, default=10.0,
                        help='seconds to wait for the subscribers to acknowledge each message '
                        'on a reliable topic before counting it undelivered')
    parser.add_argument('--hold', type=float, default=3.0,
                        help='seconds to keep the latched topics offered after the last message')
    parser.add_argument('--force', action='store_true',
                        help='republish topics whose recorded type hash differs from the '
                        'installed definition')
    argv = list(argv) if argv is not None else sys.argv[1:]
    # Everything from --ros-args on is rclpy's (remapping rules, a node name, a domain).
    split = argv.index('--ros-args') if '--ros-args' in argv else len(argv)
    options = parser.parse_intermixed_args(argv[:split])
    ros_args = argv[split + 1:]
    for name in ('rate', 'delay', 'wait', 'ack_timeout', 'hold'):
        value = getattr(options, name)
        if not value >= 0 or value == float('inf'):
            print(f'replay: --{name.replace("_", "-")} {value:g}: give a finite number >= 0',
                  file=sys.stderr)
            return EXIT_REFUSED
    if not options.live and not options.namespace.strip('/'):
        print('replay: --namespace is empty: give one, or --live to publish on the recorded '
              'names', file=sys.stderr)
        return EXIT_REFUSED

    try:
        files = recording_files(options.path)
    except FileNotFoundError as exc:
        print(f'replay: {exc}', file=sys.stderr)
        return EXIT_REFUSED
    cycles = [read_cycle(p, k + 1) for k, p in enumerate(files)]
    status, problems = integrity(options.path, cycles)
    if status:
        for line in problems:
            print(f'replay: {line}', file=sys.stderr)
        print('replay: refused: the recording is not intact; nothing published (`review '
              'PATH` shows what is wrong; `review --recover FILE` writes an intact copy of what '
              'survived of a damaged file; an intact file of it replays alone: `replay FILE`)',
              file=sys.stderr)
        return EXIT_REFUSED
    try:
        records = to_replay(cycles, options.cycle, options.topics)
    except SystemExit as exc:                      # pick(): no such cycle
        print(exc, file=sys.stderr)
        return EXIT_REFUSED
    kept = [m for m in records if not protected(m.topic)]
    for topic in sorted({m.topic for m in records} - {m.topic for m in kept}):
        n = sum(1 for m in records if m.topic == topic)
        print(f'replay: {topic}: {n} message(s) skipped: approval and release topics are '
              'never republished', file=sys.stderr)
    records = kept
    if not records:
        print('replay: nothing to republish', file=sys.stderr)
        return EXIT_UNDELIVERED

    import rclpy
    from rclpy.duration import Duration
    from rclpy.node import Node
    from rclpy.qos import ReliabilityPolicy
    try:
        rclpy.init(args=['replay', '--ros-args'] + ros_args)
    except Exception as exc:               # rclpy's UnknownROSArgsError and the like
        print(f'replay: bad ROS arguments {ros_args}: {exc}', file=sys.stderr)
        return EXIT_REFUSED
    node = Node('audit_replay')
    publishers: Dict[str, object] = {}
    reliable: Dict[str, bool] = {}
    skipped = set()
    undelivered: Dict[str, int] = {}
    unheard: Dict[str, int] = {}
    withheld: Dict[str, int] = {}      # on topics skipped above (type, hash, remapping)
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
            qos = qos_from_metadata(dict(m.channel.metadata))
            publisher = node.create_publisher(
                cls, replay_topic(m.topic, options.namespace, options.live), qos)
            # The name after the command line's remapping rules: they may not lead a replay
            # onto an approval or release topic, nor (without --live) out of its namespace.
            resolved = publisher.topic_name
            outside = not options.live and not resolved.startswith(
                '/' + options.namespace.strip('/') + '/')
            if protected(resolved) or outside:
                print(f'replay: {m.topic}: remapped to {resolved}, '
                      + ('an approval or release topic' if protected(resolved)
                         else f'outside {options.namespace} (give --live)') + '; skipped',
                      file=sys.stderr)
                node.destroy_publisher(publisher)
                skipped.add(m.topic)
                continue
            publishers[m.topic] = publisher
            reliable[m.topic] = qos.reliability == ReliabilityPolicy.RELIABLE
        for topic in sorted(skipped):
            withheld[topic] = sum(1 for m in records if m.topic == topic)
        records = [m for m in records if m.topic in publishers]
        if not records:
            print('replay: nothing to republish', file=sys.stderr)
            return EXIT_UNDELIVERED
        when = plan([(m.log_time, m) for m in records], options.rate)
        where = 'on the live topic names' if options.live else f'under {options.namespace}'
        print(f'replay: {len(records)} messages on {len(publishers)} topics {where} over '
              f'{(when[-1] if when else 0):.1f} s (rate {options.rate:g})', flush=True)
        time.sleep(options.delay)
        deadline = time.monotonic() + options.wait
        while time.monotonic() < deadline and any(p.get_subscription_count() == 0
                                                  for p in publishers.values()):
            time.sleep(0.05)
        ack = Duration(seconds=options.ack_timeout)
        start = time.monotonic()
        for m, at in zip(records, when):
            wait = start + at - time.monotonic()
            if wait > 0:
                time.sleep(wait)
            publisher = publishers[m.topic]
            heard = publisher.get_subscription_count() > 0
            publisher.publish(m.data)
            if not heard:
                unheard[m.topic] = unheard.get(m.topic, 0) + 1
            elif reliable[m.topic] and not publisher.wait_for_all_acked(ack):
                # Not acknowledged: the next message could overwrite it in the writer's
                # history (keep-last depth) before the subscriber has it.
                undelivered[m.topic] = undelivered.get(m.topic, 0) + 1
        print(f'replay: done; offering the latched topics for {options.hold:g} s more',
              flush=True)
        time.sleep(options.hold)
    except KeyboardInterrupt:
        print('replay: interrupted', file=sys.stderr)
        return EXIT_UNDELIVERED
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    for topic, n in sorted(unheard.items()):
        print(f'replay: {topic}: {n} message(s) published while no node subscribed: '
              'undelivered', file=sys.stderr)
    for topic, n in sorted(undelivered.items()):
        print(f'replay: {topic}: {n} message(s) not acknowledged by every subscriber within '
              f'{options.ack_timeout:g} s: undelivered', file=sys.stderr)
    lost = sum(unheard.values()) + sum(undelivered.values()) + sum(withheld.values())
    if lost:
        print(f'replay: {lost} of {len(records) + sum(withheld.values())} messages undelivered'
              + (f' ({sum(withheld.values())} on skipped topics)' if withheld else ''),
              file=sys.stderr)
        return EXIT_UNDELIVERED
    print(f'replay: {len(records)} messages delivered', flush=True)
    return EXIT_OK


if __name__ == '__main__':
    sys.exit(main())
