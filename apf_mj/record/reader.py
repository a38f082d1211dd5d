"""Reading recordings back: summaries for ``apf-mj info``, salvage of torn files, recovery.

A file that was finished properly is read through its summary and index. A torn one (the
process was killed, the disk filled) has no footer: it is read front to back and every complete,
CRC-valid chunk is kept, so at most the chunk being written is lost.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Message, Metadata, Schema
from mcap.stream_reader import CRCValidationError, StreamReader, breakup_chunk
from mcap.writer import CompressionType, Writer

from apf_mj.errors import InputError

_MAGIC = b"\x89MCAP0\r\n"
_TORN = (McapError, CRCValidationError, ValueError, EOFError, OSError)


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
        complete: Whether the file was finished properly (footer, summary).
        chunks: Complete chunks read.
        reason: Why reading stopped early, for a torn file.
        schemas: Schema records by id.
        channels: Channel records by id.
        messages: Messages in file order.
        metadata: Metadata records by name.
    """

    complete: bool = False
    chunks: int = 0
    reason: str = ""
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    messages: list[Message] = field(default_factory=list)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)


@dataclass
class Info:
    """What ``apf-mj info`` reports of a recording.

    Attributes:
        path: The file.
        complete: Whether it was finished properly; False for a salvaged torn file.
        salvaged_chunks: For a torn file, the complete chunks recovered.
        reason: For a torn file, where reading stopped.
        start: Log time of the first message [s].
        end: Log time of the last message [s].
        topics: Every topic with its message count.
        scenario: The ``scenario`` metadata, if any.
        outcome: The ``outcome`` metadata, values decoded from JSON, if any.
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
        }


def _check_file(path: Path) -> None:
    if not path.exists():
        raise InputError(f"recording {path}: no such file")
    if not path.is_file():
        raise InputError(f"recording {path}: not a file")
    with path.open("rb") as f:
        if f.read(len(_MAGIC)) != _MAGIC:
            raise InputError(f"recording {path}: not an MCAP file")


def salvage(path: Path | str) -> Salvage:
    """Read every complete chunk of a recording, torn or not.

    Raises:
        InputError: The file is missing or not MCAP at all.
    """
    path = Path(path)
    _check_file(path)
    found = Salvage()
    with path.open("rb") as f:
        reader = StreamReader(f, emit_chunks=True, validate_crcs=True)
        try:
            for record in reader.records:
                if isinstance(record, Chunk):
                    for inner in breakup_chunk(record, validate_crc=True):
                        _keep(found, inner)
                    found.chunks += 1
                else:
                    _keep(found, record)
            found.complete = True
        except _TORN as exc:
            found.reason = f"the file ends in a broken or cut record ({type(exc).__name__})"
    return found


def _keep(found: Salvage, record: object) -> None:
    if isinstance(record, Message):
        found.messages.append(record)
    elif isinstance(record, Schema):
        found.schemas[record.id] = record
    elif isinstance(record, Channel):
        found.channels[record.id] = record
    elif isinstance(record, Metadata):
        found.metadata[record.name] = dict(record.metadata)


def _decode_outcome(metadata: dict[str, str]) -> dict[str, object]:
    decoded: dict[str, object] = {}
    for key, text in metadata.items():
        try:
            decoded[key] = json.loads(text)
        except json.JSONDecodeError:
            decoded[key] = text
    return decoded


def read_info(path: Path | str) -> Info:
    """Summarise a recording; a torn one is salvaged and says so.

    Raises:
        InputError: The file is missing or not MCAP at all.
    """
    path = Path(path)
    _check_file(path)
    summary = None
    try:
        with path.open("rb") as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    except _TORN:
        summary = None
    if summary is not None and summary.statistics is not None:
        stats = summary.statistics
        topics = [
            TopicStats(c.topic, summary.schemas[c.schema_id].name if c.schema_id else "",
                       c.message_encoding, stats.channel_message_counts.get(c.id, 0))
            for c in summary.channels.values()
        ]
        return Info(path, True, 0, "", stats.message_start_time / 1e9,
                    stats.message_end_time / 1e9, sorted(topics, key=lambda t: t.topic),
                    metadata.get("scenario", {}), _decode_outcome(metadata.get("outcome", {})))
    found = salvage(path)
    counts: dict[int, int] = {}
    for message in found.messages:
        counts[message.channel_id] = counts.get(message.channel_id, 0) + 1
    topics = [
        TopicStats(c.topic, found.schemas[c.schema_id].name if c.schema_id in found.schemas
                   else "", c.message_encoding, counts.get(c.id, 0))
        for c in found.channels.values()
    ]
    times = [m.log_time for m in found.messages] or [0]
    return Info(path, False, found.chunks, found.reason or "no summary", min(times) / 1e9,
                max(times) / 1e9, sorted(topics, key=lambda t: t.topic),
                found.metadata.get("scenario", {}),
                _decode_outcome(found.metadata.get("outcome", {})))


def recover(source: Path | str, target: Path | str) -> Salvage:
    """Rewrite what can be salvaged from ``source`` as a valid, indexed MCAP file.

    Raises:
        InputError: ``source`` is missing or not MCAP, or ``target`` cannot be written.
    """
    source, target = Path(source), Path(target)
    found = salvage(source)
    if not target.parent.is_dir():
        raise InputError(f"recover {target}: folder {target.parent} does not exist")
    if target.resolve() == source.resolve():
        raise InputError(f"recover {target}: must differ from the input file")
    partial = target.with_name(target.name + ".partial")
    try:
        with partial.open("wb") as out:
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
                if m.channel_id in channel_ids:
                    writer.add_message(channel_ids[m.channel_id], m.log_time, m.data,
                                       m.publish_time, m.sequence)
            for name, values in found.metadata.items():
                writer.add_metadata(name, values)
            writer.add_metadata("recovery", {
                "source": str(source),
                "source_complete": json.dumps(found.complete),
                "chunks": str(found.chunks),
                "messages": str(len(found.messages)),
            })
            writer.finish()
        partial.replace(target)
    except OSError as exc:
        partial.unlink(missing_ok=True)
        raise InputError(f"recover {target}: cannot be written ({exc.strerror})") from None
    return found
