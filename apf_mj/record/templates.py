"""Messages of a fixed shape, encoded by foxglove-sdk once and then rewritten number by number.

A run's per-update messages (the frames, the pose, the force arrows) have the same fields every
update; only their numbers and their time change. Building each through the SDK's message
classes costs about a microsecond per object, and an update's messages are some thirty objects.
A :class:`MessageTemplate` has the SDK build and encode its message with marker numbers, finds
the eight bytes of each (a protobuf ``double`` is written as it is), and from then on writes an
update's numbers into a copy of those bytes with one ``struct.pack``.

What comes out is the SDK's encoding of the same message but for one thing: a number that is
zero is written (as +0.0), where protobuf's encoders leave such a field out. Every protobuf
reader (Foxglove, ``mcap-protobuf-support``) decodes the two alike; a written zero costs nine
bytes.

A timestamp's seconds and nanoseconds are varints, whose widths vary (and a zero is left out):
each pair of widths gets a layout of its own, made when first met. A run meets a handful.

A number may also sit in a packed array (``LaserScan.ranges``), where the SDK writes zeros too
(but keeps a -0.0, which a template writes as +0.0).

Whoever writes these messages sees only an :class:`Encoder`: a message's numbers and time in,
its bytes out. :class:`MessageTemplate` is one; :class:`SdkEncoder`, the SDK's own encoding of
every message (a template's fallback for a layout it cannot make), is the other.
"""

from __future__ import annotations

import functools
import operator
import struct
import warnings
from collections.abc import Callable, Sequence
from typing import Any, Protocol

import numpy as np
from foxglove.messages import Timestamp


class Encodable(Protocol):
    """A foxglove-sdk message."""

    def encode(self) -> bytes:
        """The message's protobuf encoding."""
        ...


Build = Callable[[Sequence[float], Timestamp], Encodable]
"""Makes the message from its numbers (each into one ``double`` field, as it is) and its time."""


class Encoder(Protocol):
    """Encodes the messages of one fixed shape from their numbers and their time."""

    def encode(self, values: list[float], timestamp: Timestamp) -> bytes:
        """The message of ``values`` (its numbers, as plain floats) at ``timestamp``, encoded."""
        ...


EncoderType = Callable[[Build, int], Encoder]
"""Makes the encoder of a build's messages of a count of numbers: :class:`MessageTemplate`,
:class:`SdkEncoder`."""


class SdkEncoder:
    """The SDK's own encoding: each message built from its objects, then encoded."""

    def __init__(self, build: Build, count: int) -> None:
        """An encoder of the messages ``build`` makes from ``count`` numbers and a time."""
        self.build = build
        self.count = count

    def encode(self, values: list[float], timestamp: Timestamp) -> bytes:
        """``build(values, timestamp).encode()``."""
        if len(values) != self.count:
            raise ValueError(f"an encoder of {self.count} numbers was given {len(values)}")
        return self.build(values, timestamp).encode()


_MARKER_BITS = 0x7FE5_A3C0_5A00_0000
"""Bits of the first marker, a large normal double unlike any number a run writes; the k-th
marker adds k."""


def _marker(k: int) -> float:
    return struct.unpack("<d", struct.pack("<Q", _MARKER_BITS + k))[0]


@functools.lru_cache(maxsize=4096)
def varint(n: int) -> bytes:
    """``n`` (>= 0) as a protobuf varint: seven bits a byte, the lowest first."""
    out = bytearray()
    while n > 0x7F:
        out.append(0x80 | (n & 0x7F))
        n >>= 7
    out.append(n)
    return bytes(out)


def _pair(width: int) -> tuple[int, int]:
    """Two counts below 1e9 whose varints are ``width`` (<= 5) bytes long, every byte different.

    Two nanosecond counts or two second counts of a timestamp, to tell its bytes by.
    """
    if width == 0:
        return 0, 0  # a zero is left out of the encoding: there are no bytes to find
    low = sum(0x55 << (7 * i) for i in range(width - 1)), sum(0x2A << (7 * i)
                                                               for i in range(width - 1))
    top = 1 << (7 * (width - 1))
    return low[0] + top, low[1] + 2 * top


def _picker(indices: Sequence[int]) -> Callable[[Sequence[Any]], tuple[Any, ...]]:
    """A function giving the items of a sequence at ``indices``, as a tuple."""
    if len(indices) == 1:
        index = indices[0]
        return lambda values: (values[index],)
    return operator.itemgetter(*indices)


