"""An MCAP file read record by record, so that damage costs only the record it is in.

:func:`scan` walks the file from its start. Every record is parsed strictly (lengths, strings,
maps, and for a chunk its decompression, size and CRC); a chunk is kept whole or not at all.
When a record does not parse, the walk resynchronises on the next place a record can start:
the offsets that the summary's chunk and metadata indexes give, when the summary is intact,
and any chunk record found by its signature (opcode, then the compression name at its fixed
offset), each then parsed in full. A file cut short ends the walk in its last record.

Schemas and channels come from the chunks and, when a chunk that defined them is lost, from the
summary, so the messages of later chunks keep their topics. What was dropped is counted: chunks,
and messages when the message indexes or the summary's statistics tell how many.

The format: https://mcap.dev/spec (records, chunks, summary, footer).
"""

from __future__ import annotations

import re
import struct
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from mcap.records import Channel, Message, Schema

from apf_mj.record import definitions
from apf_mj.record.source import Source

MAGIC = b"\x89MCAP0\r\n"
HEADER, FOOTER, SCHEMA, CHANNEL, MESSAGE, CHUNK, MESSAGE_INDEX, CHUNK_INDEX = range(1, 9)
STATISTICS, METADATA, METADATA_INDEX, DATA_END = 0x0B, 0x0C, 0x0D, 0x0F
KNOWN = frozenset(range(0x01, 0x10))
FOOTER_SIZE = 1 + 8 + 20
MAX_CHUNK_BYTES = 1 << 30
"""Largest uncompressed chunk accepted; a bigger size is damage, not a chunk [bytes]."""
MAX_RECORD_BYTES = 1 << 30
"""Longest record read; a longer one is damage: the most memory one record takes [bytes]."""

_NAMES = {HEADER: "header", FOOTER: "footer", SCHEMA: "schema", CHANNEL: "channel",
          MESSAGE: "message", CHUNK: "chunk", MESSAGE_INDEX: "message index",
          CHUNK_INDEX: "chunk index", 0x09: "attachment", 0x0A: "attachment index",
          STATISTICS: "statistics", METADATA: "metadata", METADATA_INDEX: "metadata index",
          0x0E: "summary offset", DATA_END: "data end"}
_CHUNK_SIGNATURE = re.compile(
    rb"\x06.{36}(?:\x04\x00\x00\x00zstd|\x03\x00\x00\x00lz4)", re.DOTALL)
"""A compressed chunk record's start: opcode, length, times, size, CRC, compression name."""
CHUNK_LEAD = b"\x06"
"""The byte every chunk record starts with."""


class _Bad(Exception):
    """A record that does not parse."""


class _Cursor:
    """Reads little-endian fields from ``data[pos:end]``, refusing to read past ``end``."""

    def __init__(self, data: bytes | memoryview, pos: int, end: int) -> None:
        self.data, self.pos, self.end = data, pos, end

    def take(self, n: int) -> bytes:
        if n < 0 or self.pos + n > self.end:
            raise _Bad("a field runs past the end of its record")
        out = bytes(self.data[self.pos:self.pos + n])
        self.pos += n
        return out

    def unpack(self, fmt: str) -> int:
        size = struct.calcsize(fmt)
        if self.pos + size > self.end:
            raise _Bad("a field runs past the end of its record")
        (value,) = struct.unpack_from(fmt, self.data, self.pos)
        self.pos += size
        return value

    def u16(self) -> int:
        return self.unpack("<H")

    def u32(self) -> int:
        return self.unpack("<I")

    def u64(self) -> int:
        return self.unpack("<Q")

    def string(self) -> str:
        try:
            return self.take(self.u32()).decode()
        except UnicodeDecodeError:
            raise _Bad("a string is not UTF-8") from None

    def string_map(self) -> dict[str, str]:
        length = self.u32()
        inner = _Cursor(self.data, self.pos, self.pos + length)
        if inner.end > self.end:
            raise _Bad("a map runs past the end of its record")
        out = {}
        while inner.pos < inner.end:
            key = inner.string()
            out[key] = inner.string()
        self.pos = inner.end
        return out

    def rest(self) -> bytes:
        return self.take(self.end - self.pos)

    def done(self) -> None:
        if self.pos != self.end:
            raise _Bad("the record has bytes left over")


