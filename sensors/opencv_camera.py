"""A real camera, a video file or a network stream, read through OpenCV."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from memory.clock import Clock, RealClock
from sensors.camera import CameraError


def _parse_source(source: int | str | Path) -> int | str:
    """A device index stays an int ("0" becomes 0); files and URLs stay strings."""
    if isinstance(source, bool):
        raise CameraError(f"camera source {source!r}: give a device index, a video file or a stream URL")
    if isinstance(source, int):
        return source
    text = str(source)
    if text.isdigit():
        return int(text)
    return text


class OpenCVCamera:
    """``Camera`` over ``cv2.VideoCapture``: a device index (``0``), a video file, or
    a stream URL (``rtsp://...``, ``http://...``). Timestamps come from ``clock``
    (the process clock), taken when the frame arrives."""

    def __init__(self, source: int | str | Path, clock: Clock | None = None) -> None:
        self.source = _parse_source(source)
        self._clock = clock or RealClock()
        if isinstance(self.source, str) and "://" not in self.source and not Path(self.source).exists():
            raise CameraError(f"camera {self.source}: no such file; give an existing video file, a device index or a stream URL")
        self._capture = cv2.VideoCapture(self.source)
        if not self._capture.isOpened():
            self._capture.release()
            raise CameraError(f"camera {self.source!r}: cannot open it; check that it is connected, not in use, "
                              "and that OpenCV can decode it")

    def read(self) -> tuple[float, np.ndarray]:
        if self._capture is None:
            raise CameraError(f"camera {self.source!r}: read after close; open it again")
        ok, frame = self._capture.read()
        stamp = self._clock.now()
        if not ok or frame is None:
            raise CameraError(f"camera {self.source!r}: no frame (end of the video, or the device stopped delivering)")
        if frame.ndim == 2:
            frame = cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR)
        elif frame.shape[2] == 4:
            frame = cv2.cvtColor(frame, cv2.COLOR_BGRA2BGR)
        return stamp, np.ascontiguousarray(frame, dtype=np.uint8)

    def close(self) -> None:
        if self._capture is not None:
            self._capture.release()
            self._capture = None
