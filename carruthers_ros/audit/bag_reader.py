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
"""The audit trail's reading side.

`scan` reads an MCAP file record by record, checking every CRC, and keeps what is intact of a
truncated or corrupt one; `recover` writes that to a new file; `check_bag` holds a bag
directory's files against its metadata.yaml (a listed file missing, one not listed, one the
audit recorder did not write); `latest_message` finds a topic's newest message in a directory
of recordings.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import struct
import tempfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple

from carruthers_ros.audit.bag_format import LIBRARY, PROFILE, RECOVERY_METADATA, utc


# ------------------------------------------------------------------ reading, checking, recovering

MAGIC = b'\x89MCAP0\r\n'


@dataclass
class Scan:
    """Everything intact in one MCAP file, and what is wrong with the rest."""

    path: Path
    # 'ok'; 'truncated' (ends early: the writer stopped); 'corrupt' (bytes changed);
    # 'foreign' (not an MCAP file at all: no MCAP magic at its start).
    status: str = 'ok'
    problems: List[str] = field(default_factory=list)
    header: Any = None
    schemas: Dict[int, Any] = field(default_factory=dict)
    channels: Dict[int, Any] = field(default_factory=dict)
    messages: List[Any] = field(default_factory=list)       # mcap Message records, file order
    metadata: List[Any] = field(default_factory=list)       # mcap Metadata records
    statistics: Any = None
    chunks: int = 0
    chunks_lost: int = 0
    # What could not be read: one entry per lost chunk or unreadable byte range
    # ({'what', 'byte', 'bytes', 'why', and the chunk's message time range if its
    # header survived}).
    lost: List[Dict[str, Any]] = field(default_factory=list)
    bytes_read: int = 0
    size: int = 0
    sha256: str = ''                   # of the file's bytes as read

    @property
    def messages_lost(self) -> Optional[int]:
        """Messages the file held but are not readable (None: unknown, e.g. a truncated file).

        Known only when its Statistics record survived to say how many it held.
        """
        if self.statistics is None:
            return None
        return max(0, int(self.statistics.message_count) - len(self.messages))

    @property
    def intact(self) -> bool:
        return self.status == 'ok'

    def meta(self, name: str) -> Dict[str, str]:
        """Return the first metadata record of that name (empty if none survived)."""
        return next((dict(m.metadata) for m in self.metadata if m.name == name), {})

    def summary_line(self) -> str:
        if self.status == 'ok':
            return 'ok'
        if self.status == 'foreign':
            return 'foreign: ' + '; '.join(self.problems)
        return (f'{self.status}: ' + '; '.join(self.problems)
                + f' — recovered {len(self.messages)} messages from {self.chunks} intact chunks'
                + (f', {self.chunks_lost} chunks lost' if self.chunks_lost else ''))


def scan(path) -> Scan:
    """Read an MCAP file record by record, checking the chunk, data-section and summary CRCs.

    Keep every intact record. A truncated file (the recorder stopped while writing it) or a
    damaged chunk costs only what is damaged: later chunks are still read, as long as the record
    framing is intact.
    """
    from mcap.data_stream import ReadDataStream
    from mcap.opcode import Opcode
    from mcap.records import (Channel, Chunk, DataEnd, Footer, Header, Message, Metadata,
                              Schema, Statistics)
    from mcap.stream_reader import breakup_chunk

    path = Path(path)
    out = Scan(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        out.status = 'corrupt'
        out.problems.append(f'cannot read the file: {exc}')
        return out
    out.size = len(data)
    out.sha256 = hashlib.sha256(data).hexdigest()
    if not data:
        out.status = 'truncated'
        out.problems.append('the file is empty: nothing was written to it')
        return out
    if data[:min(len(data), len(MAGIC))] != MAGIC[:min(len(data), len(MAGIC))]:
        out.status = 'foreign'
        out.problems.append('not an MCAP file (no MCAP magic at its start: '
                            f'{_first_bytes(data)})')
        return out
    if len(data) < len(MAGIC):
        out.status = 'truncated'
        out.problems.append(f'ends at byte {len(data)}, inside the MCAP magic')
        return out

    def parse(cls, body: bytes, length: int):
        stream = ReadDataStream(io.BytesIO(body))
        return cls.read(stream, length) if cls is Message else cls.read(stream)

    readers = {Opcode.HEADER: Header, Opcode.SCHEMA: Schema, Opcode.CHANNEL: Channel,
               Opcode.MESSAGE: Message, Opcode.CHUNK: Chunk, Opcode.METADATA: Metadata,
               Opcode.DATA_END: DataEnd, Opcode.STATISTICS: Statistics, Opcode.FOOTER: Footer}
    known = {int(o) for o in Opcode}
    pos = len(MAGIC)
    footer = None
    data_end = None
    while pos < len(data):
        if pos + 9 > len(data):
            out.problems.append(f'cut off at byte {pos} of {len(data)} inside a record header')
            if data[pos] == Opcode.CHUNK:
                out.chunks_lost += 1
                out.lost.append({'what': 'chunk', 'byte': pos, 'bytes': len(data) - pos,
                                 'why': 'cut off inside its record header'})
            break
        opcode = data[pos]
        (length,) = struct.unpack_from('<Q', data, pos + 1)
        if opcode not in known and opcode < 0x80:
            out.problems.append(f'unreadable record header at byte {pos} (opcode {opcode:#x}): '
                                'nothing after it can be located')
            out.status = 'corrupt'
            out.lost.append({'what': 'bytes', 'byte': pos, 'bytes': len(data) - pos,
                             'why': 'after an unreadable record header'})
            break
        end = pos + 9 + length
        if end > len(data):
            name = Opcode(opcode).name.lower() if opcode in known else f'{opcode:#x}'
            out.problems.append(f'cut off at byte {len(data)}: a {name} record at byte {pos} '
                                f'needs {length} bytes, {len(data) - pos - 9} are there')
            if opcode == Opcode.CHUNK:
                out.chunks_lost += 1
                out.lost.append(dict({'what': 'chunk', 'byte': pos, 'bytes': len(data) - pos,
                                      'why': 'cut off'}, **_chunk_times(data, pos)))
            elif data_end is None and opcode in (Opcode.SCHEMA, Opcode.CHANNEL,
                                                 Opcode.MESSAGE, Opcode.METADATA):
                # In the data section; after DataEnd only the summary (a repetition) is cut.
                out.lost.append({'what': name, 'byte': pos, 'bytes': len(data) - pos,
                                 'why': 'cut off'})
            break
        body = data[pos + 9:end]
        cls = readers.get(opcode)
        record = None
        try:
            record = parse(cls, body, length) if cls is not None else None
        except Exception as exc:  # a damaged record: keep going with the next one
            out.status = 'corrupt'
            out.problems.append(f'damaged {cls.__name__} record at byte {pos}: {exc}')
            if opcode == Opcode.CHUNK:
                out.chunks_lost += 1
                out.lost.append(dict({'what': 'chunk', 'byte': pos, 'bytes': end - pos,
                                      'why': f'unreadable ({exc})'}, **_chunk_times(data, pos)))
        if isinstance(record, Chunk):
            try:
                records = breakup_chunk(record, validate_crc=True)
            except Exception as exc:
                out.status = 'corrupt'
                out.chunks_lost += 1
                out.problems.append(f'chunk at byte {pos} is damaged ({exc}); its messages '
                                    f'{utc(record.message_start_time)}..'
                                    f'{utc(record.message_end_time)} are lost')
                out.lost.append({'what': 'chunk', 'byte': pos, 'bytes': end - pos,
                                 'why': f'damaged ({exc})',
                                 'message_start_ns': int(record.message_start_time),
                                 'message_end_ns': int(record.message_end_time)})
            else:
                out.chunks += 1
                for r in records:
                    _keep(out, r)
        elif isinstance(record, Header):
            out.header = record
        elif isinstance(record, Metadata):
            out.metadata.append(record)
        elif isinstance(record, (Schema, Channel, Message)):
            _keep(out, record)
        elif isinstance(record, DataEnd):
            data_end = record
            crc = zlib.crc32(data[:pos])
            if record.data_section_crc and record.data_section_crc != crc:
                out.status = 'corrupt'
                out.problems.append('the data section CRC does not match: some bytes before '
                                    f'byte {pos} were changed')
        elif isinstance(record, Statistics):
            out.statistics = record
        elif isinstance(record, Footer):
            footer = record
            if record.summary_crc and record.summary_start:
                crc = zlib.crc32(data[record.summary_start:pos + 1 + 8 + 8 + 8])
                if crc != record.summary_crc:
                    out.status = 'corrupt'
                    out.problems.append('the summary section CRC does not match')
            pos = end
            break
        pos = end
    out.bytes_read = pos
    if out.statistics is not None and out.statistics.chunk_count > out.chunks + out.chunks_lost:
        # The summary counted more chunks than were found (e.g. after an unreadable header).
        out.chunks_lost = int(out.statistics.chunk_count) - out.chunks
    if footer is None:
        if out.status == 'ok':
            out.status = 'truncated'
        if not out.problems:
            out.problems.append(f'ends at byte {len(data)} without a footer')
        out.problems[-1] += (' (the file was not closed: the recorder stopped while writing it)'
                             if data_end is None else '')
    elif data[pos:pos + len(MAGIC)] != MAGIC:
        out.status = 'corrupt' if out.status == 'ok' else out.status
        out.problems.append('no MCAP magic after the footer')
    return out


def _first_bytes(data: bytes) -> str:
    head = data[:8]
    text = head.decode('ascii', 'replace')
    if all(32 <= b < 127 for b in head):
        return f'it starts with {text!r}'
    return f'it starts with bytes {head.hex(" ")}'


def _chunk_times(data: bytes, pos: int) -> Dict[str, int]:
    """Return a chunk record's message time range, if its first 16 bytes survived."""
    body = pos + 9
    if body + 16 > len(data):
        return {}
    start, end = struct.unpack_from('<QQ', data, body)
    return {'message_start_ns': int(start), 'message_end_ns': int(end)}