class _Layout:
    """The template for one layout: constant bytes between the holes the numbers go into."""

    def __init__(self, build: Build, count: int, sec_width: int, nsec_width: int) -> None:
        markers = [_marker(k) for k in range(count)]
        (sec_a, sec_b), (nsec_a, nsec_b) = _pair(sec_width), _pair(nsec_width)
        base = build(markers, Timestamp(sec_a, nsec_a)).encode()
        holes: list[tuple[int, int, int]] = []  # (offset, width, source index)
        for k, marker in enumerate(markers):
            pattern = struct.pack("<d", marker)
            at = base.find(pattern)
            if at < 0:
                raise ValueError(f"the message's number {k} is not written as a double")
            while at >= 0:  # a number may be written in several fields
                holes.append((at, 8, k))
                at = base.find(pattern, at + 8)
        for width, other, source in ((sec_width, Timestamp(sec_b, nsec_a), count),
                                     (nsec_width, Timestamp(sec_a, nsec_b), count + 1)):
            if width == 0:
                continue
            changed = build(markers, other).encode()
            if len(changed) != len(base):
                raise ValueError("a timestamp's bytes moved the message's layout")
            diff = np.flatnonzero(np.frombuffer(base, np.uint8)
                                  != np.frombuffer(changed, np.uint8)).tolist()
            mine = varint(sec_a if source == count else nsec_a)
            starts = diff[::width]
            if not diff or len(diff) % width or any(
                    base[at:at + width] != mine or diff[i * width:(i + 1) * width]
                    != list(range(at, at + width)) for i, at in enumerate(starts)):
                raise ValueError("a timestamp's bytes could not be found")
            holes.extend((at, width, source) for at in starts)
        holes.sort()
        formats, segments, at = ["<"], [], 0
        for offset, width, source in holes:
            if offset < at:
                raise ValueError("the message's numbers overlap")
            formats.append(f"{offset - at}s" + ("d" if source < count else f"{width}s"))
            segments.append(base[at:offset])
            at = offset + width
        formats.append(f"{len(base) - at}s")
        segments.append(base[at:])
        self._struct = struct.Struct("".join(formats))
        self._args: list[object] = [None] * (2 * len(holes) + 1)
        self._args[0::2] = segments
        self._pick = _picker([source for _, _, source in holes])
        # Once, against the SDK: other numbers at another time of the same widths.
        numbers = [1.0 + k / 7.0 for k in range(count)]
        if self.pack(numbers, varint(sec_b), varint(nsec_b)) != build(
                numbers, Timestamp(sec_b, nsec_b)).encode():
            raise ValueError("the template does not write what the SDK writes")

    def pack(self, values: list[float], sec: bytes, nsec: bytes) -> bytes:
        args = self._args.copy()
        args[1::2] = self._pick([*values, sec, nsec])
        return self._struct.pack(*args)


class MessageTemplate:
    """One message of a fixed shape, encoded from its numbers and time without the SDK's objects.

    Example: ``MessageTemplate(lambda v, ts: PoseInFrame(timestamp=ts, ...), 7)`` encodes a pose
    from its seven numbers; ``template.encode(values, ts)`` decodes as
    ``build(values, ts).encode()`` does, for any numbers and time (but a -0.0 in a packed
    array, which it writes +0.0), and is the same bytes when none of the numbers is zero.
    Each layout is checked against the SDK once, when first met.
    """

    def __init__(self, build: Build, count: int) -> None:
        """A template for the messages ``build`` makes from ``count`` (>= 1) numbers and a time.

        Raises:
            ValueError: ``build`` does not write each number as a ``double`` of its own.
        """
        if count < 1:
            raise ValueError(f"a template needs numbers, not {count}")
        self.build = build
        self.count = count
        self._sdk = SdkEncoder(build, count)
        # One layout made now, so that a build a template cannot take fails here, not later.
        self._layouts: dict[tuple[int, int], _Layout | None] = {
            (1, 1): _Layout(build, count, 1, 1)}

    def encode(self, values: list[float], timestamp: Timestamp) -> bytes:
        """The encoding of ``build(values, timestamp)``: the SDK's, but for zeros written out.

        Args:
            values: The ``count`` numbers, as plain floats.
            timestamp: The message's time.
        """
        if len(values) != self.count:
            raise ValueError(f"a template of {self.count} numbers was given {len(values)}")
        if 0.0 in values:  # -0.0 too: written as +0.0, as the SDK's reader finds it
            values = [v + 0.0 for v in values]
        s, n = timestamp.sec, timestamp.nsec
        sec, nsec = varint(s), varint(n)
        key = (len(sec) if s else 0, len(nsec) if n else 0)
        if key not in self._layouts:
            try:
                self._layouts[key] = _Layout(self.build, self.count, *key)
            except ValueError as exc:  # the markers could not find it: the SDK's, every time
                warnings.warn(f"apf_mj: a message template falls back to foxglove-sdk's own "
                              f"encoding for timestamps of {key} bytes ({exc})", RuntimeWarning,
                              stacklevel=2)
                self._layouts[key] = None
        layout = self._layouts[key]
        if layout is None:
            return self._sdk.encode(values, timestamp)
        return layout.pack(values, sec, nsec)
