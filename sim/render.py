"""The simulated webcam: what the robot's camera sees from a true pose.

Why it is built this way:

* Everything that does not depend on the pose is baked once (``sim.scene``): every
  face side, the floor, the ceiling and the obstacle tops become textures with their
  lighting baked in, packed into one (4-channel: OpenCV's fast path) atlas.
* Per frame, one ray per column finds the vertical spans of the faces that column
  sees (``sim.spans``), cutting it into runs of rows showing one surface; per-pixel
  texture coordinates are then ``np.repeat``-ed from per-run values, with no
  per-pixel loop per layer, and the frame is one ``cv2.remap`` from the atlas.
* The camera's tilt is a pure rotation: the level picture is rendered on a slightly
  larger canvas and turned into the tilted one by the exact homography K R K^-1
  (``sim.pinhole``), precomputed as fixed-point maps for a second remap.
* The thesis's camera noise (section 3.3) comes last (``sim.camera_noise``): shot
  noise whose variance grows with intensity, amplifier (read) noise strongest in the
  blue channel, and a radial motion blur while the robot drives.

Units: millimetres, degrees, seconds; images H x W x 3 uint8 BGR. ``render`` changes
no state, so threads may share one Renderer.
"""

from __future__ import annotations

import math
import struct

import cv2
import numpy as np

from sim.bake import MAX_LEVELS
from sim.camera_noise import CameraNoise, SensorNoise, radial_motion_blur
from sim.errors import SimError
from sim.pinhole import PinholeCamera
from sim.scene import BakedScene
from sim.spans import SpanCaster, Spans, column_runs
from sim.world import World

FAR_MM = 100_000.0  # the floor and ceiling end here [mm]

__all__ = ["CameraNoise", "PinholeCamera", "Renderer", "radial_motion_blur"]


def _frame_seed(seed: int, values: tuple[float, ...]) -> list[int]:
    return [int(seed) & 0xFFFFFFFF] + [struct.unpack("<Q", struct.pack("<d", float(v)))[0] for v in values]


