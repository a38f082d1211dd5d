"""Reading recordings back: summaries for ``apf-mj info``, salvage of damaged files, recovery.

Every file is read record by record (:mod:`apf_mj.record.scan`) and every chunk's CRC is
checked, finished file or not, so a summary never calls a damaged file complete. A torn file (the
process was killed, the disk filled) has no footer: every complete chunk is kept, so at most the
chunk being written is lost. A damaged one (a flipped byte, a bad disk block) loses the chunk the
damage is in, and reading resumes at the next chunk.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from mcap.records import Channel, Message, Schema
from mcap.writer import CompressionType, Writer

from apf_mj.errors import InputError, counted
from apf_mj.outputs import OutputFile, WriteFailed, write_reason
from apf_mj.record.scan import MAGIC, Scan, scan
from apf_mj.record.source import Source


@dataclass
class TopicStats:
    """One topic of a recording.

    Attributes:
        topic: Topic name.
        schema: Schema name.
        encoding: Message encoding (``protobuf``, ``json``).
        count: Number of messages.
    """

    topic: str
    schema: str
    encoding: str
    count: int


@dataclass
class Salvage:
    """Everything that could be read from a recording.

    Attributes:
        complete: Whether the file was finished properly (footer, summary) and is undamaged.
        chunks: Complete, CRC-valid chunks read.
        reason: Why the file is not complete: torn, damaged, or both; empty if complete.
        damage: One line per damaged place, with its byte offset.
        chunks_dropped: Chunks lost to damage.
        messages_dropped: Messages lost with them (and messages whose channel was lost); None
            when no index tells how many.
        orphans: Messages of intact chunks dropped because their channel is defined nowhere
            that survived (counted in ``messages_dropped``).
        schemas: Schema records by id.
        channels: Channel records by id.
        messages: Messages in file order whose channel is known.
        metadata: Metadata records by name.
    """

    complete: bool = False
    chunks: int = 0
    reason: str = ""
    damage: list[str] = field(default_factory=list)
    chunks_dropped: int = 0
    messages_dropped: int | None = 0
    orphans: int = 0
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    messages: list[Message] = field(default_factory=list)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)

    @property
    def damaged(self) -> bool:
        """Whether damage (not only a cut-off end) was found."""
        return bool(self.damage)


@dataclass
class Info:
    """What ``apf-mj info`` reports of a recording.

    Attributes:
        path: The file.
        complete: Whether it was finished properly; False for a salvaged torn file.
        salvaged_chunks: For a torn or damaged file, the complete chunks recovered.
        reason: For a torn or damaged file, what is wrong with it.
        start: Log time of the first message [s].
        end: Log time of the last message [s].
        topics: Every topic with its message count.
        scenario: The ``scenario`` metadata, if any.
        outcome: The ``outcome`` metadata, values decoded from JSON, if any.
        damage: One line per damaged place, with its byte offset.
        chunks_dropped: Chunks lost to damage.
        messages_dropped: Messages lost to damage; None if unknown.
        orphans: Of those, messages of intact chunks whose channel was defined only in a lost
            chunk.
    """

    path: Path
    complete: bool
    salvaged_chunks: int
    reason: str
    start: float
    end: float
    topics: list[TopicStats]
    scenario: dict[str, str]
    outcome: dict[str, object]
    damage: list[str] = field(default_factory=list)
    chunks_dropped: int = 0
    messages_dropped: int | None = 0
    orphans: int = 0

    @property
    def duration(self) -> float:
        """Time between the first and last message [s]."""
        return self.end - self.start

    def to_dict(self) -> dict[str, object]:
        """JSON-ready form."""
        return {
            "path": str(self.path),
            "complete": self.complete,
            "salvaged_chunks": self.salvaged_chunks if not self.complete else None,
            "reason": self.reason or None,
            "start": self.start,
            "end": self.end,
            "duration": self.duration,
            "topics": [
                {"topic": t.topic, "schema": t.schema, "encoding": t.encoding, "count": t.count,
                 "rate": (t.count - 1) / self.duration
                 if self.duration > 0 and t.count > 1 else None}
                for t in self.topics
            ],
            "scenario": self.scenario,
            "outcome": self.outcome or None,
            "damaged": bool(self.damage),
            "damage": self.damage,
            "chunks_dropped": self.chunks_dropped,
            "messages_dropped": self.messages_dropped,
            "messages_without_channel": self.orphans,
        }


@contextmanager
def _opened(path: Path) -> Iterator[Source]:
    """A recording, read where it lies (never whole: a file may be gigabytes).

    Raises:
        InputError: The file is missing, not a file, unreadable, or not MCAP at all.
    """
    if not path.exists():
        raise InputError(f"recording {path}: no such file")
    if not path.is_file():
        raise InputError(f"recording {path}: not a file")
    try:
        file = path.open("rb")
    except OSError as exc:
        raise InputError(f"recording {path}: cannot be read ({exc.strerror})") from None
    with file:
        try:
            source = Source(file)
            # A damaged opening magic is forgiven when the closing one is there.
            if source.read(0, len(MAGIC)) != MAGIC and \
                    source.read(source.size - len(MAGIC), len(MAGIC)) != MAGIC:
                raise InputError(f"recording {path}: not an MCAP file")
            yield source
        except OSError as exc:
            raise InputError(f"recording {path}: cannot be read ({exc.strerror})") from None


def _reason(found: Scan) -> str:
    parts = []
    if found.torn:
        parts.append("the file ends in a cut record or before its summary (torn)")
    if found.damage:
        lost = ("" if found.messages_dropped is None
                else f" and {found.messages_dropped} messages")
        parts.append(f"damaged in {len(found.damage)} place(s), {found.chunks_dropped} chunks"
                     f"{lost} dropped; first: {found.damage[0]}")
    if found.orphans:
        parts.append(orphans_dropped(found.orphans))
    if not parts and not found.complete:
        parts.append("no summary")
    return "; ".join(parts)


def orphans_dropped(count: int) -> str:
    """What is said of ``count`` messages dropped for want of their channel's definition."""
    return (f"{counted(count, 'message')} of intact chunks dropped: their channels were "
            "defined only in a lost chunk")