@dataclass
class Scan:
    """Everything read from an MCAP file, and what was lost.

    Attributes:
        complete: The file has a valid footer and summary, and no damage was found.
        torn: The file ends before its footer (cut short, or the writer was killed).
        damage: One line per damaged place, with its byte offset.
        chunks: Chunks read whole and CRC-valid.
        chunks_dropped: Chunks lost to damage (a cut-off last chunk is not counted).
        messages_dropped: Messages known to be lost with them; None if no index tells.
        orphans: Messages kept whose channel is defined nowhere that survived.
        schemas: Schema records by id.
        channels: Channel records by id.
        messages: Messages in file order.
        metadata: Metadata records by name.
        message_count: The number of messages the summary's statistics give, if any.
    """

    complete: bool = False
    torn: bool = False
    damage: list[str] = field(default_factory=list)
    chunks: int = 0
    chunks_dropped: int = 0
    messages_dropped: int | None = 0
    orphans: int = 0
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    messages: list[Message] = field(default_factory=list)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    message_count: int | None = None
    keep_data: bool = True
    copies: tuple[dict[int, Schema], dict[int, Channel]] = field(
        default_factory=lambda: ({}, {}), repr=False)
    _targets: set[int] = field(default_factory=set, repr=False)
    _dropped_chunk: bool = field(default=False, repr=False)


def _decompress(compression: str, raw: bytes, size: int) -> bytes:
    if size > MAX_CHUNK_BYTES:
        raise _Bad(f"an implausible uncompressed size of {size} bytes")
    if compression == "":
        return raw
    try:
        if compression == "zstd":
            import zstandard

            return zstandard.ZstdDecompressor().decompress(raw, max_output_size=size)
        if compression == "lz4":
            import lz4.frame

            return lz4.frame.decompress(raw)
    except Exception as exc:  # zstandard.ZstdError, lz4's RuntimeError: a broken frame
        raise _Bad(f"its {compression} data does not decompress ({exc})") from None
    raise _Bad(f"unknown compression {compression!r}")


def _schema(c: _Cursor) -> Schema:
    schema_id, name, encoding = c.u16(), c.string(), c.string()
    data = c.take(c.u32())
    c.done()
    return Schema(id=schema_id, name=name, encoding=encoding, data=data)


def _channel(c: _Cursor) -> Channel:
    channel_id, schema_id, topic, encoding = c.u16(), c.u16(), c.string(), c.string()
    metadata = c.string_map()
    c.done()
    return Channel(id=channel_id, schema_id=schema_id, topic=topic, message_encoding=encoding,
                   metadata=metadata)


def _message(c: _Cursor) -> Message:
    channel_id, sequence, log_time, publish_time = c.u16(), c.u32(), c.u64(), c.u64()
    return Message(channel_id=channel_id, sequence=sequence, log_time=log_time,
                   publish_time=publish_time, data=c.rest())


def _chunk(c: _Cursor) -> list[Schema | Channel | Message]:
    """The records of a chunk, all of them or an error."""
    c.u64(), c.u64()  # message start and end time
    size, crc, compression = c.u64(), c.u32(), c.string()
    raw = c.take(c.u64())
    c.done()
    data = _decompress(compression, raw, size)
    if len(data) != size:
        raise _Bad(f"it holds {len(data)} bytes, not the {size} it declares")
    if crc and zlib.crc32(data) != crc:
        raise _Bad("its CRC does not match")
    records: list[Schema | Channel | Message] = []
    pos = 0
    while pos < len(data):
        if pos + 9 > len(data):
            raise _Bad("a record inside it is cut short")
        op, length = data[pos], struct.unpack_from("<Q", data, pos + 1)[0]
        inner = _Cursor(data, pos + 9, pos + 9 + length)
        if inner.end > len(data):
            raise _Bad("a record inside it runs past its end")
        if op == SCHEMA:
            records.append(_schema(inner))
        elif op == CHANNEL:
            records.append(_channel(inner))
        elif op == MESSAGE:
            records.append(_message(inner))
        elif op not in KNOWN:
            raise _Bad(f"a record inside it has the unknown opcode {op:#04x}")
        pos = inner.end
    return records