def _keep(out: Scan, record) -> None:
    from mcap.records import Channel, Message, Schema
    if isinstance(record, Schema):
        out.schemas.setdefault(record.id, record)
    elif isinstance(record, Channel):
        out.channels.setdefault(record.id, record)
    elif isinstance(record, Message):
        out.messages.append(record)


class RecoveryRefused(ValueError):
    """A recovery that would lose or overwrite something; the message says what and why."""


def recovery_target(path, output=None, overwrite: bool = False) -> Tuple[Path, Path]:
    """Return (source, output) of a recovery, or raise RecoveryRefused saying why not.

    The source must be an existing file; the output (default <name>.recovered.mcap beside it)
    may never be the source, and may exist only with `overwrite`.
    """
    path = Path(path)
    if not path.exists():
        raise RecoveryRefused(f'{path}: no such file: nothing to recover')
    if not path.is_file():
        raise RecoveryRefused(f'{path}: not a file (recover one MCAP file of the recording)')
    output = Path(output) if output else path.with_name(path.stem + '.recovered.mcap')
    if output.exists() and (output.resolve() == path.resolve() or os.path.samefile(output, path)):
        raise RecoveryRefused(f'{output}: the output is the damaged file itself; recovery '
                              'writes a new file and keeps the original (give another -o)')
    if output.is_dir():
        raise RecoveryRefused(f'{output}: is a directory (give the output file\'s name)')
    if output.exists() and not overwrite:
        raise RecoveryRefused(f'{output}: exists; not overwritten (--force replaces it)')
    return path, output


