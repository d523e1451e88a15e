"""Procedural surface textures for the simulated camera.

The thesis robot found its places by the edges in its pictures (section 5.2: chairs,
the battery charger, the small wall's texture, the magazine on the cupboard), so a
simulated wall must carry real structure: mortar lines, plank joints, book spines,
poster shapes and text-like strokes, door panels, window frames. Each texture is
drawn from ``(kind, colour, seed)`` alone and cached, so two surfaces with the same
triple look exactly alike; the world files use that for look-alike places.

A texture *tile* is an H x W x 3 uint8 BGR image. How it lies on a face:

* repeated kinds (brick, wood, shelves, plain, fabric, metal, tiles, carpet) tile the face
  with one tile every ``tile_span * scale_mm`` millimetres in both directions;
* fitted kinds (poster, door, window) are one object: the tile is stretched over the
  whole face.

Every repeated tile is periodic (its right edge continues into its left edge, its
bottom into its top), so tiling shows no seams.

The kinds are drawn in ``texture_objects`` (brick, wood, shelves, poster, door,
window) and ``texture_materials`` (plain, fabric, metal, tiles, carpet) with the
brushes of ``texture_brushes``; this module names them and makes the tiles.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from functools import lru_cache
from typing import Callable

import numpy as np

from sim.errors import SimError
from sim.texture_brushes import periodic_noise
from sim.texture_materials import draw_carpet, draw_fabric, draw_metal, draw_plain, draw_tiles
from sim.texture_objects import draw_brick, draw_door, draw_poster, draw_shelves, draw_window, draw_wood

__all__ = ["Color", "KINDS", "TextureKind", "periodic_noise", "texture_kind", "texture_tile"]

Color = tuple[int, int, int]


@dataclass(frozen=True)
class TextureKind:
    """How one kind of texture is drawn and laid onto a face."""

    name: str
    size_px: tuple[int, int]  # (width, height) of the tile image [px]
    tile_span: float  # one tile covers tile_span * scale_mm on the surface (repeated kinds)
    fitted: bool  # stretched over the whole face instead of repeated
    draw: Callable[[np.random.Generator, np.ndarray, tuple[int, int]], np.ndarray]



KINDS: dict[str, TextureKind] = {
    k.name: k
    for k in (
        TextureKind("brick", (512, 512), 4.0, False, draw_brick),
        TextureKind("wood", (256, 256), 1.0, False, draw_wood),
        TextureKind("shelves", (256, 256), 1.0, False, draw_shelves),
        TextureKind("poster", (256, 320), 1.0, True, draw_poster),
        TextureKind("door", (192, 448), 1.0, True, draw_door),
        TextureKind("window", (320, 300), 1.0, True, draw_window),
        TextureKind("plain", (128, 128), 1.0, False, draw_plain),
        TextureKind("fabric", (192, 192), 1.0, False, draw_fabric),
        TextureKind("metal", (256, 256), 1.0, False, draw_metal),
        TextureKind("tiles", (512, 512), 4.0, False, draw_tiles),
        TextureKind("carpet", (256, 256), 2.0, False, draw_carpet),
    )
}


def texture_kind(name: str) -> TextureKind:
    try:
        return KINDS[name]
    except KeyError:
        raise SimError(f"unknown texture {name!r}; the renderer draws: {', '.join(KINDS)}") from None


@lru_cache(maxsize=256)
def texture_tile(kind: str, color_bgr: Color, seed: int) -> np.ndarray:
    """The tile of a surface (read-only H x W x 3 uint8 BGR), the same for the same
    (kind, colour, seed) in every process."""
    spec = texture_kind(kind)
    rng = np.random.default_rng([zlib.crc32(kind.encode("utf-8")), int(seed)])
    color = np.array(color_bgr, np.float32)
    image = np.clip(spec.draw(rng, color, spec.size_px), 0, 255).astype(np.uint8)
    image.setflags(write=False)
    return image
