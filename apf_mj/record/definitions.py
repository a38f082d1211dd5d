"""Copies of a recording's schemas and channels, kept outside its chunks.

The SDK writes a channel's Schema and Channel records once, in the chunk of the channel's first
message. In a torn file (no summary, which repeats them) whose chunk that was is damaged, every
later message of those channels had no channel: ``recover`` kept 3 of 3,466 messages of intact
chunks. So the writer copies each definition, read back from the file once its chunk is closed
(:class:`DefinitionCopier`), into a metadata record :data:`NAME` of its own, and the scan takes
the definitions from there (:func:`from_metadata`) when their chunk is lost.
"""

from __future__ import annotations

import base64
import json
import struct
from pathlib import Path

from mcap.records import Channel, Schema

NAME = "apf_mj.definitions"
"""The metadata records that hold the copies; several, each with the definitions new then."""


def to_metadata(schemas: list[Schema], channels: list[Channel]) -> dict[str, str]:
    """Definitions as metadata values: ``schema/ID`` and ``channel/ID``, each JSON."""
    values = {f"schema/{s.id}": json.dumps({
        "name": s.name, "encoding": s.encoding, "data": base64.b64encode(s.data).decode()})
        for s in schemas}
    values.update({f"channel/{c.id}": json.dumps({
        "schema_id": c.schema_id, "topic": c.topic, "message_encoding": c.message_encoding,
        "metadata": dict(c.metadata)}) for c in channels})
    return values


def from_metadata(values: dict[str, str]) -> tuple[list[Schema], list[Channel]]:
    """The definitions in a :data:`NAME` record; a value that does not parse is left out."""
    schemas, channels = [], []
    for key, text in values.items():
        kind, _, number = key.partition("/")
        try:
            item = json.loads(text)
            if kind == "schema":
                schemas.append(Schema(id=int(number), name=str(item["name"]),
                                      encoding=str(item["encoding"]),
                                      data=base64.b64decode(item["data"], validate=True)))
            elif kind == "channel":
                channels.append(Channel(
                    id=int(number), schema_id=int(item["schema_id"]), topic=str(item["topic"]),
                    message_encoding=str(item["message_encoding"]),
                    metadata={str(k): str(v) for k, v in dict(item["metadata"]).items()}))
        except (ValueError, KeyError, TypeError, RecursionError):
            continue
    return schemas, channels


class DefinitionCopier:
    """Reads back an MCAP file as it grows, for the definitions it gained.

    Only a chunk whose message indexes name a channel not seen yet is decompressed; the rest
    of the file is passed over by its records' lengths.
    """

    def __init__(self, path: Path) -> None:
        """Follow the file at ``path``, from its start."""
        from apf_mj.record.scan import MAGIC

        self.path = path
        self._pos = len(MAGIC)
        self._schemas: set[int] = set()
        self._channels: set[int] = set()

    def new(self) -> dict[str, str]:
        """The definitions written since the last call, as metadata values (empty if none).

        Call it right after the writer closed a chunk: the file then ends in whole records.
        """
        from apf_mj.record.scan import CHUNK, MESSAGE_INDEX
        from apf_mj.record.source import Source

        schemas: list[Schema] = []
        channels: list[Channel] = []
        with self.path.open("rb") as file:
            source = Source(file)
            chunk: tuple[int, int] | None = None
            named: set[int] = set()
            pos = self._pos
            while pos + 9 <= source.size:
                head = source.read(pos, 9)
                op, length = head[0], struct.unpack_from("<Q", head, 1)[0]
                if pos + 9 + length > source.size:
                    break
                if op == MESSAGE_INDEX:
                    named.add(struct.unpack("<H", source.read(pos + 9, 2))[0])
                else:
                    self._settle(source, chunk, named, schemas, channels)
                    chunk, named = ((pos, length) if op == CHUNK else None), set()
                pos += 9 + length
            self._settle(source, chunk, named, schemas, channels)
            self._pos = pos
        return to_metadata(schemas, channels) if schemas or channels else {}

    def _settle(self, source, chunk: tuple[int, int] | None, named: set[int],
                schemas: list[Schema], channels: list[Channel]) -> None:
        """Take the new definitions of ``chunk`` if its indexes name a channel not seen."""
        if chunk is None or named <= self._channels:
            return
        from apf_mj.record.scan import chunk_records

        pos, length = chunk
        for record in chunk_records(source.read(pos + 9, length)) or []:
            if isinstance(record, Schema) and record.id not in self._schemas:
                self._schemas.add(record.id)
                schemas.append(record)
            elif isinstance(record, Channel) and record.id not in self._channels:
                self._channels.add(record.id)
                channels.append(record)