def recover(path, output=None, overwrite: bool = False) -> Tuple[Path, Scan]:
    """Write what is intact of an MCAP file to a new, properly closed one.

    By default <name>.recovered.mcap beside it. Returns its path and the scan of the source.
    Never writes over the source, nor over any existing file unless `overwrite`
    (RecoveryRefused says why); the output appears whole or not at all.
    """
    from mcap.writer import CompressionType, Writer
    path, output = recovery_target(path, output, overwrite)
    found = scan(path)
    usable = [m for m in found.messages if m.channel_id in found.channels]
    fd, tmp = tempfile.mkstemp(prefix=f'.{output.name}.', suffix='.part', dir=output.parent)
    try:
        with os.fdopen(fd, 'wb') as stream:
            _write_recovered(stream, path, found, usable, Writer, CompressionType)
        if overwrite:
            os.replace(tmp, output)
        else:
            _place_new(tmp, output)
    except FileExistsError:
        os.unlink(tmp)
        raise RecoveryRefused(f'{output}: exists; not overwritten (--force replaces it)') \
            from None
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return output, found


def _place_new(tmp: str, output: Path) -> None:
    """Move a finished file to `output`, which must not exist (FileExistsError if it does)."""
    try:
        # Linked, not renamed: a file that appeared at `output` meanwhile is kept.
        os.link(tmp, output)
    except FileExistsError:
        raise
    except OSError:                 # a file system without hard links
        if output.exists():
            raise FileExistsError(str(output)) from None
        os.replace(tmp, output)
        return
    os.unlink(tmp)


