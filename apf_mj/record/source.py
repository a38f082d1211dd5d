"""A recording read where it lies: bytes at an offset, CRCs and searches over ranges.

:class:`Source` never holds the file: each read takes the bytes asked for, and a CRC or a
search over a range goes through it a window at a time. A 3 GB file of 200 KB of MCAP and then
zeros is read in a few megabytes of memory (it took 3 GB), and the most any read takes is one
record (a chunk, at most :data:`~apf_mj.record.scan.MAX_RECORD_BYTES`).
"""

from __future__ import annotations

import io
import re
import zlib
from typing import BinaryIO

WINDOW = 8 << 20
"""Bytes read at a time by a CRC or a search over a range [bytes]."""
OVERLAP = 64
"""Bytes each search window shares with the one before, more than a pattern spans [bytes]."""


class Source:
    """A file, or bytes, read by offset.

    Attributes:
        size: Its length [bytes].
    """

    def __init__(self, file: BinaryIO | bytes) -> None:
        """Read ``file`` (open for binary reading, seekable) or bytes in memory."""
        self._file: BinaryIO = io.BytesIO(file) if isinstance(file, bytes | bytearray) else file
        self.size = self._file.seek(0, io.SEEK_END)

    def read(self, pos: int, count: int) -> bytes:
        """The bytes ``[pos, pos + count)``, fewer where the file starts or ends."""
        if pos < 0:
            pos, count = 0, count + pos
        if pos >= self.size or count <= 0:
            return b""
        self._file.seek(pos)
        return self._file.read(min(count, self.size - pos))

    def crc(self, start: int, end: int) -> int:
        """The CRC-32 of the bytes ``[start, end)``."""
        value = 0
        for pos in range(start, end, WINDOW):
            value = zlib.crc32(self.read(pos, min(WINDOW, end - pos)), value)
        return value

    def match(self, pattern: re.Pattern[bytes], pos: int) -> bool:
        """Whether ``pattern`` (spanning at most :data:`OVERLAP` bytes) matches at ``pos``."""
        return pattern.match(self.read(pos, OVERLAP)) is not None

    def search(self, pattern: re.Pattern[bytes], start: int, end: int, lead: bytes = b""
               ) -> int | None:
        """Where ``pattern`` (at most :data:`OVERLAP` bytes) first matches in ``[start, end)``.

        Args:
            pattern: What to look for.
            start: Where to start [bytes].
            end: Where to stop [bytes].
            lead: The bytes every match starts with, if known: a window without them (a run of
                zeros, say) is passed over at the speed of a byte search.
        """
        pos = start
        while pos < end:
            window = self.read(pos, min(WINDOW, end - pos))
            first = window.find(lead) if lead else 0
            found = None if first < 0 else pattern.search(window, first)
            if found is not None:
                return pos + found.start()
            if pos + len(window) >= end:
                return None
            pos += len(window) - OVERLAP
        return None
