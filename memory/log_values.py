"""The memory log's value encoding: one value as (kind, JSON text) and back.

``json`` (numbers, strings, lists, dicts, dataclasses as objects of their fields),
``array`` (``{"dtype", "shape", "data"}``), ``picture`` (the PNG file's path
relative to the log's folder) or ``repr`` (the ``repr`` of a value JSON cannot
hold); pictures nested inside a value become ``{"$picture": path}``.
"""

from __future__ import annotations

import dataclasses
import enum
import json
import os
from pathlib import Path
from typing import Any, Callable

import cv2
import numpy as np

from memory.errors import MemoryStoreError

MIN_PICTURE_ELEMENTS = 1024  # a grey/RGBA uint8 array this big is a picture, not a list
_MAX_DEPTH = 32  # nesting beyond this is logged as repr (cycles, pathological values)


def is_picture(array: np.ndarray) -> bool:
    """H x W x 3 uint8 (a BGR frame) always; grey or 4-channel uint8 when big."""
    if array.dtype != np.uint8 or array.size == 0:
        return False
    if array.ndim == 3 and array.shape[2] == 3:
        return True
    grey_or_rgba = array.ndim == 2 or (array.ndim == 3 and array.shape[2] in (1, 4))
    return grey_or_rgba and array.size >= MIN_PICTURE_ELEMENTS


class ValueEncoder:
    """Turns one value into (kind, JSON text), saving its pictures through
    ``save_picture(array) -> path relative to the log's folder``."""

    def __init__(self, save_picture: Callable[[np.ndarray], str]) -> None:
        self._save_picture = save_picture

    def encode(self, value: Any) -> tuple[str, str]:
        if isinstance(value, np.ndarray):
            if is_picture(value):
                return "picture", json.dumps(self._save_picture(value))
            data = {"dtype": str(value.dtype), "shape": list(value.shape), "data": self._array_data(value, 0)}
            return "array", json.dumps(data)
        plain = self.jsonable(value, 0)
        if isinstance(plain, dict) and list(plain) == ["$repr"] and not isinstance(value, dict):
            return "repr", json.dumps(plain["$repr"])
        return "json", json.dumps(plain)

    def jsonable(self, value: Any, depth: int) -> Any:
        if value is None or isinstance(value, (bool, int, float, str)):
            return value
        if depth > _MAX_DEPTH:
            return {"$repr": _short_repr(value)}
        if isinstance(value, np.generic):
            return self.jsonable(value.item(), depth + 1)
        if isinstance(value, np.ndarray):
            if is_picture(value):
                return {"$picture": self._save_picture(value)}
            return self._array_data(value, depth)
        if isinstance(value, enum.Enum):
            return value.name
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            return {f.name: self.jsonable(getattr(value, f.name), depth + 1) for f in dataclasses.fields(value)}
        if isinstance(value, dict):
            return {
                key if isinstance(key, str) else str(key): self.jsonable(item, depth + 1)
                for key, item in value.items()
            }
        if isinstance(value, (list, tuple, set, frozenset)):
            return [self.jsonable(item, depth + 1) for item in value]
        if isinstance(value, os.PathLike):
            return os.fspath(value)
        return {"$repr": _short_repr(value)}

    def _array_data(self, array: np.ndarray, depth: int) -> Any:
        if array.dtype.kind in "biufU":
            return array.tolist()
        return self.jsonable(array.tolist(), depth + 1)


def _short_repr(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 10_000 else text[:10_000] + "..."


def decode_value(kind: str, text: str, folder: Path) -> Any:
    """The stored value back as Python: JSON data, an ndarray, or a picture read
    from its PNG file (BGR uint8)."""
    data = json.loads(text)
    if kind == "array":
        return np.array(data["data"], dtype=data["dtype"]).reshape(data["shape"])
    if kind == "picture":
        path = folder / data
        image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if image is None:
            raise MemoryStoreError(f"{path}: picture missing or unreadable (was the log's pictures folder moved?)")
        return image
    return data