def salvage(path: Path | str, keep_data: bool = True) -> Salvage:
    """Read every complete, CRC-valid chunk of a recording, torn, damaged or not.

    Args:
        path: The recording.
        keep_data: Whether to keep the messages' bytes (without: a digest of each, see
            :func:`~apf_mj.record.scan.scan`).

    Raises:
        InputError: The file is missing or not MCAP at all.
    """
    path = Path(path)
    with _opened(path) as source:
        found = scan(source, keep_data)
    dropped = found.messages_dropped
    if found.orphans:
        dropped = None if dropped is None else dropped + found.orphans
    return Salvage(
        complete=found.complete, chunks=found.chunks, reason=_reason(found),
        damage=found.damage, chunks_dropped=found.chunks_dropped, messages_dropped=dropped,
        orphans=found.orphans,
        schemas=found.schemas, channels=found.channels,
        messages=_once(m for m in found.messages if m.channel_id in found.channels),
        metadata=found.metadata)


def _once(messages: Iterable[Message]) -> list[Message]:
    """``messages`` in order, each kept once.

    A chunk seen twice (duplicated in the file, or two copies of a file joined) holds the same
    messages twice: the same channel, sequence, times and bytes.
    """
    seen: set[tuple[int, int, int, int, bytes]] = set()
    kept = []
    for m in messages:
        key = (m.channel_id, m.sequence, m.log_time, m.publish_time, bytes(m.data))
        if key not in seen:
            seen.add(key)
            kept.append(m)
    return kept


