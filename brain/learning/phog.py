"""PHOG: a pyramid of histograms of oriented edge gradients, one vector per picture.

The descriptor turns a picture into the fixed-length vector that clustering groups
into places (thesis sections 3.5, 4.3 and 5.3; Bosch, Zisserman & Munoz 2007):

1. grey picture -> histogram equalization, so pictures taken under other lighting
   give similar histograms (thesis 3.1);
2. Gaussian smoothing (5 x 5, sigma 1.25) against shot noise (thesis 3.3, 5.3);
3. Canny edges with hysteresis thresholds 1 and 128 (thesis 3.4, table 1);
4. every edge pixel votes its gradient magnitude into one of 8 orientation bins
   over the full 360 degrees, so a dark-to-light edge and a light-to-dark edge fall
   into opposite bins;
5. one histogram per cell: either a plain rows x cols grid (thesis 3.5: 5 x 5 gives
   200 numbers) or the pyramid 1, 2 x 2, 4 x 4 (thesis 5.3: 21 histograms, 168
   numbers), concatenated coarse level first and normalised as one vector.

Orientation bins are centred on the eight major directions: bin k holds gradient
directions within 22.5 degrees of k * 45 degrees, measured counter-clockwise as the
picture is seen (0 = towards the right, 90 = towards the top). A vertical edge
therefore fills bin 0 or 4, a horizontal edge bin 2 or 6, a diagonal an odd bin.

Which gradients vote (``gradient_source``):

* ``"smoothed"`` (default, Bosch's PHOG): the Sobel gradients of the smoothed
  picture, read at the Canny edge pixels. These are the gradients Canny itself
  thresholds (one Sobel pass feeds both), so the weight is the contrast of the edge
  and the direction keeps its polarity.
* ``"edges"`` (thesis 3.5 / 4.3 taken literally: "the magnitude and orientation
  images are recalculated on the Canny edge detector result"): Sobel gradients of
  the binary edge image. On a one-pixel-wide edge line that gradient is zero *at*
  the edge pixels (both neighbours across the line are equal), so the only reading
  that yields a histogram is to let every pixel with a non-zero edge-image gradient
  vote, i.e. the two flanks of each edge line. The flanks point in opposite
  directions, so every edge fills two opposite bins equally: the polarity is lost
  and every edge weighs the same whatever its contrast. ``scripts/bench_features.py``
  measures how well each source tells places apart: on the simulator's 14 labelled
  places (thesis 5.3, pictures jittered around each place on the room's other
  days) a picture's nearest descriptor shows its own place 90 % of the time with
  "smoothed" and 85 % with "edges"; hence the default.

Speed: a single Sobel pass feeds Canny (``cv2.Canny(dx, dy, ...)``) and the votes;
magnitude and direction are computed only at voting pixels; one ``np.bincount``
over ``cell * bins + bin`` fills the finest level, and a second one, over a
precomputed map of which finest cells make up which coarser cell, gives every
level at once (2 x 2 finer cells sum to one coarser cell), with no loop over cells.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from functools import lru_cache
from typing import Any

import cv2
import numpy as np

from brain.learning.errors import LearningError

NORMALISATIONS = ("l2", "l1", "none")
GRADIENT_SOURCES = ("smoothed", "edges")
_EPS = 1e-12


@dataclass(frozen=True)
class PhogSettings:
    """Every knob of the descriptor; the defaults are the thesis's choices (5.2-5.3).

    ``blur_ksize`` 1 means no smoothing (table 1's "smoothing false" rows).
    ``grid`` (rows, cols) replaces the pyramid by one plain grid. Canny thresholds
    are in units of the L1 Sobel gradient of the 8-bit smoothed picture.
    """

    equalize: bool = True
    blur_ksize: int = 5  # [px] Gaussian kernel side, odd
    blur_sigma: float = 1.25  # [px]
    canny_low: float = 1  # hysteresis low threshold
    canny_high: float = 128  # hysteresis high threshold
    bins: int = 8  # orientation bins over 360 deg
    pyramid_levels: int = 3  # 1 + 2x2 + 4x4 cells
    grid: tuple[int, int] | None = None  # plain rows x cols grid instead of the pyramid
    normalise: str = "l2"  # "l2", "l1" or "none" (raw summed Sobel magnitudes)
    gradient_source: str = "smoothed"  # "smoothed" (Bosch) or "edges" (thesis, literal)

    def __post_init__(self) -> None:
        if not isinstance(self.equalize, bool):
            raise LearningError(f"PHOG equalize must be true or false, not {self.equalize!r}")
        if not _is_int(self.blur_ksize) or self.blur_ksize < 1 or self.blur_ksize % 2 == 0:
            raise LearningError(f"PHOG blur_ksize must be an odd whole number >= 1 (1 = no smoothing), not {self.blur_ksize!r}")
        if not _is_number(self.blur_sigma) or not self.blur_sigma > 0:
            raise LearningError(f"PHOG blur_sigma must be a number > 0 [px], not {self.blur_sigma!r}")
        if not _is_number(self.canny_low) or not _is_number(self.canny_high) or not 0 <= self.canny_low <= self.canny_high:
            raise LearningError(
                f"PHOG Canny thresholds must satisfy 0 <= low <= high, not low={self.canny_low!r} high={self.canny_high!r}"
            )
        if not _is_int(self.bins) or not 2 <= self.bins <= 360:
            raise LearningError(f"PHOG bins must be a whole number from 2 to 360, not {self.bins!r}")
        if not _is_int(self.pyramid_levels) or not 1 <= self.pyramid_levels <= 8:
            raise LearningError(f"PHOG pyramid_levels must be a whole number from 1 to 8, not {self.pyramid_levels!r}")
        if self.grid is not None:
            grid = tuple(self.grid) if isinstance(self.grid, (tuple, list)) else None
            if grid is None or len(grid) != 2 or not all(_is_int(n) and n >= 1 for n in grid):
                raise LearningError(f"PHOG grid must be two whole numbers >= 1 (rows, cols) or empty, not {self.grid!r}")
            object.__setattr__(self, "grid", (int(grid[0]), int(grid[1])))
        if self.normalise not in NORMALISATIONS:
            raise LearningError(f"PHOG normalise must be one of {', '.join(NORMALISATIONS)}, not {self.normalise!r}")
        if self.gradient_source not in GRADIENT_SOURCES:
            raise LearningError(
                f"PHOG gradient_source must be one of {', '.join(GRADIENT_SOURCES)}, not {self.gradient_source!r}"
            )

    @property
    def level_shapes(self) -> list[tuple[int, int]]:
        """(rows, cols) of cells of each level, in descriptor order."""
        if self.grid is not None:
            return [self.grid]
        return [(2**level, 2**level) for level in range(self.pyramid_levels)]

    @property
    def descriptor_length(self) -> int:
        return self.bins * sum(rows * cols for rows, cols in self.level_shapes)

    def to_dict(self) -> dict[str, Any]:
        values = asdict(self)
        values["grid"] = list(self.grid) if self.grid is not None else None
        return values

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> "PhogSettings":
        if not isinstance(values, dict):
            raise LearningError(f"PHOG settings must be a mapping of names to values, not {type(values).__name__}")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise LearningError(f"unknown PHOG setting(s) {', '.join(unknown)}; known: {', '.join(sorted(known))}")
        values = dict(values)
        if isinstance(values.get("grid"), list):
            values["grid"] = tuple(values["grid"])
        return cls(**values)


def _is_int(value: Any) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool) and np.isfinite(value)


def phog_descriptor(image: np.ndarray, settings: PhogSettings = PhogSettings()) -> np.ndarray:
    """The PHOG vector (float32, ``settings.descriptor_length``) of a BGR or grey
    uint8 picture. A picture without a single edge gives the zero vector."""
    smoothed = _smoothed(_gray(image), settings)
    gx, gy, voters, _ = _votes(smoothed, settings)
    return _normalised(_pyramid(gx, gy, voters, smoothed.shape, settings), settings.normalise)


def phog_stages(image: np.ndarray, settings: PhogSettings = PhogSettings()) -> dict[str, Any]:
    """The intermediate pictures of ``phog_descriptor``, for tuning by eye.

    Keys: ``gray``, ``equalized``, ``smoothed``, ``edges`` (uint8 images),
    ``magnitude`` (float32, Sobel units, zero where no pixel votes), ``orientation``
    ([deg] 0-360, counter-clockwise as seen), ``descriptor`` and ``cells`` (one
    (rows, cols, bins) array per level, cut from the descriptor).
    """
    gray = _gray(image)
    equalized = cv2.equalizeHist(gray) if settings.equalize else gray
    smoothed = _smoothed(gray, settings)
    gx, gy, voters, edges = _votes(smoothed, settings)
    magnitude, orientation = cv2.cartToPolar(gx.astype(np.float32), -gy.astype(np.float32), angleInDegrees=True)
    vote_mask = np.zeros(magnitude.size, dtype=bool)
    vote_mask[voters] = True
    magnitude[~vote_mask.reshape(magnitude.shape)] = 0
    descriptor = _normalised(_pyramid(gx, gy, voters, smoothed.shape, settings), settings.normalise)
    return {
        "gray": gray,
        "equalized": equalized,
        "smoothed": smoothed,
        "edges": edges,
        "magnitude": magnitude,
        "orientation": orientation,
        "descriptor": descriptor,
        "cells": split_levels(descriptor, settings),
    }


def split_levels(descriptor: np.ndarray, settings: PhogSettings = PhogSettings()) -> list[np.ndarray]:
    """Cut a descriptor back into one (rows, cols, bins) histogram array per level."""
    descriptor = np.asarray(descriptor)
    if descriptor.shape != (settings.descriptor_length,):
        raise LearningError(
            f"a PHOG descriptor for these settings has {settings.descriptor_length} numbers, not shape {descriptor.shape}"
        )
    levels, start = [], 0
    for rows, cols in settings.level_shapes:
        stop = start + rows * cols * settings.bins
        levels.append(descriptor[start:stop].reshape(rows, cols, settings.bins))
        start = stop
    return levels


def _gray(image: np.ndarray) -> np.ndarray:
    image = np.asarray(image)
    if image.dtype != np.uint8:
        raise LearningError(f"PHOG needs an 8-bit picture (uint8), not {image.dtype}")
    if image.ndim == 2:
        return image
    if image.ndim == 3 and image.shape[2] == 3:
        return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    if image.ndim == 3 and image.shape[2] == 4:
        return cv2.cvtColor(image, cv2.COLOR_BGRA2GRAY)
    if image.ndim == 3 and image.shape[2] == 1:
        return image[:, :, 0]
    raise LearningError(f"PHOG needs an H x W grey or H x W x 3 BGR picture, not shape {image.shape}")


def _smoothed(gray: np.ndarray, settings: PhogSettings) -> np.ndarray:
    equalized = cv2.equalizeHist(gray) if settings.equalize else gray
    if settings.blur_ksize == 1:
        return equalized
    k = settings.blur_ksize
    return cv2.GaussianBlur(equalized, (k, k), settings.blur_sigma)


def _votes(smoothed: np.ndarray, settings: PhogSettings) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Sobel x, Sobel y (int16, image rows pointing down) of the voting gradients,
    the flat indices of the voting pixels and the Canny edge image."""
    # BORDER_REPLICATE is what cv2.Canny uses inside, so Canny(dx, dy) equals Canny(image).
    dx = cv2.Sobel(smoothed, cv2.CV_16S, 1, 0, ksize=3, borderType=cv2.BORDER_REPLICATE)
    dy = cv2.Sobel(smoothed, cv2.CV_16S, 0, 1, ksize=3, borderType=cv2.BORDER_REPLICATE)
    edges = cv2.Canny(dx, dy, settings.canny_low, settings.canny_high)
    if settings.gradient_source == "smoothed":
        return dx, dy, _flat_nonzero(edges), edges
    gx = cv2.Sobel(edges, cv2.CV_16S, 1, 0, ksize=3, borderType=cv2.BORDER_REPLICATE)
    gy = cv2.Sobel(edges, cv2.CV_16S, 0, 1, ksize=3, borderType=cv2.BORDER_REPLICATE)
    return gx, gy, _flat_nonzero(cv2.bitwise_or(gx, gy)), edges


def _flat_nonzero(image: np.ndarray) -> np.ndarray:
    # Through a bool array: np.flatnonzero on uint8 directly is ~5x slower.
    return np.flatnonzero(image.ravel() != 0)


def _pyramid(gx: np.ndarray, gy: np.ndarray, voters: np.ndarray, shape: tuple[int, int], settings: PhogSettings) -> np.ndarray:
    """Summed magnitudes per (cell, bin) of every level, in descriptor order (float64)."""
    rows, cols = settings.level_shapes[-1]
    bins = settings.bins
    # Each finest cell gets bins + 1 slots: a direction just under 360 deg rounds to
    # slot ``bins``, which _level_map folds into bin 0, instead of wrapping every vote.
    slots = bins + 1
    offsets = _cell_offsets(shape[0], shape[1], rows, cols, slots)
    if voters.size == 0:
        return np.zeros(settings.descriptor_length)
    x = gx.ravel()[voters].astype(np.float32)
    y = gy.ravel()[voters].astype(np.float32)
    magnitude, clockwise_deg = cv2.cartToPolar(x, y, angleInDegrees=True)
    # Image rows point down, so cartToPolar's angle turns clockwise as seen; the
    # counter-clockwise bin is round((360 - angle) * bins / 360), in 0 .. bins.
    slot = ((bins + 0.5) - clockwise_deg.ravel() * (bins / 360.0)).astype(np.intp)
    slot += offsets[voters]
    finest = np.bincount(slot, weights=magnitude.ravel(), minlength=rows * cols * slots)
    sources, targets = _level_map(settings)
    return np.bincount(targets, weights=finest[sources], minlength=settings.descriptor_length)


@lru_cache(maxsize=8)
def _cell_offsets(height: int, width: int, rows: int, cols: int, slots: int) -> np.ndarray:
    """Flat (height * width) array of ``cell * slots`` for every pixel, in the
    smallest integer type that holds it (a smaller table stays in the CPU cache).

    Pixel row y lies in cell row floor(y * rows / height): with rows = 2^level these
    boundaries nest, so 2 x 2 finer cells make exactly one coarser cell.
    """
    if height < rows or width < cols:
        raise LearningError(f"a {width} x {height} px picture is too small for {cols} x {rows} PHOG cells")
    largest = rows * cols * slots
    dtype = np.uint8 if largest <= 2**8 else np.uint16 if largest <= 2**16 else np.int64
    cell_row = np.arange(height, dtype=np.int64) * rows // height
    cell_col = np.arange(width, dtype=np.int64) * cols // width
    offsets = ((cell_row[:, None] * cols + cell_col[None, :]) * slots).astype(dtype).ravel()
    offsets.setflags(write=False)
    return offsets


@lru_cache(maxsize=16)
def _level_map(settings: PhogSettings) -> tuple[np.ndarray, np.ndarray]:
    """(sources, targets): finest slot ``sources[i]`` adds into descriptor element
    ``targets[i]``, once per level, so one np.bincount builds every level."""
    rows, cols = settings.level_shapes[-1]
    bins, slots = settings.bins, settings.bins + 1
    i, j, slot = (a.ravel() for a in np.meshgrid(np.arange(rows), np.arange(cols), np.arange(slots), indexing="ij"))
    source = (i * cols + j) * slots + slot
    sources, targets, start = [], [], 0
    for level_rows, level_cols in settings.level_shapes:
        cell = (i * level_rows // rows) * level_cols + j * level_cols // cols
        sources.append(source)
        targets.append(start + cell * bins + slot % bins)
        start += level_rows * level_cols * bins
    sources_array, targets_array = np.concatenate(sources), np.concatenate(targets)
    sources_array.setflags(write=False)
    targets_array.setflags(write=False)
    return sources_array, targets_array


def _normalised(vector: np.ndarray, normalise: str) -> np.ndarray:
    if normalise == "l2":
        norm = float(np.sqrt(np.dot(vector, vector)))
    elif normalise == "l1":
        norm = float(np.abs(vector).sum())
    else:
        norm = 1.0
    if norm < _EPS:
        return np.zeros(vector.shape, dtype=np.float32)
    return (vector / norm).astype(np.float32)
