"""Low-level reading of a run log: the records we need, fast, from complete or damaged files.

With a summary section (a finished file) the chunk indexes of the mcap library's indexed reader say
where the chunks are. Without one (the writer was killed, or the file was cut) the file is scanned
record by record and every complete chunk is recovered; the scan stops at the first incomplete record.

Messages are not turned into `mcap` Message objects: the payloads of the wanted channels are sliced
straight out of each decompressed chunk, which is several times faster for millions of small messages.
"""

from __future__ import annotations

import io
import struct
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TypeVar

import zstandard
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Attachment, Channel, Metadata, Schema

from auvform.errors import InputError
from auvform.recording.run_folder import LOG_NAME

MAGIC = b"\x89MCAP0\r\n"
_RECORD_HEAD = struct.Struct("<BQ")  # opcode, record length
_RECORD_HEAD_AND_ID = struct.Struct("<BQH")
_MESSAGE_HEAD = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time
_CHUNK_HEAD = struct.Struct("<QQQII")  # start time, end time, uncompressed size, crc, compression length

_MAX_CHUNK_SIZE = 1 << 40
"""Larger than any chunk a writer makes (ours are about 1 MB), within what an allocation can ask for."""

_R = TypeVar("_R")

WantChannel = Callable[[Channel, Schema | None], bool]
"""Decides from a channel and its schema whether its messages are collected."""


@dataclass
class LogContents:
    """What was read from a log file."""

    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    messages: dict[int, list[bytes]] = field(default_factory=dict)
    """Payloads of the wanted channels, by channel id, in file order."""
    log_times: dict[int, list[int]] = field(default_factory=dict)
    """Log times (ns) beside `messages`, when `read_log` was asked for them."""
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    attachments: dict[str, bytes] = field(default_factory=dict)
    footer: bool = False
    """True if the file ends with its footer (the writer finished it)."""
    chunks: int = 0
    last_log_time_ns: int = 0
    problems: list[str] = field(default_factory=list)


def _file_bytes(path: Path) -> bytes:
    try:
        data = path.read_bytes()
    except IsADirectoryError:
        if (path / LOG_NAME).is_file():  # the folder of `auvsim run --out`
            raise InputError(f"{path}: is a run folder, not its log: give {path / LOG_NAME}") from None
        raise InputError(f"{path}: is a directory, not an MCAP run log") from None
    except FileNotFoundError:
        raise InputError(f"{path}: no such file") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc.strerror}") from None
    if not data:
        raise InputError(f"{path}: the file is empty, not an MCAP run log")
    if data[: len(MAGIC)] != MAGIC:
        raise InputError(f"{path}: not an MCAP file (it does not start with the MCAP magic bytes)")
    return data


def _parse(reader: Callable[[ReadDataStream], _R], body: bytes) -> _R:
    return reader(ReadDataStream(io.BytesIO(body)))


class _Collector:
    """Accumulates records into a LogContents, deciding per channel whether to keep its messages."""

    def __init__(self, want: WantChannel, decode_chunks: bool, check_crc: bool,
                 log_times: bool = False) -> None:
        self.out = LogContents()
        self.log_times = log_times
        self.check_crc = check_crc
        self.want = want
        self.decode_chunks = decode_chunks
        self.wanted: set[int] = set()

    def schema(self, s: Schema) -> None:
        self.out.schemas[s.id] = s

    def channel(self, c: Channel) -> None:
        self.out.channels[c.id] = c
        if self.want(c, self.out.schemas.get(c.schema_id)):
            self.wanted.add(c.id)
            self.out.messages.setdefault(c.id, [])
            if self.log_times:
                self.out.log_times.setdefault(c.id, [])

    def chunk(self, body: bytes) -> None:
        """Decompress one Chunk record's body and take in the records inside."""
        _, end_time, size, crc, clen = _CHUNK_HEAD.unpack_from(body)
        pos = _CHUNK_HEAD.size
        compression = body[pos:pos + clen].decode()
        pos += clen
        (rlen,) = struct.unpack_from("<Q", body, pos)
        pos += 8
        raw = body[pos:pos + rlen]
        if len(raw) != rlen:
            raise ValueError("chunk shorter than its declared length")
        if size > _MAX_CHUNK_SIZE:  # a damaged header: zstandard cannot even size such a buffer
            raise ValueError(f"chunk declares an uncompressed size of {size} bytes")
        if compression == "zstd":
            data = zstandard.ZstdDecompressor().decompress(raw, max_output_size=size)
        elif compression == "":
            data = bytes(raw)
        else:
            raise ValueError(f"unsupported chunk compression {compression!r}")
        if len(data) != size or (self.check_crc and crc != 0 and zlib.crc32(data) != crc):
            raise ValueError("chunk fails its size or CRC check")
        if self.log_times:
            self._records_in_chunk_with_times(data)
        else:
            self._records_in_chunk(data)
        self.out.chunks += 1
        self.out.last_log_time_ns = max(self.out.last_log_time_ns, end_time)

    def _records_in_chunk(self, data: bytes) -> None:
        # The hot loop of loading: one unpack per record. Every record a chunk may hold (message,
        # schema, channel) starts with a u16 id, so opcode, length and that id unpack together.
        pos, n = 0, len(data)
        wanted, messages = self.wanted, self.out.messages
        unpack, payload_offset = _RECORD_HEAD_AND_ID.unpack_from, _RECORD_HEAD.size + _MESSAGE_HEAD.size
        message_op = int(Opcode.MESSAGE)  # a plain int compares faster than the IntEnum
        while pos < n:
            op, length, cid = unpack(data, pos)
            body = pos + 9
            end = body + length
            if op == message_op:
                if cid in wanted:
                    messages[cid].append(data[pos + payload_offset:end])
            elif op == Opcode.SCHEMA:
                self.schema(_parse(Schema.read, data[body:end]))
            elif op == Opcode.CHANNEL:
                self.channel(_parse(Channel.read, data[body:end]))
            pos = end


    def _records_in_chunk_with_times(self, data: bytes) -> None:
        # `_records_in_chunk`, also keeping each wanted message's log time.
        pos, n = 0, len(data)
        wanted, messages, times = self.wanted, self.out.messages, self.out.log_times
        unpack, payload_offset = _RECORD_HEAD_AND_ID.unpack_from, _RECORD_HEAD.size + _MESSAGE_HEAD.size
        log_time = struct.Struct("<Q").unpack_from
        message_op = int(Opcode.MESSAGE)
        while pos < n:
            op, length, cid = unpack(data, pos)
            body = pos + 9
            end = body + length
            if op == message_op:
                if cid in wanted:
                    messages[cid].append(data[pos + payload_offset:end])
                    times[cid].append(log_time(data, body + 6)[0])  # after channel id and sequence
            elif op == Opcode.SCHEMA:
                self.schema(_parse(Schema.read, data[body:end]))
            elif op == Opcode.CHANNEL:
                self.channel(_parse(Channel.read, data[body:end]))
            pos = end


