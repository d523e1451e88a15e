"""The texture painter's brushes: a smooth periodic noise field and the small
drawing steps every kind of texture is made of (tints, fills, brightness
modulation, rectangles that wrap around a periodic tile's edges, text-like
strokes). Images are float32 H x W x 3 BGR until ``textures`` clips them.
"""

from __future__ import annotations

import cv2
import numpy as np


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


def tinted(color: np.ndarray, factor: float | np.ndarray) -> np.ndarray:
    return np.clip(color * factor, 0, 255)


def fill(size: tuple[int, int], color: np.ndarray) -> np.ndarray:
    w, h = size
    return np.broadcast_to(color.astype(np.float32), (h, w, 3)).copy()


def modulate(image: np.ndarray, field: np.ndarray, amount: float) -> np.ndarray:
    """Multiply brightness by ``1 + amount * field``."""
    return image * (1.0 + amount * field)[:, :, None]


def random_color(rng: np.random.Generator, lo: int = 30, hi: int = 230) -> np.ndarray:
    return rng.integers(lo, hi, size=3).astype(np.float32)


def wrap_rect(img: np.ndarray, x0: int, y0: int, x1: int, y1: int, color) -> None:
    """A filled rectangle that wraps around the tile's edges (periodic tiles)."""
    h, w = img.shape[:2]
    for dx in (-w, 0, w):
        for dy in (-h, 0, h):
            cv2.rectangle(img, (x0 + dx, y0 + dy), (x1 + dx, y1 + dy), color, -1)


def text_strokes(rng: np.random.Generator, img: np.ndarray, x0: int, y0: int, x1: int, y1: int,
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