def _write_recovered(stream, path: Path, found: Scan, usable, Writer, CompressionType) -> None:
    writer = Writer(stream, compression=CompressionType.ZSTD, enable_data_crcs=True)
    header = found.header
    writer.start(profile=header.profile if header else PROFILE,
                 library=(header.library if header else '') + ' (recovered by carruthers_ros)')
    for m in found.metadata:
        writer.add_metadata(m.name, dict(m.metadata))
    lost = found.messages_lost
    # What the source was (its hash names exactly the damaged bytes recovered from) and
    # what of it was lost.
    writer.add_metadata(RECOVERY_METADATA, {
        'source': str(path), 'source_sha256': found.sha256,
        'source_size': str(found.size), 'status': found.status,
        'problems': json.dumps(found.problems),
        'messages_recovered': str(len(usable)),
        'messages_without_channel': str(len(found.messages) - len(usable)),
        'messages_lost': str(lost) if lost is not None else
        'unknown (no Statistics record survived)',
        'chunks_recovered': str(found.chunks), 'chunks_lost': str(found.chunks_lost),
        'bytes_unread': str(sum(int(x.get('bytes', 0)) for x in found.lost)),
        'lost': json.dumps(found.lost)})
    schema_ids = {}
    for sid, s in sorted(found.schemas.items()):
        schema_ids[sid] = writer.register_schema(s.name, s.encoding, s.data)
    channel_ids = {}
    for cid, c in sorted(found.channels.items()):
        channel_ids[cid] = writer.register_channel(c.topic, c.message_encoding,
                                                   schema_ids.get(c.schema_id, 0),
                                                   dict(c.metadata))
    for m in usable:
        writer.add_message(channel_ids[m.channel_id], log_time=m.log_time, data=m.data,
                           publish_time=m.publish_time, sequence=m.sequence)
    writer.finish()


# ------------------------------------------------------------------ the bag directory

@dataclass
class BagProblem:
    """One thing wrong with a bag directory as a whole (not inside one file)."""

    # 'damaged': part of the recording is missing or its list is unreadable (review exit 1);
    # 'foreign': a file that is not this recording's (exit 2).
    severity: str
    text: str


def written_by_recorder(found: Scan) -> bool:
    """Whether the audit recorder wrote the file (its header names it; a recovered copy too)."""
    return found.header is not None and LIBRARY in str(found.header.library or '')


