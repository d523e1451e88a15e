"""The material textures: surfaces whose look is mostly their grain (painted
plaster, woven fabric, brushed metal, floor tiles, carpet). Each ``draw_*``
takes ``(rng, colour, (width, height))`` and returns a float32 BGR tile;
``textures`` names them and lays them on faces.
"""

from __future__ import annotations

import cv2
import numpy as np

from sim.texture_brushes import fill, modulate, periodic_noise, tinted


def draw_plain(rng, color, size):
    """Painted plaster: the colour with faint blotches and a fine roller grain."""
    w, h = size
    blotch = periodic_noise(rng, (h, w), (30, 30))
    grain = periodic_noise(rng, (h, w), (1.0, 1.0))
    return modulate(fill(size, color), 0.03 * blotch + 0.015 * grain, 1.0)


def draw_fabric(rng, color, size):
    """Woven upholstery: a fine over-under weave, a coarser stitched seam grid and
    a pile that shades in patches."""
    w, h = size
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    period = 6.0
    weave = np.sin(2 * np.pi * xx / period) * np.sin(2 * np.pi * yy / period)
    pile = periodic_noise(rng, (h, w), (8, 8))
    img = modulate(fill(size, color), 0.10 * weave + 0.10 * pile, 1.0)
    seam = tinted(color, 0.45).tolist()
    step = w // 2
    for k in range(2):
        cv2.line(img, (k * step + step // 2, 0), (k * step + step // 2, h), seam, 2)
        cv2.line(img, (0, k * step + step // 2), (w, k * step + step // 2), seam, 2)
    return img


def draw_metal(rng, color, size):
    """Brushed sheet metal: streaks along the brushing, a seam with a lit edge at
    the tile border, screws near the corners, a few vent slots."""
    w, h = size
    streaks = periodic_noise(rng, (h, w), (0.7, 40))
    sheen = periodic_noise(rng, (h, w), (60, 60))
    img = modulate(fill(size, color), 0.06 * streaks + 0.08 * sheen, 1.0)
    seam = max(2, w // 64)
    img[:seam] *= 0.45
    img[seam:2 * seam] *= 1.35
    img[:, :seam] *= 0.5
    img[:, seam:2 * seam] *= 1.3
    for sx, sy in ((w // 10, h // 10), (w - w // 10, h // 10), (w // 10, h - h // 10), (w - w // 10, h - h // 10)):
        r = max(2, w // 50)
        cv2.circle(img, (sx, sy), r, tinted(color, 0.5).tolist(), -1, cv2.LINE_AA)
        cv2.line(img, (sx - r, sy), (sx + r, sy), tinted(color, 1.4).tolist(), 1, cv2.LINE_AA)
    if rng.random() < 0.6:
        slots = int(rng.integers(3, 7))
        x0 = int(w * rng.uniform(0.25, 0.45))
        y0 = int(h * rng.uniform(0.3, 0.5))
        for k in range(slots):
            y = y0 + k * max(5, h // 24)
            cv2.rectangle(img, (x0, y), (x0 + w // 3, y + max(2, h // 70)), tinted(color, 0.3).tolist(), -1)
    return img


def draw_tiles(rng, color, size):
    """Square floor or ceiling tiles, four by four per texture tile, each with its
    own tint and a speckle, separated by grout lines."""
    w, h = size
    n = 4
    grout = tinted(color, 0.62)
    img = fill(size, grout)
    grout_px = max(2, w // 128)
    speckle = periodic_noise(rng, (h, w), (0.9, 0.9))
    for row in range(n):
        for col in range(n):
            x0, y0 = col * w // n + grout_px, row * h // n + grout_px
            x1, y1 = (col + 1) * w // n - 1, (row + 1) * h // n - 1
            tint = 1.0 + rng.normal(0, 0.05) + rng.normal(0, 0.008, size=3)
            img[y0:y1 + 1, x0:x1 + 1] = tinted(color, tint)
    return modulate(img, speckle, 0.05)


def draw_carpet(rng, color, size):
    """Office carpet tiles: a dense speckled pile, two tufts of colour, and the
    seams of square carpet tiles laid with alternating pile direction."""
    w, h = size
    speckle = periodic_noise(rng, (h, w), (0.8, 0.8))
    mottle = periodic_noise(rng, (h, w), (6, 6))
    img = modulate(fill(size, color), 0.12 * speckle + 0.06 * mottle, 1.0)
    fleck = tinted(color, rng.uniform(0.4, 0.7)).astype(np.float32)
    img[speckle > 1.8] = fleck
    half = w // 2
    for row in range(2):
        for col in range(2):
            if (row + col) % 2:
                img[row * half:(row + 1) * half, col * half:(col + 1) * half] *= 0.93
    return img
