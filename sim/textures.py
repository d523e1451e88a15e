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
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from functools import lru_cache
from typing import Callable

import cv2
import numpy as np

from sim.errors import SimError

Color = tuple[int, int, int]


@dataclass(frozen=True)
class TextureKind:
    """How one kind of texture is drawn and laid onto a face."""

    name: str
    size_px: tuple[int, int]  # (width, height) of the tile image [px]
    tile_span: float  # one tile covers tile_span * scale_mm on the surface (repeated kinds)
    fitted: bool  # stretched over the whole face instead of repeated
    draw: Callable[[np.random.Generator, np.ndarray, tuple[int, int]], np.ndarray]


# ----------------------------------------------------------------------------------
# Building blocks
# ----------------------------------------------------------------------------------


def periodic_noise(rng: np.random.Generator, size: tuple[int, int], feature_px: tuple[float, float]) -> np.ndarray:
    """Smooth random field, zero mean and unit deviation, periodic in both axes.

    ``size`` is (height, width) [px]; ``feature_px`` the (vertical, horizontal)
    correlation length [px]: unequal lengths give streaks (wood grain, brushed metal).
    Low-pass filtering white noise in the Fourier domain keeps the field periodic."""
    h, w = size
    white = rng.standard_normal((h, w))
    fy = np.fft.fftfreq(h)[:, None]
    fx = np.fft.fftfreq(w)[None, :]
    sy, sx = feature_px
    gain = np.exp(-2.0 * (np.pi**2) * ((fy * sy) ** 2 + (fx * sx) ** 2))
    field = np.real(np.fft.ifft2(np.fft.fft2(white) * gain))
    field -= field.mean()
    std = field.std()
    return (field / std if std > 0 else field).astype(np.float32)


def _tinted(color: np.ndarray, factor: float | np.ndarray) -> np.ndarray:
    return np.clip(color * factor, 0, 255)


def _fill(size: tuple[int, int], color: np.ndarray) -> np.ndarray:
    w, h = size
    return np.broadcast_to(color.astype(np.float32), (h, w, 3)).copy()


def _modulate(image: np.ndarray, field: np.ndarray, amount: float) -> np.ndarray:
    """Multiply brightness by ``1 + amount * field``."""
    return image * (1.0 + amount * field)[:, :, None]


def _random_color(rng: np.random.Generator, lo: int = 30, hi: int = 230) -> np.ndarray:
    return rng.integers(lo, hi, size=3).astype(np.float32)


def _wrap_rect(img: np.ndarray, x0: int, y0: int, x1: int, y1: int, color) -> None:
    """A filled rectangle that wraps around the tile's edges (periodic tiles)."""
    h, w = img.shape[:2]
    for dx in (-w, 0, w):
        for dy in (-h, 0, h):
            cv2.rectangle(img, (x0 + dx, y0 + dy), (x1 + dx, y1 + dy), color, -1)