class Renderer:
    """Renders a World through its camera mount; see the module docstring.

    ``width_px``/``height_px`` default to the world's camera; ``seed`` makes the
    noise of every (pose, time) reproducible; ``noise=None`` renders pictures
    without noise and motion blur (for comparing views). Building one bakes every texture (well under a
    second for the default world); ``render`` then costs a few milliseconds."""

    def __init__(self, world: World, width_px: int | None = None, height_px: int | None = None, seed: int = 0,
                 noise: CameraNoise | None = CameraNoise()) -> None:
        mount = world.camera
        self.world = world
        self.seed = int(seed)
        self.noise = noise
        self.camera = PinholeCamera.create(width_px or mount.width_px, height_px or mount.height_px,
                                           mount.hfov_deg, mount.tilt_deg)
        self.mount_height_mm = float(mount.height_mm)
        self.mount_forward_mm = float(mount.forward_mm)
        # driving straight ahead, the view expands from the horizon point ahead
        self._expansion_centre = (self.camera.width_px / 2,
                                  self.camera.height_px / 2 - self.camera.focal_px * math.tan(math.radians(mount.tilt_deg)))
        self._scene = BakedScene(world, self.mount_height_mm)
        self._atlas, self._table = self._scene.atlas, self._scene.table
        self._prepare_pixels()
        self._spans = SpanCaster(self._scene, self.camera, self._col_offset)

    # -- per-pixel constants -------------------------------------------------------
    def _prepare_pixels(self) -> None:
        """Everything per canvas pixel that does not depend on the pose. The canvas
        is stored transposed, (column, row), so that each image column, the unit of
        the ray casting, is contiguous in memory."""
        cam = self.camera
        w, h, f = cam.canvas_w, cam.canvas_h, cam.focal_px
        self._col_offset = (cam.canvas_cx - (np.arange(w) + 0.5)) / f  # leftwards per forward [mm/mm]
        below = np.arange(h, dtype=np.float64) + 0.5 - cam.canvas_cy  # rows under the horizon [px]
        ceiling_rise = self.world.ceiling_height_mm - self.mount_height_mm
        with np.errstate(divide="ignore"):
            floor_depth = np.where(below > 0, self.mount_height_mm * f / below, np.inf)
            ceiling_depth = np.where(below < 0, ceiling_rise * f / -below, np.inf) if ceiling_rise > 0 else np.inf
        depth = np.minimum(np.minimum(floor_depth, ceiling_depth), FAR_MM)  # forward distance [mm]
        is_floor = (below >= 0) | (ceiling_rise <= 0)
        self._plane_forward = np.ascontiguousarray(np.broadcast_to(depth[None, :], (w, h)), np.float32)
        self._plane_left = (self._col_offset[:, None] * depth[None, :]).astype(np.float32)
        self._row_index = np.ascontiguousarray(np.broadcast_to(np.arange(h, dtype=np.float32)[None, :], (w, h)))
        # mip level per pixel: footprint of one pixel on the plane, across and along the view
        height_above = np.where(is_floor, self.mount_height_mm, max(ceiling_rise, 1.0))
        ray_len = np.sqrt(1.0 + self._col_offset**2)[:, None]
        footprint = (depth / f * np.sqrt(np.maximum(depth / height_above, 1.0)))[None, :] * ray_len
        x0, y0, x1, y1 = self._scene.plane_bounds
        self._plane_x = np.empty((2, w, h), np.float32)  # texel x = [0] * world x + [1]
        self._plane_y = np.empty((2, w, h), np.float32)
        rows_of = np.broadcast_to(is_floor[None, :], (w, h))
        for entry, where in ((self._scene.floor_entry, rows_of), (self._scene.ceiling_entry, ~rows_of)):
            texel_mm = (x1 - x0) / self._table[entry, 0, 2]
            level = _mip_level(footprint / texel_mm)
            tx0, ty0, tw, th = (self._table[entry, :, i][level] for i in range(4))
            sx, sy = tw / (x1 - x0), th / (y1 - y0)
            self._plane_x[0][where] = sx[where]
            self._plane_x[1][where] = (tx0 - 0.5 - sx * x0)[where]
            self._plane_y[0][where] = sy[where]
            self._plane_y[1][where] = (ty0 - 0.5 - sy * y0)[where]
        # output pixel -> transposed canvas position, as fixed-point maps for one remap
        self._tilt_maps = None
        if cam.homography is not None:
            ys, xs = np.mgrid[0:cam.height_px, 0:cam.width_px].astype(np.float64)
            p = np.stack([xs, ys, np.ones_like(xs)], axis=-1) @ cam.homography.T
            canvas_x = (p[..., 0] / p[..., 2]).astype(np.float32)
            canvas_y = (p[..., 1] / p[..., 2]).astype(np.float32)
            self._tilt_maps = cv2.convertMaps(canvas_y, canvas_x, cv2.CV_16SC2)
        self._sensor = SensorNoise(self.noise, cam.height_px, cam.width_px, self.seed) if self.noise else None

    # -- one frame -----------------------------------------------------------------
    def render(self, pose_true: tuple[float, float, float], t_s: float = 0.0, moving_speed_mm_s: float = 0.0,
               rng: np.random.Generator | None = None) -> np.ndarray:
        """The camera picture from the robot's true pose (x_mm, y_mm, theta_deg) at
        time ``t_s`` while driving at ``moving_speed_mm_s``. Without ``rng`` the noise
        is a function of (seed, pose, time, speed) alone."""
        x, y, theta = (float(v) for v in pose_true)
        t_s, moving_speed_mm_s = float(t_s), float(moving_speed_mm_s)
        image = self.render_clean((x, y, theta), t_s)
        if self.noise is None:
            return image
        if moving_speed_mm_s:
            image = radial_motion_blur(image, moving_speed_mm_s, self.noise, self._expansion_centre)
        if rng is None:
            rng = np.random.default_rng(_frame_seed(self.seed, (x, y, theta, t_s, moving_speed_mm_s)))
        return self._sensor.apply(image, rng)

    def render_clean(self, pose_true: tuple[float, float, float], t_s: float = 0.0) -> np.ndarray:
        """The noise-free, blur-free picture (to compare views)."""
        x, y, theta = (float(v) for v in pose_true)
        if not all(math.isfinite(v) for v in (x, y, theta, t_s)):
            raise SimError(f"cannot render from pose {pose_true!r} at t={t_s!r} s: every number must be finite")
        c, s = math.cos(math.radians(theta)), math.sin(math.radians(theta))
        cam = (x + self.mount_forward_mm * c, y + self.mount_forward_mm * s)
        spans = self._spans.visible_spans(cam, c, s, t_s)
        canvas = self._draw(cam, c, s, spans)  # transposed, BGRA
        if self._tilt_maps is not None:
            image = cv2.remap(canvas, self._tilt_maps[0], self._tilt_maps[1], cv2.INTER_LINEAR,
                              borderMode=cv2.BORDER_REPLICATE)
        else:
            image = cv2.transpose(canvas)
        return cv2.cvtColor(image, cv2.COLOR_BGRA2BGR)

    def _draw(self, cam, c, s, spans: Spans) -> np.ndarray:
        camera = self.camera
        w, h, f, cy = camera.canvas_w, camera.canvas_h, camera.focal_px, camera.canvas_cy
        # floor and ceiling under everything
        world_x = cv2.addWeighted(self._plane_forward, c, self._plane_left, -s, cam[0])
        world_y = cv2.addWeighted(self._plane_forward, s, self._plane_left, c, cam[1])
        bx0, by0, bx1, by1 = self._scene.plane_bounds
        map_x = np.clip(world_x, bx0, bx1)
        map_y = np.clip(world_y, by0, by1)
        map_x *= self._plane_x[0]
        map_x += self._plane_x[1]
        map_y *= self._plane_y[0]
        map_y += self._plane_y[1]
        n = spans.n
        if n == 0:
            return cv2.remap(self._atlas, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        faces = spans.faces
        k_face = spans.face
        length, top, bottom = faces.length[k_face], faces.top[k_face], faces.bottom[k_face]
        entry = faces.entry[k_face, spans.side.astype(np.int64)]
        # mip level from the pixel's footprint on the face, across and along
        ray_len = np.sqrt(1.0 + self._col_offset**2)[:, None]
        cos_inc = np.abs(spans.denom) / np.maximum(ray_len * length, 1e-9)
        footprint = spans.depth / f * np.sqrt(ray_len / np.maximum(cos_inc, 0.05))
        level = _mip_level(footprint * self._table[entry, 0, 2] / np.maximum(length, 1e-9))
        tx0, ty0, tw, th = (self._table[entry, level, i] for i in range(4))
        sx = tw / np.maximum(length, 1e-9)
        sy = th / np.maximum(top - bottom, 1e-9)
        # texel = (ux, a * row + b) along each column of a face
        table = np.zeros((3, w, n + 1), np.float32)
        table[0, :, :n] = tx0 + spans.along * length * sx - 0.5
        slope = sy * spans.depth / f
        table[1, :, :n] = slope
        table[2, :, :n] = ty0 - 0.5 + sy * (top - self.mount_height_mm) - slope * (cy - 0.5)
        label, lengths = column_runs(spans.first_row, spans.end_row, n, h)
        run = (label + (n + 1) * np.arange(w)[:, None]).ravel()  # (column, layer) of each run, flat
        flat_lengths = lengths.ravel()
        run_face = np.zeros((w, n + 1), np.uint8)
        run_face[:, :n] = spans.is_face
        on_face = np.repeat(run_face.ravel()[run], flat_lengths).reshape(w, h)
        values = np.repeat(table.reshape(3, -1)[:, run], flat_lengths, axis=1).reshape(3, w, h)
        face_y = values[1]
        face_y *= self._row_index
        face_y += values[2]
        cv2.copyTo(values[0], on_face, map_x)
        cv2.copyTo(face_y, on_face, map_y)
        if spans.is_top.any():
            self._map_tops(spans, label, flat_lengths, world_x, world_y, cam, map_x, map_y)
        return cv2.remap(self._atlas, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)

    def _map_tops(self, spans, label, flat_lengths, world_x, world_y, cam, map_x, map_y) -> None:
        """Texture coordinates on obstacle tops, for the few pixels that show one."""
        n, w = spans.n, label.shape[0]
        run_layer = label.ravel()
        run_col = np.repeat(np.arange(w), label.shape[1])
        run_is_top = np.zeros(len(run_layer), bool)
        inside = run_layer < n
        run_is_top[inside] = spans.is_top[run_col[inside], run_layer[inside]]
        run_of_pixel = np.repeat(np.arange(len(run_layer), dtype=np.int32), flat_lengths)
        pixels = np.flatnonzero(run_is_top[run_of_pixel])
        if not len(pixels):
            return
        runs = run_of_pixel[pixels]
        col, layer = run_col[runs], run_layer[runs]
        j = spans.top[col, layer]
        ratio = (self.mount_height_mm - self._scene.top_heights[j]) / self.mount_height_mm
        px = cam[0] + ratio * (world_x.ravel()[pixels] - cam[0])
        py = cam[1] + ratio * (world_y.ravel()[pixels] - cam[1])
        entries = self._scene.top_entry_ids[j]
        bounds = self._scene.top_bounds[j]
        width = np.maximum(bounds[:, 2] - bounds[:, 0], 1e-9)
        height = np.maximum(bounds[:, 3] - bounds[:, 1], 1e-9)
        footprint = spans.depth[col, layer] / self.camera.focal_px
        level = _mip_level(footprint * self._table[entries, 0, 2] / width)
        tx0, ty0, tw, th = (self._table[entries, level, i] for i in range(4))
        px = np.clip(px, bounds[:, 0], bounds[:, 2])
        py = np.clip(py, bounds[:, 1], bounds[:, 3])
        map_x.ravel()[pixels] = tx0 - 0.5 + (px - bounds[:, 0]) * tw / width
        map_y.ravel()[pixels] = ty0 - 0.5 + (py - bounds[:, 1]) * th / height


def _mip_level(texels_per_pixel: np.ndarray) -> np.ndarray:
    """The pyramid level whose texels are about one pixel wide."""
    return np.clip(np.floor(np.log2(np.maximum(texels_per_pixel, 1e-6)) + 0.5), 0, MAX_LEVELS - 1).astype(np.int64)