def check_bag(directory, scans: Dict[str, Scan]) -> List[BagProblem]:
    """Hold a bag directory's MCAP files (name -> scan) against its metadata.yaml.

    The recorder writes metadata.yaml when a file opens and when it closes: it lists every
    closed file (relative_file_paths, with each file's message count) and names the ones being
    written (custom_data carruthers_ros.in_progress). Wrong: no or an unreadable metadata.yaml,
    a listed file missing or holding another number of messages, a file it does not name, a
    file the recorder did not write. Recovered copies (*.recovered.mcap) are not the
    recording's files and are not checked.
    """
    import yaml
    directory = Path(directory)
    out: List[BagProblem] = []
    names = {n: s for n, s in scans.items() if not n.endswith('.recovered.mcap')}
    for name, found in sorted(names.items()):
        if found.status != 'foreign' and found.header is not None \
                and not written_by_recorder(found):
            out.append(BagProblem('foreign', f'{directory / name}: not written by the audit '
                                  f'recorder (its MCAP header names {found.header.library!r})'))
    meta_path = directory / 'metadata.yaml'
    if not meta_path.exists():
        out.append(BagProblem('damaged', f'{meta_path}: missing, so the files present cannot '
                              'be checked against the list of the recording\'s files'))
        return out
    try:
        info = yaml.safe_load(meta_path.read_text())
        bag = info['rosbag2_bagfile_information']
        listed = [str(p) for p in bag['relative_file_paths']]
        counts = {str(f['path']): int(f['message_count']) for f in bag.get('files') or ()}
        custom = bag.get('custom_data') or {}
        if not isinstance(custom, dict):
            raise TypeError('custom_data is not a mapping')
        in_progress = [n for n in str(custom.get('carruthers_ros.in_progress') or '').split(',')
                       if n]
    except (OSError, UnicodeDecodeError, yaml.YAMLError, KeyError, TypeError, ValueError,
            AttributeError) as exc:
        why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        out.append(BagProblem('damaged', f'{meta_path}: unreadable ({type(exc).__name__}: '
                              f'{why}), so the files present cannot be checked against the '
                              'list of the recording\'s files'))
        return out
    for name in listed:
        if name not in names:
            out.append(BagProblem('damaged', f'{directory / name}: listed in metadata.yaml but '
                                  'missing: that part of the recording is lost'))
        elif name in counts and names[name].intact and counts[name] != len(names[name].messages):
            out.append(BagProblem('damaged', f'{directory / name}: holds '
                                  f'{len(names[name].messages)} messages, metadata.yaml says '
                                  f'{counts[name]} (the file was replaced or changed)'))
    for name in sorted(set(names) - set(listed) - set(in_progress)):
        out.append(BagProblem('foreign', f'{directory / name}: not a file of this recording '
                              '(metadata.yaml neither lists it nor names it as being written)'))
    return out


def latest_message(directory, topic: str) -> Optional[bytes]:
    """Return the serialized bytes of the newest message on `topic`, or None.

    Searched for anywhere in a directory of recordings (bag directories or MCAP files) the audit
    recorder wrote; files it did not write are passed over. Damaged files give what is intact:
    this is how a restarted node gets back what it had published before it died.
    """
    root = Path(directory).expanduser()
    if not root.exists():
        return None
    best: Optional[Tuple[int, bytes]] = None
    for path in sorted(root.rglob('*.mcap')):
        if path.name.endswith('.recovered.mcap'):
            continue
        try:
            found = scan(path)
        except (OSError, ValueError):
            continue
        if not written_by_recorder(found):
            continue            # not the audit trail's: another program's file left there
        wanted = {cid for cid, ch in found.channels.items() if ch.topic == topic}
        for record in found.messages:
            if record.channel_id in wanted and (best is None or record.log_time >= best[0]):
                best = (record.log_time, bytes(record.data))
    return best[1] if best else None