def _text_strokes(rng: np.random.Generator, img: np.ndarray, x0: int, y0: int, x1: int, y1: int,
                  line_px: int, color, words: bool = True) -> None:
    """Rows of short dark strokes that read as printed text from a distance."""
    y = y0 + line_px
    while y <= y1:
        x = x0
        end = x1 - int(rng.integers(0, max(1, (x1 - x0) // 3)))
        while x < end:
            n = int(rng.integers(2, 8))
            word = max(2, int(n * line_px * 0.55))
            if words and x + word <= end:
                for k in range(n):
                    cx = x + int(k * line_px * 0.55)
                    tall = rng.random() < 0.3
                    cv2.line(img, (cx, y), (cx + max(1, line_px // 3), y - (line_px if tall else line_px * 2 // 3)),
                             color, 1, cv2.LINE_AA)
                    cv2.line(img, (cx, y), (cx + max(1, line_px // 3), y), color, 1, cv2.LINE_AA)
            x += word + line_px // 2 + 1
        y += int(line_px * 1.7) + 1


# ----------------------------------------------------------------------------------
# The kinds
# ----------------------------------------------------------------------------------


def _draw_brick(rng, color, size):
    """Four bricks per course, 13 courses per tile, half-brick bond; each brick its
    own tint; mortar joints about 10 mm when scale_mm is one brick's length."""
    w, h = size
    mortar = np.array([185, 190, 195], np.float32) * (0.75 + 0.2 * rng.random())
    img = _fill(size, mortar)
    courses, per_course = 13, 4
    brick_w = w / per_course
    joint = max(2, int(round(w / 96)))
    for row in range(courses):
        top = int(round(row * h / courses))
        bottom = int(round((row + 1) * h / courses)) - joint
        offset = brick_w / 2 if row % 2 else 0.0
        for col in range(per_course):
            left = int(round(offset + col * brick_w))
            right = int(round(offset + (col + 1) * brick_w)) - joint
            tint = 1.0 + rng.normal(0, 0.09) + rng.normal(0, 0.025, size=3)
            _wrap_rect(img, left, top, right, bottom, _tinted(color, tint).tolist())
    grit = periodic_noise(rng, (h, w), (1.5, 1.5))
    blotch = periodic_noise(rng, (h, w), (12, 12))
    return _modulate(img, 0.05 * grit + 0.06 * blotch, 1.0)


def _draw_wood(rng, color, size):
    """Horizontal planks with grain along them, dark joints and a few knots."""
    w, h = size
    planks = 5
    warp = periodic_noise(rng, (h, w), (10, 60))
    grain_noise = periodic_noise(rng, (h, w), (0.8, 25))
    yy = np.arange(h, dtype=np.float32)[:, None]
    img = np.empty((h, w, 3), np.float32)
    plank_h = h / planks
    for p in range(planks):
        y0, y1 = int(round(p * plank_h)), int(round((p + 1) * plank_h))
        freq = 2 * np.pi / rng.uniform(5, 11)
        phase = rng.uniform(0, 2 * np.pi)
        rows = slice(y0, y1)
        rings = np.sin(freq * (yy[rows] + 6 * warp[rows]) + phase)
        shade = 1.0 + rng.normal(0, 0.07) + 0.10 * rings + 0.05 * grain_noise[rows]
        img[rows] = color[None, None, :] * shade[:, :, None]
        joint_w = max(1, h // 110)
        img[y0:y0 + joint_w] *= 0.45
        # one butt joint per plank, at a random place
        x = int(rng.integers(0, w))
        img[y0:y1, x:x + joint_w] *= 0.5
        for _ in range(int(rng.integers(0, 2))):
            cx, cy = int(rng.integers(0, w)), int(rng.integers(y0 + 3, max(y0 + 4, y1 - 3)))
            axes = (int(rng.integers(4, 9)), int(rng.integers(2, 4)))
            knot = img.copy()
            cv2.ellipse(knot, (cx, cy), axes, 0, 0, 360, _tinted(color, 0.55).tolist(), -1, cv2.LINE_AA)
            cv2.ellipse(knot, (cx, cy), (axes[0] + 3, axes[1] + 2), 0, 0, 360, _tinted(color, 0.75).tolist(), 1, cv2.LINE_AA)
            img[y0:y1] = knot[y0:y1]
    return img


def _draw_shelves(rng, color, size):
    """One shelf board per tile carrying a row of books: coloured spines of random
    width and height, a few leaning, title bands across the spines."""
    w, h = size
    back = _tinted(color, 0.35)
    img = _fill(size, back)
    board_h = max(4, h // 14)
    board = _tinted(color, 1.05)
    img[h - board_h:] = board
    img[h - board_h:h - board_h + max(1, board_h // 4)] = _tinted(color, 1.35)
    img[h - max(1, board_h // 5):] = _tinted(color, 0.3)  # the board's shadowed underside
    x = int(rng.integers(0, 6))
    floor_y = h - board_h
    while x < w - 6:
        book_w = int(rng.integers(w // 28, w // 9))
        if x + book_w > w - 2:
            break
        book_h = int(rng.uniform(0.45, 0.85) * (h - board_h))
        spine = _random_color(rng, 25, 220)
        lean = rng.random() < 0.12 and x + book_w + book_h // 3 < w - 2
        if lean:
            angle = np.radians(rng.uniform(8, 22))
            corners = np.array([
                [x, floor_y],
                [x + book_w / np.cos(angle), floor_y],
                [x + book_w / np.cos(angle) + book_h * np.sin(angle), floor_y - book_h * np.cos(angle)],
                [x + book_h * np.sin(angle), floor_y - book_h * np.cos(angle)],
            ], np.int32)
            cv2.fillConvexPoly(img, corners, spine.tolist(), cv2.LINE_AA)
            x = int(corners[:, 0].max()) + int(rng.integers(1, 4))
            continue
        top = floor_y - book_h
        cv2.rectangle(img, (x, top), (x + book_w - 1, floor_y - 1), spine.tolist(), -1)
        for _ in range(int(rng.integers(1, 3))):
            band_y = int(rng.integers(top + 3, max(top + 4, floor_y - 6)))
            band_h = int(rng.integers(2, 6))
            cv2.rectangle(img, (x + 1, band_y), (x + book_w - 2, band_y + band_h), _tinted(spine, 1.7).tolist(), -1)
        img[top:floor_y, x:x + 1] *= 0.6
        x += book_w + int(rng.integers(0, 3))
        if rng.random() < 0.05:
            x += int(rng.integers(w // 20, w // 8))
    grit = periodic_noise(rng, (h, w), (1.2, 1.2))
    return _modulate(img, grit, 0.04)


def _draw_poster(rng, color, size):
    """A printed poster: coloured background, a title, big shapes at many angles,
    paragraphs of text-like strokes, a thin border."""
    w, h = size
    paper = np.clip(color * 0.35 + 165, 0, 255)
    img = _fill(size, paper).astype(np.uint8)  # putText draws on 8-bit images only
    ink = _tinted(color, 0.35).tolist()
    banner_h = int(h * rng.uniform(0.14, 0.22))
    cv2.rectangle(img, (0, 0), (w, banner_h), color.tolist(), -1)
    letters = "ABCDEFGHIJKLMNOPRSTUVWXYZ"
    title = "".join(rng.choice(list(letters), size=int(rng.integers(4, 8))))
    cv2.putText(img, title, (int(w * 0.07), int(banner_h * 0.75)), cv2.FONT_HERSHEY_DUPLEX,
                banner_h / 40.0, (245, 245, 245), max(1, banner_h // 14), cv2.LINE_AA)
    area_top, area_bottom = banner_h + h // 20, int(h * 0.62)
    for _ in range(int(rng.integers(3, 7))):
        shape_color = _random_color(rng).tolist()
        cx = int(rng.integers(w // 8, w - w // 8))
        cy = int(rng.integers(area_top + h // 16, area_bottom - h // 16))
        r = int(rng.integers(w // 14, w // 5))
        kind = int(rng.integers(0, 4))
        if kind == 0:
            cv2.circle(img, (cx, cy), r, shape_color, -1, cv2.LINE_AA)
        elif kind == 1:
            box = cv2.boxPoints(((cx, cy), (2 * r, r * rng.uniform(0.6, 1.6)), float(rng.uniform(0, 180))))
            cv2.fillConvexPoly(img, box.astype(np.int32), shape_color, cv2.LINE_AA)
        elif kind == 2:
            pts = np.array([[cx + r * np.cos(a), cy + r * np.sin(a)]
                            for a in rng.uniform(0, 2 * np.pi) + np.array([0, 2.1, 4.2])], np.int32)
            cv2.fillConvexPoly(img, pts, shape_color, cv2.LINE_AA)
        else:
            pts = np.cumsum(rng.integers(-r, r, size=(5, 2)), axis=0) + [cx, cy]
            cv2.polylines(img, [pts.astype(np.int32)], False, shape_color, max(2, w // 60), cv2.LINE_AA)
    _text_strokes(rng, img, w // 12, area_bottom + h // 30, w - w // 12, h - h // 12, max(5, h // 45), ink)
    cv2.rectangle(img, (0, 0), (w - 1, h - 1), _tinted(color, 0.5).tolist(), max(2, w // 80))
    return img.astype(np.float32)


def _draw_door(rng, color, size):
    """A panelled door: frame, four recessed panels with lit and shaded bevels, a
    lever handle with its rosette at about one metre, a kick plate."""
    w, h = size
    grain = periodic_noise(rng, (h, w), (40, 1.5))
    img = _modulate(_fill(size, color), grain, 0.05)
    light, dark = _tinted(color, 1.35).tolist(), _tinted(color, 0.55).tolist()
    margin, gap = w // 7, w // 10
    panel_w = (w - 2 * margin - gap) // 2
    rows = [(int(h * 0.08), int(h * 0.44)), (int(h * 0.58), int(h * 0.84))]
    for (y0, y1) in rows:
        for col in range(2):
            x0 = margin + col * (panel_w + gap)
            x1 = x0 + panel_w
            bevel = max(2, w // 40)
            cv2.rectangle(img, (x0, y0), (x1, y1), dark, bevel)
            cv2.line(img, (x0 + bevel, y1 - bevel), (x1 - bevel, y1 - bevel), light, max(1, bevel // 2))
            cv2.line(img, (x1 - bevel, y0 + bevel), (x1 - bevel, y1 - bevel), light, max(1, bevel // 2))
    handle_y = int(h * (1 - 1000 / 2100))
    handle_x = w - margin // 2 - w // 20
    metal = (190, 190, 195)
    cv2.circle(img, (handle_x, handle_y), max(3, w // 28), metal, -1, cv2.LINE_AA)
    cv2.rectangle(img, (handle_x - w // 6, handle_y - max(2, w // 70)), (handle_x, handle_y + max(2, w // 70)), metal, -1)
    cv2.rectangle(img, (handle_x - w // 6, handle_y + max(2, w // 70)), (handle_x, handle_y + max(3, w // 50)), (90, 90, 95), -1)
    cv2.circle(img, (handle_x, handle_y + w // 9), max(2, w // 60), (60, 60, 60), -1, cv2.LINE_AA)
    plate_top = int(h * 0.92)
    img[plate_top:] = np.array([150, 152, 156], np.float32)
    img[plate_top:plate_top + 2] = 90
    if rng.random() < 0.7:
        sx0, sy0 = int(w * 0.35), int(h * 0.50)
        cv2.rectangle(img, (sx0, sy0), (sx0 + w // 3, sy0 + h // 25), (235, 235, 235), -1)
        _text_strokes(rng, img, sx0 + 2, sy0 + 1, sx0 + w // 3 - 2, sy0 + h // 25 - 1, max(4, h // 120), (40, 40, 40))
    cv2.rectangle(img, (0, 0), (w - 1, h - 1), dark, max(2, w // 50))
    return img


def _draw_window(rng, color, size):
    """A window: thick frame, mullions, bright sky panes (the surface colour) with
    clouds, the tops of trees and a building across the street."""
    w, h = size
    yy = np.linspace(0, 1, h, dtype=np.float32)[:, None, None]
    sky_top = np.clip(color * 1.05, 0, 255)
    sky_low = np.clip(color * 0.35 + 170, 0, 255)
    img = np.broadcast_to(sky_top * (1 - yy) + sky_low * yy, (h, w, 3)).astype(np.float32).copy()
    clouds = periodic_noise(rng, (h, w), (10, 30))
    img += 30 * np.clip(clouds, 0, None)[:, :, None]
    building = _random_color(rng, 90, 170).tolist()
    bx = int(rng.integers(0, w // 2))
    by = int(h * rng.uniform(0.45, 0.6))
    cv2.rectangle(img, (bx, by), (bx + int(w * rng.uniform(0.3, 0.6)), h), building, -1)
    for wy in range(by + 8, h - 6, 18):
        for wx in range(bx + 6, bx + int(w * 0.5), 16):
            cv2.rectangle(img, (wx, wy), (wx + 7, wy + 9), _tinted(np.array(building), 0.6).tolist(), -1)
    trees = periodic_noise(rng, (h, w), (6, 6))
    line = h * 0.72 + 14 * periodic_noise(rng, (1, w), (1, 12))[0]
    tree_mask = (np.arange(h)[:, None] > line[None, :] - 8 * trees)
    img[tree_mask] = np.array([40, 90, 55], np.float32) * (1 + 0.25 * trees[tree_mask])[:, None]
    frame = np.array([225, 228, 230], np.float32) * (0.85 + 0.15 * rng.random())
    border = max(4, w // 18)
    cv2.rectangle(img, (0, 0), (w - 1, h - 1), frame.tolist(), border)
    columns = int(rng.integers(2, 4))
    for c in range(1, columns):
        x = int(c * w / columns)
        cv2.line(img, (x, 0), (x, h), frame.tolist(), max(3, border // 2))
    cv2.line(img, (0, int(h * 0.33)), (w, int(h * 0.33)), frame.tolist(), max(3, border // 2))
    img[h - border:] = frame * 0.8
    img[h - border:h - border + 2] = frame * 0.55
    return img


def _draw_plain(rng, color, size):
    """Painted plaster: the colour with faint blotches and a fine roller grain."""
    w, h = size
    blotch = periodic_noise(rng, (h, w), (30, 30))
    grain = periodic_noise(rng, (h, w), (1.0, 1.0))
    return _modulate(_fill(size, color), 0.03 * blotch + 0.015 * grain, 1.0)


def _draw_fabric(rng, color, size):
    """Woven upholstery: a fine over-under weave, a coarser stitched seam grid and
    a pile that shades in patches."""
    w, h = size
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    period = 6.0
    weave = np.sin(2 * np.pi * xx / period) * np.sin(2 * np.pi * yy / period)
    pile = periodic_noise(rng, (h, w), (8, 8))
    img = _modulate(_fill(size, color), 0.10 * weave + 0.10 * pile, 1.0)
    seam = _tinted(color, 0.45).tolist()
    step = w // 2
    for k in range(2):
        cv2.line(img, (k * step + step // 2, 0), (k * step + step // 2, h), seam, 2)
        cv2.line(img, (0, k * step + step // 2), (w, k * step + step // 2), seam, 2)
    return img


def _draw_metal(rng, color, size):
    """Brushed sheet metal: streaks along the brushing, a seam with a lit edge at
    the tile border, screws near the corners, a few vent slots."""
    w, h = size
    streaks = periodic_noise(rng, (h, w), (0.7, 40))
    sheen = periodic_noise(rng, (h, w), (60, 60))
    img = _modulate(_fill(size, color), 0.06 * streaks + 0.08 * sheen, 1.0)
    seam = max(2, w // 64)
    img[:seam] *= 0.45
    img[seam:2 * seam] *= 1.35
    img[:, :seam] *= 0.5
    img[:, seam:2 * seam] *= 1.3
    for sx, sy in ((w // 10, h // 10), (w - w // 10, h // 10), (w // 10, h - h // 10), (w - w // 10, h - h // 10)):
        r = max(2, w // 50)
        cv2.circle(img, (sx, sy), r, _tinted(color, 0.5).tolist(), -1, cv2.LINE_AA)
        cv2.line(img, (sx - r, sy), (sx + r, sy), _tinted(color, 1.4).tolist(), 1, cv2.LINE_AA)
    if rng.random() < 0.6:
        slots = int(rng.integers(3, 7))
        x0 = int(w * rng.uniform(0.25, 0.45))
        y0 = int(h * rng.uniform(0.3, 0.5))
        for k in range(slots):
            y = y0 + k * max(5, h // 24)
            cv2.rectangle(img, (x0, y), (x0 + w // 3, y + max(2, h // 70)), _tinted(color, 0.3).tolist(), -1)
    return img


def _draw_tiles(rng, color, size):
    """Square floor or ceiling tiles, four by four per texture tile, each with its
    own tint and a speckle, separated by grout lines."""
    w, h = size
    n = 4
    grout = _tinted(color, 0.62)
    img = _fill(size, grout)
    grout_px = max(2, w // 128)
    speckle = periodic_noise(rng, (h, w), (0.9, 0.9))
    for row in range(n):
        for col in range(n):
            x0, y0 = col * w // n + grout_px, row * h // n + grout_px
            x1, y1 = (col + 1) * w // n - 1, (row + 1) * h // n - 1
            tint = 1.0 + rng.normal(0, 0.05) + rng.normal(0, 0.008, size=3)
            img[y0:y1 + 1, x0:x1 + 1] = _tinted(color, tint)
    return _modulate(img, speckle, 0.05)


def _draw_carpet(rng, color, size):
    """Office carpet tiles: a dense speckled pile, two tufts of colour, and the
    seams of square carpet tiles laid with alternating pile direction."""
    w, h = size
    speckle = periodic_noise(rng, (h, w), (0.8, 0.8))
    mottle = periodic_noise(rng, (h, w), (6, 6))
    img = _modulate(_fill(size, color), 0.12 * speckle + 0.06 * mottle, 1.0)
    fleck = _tinted(color, rng.uniform(0.4, 0.7)).astype(np.float32)
    img[speckle > 1.8] = fleck
    half = w // 2
    for row in range(2):
        for col in range(2):
            if (row + col) % 2:
                img[row * half:(row + 1) * half, col * half:(col + 1) * half] *= 0.93
    return img


KINDS: dict[str, TextureKind] = {
    k.name: k
    for k in (
        TextureKind("brick", (512, 512), 4.0, False, _draw_brick),
        TextureKind("wood", (256, 256), 1.0, False, _draw_wood),
        TextureKind("shelves", (256, 256), 1.0, False, _draw_shelves),
        TextureKind("poster", (256, 320), 1.0, True, _draw_poster),
        TextureKind("door", (192, 448), 1.0, True, _draw_door),
        TextureKind("window", (320, 300), 1.0, True, _draw_window),
        TextureKind("plain", (128, 128), 1.0, False, _draw_plain),
        TextureKind("fabric", (192, 192), 1.0, False, _draw_fabric),
        TextureKind("metal", (256, 256), 1.0, False, _draw_metal),
        TextureKind("tiles", (512, 512), 4.0, False, _draw_tiles),
        TextureKind("carpet", (256, 256), 2.0, False, _draw_carpet),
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
