"""A camera's frames as a video file (MP4, H.264), for watching a run without Foxglove.

Written with PyAV (FFmpeg's libraries, in the ``render`` extra): H.264 (``libx264``) where the
FFmpeg build has it, else MPEG-4 part 2, in the container the file's suffix names (``.mp4``,
``.mkv``, ``.mov``...); VP9 (else VP8) in ``.webm``, which takes no other. Frames come at the
camera rate of simulated time, so the video plays the run at real time.
"""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction
from pathlib import Path
from typing import Any, cast

import numpy as np

from apf_mj.errors import InputError
from apf_mj.model.mjcf import WORLD_SUFFIX
from apf_mj.outputs import OutputError, OutputFile, WriteFailed, write_reason

CODECS = ("libx264", "mpeg4")
"""Encoders tried, in order, for every container but WebM."""

WEBM_CODECS = ("libvpx-vp9", "libvpx")
"""Encoders tried, in order, for WebM, which takes VP9 or VP8 and neither of :data:`CODECS`."""

REALTIME = {"deadline": "realtime", "cpu-used": "8"}
"""libvpx's options for a video as fast to encode as H.264: its default is 20 times slower."""

CONTAINERS = {".mp4": "mp4", ".m4v": "mp4", ".mov": "mov", ".mkv": "matroska",
              ".webm": "webm", ".avi": "avi"}
"""The containers a video file's suffix names: FFmpeg's muxer for each."""


def check_recording_name(path: Path, label: str, instead: str = "") -> None:
    """Refuse an MCAP output named as a video (``run.mp4``) or a world (``run.xml``).

    As a video named ``.mcap`` is refused, and a world not named ``.xml``
    (:func:`~apf_mj.model.mjcf.check_world_target`): ``bench`` would read a recording in a
    folder of worlds as one.

    Raises:
        InputError: ``label path: named as a video (.mp4), but it is an MCAP recording; ...``
            with ``instead`` (what to give for a video) at the end; or ``named as a world``.
    """
    suffix = path.suffix.lower()
    if suffix in CONTAINERS:
        raise InputError(f"{label} {path}: named as a video ({path.suffix}), but it is an MCAP "
                         f"recording; name it FILE.mcap{instead}")
    if suffix == WORLD_SUFFIX:
        raise InputError(f"{label} {path}: named as a world ({path.suffix}), but it is an MCAP "
                         "recording; name it FILE.mcap")


class VideoFile:
    """An open video file that takes RGB frames.

    It is an output like the recording (:class:`~apf_mj.outputs.OutputFile`): written as
    ``<path>.partial``, locked against a second writer, moved into place when it is closed,
    never over one of the run's inputs, a link or anything but a regular file, and over an
    existing file only when ``overwrite`` allows it.

    Attributes:
        path: The file.
        camera: The camera whose frames it takes.
        frames: Frames written so far.
    """

    def __init__(self, path: Path, camera: str, rate: float, width: int, height: int,
                 overwrite: bool = False, inputs: Sequence[Path] = ()) -> None:
        """Open the file now, so that a bad path fails before the run.

        Args:
            path: The video file; its suffix chooses the container (:data:`CONTAINERS`).
            camera: The camera whose frames it takes.
            rate: Frames per second [Hz].
            width: Frame width [px], even.
            height: Frame height [px], even.
            overwrite: Whether an existing file may be replaced.
            inputs: The run's input files, which the video may not be.

        Raises:
            InputError: PyAV is missing, the size is odd, the path is a folder, the suffix
                names no container, or the file must not or cannot be written (an
                :class:`~apf_mj.outputs.OutputError`).
        """
        try:
            import av
        except ImportError:
            raise InputError("video files need PyAV: pip install 'apf-mj[render]'") from None
        if width % 2 or height % 2:
            raise InputError(f"video size must be even, got {width}x{height}")
        self.path = Path(path)
        if self.path.is_dir():
            raise InputError(f"video {self.path}: is a folder; give a file in it, such as "
                             f"{self.path / 'run.mp4'}")
        container = CONTAINERS.get(self.path.suffix.lower())
        if container is None:
            raise InputError(f"video {self.path}: the suffix names no video container; use "
                             f"one of {', '.join(CONTAINERS)}")
        codec = _codec(container, av.codecs_available)
        if codec is None:
            raise InputError(f"video {self.path}: WebM takes VP9 or VP8, and this FFmpeg build "
                             "encodes neither; use .mp4 or .mkv")
        self.camera = camera
        self.frames = 0
        self.output: OutputFile | None = OutputFile(self.path, overwrite, inputs, "video")
        try:
            self._container: Any = av.open(str(self.output.partial), mode="w", format=container)
            fps = Fraction(rate).limit_denominator(1000)
            options = REALTIME if codec in WEBM_CODECS else {}
            self._stream: Any = cast(Any, self._container.add_stream(codec, rate=fps,
                                                                      options=options))
            self._stream.width, self._stream.height = width, height
            self._stream.pix_fmt = "yuv420p"
        except (OSError, ValueError, av.error.FFmpegError) as exc:
            self.output.discard()
            raise InputError(f"video {self.path}: cannot be written ({write_reason(exc)})") \
                from None
        self.codec = codec

    def write(self, picture: np.ndarray) -> None:
        """Append one (height, width, 3) RGB frame.

        Raises:
            OutputError: The frame cannot be written (a full disk); the partial file is
                removed and the video closed.
        """
        import av

        frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(picture), format="rgb24")
        try:
            for packet in self._stream.encode(frame):
                self._container.mux(packet)
        except (OSError, av.error.FFmpegError) as exc:
            self._fail(exc)
        self.frames += 1

    def close(self) -> Path | None:
        """Flush the encoder, finish the file and move it into place; safe to call twice.

        Returns:
            The finished file, or None when it was already closed.

        Raises:
            OutputError: The end of the video cannot be written, or the file cannot be moved
                into place; the partial file is removed.
        """
        if self._container is None or self.output is None:
            return None
        import av

        try:
            for packet in self._stream.encode():
                self._container.mux(packet)
            self._container.close()
        except (OSError, av.error.FFmpegError) as exc:
            self._fail(exc)
        self._container = None
        output, self.output = self.output, None
        try:
            return output.commit()
        except OutputError:
            output.partial.unlink(missing_ok=True)
            raise

    def discard(self) -> None:
        """Close the video unfinished and remove its partial file; safe to call twice."""
        container, self._container = self._container, None
        if container is not None:
            try:
                container.close()
            except Exception:  # noqa: BLE001 - the file goes anyway
                pass
        if self.output is not None:
            self.output.discard()
            self.output = None

    def _fail(self, exc: BaseException) -> None:
        """Give up the video after a failed write: close it, remove the partial file, raise."""
        reason = write_reason(exc, None if self.output is None else self.output.partial)
        self.discard()
        raise WriteFailed(f"video {self.path}: cannot be written ({reason}); the partial video "
                          "is removed") from None


def _codec(container: str, available: set[str]) -> str | None:
    """The encoder for ``container`` among the ``available`` ones; None if WebM has none.

    For any other container, MPEG-4 part 2 is the last resort, built into every FFmpeg.
    """
    if container == "webm":
        return next((c for c in WEBM_CODECS if c in available), None)
    return next(c for c in CODECS if c in available or c == CODECS[-1])