def read_log(path: Path, want: WantChannel, *, decode_chunks: bool = True,
             log_times: bool = False) -> LogContents:
    """Read a run log: schemas, channels, metadata, attachments and the wanted channels' payloads
    (and their log times with `log_times`).

    Raises InputError (exit 2) for a file that is missing, empty or not MCAP. Damage after the start is not
    an error: what could be read is returned and `problems` says what was lost.
    """
    path = Path(path)
    data = _file_bytes(path)
    # A finished file is trusted like the mcap library's indexed reader trusts it (no chunk CRCs);
    # recovering a damaged one checks every chunk's CRC.
    collector = _Collector(want, decode_chunks, check_crc=False, log_times=log_times)
    if not _read_indexed(data, collector):
        collector = _Collector(want, decode_chunks, check_crc=True, log_times=log_times)
        _read_stream(data, collector)
    return collector.out


def _read_indexed(data: bytes, c: _Collector) -> bool:
    """Read through the summary section; False if the file has none (or it is unreadable)."""
    try:
        reader = SeekingReader(io.BytesIO(data))
        summary = reader.get_summary()
        if summary is None:
            return False
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        attachments = {a.name: a.data for a in reader.iter_attachments()}
    except (McapError, struct.error, ValueError, UnicodeDecodeError):
        return False
    c.out.footer = True
    c.out.metadata, c.out.attachments = metadata, attachments
    for s in summary.schemas.values():
        c.schema(s)
    for ch in summary.channels.values():
        c.channel(ch)
    if not c.decode_chunks:
        return True
    for ci in sorted(summary.chunk_indexes, key=lambda ci: ci.chunk_start_offset):
        # Chunks whose message index lists none of the wanted channels need not be opened.
        if ci.message_index_offsets and not c.wanted.intersection(ci.message_index_offsets):
            continue
        start = ci.chunk_start_offset + _RECORD_HEAD.size
        try:
            c.chunk(data[start:ci.chunk_start_offset + ci.chunk_length])
        except (ValueError, struct.error, zstandard.ZstdError) as exc:
            c.out.problems.append(f"chunk at byte {ci.chunk_start_offset} is damaged ({exc}); skipped")
    return True


def _read_stream(data: bytes, c: _Collector) -> None:
    """Scan records from the start; stop at the footer or at the first incomplete record."""
    size = len(data)
    pos = len(MAGIC)
    while True:
        if pos + _RECORD_HEAD.size > size:
            c.out.problems.append(f"the file ends at byte {size} without a footer")
            return
        op, length = _RECORD_HEAD.unpack_from(data, pos)
        body, end = pos + _RECORD_HEAD.size, pos + _RECORD_HEAD.size + length
        if end > size:
            c.out.problems.append(f"the file ends inside the record at byte {pos} (of {size})")
            return
        record = data[body:end]
        try:
            if op == Opcode.FOOTER:
                c.out.footer = True
                return
            if op == Opcode.CHUNK:
                if c.decode_chunks:
                    c.chunk(record)
            elif op == Opcode.SCHEMA:
                c.schema(_parse(Schema.read, record))
            elif op == Opcode.CHANNEL:
                c.channel(_parse(Channel.read, record))
            elif op == Opcode.METADATA:
                m = _parse(Metadata.read, record)
                c.out.metadata[m.name] = dict(m.metadata)
            elif op == Opcode.ATTACHMENT:
                a = _parse(Attachment.read, record)
                c.out.attachments[a.name] = a.data
        except (ValueError, struct.error, zstandard.ZstdError, McapError, UnicodeDecodeError) as exc:
            c.out.problems.append(f"record at byte {pos} is damaged ({exc}); skipped")
        pos = end
