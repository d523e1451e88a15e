"""The webcam's sensor noise and motion blur (thesis section 3.3), applied last to
every rendered picture. Units: 8-bit intensity levels, millimetres, seconds."""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class CameraNoise:
    """The webcam's sensor noise (thesis section 3.3), in 8-bit intensity levels.

    Per pixel and channel the variance is ``shot_gain * I + read_sigma^2``: shot
    noise grows with the square root of intensity, amplifier noise is constant and
    strongest in the blue channel. ``exposure_s`` and ``blur_depth_mm`` set the
    motion blur: driving at v mm/s for one exposure enlarges the view of things
    ``blur_depth_mm`` away by v * exposure / depth."""

    shot_gain: float = 0.09  # [levels^2 per level]
    read_sigma_bgr: tuple[float, float, float] = (2.4, 1.6, 1.7)  # [levels]
    exposure_s: float = 1 / 30  # [s]
    blur_depth_mm: float = 1500.0  # [mm]


class SensorNoise:
    """Applies ``CameraNoise`` to pictures of one size, fast enough for every frame.

    The per-intensity deviation is a lookup table, and the normal samples are a
    window into a bank of two pictures' worth drawn once from the seed; each frame
    starts its window at a random offset. Neighbouring pixels stay independent and a
    frame's noise is still a function of its own random state."""

    def __init__(self, noise: CameraNoise, height_px: int, width_px: int, seed: int) -> None:
        self.noise = noise
        self.size = height_px * width_px * 3
        self.shape = (height_px, width_px, 3)
        bank_rng = np.random.default_rng([int(seed) & 0xFFFFFFFF, 0x5E05])
        self._bank = bank_rng.standard_normal(2 * self.size, dtype=np.float32)
        levels = np.arange(256, dtype=np.float64)[:, None]
        read = np.asarray(noise.read_sigma_bgr, np.float64)[None, :]
        self._sigma_lut = np.sqrt(noise.shot_gain * levels + read**2).astype(np.float32).reshape(256, 1, 3)

    def apply(self, image: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        offset = int(rng.integers(0, self.size))
        normal = self._bank[offset:offset + self.size].reshape(self.shape)
        sigma = cv2.LUT(image, self._sigma_lut)
        cv2.multiply(sigma, normal, sigma)
        return cv2.add(image, sigma, dtype=cv2.CV_8U)


def radial_motion_blur(image: np.ndarray, speed_mm_s: float, noise: CameraNoise, centre: tuple[float, float]) -> np.ndarray:
    """Driving forward during the exposure smears the picture away from the centre
    of expansion; averaged zoomed copies approximate that smear."""
    growth = abs(speed_mm_s) * noise.exposure_s / noise.blur_depth_mm
    h, w = image.shape[:2]
    smear_px = growth * math.hypot(w, h) / 2
    if smear_px < 0.5:
        return image
    taps = int(min(8, max(2, math.ceil(smear_px))))
    acc = image.astype(np.float32)
    cx, cy = centre
    for k in range(1, taps):
        s = 1.0 + growth * k / (taps - 1)
        m = np.array([[s, 0, (1 - s) * cx], [0, s, (1 - s) * cy]], np.float32)
        acc += cv2.warpAffine(image, m, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return (acc * (1.0 / taps) + 0.5).astype(np.uint8)