def chunk_records(content: bytes) -> list[Schema | Channel | Message] | None:
    """The records of a chunk record's content, or None if it does not parse whole."""
    try:
        return _chunk(_Cursor(content, 0, len(content)))
    except _Bad:
        return None


def _keep(found: Scan, record: Schema | Channel | Message) -> None:
    if isinstance(record, Message):
        if not found.keep_data:  # a digest stands in for the bytes: enough to tell twins
            record.data = struct.pack("<IQ", zlib.crc32(record.data), len(record.data))
        found.messages.append(record)
    elif isinstance(record, Schema):
        found.schemas.setdefault(record.id, record)
    else:
        found.channels.setdefault(record.id, record)


def _record(found: Scan, data: Source, pos: int, op: int, c: _Cursor, summary: bool) -> None:
    """Parse one top-level record and keep what it holds."""
    if op == HEADER:
        c.string(), c.string()
        c.done()
    elif op == CHUNK:
        for record in _chunk(c):
            _keep(found, record)
        found.chunks += 1
        found._dropped_chunk = False
    elif op in (SCHEMA, CHANNEL, MESSAGE):
        read: dict[int, Callable[[_Cursor], Schema | Channel | Message]] = {
            SCHEMA: _schema, CHANNEL: _channel, MESSAGE: _message}
        _keep(found, read[op](c))
    elif op == MESSAGE_INDEX:
        c.u16()
        entries = c.u32()
        if entries % 16:
            raise _Bad("its entries are not whole")
        c.take(entries)
        c.done()
        if found._dropped_chunk and found.messages_dropped is not None:
            found.messages_dropped += entries // 16
    elif op == METADATA:
        name, values = c.string(), c.string_map()
        c.done()
        if name == definitions.NAME:  # the writer's copies of the definitions
            schemas, channels = definitions.from_metadata(values)
            for schema in schemas:
                found.copies[0].setdefault(schema.id, schema)
            for channel in channels:
                found.copies[1].setdefault(channel.id, channel)
        else:
            found.metadata.setdefault(name, values)
    elif op == DATA_END:
        crc = c.u32()
        c.done()
        if crc and data.crc(0, pos) != crc and not found.damage:
            found.damage.append(f"byte {pos}: the data section's CRC does not match (a header, "
                                "metadata or index record is damaged)")
    elif op == STATISTICS and summary:
        found.message_count = c.u64()
    elif op == CHUNK_INDEX and summary:
        c.u64(), c.u64()
        found._targets.add(c.u64())
    elif op == METADATA_INDEX and summary:
        found._targets.add(c.u64())


def _footer(data: Source) -> tuple[int, int, int] | None:
    """Position of a well-formed footer, its summary start and summary CRC; else None."""
    pos = data.size - len(MAGIC) - FOOTER_SIZE
    if pos < len(MAGIC):
        return None
    tail = data.read(pos, FOOTER_SIZE + len(MAGIC))
    if tail[-len(MAGIC):] != MAGIC:
        return None
    op, length = tail[0], struct.unpack_from("<Q", tail, 1)[0]
    if op != FOOTER or length != 20:
        return None
    start, _, crc = struct.unpack_from("<QQI", tail, 9)
    return pos, start, crc


def _walk(found: Scan, data: Source, start: int, end: int, summary: bool) -> int:
    """Read the records in ``data[start:end]``, resynchronising after damage; return the stop."""
    pos = start
    while pos < end:
        if pos + 9 > end:
            found.torn = True
            return pos
        head = data.read(pos, 9)
        op, length = head[0], struct.unpack_from("<Q", head, 1)[0]
        if op == FOOTER and pos + FOOTER_SIZE + len(MAGIC) == data.size:
            return pos
        stop = pos + 9 + length
        fits = op in KNOWN and op != FOOTER and stop <= end and length <= MAX_RECORD_BYTES
        if fits:
            try:
                content = data.read(pos + 9, length)
                _record(found, data, pos, op, _Cursor(content, 0, length), summary)
                pos = stop
                continue
            except _Bad as exc:
                what = f"byte {pos}: a {_NAMES[op]} record does not parse: {exc}"
        else:
            what = (f"byte {pos}: no record starts here (opcode {op:#04x})" if op not in KNOWN
                    else f"byte {pos}: a {_NAMES[op]} record claims {length} bytes, more than "
                         "the file holds" if stop > end
                    else f"byte {pos}: a {_NAMES[op]} record claims {length} bytes, more than "
                         f"any record may ({MAX_RECORD_BYTES})")
        resume = _resync(found, data, pos + 1, end)
        if fits and _plausible(data, stop, end):
            # Its length looks intact: what follows it is read too, up to the next chunk.
            resume = stop if resume is None else min(resume, stop)
        # Only a record that looks like a chunk from its first bytes counts as one lost.
        chunk = data.match(_CHUNK_SIGNATURE, pos)
        if resume is None:
            if not fits and op in KNOWN and (stop > end or op == FOOTER) and end == data.size:
                found.torn = True  # the file ends inside this record
                return pos
            found.damage.append(what + "; nothing readable after it")
            found.chunks_dropped += chunk
            return end
        found.damage.append(what + f"; resumed at byte {resume}")
        found.chunks_dropped += chunk
        found._dropped_chunk = found._dropped_chunk or chunk
        pos = resume
    return pos