def _finite(text: str) -> float | None:
    """A JSON number as a float; None for one that is not finite (1e999), as ``run --json``."""
    value = float(text)
    return value if math.isfinite(value) else None


def _decode_outcome(metadata: dict[str, str]) -> dict[str, object]:
    decoded: dict[str, object] = {}
    for key, text in metadata.items():
        try:  # NaN and Infinity, which are not JSON, read as null too
            decoded[key] = json.loads(text, parse_float=_finite, parse_constant=lambda _: None)
        except (ValueError, RecursionError):  # not JSON, 5000 digits, nested too deeply
            decoded[key] = text
    return decoded


def read_info(path: Path | str) -> Info:
    """Summarise a recording, every chunk read and CRC-checked; a torn or damaged one says so.

    Raises:
        InputError: The file is missing or not MCAP at all.
    """
    path = Path(path)
    found = salvage(path, keep_data=False)  # counts and times: the bytes need not be held
    counts: dict[int, int] = {}
    for message in found.messages:
        counts[message.channel_id] = counts.get(message.channel_id, 0) + 1
    topics = [
        TopicStats(c.topic, found.schemas[c.schema_id].name if c.schema_id in found.schemas
                   else "", c.message_encoding, counts.get(c.id, 0))
        for c in found.channels.values()
    ]
    times = [m.log_time for m in found.messages] or [0]
    return Info(path, found.complete, found.chunks, found.reason, min(times) / 1e9,
                max(times) / 1e9, sorted(topics, key=lambda t: t.topic),
                found.metadata.get("scenario", {}),
                _decode_outcome(found.metadata.get("outcome", {})),
                found.damage, found.chunks_dropped, found.messages_dropped, found.orphans)


def recover(source: Path | str, target: Path | str, overwrite: bool = False) -> Salvage:
    """Rewrite what can be salvaged from ``source`` as a valid, indexed MCAP file.

    ``target`` is written as ``<target>.partial`` and moved into place when finished; it is
    never ``source``, and an existing one is replaced only with ``overwrite`` (and only if it
    is a regular file).

    Raises:
        InputError: ``source`` is missing or not MCAP, is torn or damaged with no message
            left to salvage, or ``target`` must not or cannot be written.
    """
    source, target = Path(source), Path(target)
    output = OutputFile(target, overwrite, (source,), "recovered file")
    try:
        found = salvage(source)
        if not (found.complete or found.messages or found.metadata):
            raise InputError(f"recording {source}: nothing to salvage: {found.reason}; no "
                             "complete chunk holds a message, so nothing was written")
        with open(output.fd, "wb", closefd=False) as out:
            writer = Writer(out, compression=CompressionType.ZSTD)
            writer.start(profile="apf_mj", library="apf_mj recover")
            schema_ids = {old: writer.register_schema(s.name, s.encoding, s.data)
                          for old, s in found.schemas.items()}
            channel_ids = {
                old: writer.register_channel(c.topic, c.message_encoding,
                                             schema_ids.get(c.schema_id, 0), dict(c.metadata))
                for old, c in found.channels.items()
            }
            for m in found.messages:
                writer.add_message(channel_ids[m.channel_id], m.log_time, m.data,
                                   m.publish_time, m.sequence)
            for name, values in found.metadata.items():
                writer.add_metadata(name, values)
            writer.add_metadata("recovery", {
                "source": str(source),
                "source_complete": json.dumps(found.complete),
                "chunks": str(found.chunks),
                "messages": str(len(found.messages)),
                "chunks_dropped": str(found.chunks_dropped),
                "messages_dropped": json.dumps(found.messages_dropped),
            })
            writer.finish()
        os.fsync(output.fd)
    except OSError as exc:
        reason = write_reason(exc, output.partial)
        output.discard()
        raise WriteFailed(f"recovered file {target}: cannot be written ({reason}); nothing was "
                          "written") from None
    except BaseException:
        output.discard()
        raise
    output.commit()
    return found
