"""The ``Camera`` interface: one picture at a time, with the time it was taken."""

from __future__ import annotations

from typing import Protocol

import numpy as np


class CameraError(Exception):
    """A camera that cannot be opened or stopped delivering; the message names it."""


class Camera(Protocol):
    def read(self) -> tuple[float, np.ndarray]:
        """Return (timestamp [s, on the process clock], image). The image is an
        H x W x 3 uint8 array in OpenCV's BGR channel order. Raises CameraError."""

    def close(self) -> None: ...