def _plausible(data: Source, pos: int, end: int) -> bool:
    """Whether a record could start at ``pos``: a known opcode whose length fits."""
    if pos + 9 > end:
        return pos == end
    head = data.read(pos, 9)
    return head[0] in KNOWN and pos + 9 + struct.unpack_from("<Q", head, 1)[0] <= end


def _resync(found: Scan, data: Source, pos: int, end: int) -> int | None:
    """The next place at or after ``pos`` where a record may start, or None."""
    candidates = [t for t in found._targets if pos <= t < end]
    match = data.search(_CHUNK_SIGNATURE, pos, end, CHUNK_LEAD)
    while match is not None and not _plausible(data, match, end):
        match = data.search(_CHUNK_SIGNATURE, match + 1, end, CHUNK_LEAD)
    if match is not None:
        candidates.append(match)
    return min(candidates) if candidates else None


def scan(data: Source | bytes, keep_data: bool = True) -> Scan:
    """Read every record of an MCAP file that survives; count what does not.

    Args:
        data: The file, read where it lies (or its bytes).
        keep_data: Whether to keep the messages' bytes; without them each message's ``data``
            is a digest (CRC-32 and length), enough to count and to tell twins apart.
    """
    if not isinstance(data, Source):
        data = Source(data)
    found = Scan(keep_data=keep_data)
    if data.read(0, len(MAGIC)) != MAGIC:
        found.damage.append("byte 0: the file's magic is damaged")
    footer = _footer(data)
    data_end = data.size
    summary_ok = False
    if footer is None:
        found.torn = True
    else:
        footer_pos, summary_start, crc = footer
        data_end = footer_pos
        if len(MAGIC) < summary_start < footer_pos:
            if crc and data.crc(summary_start, footer_pos + 9 + 16) != crc:
                found.damage.append(f"byte {summary_start}: the summary's CRC does not match")
            else:
                summary_ok = True
                data_end = summary_start
                probe = Scan()
                _walk(probe, data, summary_start, footer_pos, summary=True)
                found.schemas, found.channels = probe.schemas, probe.channels
                found.message_count, found._targets = probe.message_count, probe._targets
    # Definitions in the chunks come first; the summary's, then the writer's copies outside the
    # chunks, fill in for lost ones.
    backup: tuple[dict[int, Any], dict[int, Any]] = (found.schemas, found.channels)
    found.schemas, found.channels = {}, {}
    _walk(found, data, len(MAGIC), data_end, summary=False)
    walked: tuple[dict[int, Any], dict[int, Any]] = (found.schemas, found.channels)
    spares: list[tuple[dict[int, Any], dict[int, Any]]] = [backup, found.copies]
    for spare in spares:
        for mine, theirs in zip(walked, spare, strict=True):
            for key, value in theirs.items():
                mine.setdefault(key, value)
    found.orphans = sum(1 for m in found.messages if m.channel_id not in found.channels)
    if found.message_count is not None and (found.chunks_dropped or found.damage):
        found.messages_dropped = max(0, found.message_count - len(found.messages))
    elif found.chunks_dropped and not found.messages_dropped:
        found.messages_dropped = None
    found.complete = footer is not None and summary_ok and not found.damage and not found.torn
    return found
