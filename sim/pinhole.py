"""The simulated webcam's optics: a pinhole camera, level or tilted.

A tilted camera is rendered on a slightly larger level canvas and turned into the
tilted picture by the exact homography K R K^-1 (see ``sim.render``).
Units: pixels, degrees."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim.errors import SimError


@dataclass(frozen=True)
class PinholeCamera:
    """The output camera (tilted) and the level canvas it is rendered from.

    Pixel centres are at (c + 0.5, r + 0.5); image x grows to the right, y down.
    ``homography`` maps output pixel coordinates to level-canvas coordinates."""

    width_px: int
    height_px: int
    focal_px: float
    canvas_w: int
    canvas_h: int
    canvas_cx: float
    canvas_cy: float
    homography: np.ndarray | None  # None: the camera is level, the canvas is the picture

    @staticmethod
    def create(width_px: int, height_px: int, hfov_deg: float, tilt_deg: float) -> "PinholeCamera":
        if width_px < 8 or height_px < 8:
            raise SimError(f"camera picture {width_px} x {height_px} px is too small; use at least 8 x 8")
        if not 0 < hfov_deg < 170:
            raise SimError(f"camera hfov {hfov_deg} deg is not usable; give 0 < hfov_deg < 170")
        f = (width_px / 2) / math.tan(math.radians(hfov_deg) / 2)
        cx, cy = width_px / 2, height_px / 2
        if abs(tilt_deg) < 1e-6:
            return PinholeCamera(width_px, height_px, f, width_px, height_px, cx, cy, None)
        tau = math.radians(tilt_deg)
        # columns: the tilted camera's right, down and forward axes in level-camera coordinates
        rotation = np.array([[1.0, 0.0, 0.0],
                             [0.0, math.cos(tau), math.sin(tau)],
                             [0.0, -math.sin(tau), math.cos(tau)]])
        k_out_inv = np.array([[1 / f, 0, -cx / f], [0, 1 / f, -cy / f], [0, 0, 1]])
        corners = np.array([[0, 0, 1], [width_px, 0, 1], [0, height_px, 1], [width_px, height_px, 1]], float)
        rays = (rotation @ k_out_inv @ corners.T).T
        if np.any(rays[:, 2] <= 0):
            raise SimError(f"camera tilt {tilt_deg} deg with hfov {hfov_deg} deg looks past straight down; use a smaller tilt")
        xs = f * rays[:, 0] / rays[:, 2]
        ys = f * rays[:, 1] / rays[:, 2]
        x_min, x_max = math.floor(xs.min()) - 1, math.ceil(xs.max()) + 1
        y_min, y_max = math.floor(ys.min()) - 1, math.ceil(ys.max()) + 1
        canvas_cx, canvas_cy = -float(x_min), -float(y_min)
        k_canvas = np.array([[f, 0, canvas_cx], [0, f, canvas_cy], [0, 0, 1]])
        # cv2 pixel coordinates put centres on integers: shift by half a pixel each way
        half = np.array([[1, 0, 0.5], [0, 1, 0.5], [0, 0, 1]])
        unhalf = np.array([[1, 0, -0.5], [0, 1, -0.5], [0, 0, 1]])
        homography = unhalf @ k_canvas @ rotation @ k_out_inv @ half
        return PinholeCamera(width_px, height_px, f, int(x_max - x_min), int(y_max - y_min),
                             canvas_cx, canvas_cy, homography)
