"""Replays a folder of pictures as if a camera took them, one per ``read()``.

For running the brain on pictures recorded elsewhere (another robot, a phone, an old
dataset) without any camera attached.
"""

from __future__ import annotations

import re
from pathlib import Path

import cv2
import numpy as np

from memory.clock import Clock
from memory.dataset import PICTURES_DIR
from sensors.camera import CameraError

PICTURE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".ppm", ".pgm", ".tif", ".tiff", ".webp")


def _natural_key(path: Path) -> list:
    """frame2.png before frame10.png."""
    return [int(part) if part.isdigit() else part.lower() for part in re.split(r"(\d+)", path.name)]


def _pictures_in(folder: Path) -> list[Path]:
    return sorted((p for p in folder.iterdir() if p.suffix.lower() in PICTURE_SUFFIXES and p.is_file()), key=_natural_key)


class FolderCamera:
    """``Camera`` over the pictures of one folder in natural name order (a dataset
    folder means its ``pictures/``); raises ``CameraError`` after the last picture
    and on a file OpenCV cannot decode, naming the file. Timestamps come from
    ``clock``."""

    def __init__(self, folder: str | Path, clock: Clock) -> None:
        self.folder = Path(folder)
        self._clock = clock
        if not self.folder.is_dir():
            raise CameraError(f"{self.folder}: no such folder of pictures; give a folder holding .png or .jpg files")
        self.files = _pictures_in(self.folder)
        if not self.files and (self.folder / PICTURES_DIR).is_dir():
            self.files = _pictures_in(self.folder / PICTURES_DIR)
        if not self.files:
            raise CameraError(f"{self.folder}: no pictures ({', '.join(PICTURE_SUFFIXES)}) in this folder")
        self._next = 0
        self._closed = False

    def read(self) -> tuple[float, np.ndarray]:
        if self._closed:
            raise CameraError(f"{self.folder}: read after close; open a new FolderCamera")
        if self._next >= len(self.files):
            raise CameraError(f"{self.folder}: no more pictures after the last one ({len(self.files)} replayed)")
        path = self.files[self._next]
        self._next += 1
        image = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if image is None:
            raise CameraError(f"{path}: cannot decode this picture; replace or remove the file")
        return self._clock.now(), image

    def close(self) -> None:
        self._closed = True
