"""A camera's frames as a video file (MP4, H.264), for watching a run without Foxglove.

Written with PyAV (FFmpeg's libraries, in the ``render`` extra): H.264 (``libx264``) where the
FFmpeg build has it, else MPEG-4 part 2, in the container the file's suffix names (``.mp4``,
``.mkv``, ``.mov``...). Frames come at the camera rate of simulated time, so the video plays the
run at real time.
"""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path
from typing import Any, cast

import numpy as np

from apf_mj.errors import InputError

CODECS = ("libx264", "mpeg4")
"""Encoders tried, in order."""


class VideoFile:
    """An open video file that takes RGB frames.

    Attributes:
        path: The file.
        camera: The camera whose frames it takes.
        frames: Frames written so far.
    """

    def __init__(self, path: Path, camera: str, rate: float, width: int, height: int) -> None:
        """Open the file now, so that a bad path fails before the run.

        Args:
            path: The video file; its suffix chooses the container.
            camera: The camera whose frames it takes.
            rate: Frames per second [Hz].
            width: Frame width [px], even.
            height: Frame height [px], even.

        Raises:
            InputError: PyAV is missing, the size is odd, or the file cannot be written.
        """
        try:
            import av
        except ImportError:
            raise InputError("--video needs PyAV: pip install 'apf-mj[render]'") from None
        if width % 2 or height % 2:
            raise InputError(f"video size must be even, got {width}x{height}")
        self.path = Path(path)
        self.camera = camera
        self.frames = 0
        try:
            self._container: Any = av.open(str(self.path), mode="w")
        except (OSError, ValueError) as exc:
            raise InputError(f"video {self.path}: cannot be written ({exc})") from None
        codec = next(c for c in CODECS if c in av.codecs_available or c == CODECS[-1])
        fps = Fraction(rate).limit_denominator(1000)
        self._stream: Any = cast(Any, self._container.add_stream(codec, rate=fps))
        self._stream.width, self._stream.height = width, height
        self._stream.pix_fmt = "yuv420p"
        self.codec = codec

    def write(self, picture: np.ndarray) -> None:
        """Append one (height, width, 3) RGB frame."""
        import av

        frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(picture), format="rgb24")
        for packet in self._stream.encode(frame):
            self._container.mux(packet)
        self.frames += 1

    def close(self) -> None:
        """Flush the encoder and finish the file; safe to call twice."""
        if self._container is None:
            return
        for packet in self._stream.encode():
            self._container.mux(packet)
        self._container.close()
        self._container = None
