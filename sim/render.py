"""The simulated webcam: what the robot's camera sees from a true pose.

Why it is built this way:

* The robot stands on a flat floor and every wall, furniture side and person is a
  vertical quad, so a *level* pinhole camera sees each face as a vertical span in
  every image column. One numpy pass intersects all columns' rays with all faces;
  each face covers only its own rows [top, bottom] and nearer spans win, so a 500 mm
  arena wall hides only the lower part of the lab behind it. Sorting the span ends
  cuts every column into runs of rows showing one surface; per-pixel values are
  then ``np.repeat``-ed from per-run values, with no per-pixel loop per layer.
* Everything that does not depend on the pose is done once: every face side gets a
  texture image with its lighting baked in (tiles from ``sim.textures``, Lambert
  shading from the lights), with a mip-map pyramid against aliasing, all packed into
  one (4-channel: OpenCV's fast path) atlas. A frame is then a per-pixel
  texture-coordinate map and one ``cv2.remap`` from the atlas. Floor, ceiling and
  obstacle tops are baked the same way, in world coordinates.
* The camera's tilt is a pure rotation: the level picture is rendered on a slightly
  larger canvas and turned into the tilted one by the exact homography K R K^-1,
  precomputed as fixed-point maps for a second remap.
* The thesis's camera noise (section 3.3) comes last: shot noise whose variance
  grows with intensity, amplifier (read) noise strongest in the blue channel, and a
  radial motion blur while the robot drives.

Units: millimetres, degrees, seconds; images H x W x 3 uint8 BGR. ``render`` changes
no state, so threads may share one Renderer.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

import cv2
import numpy as np

from sim.bake import (  # noqa: F401  (re-exported: the renderer's baking lives in sim.bake)
    DIRECTIONAL_ELEVATION_DEG,
    LIGHTING_GRID_MM,
    MAX_LEVELS,
    POINT_LIGHT_REACH_MM,
    LightModel,
    TextureAtlas,
    _grid_centres,
    _lit,
    _person_texture,
    _plane_texture,
    _tiled,
    paint_patches,
)
from sim.errors import SimError
from sim.world import Surface, World

NEAR_MM = 20.0  # faces closer to the camera than this are not drawn [mm]
FAR_MM = 100_000.0  # the floor and ceiling end here [mm]
ATLAS_BUDGET_TEXELS = 14_000_000  # all baked textures together, level 0 [texels]
FACE_TEXEL_MM = 2.5  # texel size on faces the robot can touch [mm]
TEXEL_GROWTH_PER_MM = 1 / 400  # texels grow by this [mm] per mm of distance from the arena
FLOOR_TEXEL_MM = 6.0  # [mm]
CEILING_TEXEL_MM = 24.0  # [mm]
TOP_TEXEL_MM = 3.0  # obstacle tops [mm]
PERSON_TEXEL_MM = 4.0  # [mm]
FLOOR_MARGIN_MM = 1000.0  # floor and ceiling extend this far beyond the walls [mm]


# ----------------------------------------------------------------------------------
# The camera
# ----------------------------------------------------------------------------------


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


# ----------------------------------------------------------------------------------
# Noise
# ----------------------------------------------------------------------------------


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


# ----------------------------------------------------------------------------------
# The renderer
# ----------------------------------------------------------------------------------


def _point_in_convex(point: tuple[float, float], polygon: tuple[tuple[float, float], ...]) -> bool:
    n = len(polygon)
    sign = 0.0
    for i in range(n):
        (ax, ay), (bx, by) = polygon[i], polygon[(i + 1) % n]
        cross = (bx - ax) * (point[1] - ay) - (by - ay) * (point[0] - ax)
        if cross == 0:
            continue
        if sign == 0:
            sign = cross
        elif (cross > 0) != (sign > 0):
            return False
    return True


def _distance_to_rect(p0, p1, rect) -> float:
    """About the shortest distance [mm] between a segment and an axis-aligned
    rectangle (x_min, y_min, x_max, y_max), 0 if they touch; 65 samples along the
    segment are plenty for choosing a texel size."""
    x0, y0, x1, y1 = rect
    a, b = np.array(p0, float), np.array(p1, float)
    samples = a[None, :] + np.linspace(0.0, 1.0, 65)[:, None] * (b - a)[None, :]
    dx = np.maximum(np.maximum(x0 - samples[:, 0], 0.0), samples[:, 0] - x1)
    dy = np.maximum(np.maximum(y0 - samples[:, 1], 0.0), samples[:, 1] - y1)
    return float(np.hypot(dx, dy).min())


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
        self._light = LightModel(world.lights)
        # driving straight ahead, the view expands from the horizon point ahead
        self._expansion_centre = (self.camera.width_px / 2,
                                  self.camera.height_px / 2 - self.camera.focal_px * math.tan(math.radians(mount.tilt_deg)))
        self._prepare_scene()
        self._prepare_pixels()

    # -- baking -----------------------------------------------------------------------
    def _prepare_scene(self) -> None:
        world = self.world
        faces = world.faces(0.0)
        people = {p.name for p in world.people}
        static = [f for f in faces if f.key.split(":")[0] not in people]
        ends = np.array([[*f.p0, *f.p1] for f in faces] or [[0, 0, 1, 1]], float)
        x0, x1 = float(min(ends[:, 0].min(), ends[:, 2].min())), float(max(ends[:, 0].max(), ends[:, 2].max()))
        y0, y1 = float(min(ends[:, 1].min(), ends[:, 3].min())), float(max(ends[:, 1].max(), ends[:, 3].max()))
        self._inside = (x0 - 1.0, y0 - 1.0, x1 + 1.0, y1 + 1.0)
        # a face from the floor to this height hides all behind it
        self._scene_top_mm = max([world.ceiling_height_mm] + [f.top_mm for f in faces])
        self._plane_bounds = (x0 - FLOOR_MARGIN_MM, y0 - FLOOR_MARGIN_MM, x1 + FLOOR_MARGIN_MM, y1 + FLOOR_MARGIN_MM)

        # texel size: fine where the robot comes close, coarser far away, within budget
        wanted = [FACE_TEXEL_MM + _distance_to_rect(f.p0, f.p1, world.arena) * TEXEL_GROWTH_PER_MM for f in static]
        seen = [self._seen_sides(f) for f in static]
        area = sum(math.dist(f.p0, f.p1) * (f.top_mm - f.bottom_mm) / (m * m) * sum(sides)
                   for f, m, sides in zip(static, wanted, seen))
        bw, bh = self._plane_bounds[2] - self._plane_bounds[0], self._plane_bounds[3] - self._plane_bounds[1]
        area += bw * bh * (FLOOR_TEXEL_MM**-2 + CEILING_TEXEL_MM**-2)
        stretch = max(1.0, math.sqrt(area / ATLAS_BUDGET_TEXELS))

        atlas = TextureAtlas()
        n = len(static)
        entry = np.zeros((n, 2), np.int64)  # [face, 0]: seen from its right side, [face, 1]: from its left
        for i, (face, mm, sides) in enumerate(zip(static, wanted, seen)):
            entry[i] = self._bake_face_sides(atlas, face, mm * stretch, sides)
        p0 = np.array([f.p0 for f in static], float).reshape(n, 2)
        self._static_faces = _Faces(p0, np.array([f.p1 for f in static], float).reshape(n, 2) - p0,
                                    np.array([f.bottom_mm for f in static], float),
                                    np.array([f.top_mm for f in static], float), entry,
                                    np.array([f.one_sided for f in static], bool))
        self._tops = [t for t in world.tops() if t.height_mm < self.mount_height_mm - 1.0]
        top_entries, top_bounds = [], []
        for top in self._tops:
            entry_id, bounds = self._bake_top(atlas, top, TOP_TEXEL_MM * stretch)
            top_entries.append(entry_id)
            top_bounds.append(bounds)
        # all tops' polygon edges in one array; starts[j] is where top j's begin
        polys = [np.array(t.polygon, float) for t in self._tops]
        corners = np.concatenate(polys) if polys else np.zeros((0, 2))
        self._top_edges = (corners, np.concatenate([np.roll(p, -1, axis=0) - p for p in polys]) if polys else corners,
                           np.cumsum([0] + [len(p) for p in polys[:-1]]).astype(np.int64))
        self._top_heights = np.array([t.height_mm for t in self._tops], float)
        self._top_entry_ids = np.array(top_entries, np.int64)
        self._top_bounds = np.array(top_bounds, float).reshape(len(self._tops), 4)
        self._person_entries = {p.name: self._bake_person_sides(atlas, p, PERSON_TEXEL_MM * stretch) for p in world.people}
        self._floor_entry = atlas.add(self._bake_plane(world.floor, 0.0, FLOOR_TEXEL_MM * stretch, up=True))
        self._ceiling_entry = atlas.add(self._bake_plane(world.ceiling, world.ceiling_height_mm, CEILING_TEXEL_MM * stretch,
                                                         up=False))
        self._atlas, self._table = atlas.build()

    def _seen_sides(self, face) -> tuple[bool, bool]:
        """Whether the camera can ever see the face from its right, from its left:
        not from outside the scene, from inside an obstacle, or a solid's inside."""
        p0, p1 = np.array(face.p0, float), np.array(face.p1, float)
        edge = (p1 - p0) / max(math.dist(face.p0, face.p1), 1e-9)
        right, mid = np.array([edge[1], -edge[0]]), (p0 + p1) / 2
        sides = []
        for side in (right, -right):
            probe = mid + 30.0 * side
            inside = (self._inside[0] <= probe[0] <= self._inside[2] and self._inside[1] <= probe[1] <= self._inside[3])
            in_obstacle = any(_point_in_convex(tuple(probe), o.polygon) for o in self.world.obstacles if o.height_mm > 0)
            sides.append(inside and not in_obstacle and not (face.one_sided and sides))
        return sides[0], sides[1]

    def _bake_face_sides(self, atlas: TextureAtlas, face, mm_per_texel: float, seen: tuple[bool, bool]) -> tuple[int, int]:
        length = math.dist(face.p0, face.p1)
        height = face.top_mm - face.bottom_mm
        w_px = max(2, int(round(length / mm_per_texel))) if any(seen) else 2
        h_px = max(2, int(round(height / mm_per_texel))) if any(seen) else 2
        right_surface, left_surface = face.surface, face.surface_left or face.surface
        base = _tiled(right_surface, length, face.bottom_mm, face.top_mm, w_px, h_px)
        base_left = base if left_surface == right_surface else _tiled(left_surface, length, face.bottom_mm,
                                                                      face.top_mm, w_px, h_px)
        p0, p1 = np.array(face.p0, float), np.array(face.p1, float)
        edge = (p1 - p0) / max(length, 1e-9)
        right = np.array([edge[1], -edge[0]])
        us, nu = _grid_centres(length, w_px)
        zs, nz = _grid_centres(height, h_px)
        grid_xy = p0[None, None, :] + us[None, :, None] * edge[None, None, :]
        points = np.concatenate([np.broadcast_to(grid_xy, (nz, nu, 2)),
                                 (face.top_mm - zs)[:, None, None] * np.ones((nz, nu, 1))], axis=2).reshape(-1, 3)
        ids = []
        for side, image, visible in ((right, base, seen[0]), (-right, base_left, seen[1])):
            if not visible:
                ids.append(None)
                continue
            normals = np.broadcast_to(np.array([side[0], side[1], 0.0]), points.shape)
            shade = self._light.shade(points, normals).reshape(nz, nu, 3)
            ids.append(atlas.add(_lit(image, shade)))
        if ids[0] is None and ids[1] is None:
            ids[0] = atlas.add(base)
        return (ids[0] if ids[0] is not None else ids[1], ids[1] if ids[1] is not None else ids[0])

    def _bake_person_sides(self, atlas: TextureAtlas, person, mm_per_texel: float) -> np.ndarray:
        """A person is a prism that walks without turning, so each side keeps its
        normal: bake every side lit as if the person stood at the middle of the
        path (lamps brighten a walker only on average)."""
        poly = np.array(person.polygon_at(0.0), float)
        edges = np.roll(poly, -1, axis=0) - poly
        side_mm = float(np.linalg.norm(edges[0]))
        w_px = max(2, int(round(side_mm / mm_per_texel)))
        h_px = max(2, int(round(person.height_mm / mm_per_texel)))
        base = _person_texture(person.surface, side_mm, person.height_mm, w_px, h_px)
        centre = np.mean(np.array(person.path, float), axis=0)
        zs, nz = _grid_centres(person.height_mm, h_px)
        ids = []
        for edge in edges:
            normal = np.array([edge[1], -edge[0], 0.0]) / max(np.linalg.norm(edge), 1e-9)
            foot = centre + person.radius_mm * normal[:2]
            points = np.column_stack([np.full((nz, 2), foot), person.height_mm - zs])
            shade = self._light.shade(points, np.broadcast_to(normal, points.shape)).reshape(nz, 1, 3)
            ids.append(atlas.add(_lit(base, np.repeat(shade, 2, axis=1))))
        return np.array(ids, np.int64)

    def _plane_image(self, surface: Surface, bounds, height_mm: float, mm_per_texel: float, up: bool) -> np.ndarray:
        x0, y0, x1, y1 = bounds
        w_px = max(2, int(round((x1 - x0) / mm_per_texel)))
        h_px = max(2, int(round((y1 - y0) / mm_per_texel)))
        base = _plane_texture(surface, bounds, w_px, h_px)
        if up and height_mm == 0.0:
            base = paint_patches(base, self.world.floors + self.world.rugs, bounds)
        xs, nx = _grid_centres(x1 - x0, w_px)
        ys, ny = _grid_centres(y1 - y0, h_px)
        gx, gy = np.meshgrid(x0 + xs, y0 + ys)
        points = np.stack([gx, gy, np.full_like(gx, height_mm)], axis=2).reshape(-1, 3)
        normals = np.broadcast_to(np.array([0.0, 0.0, 1.0 if up else -1.0]), points.shape)
        shade = self._light.shade(points, normals).reshape(ny, nx, 3)
        return _lit(base, shade), w_px, h_px

    def _bake_plane(self, surface: Surface, height_mm: float, mm_per_texel: float, up: bool) -> np.ndarray:
        image, w_px, h_px = self._plane_image(surface, self._plane_bounds, height_mm, mm_per_texel, up)
        if not up:
            # the ceiling's lamps: bright panels where the point lights hang
            x0, y0, x1, y1 = self._plane_bounds
            sx, sy = w_px / (x1 - x0), h_px / (y1 - y0)
            for position, bgr in self._light.points:
                cx, cy = (position[0] - x0) * sx, (position[1] - y0) * sy
                half_w, half_h = 600 * sx / 2, 300 * sy / 2
                glow = np.clip(200 + 200 * bgr / max(bgr.max(), 1e-9) * 0.25, 0, 255).tolist()
                cv2.rectangle(image, (int(cx - half_w), int(cy - half_h)), (int(cx + half_w), int(cy + half_h)), glow, -1)
                cv2.rectangle(image, (int(cx - half_w), int(cy - half_h)), (int(cx + half_w), int(cy + half_h)), (120, 120, 120), 1)
        return image

    def _bake_top(self, atlas: TextureAtlas, top, mm_per_texel: float) -> tuple[int, tuple[float, float, float, float]]:
        xs = [p[0] for p in top.polygon]
        ys = [p[1] for p in top.polygon]
        bounds = (min(xs), min(ys), max(xs), max(ys))
        image, _, _ = self._plane_image(top.surface, bounds, top.height_mm, mm_per_texel, up=True)
        return atlas.add(image), bounds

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
        x0, y0, x1, y1 = self._plane_bounds
        self._plane_x = np.empty((2, w, h), np.float32)  # texel x = [0] * world x + [1]
        self._plane_y = np.empty((2, w, h), np.float32)
        rows_of = np.broadcast_to(is_floor[None, :], (w, h))
        for entry, where in ((self._floor_entry, rows_of), (self._ceiling_entry, ~rows_of)):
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
        spans = self._visible_spans(cam, c, s, t_s)
        canvas = self._draw(cam, c, s, spans)  # transposed, BGRA
        if self._tilt_maps is not None:
            image = cv2.remap(canvas, self._tilt_maps[0], self._tilt_maps[1], cv2.INTER_LINEAR,
                              borderMode=cv2.BORDER_REPLICATE)
        else:
            image = cv2.transpose(canvas)
        return cv2.cvtColor(image, cv2.COLOR_BGRA2BGR)

    def _faces_at(self, t_s: float) -> "_Faces":
        if not self.world.people:
            return self._static_faces
        parts = [self._static_faces]
        for person in self.world.people:
            poly = np.array(person.polygon_at(t_s), float)
            n = len(poly)
            entry = np.repeat(self._person_entries[person.name][:, None], 2, axis=1)
            parts.append(_Faces(poly, np.roll(poly, -1, axis=0) - poly, np.zeros(n), np.full(n, person.height_mm), entry,
                                np.ones(n, bool)))
        return _Faces.joined(parts)

    def _visible_spans(self, cam: tuple[float, float], c: float, s: float, t_s: float) -> "_Spans":
        """Per image column, every face or obstacle top that can be seen, nearest
        first, with the rows it covers."""
        camera = self.camera
        f, cy, canvas_h = camera.focal_px, camera.canvas_cy, camera.canvas_h
        ch = self.mount_height_mm
        faces = self._faces_at(t_s).in_view(cam, c, s, self._col_offset[0], self._col_offset[-1])
        # the ray of column j is forward + offset_j * left, so a hit's t is its forward depth [mm]
        dx = c - self._col_offset * s
        dy = s + self._col_offset * c
        wx, wy = faces.p0[:, 0] - cam[0], faces.p0[:, 1] - cam[1]
        ex, ey = faces.edge[:, 0], faces.edge[:, 1]
        denom = dx[:, None] * ey - dy[:, None] * ex
        side = wx * ey - wy * ex  # < 0: the camera is on the face's right
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / denom
            depth = side * inv
            along = (wx * dy[:, None] - wy * dx[:, None]) * inv
            valid = (depth > NEAR_MM) & (along >= 0.0) & (along <= 1.0)
            row_top = cy - (f * (faces.top - ch)) / depth
            row_bot = cy - (f * (faces.bottom - ch)) / depth
        # a face covering the whole column hides everything behind it, and so does a
        # wall from floor to ceiling: all behind it lies between the two and shrinks
        full = valid & (((row_top <= 0.0) & (row_bot >= canvas_h)) | ((faces.bottom <= 0.0) & (faces.top >= self._scene_top_mm))[None, :])
        occluder = np.where(full, depth, np.inf).min(axis=1, initial=np.inf)
        key = np.where(valid & (depth <= occluder[:, None]), depth, np.inf)
        n_faces = key.shape[1]
        tops = self._top_spans(cam, dx, dy) if self._tops else None
        if tops is not None:
            tops = (np.where(tops[0] <= occluder[:, None], tops[0], np.inf), tops[1], tops[2])
            key = np.concatenate([key, tops[0]], axis=1)
            row_top = np.concatenate([row_top, tops[1]], axis=1)
            row_bot = np.concatenate([row_bot, tops[2]], axis=1)
        n = int(np.isfinite(key).sum(axis=1).max(initial=0))
        if n == 0:
            return _Spans.empty(faces)
        if n < key.shape[1]:
            pick = np.argpartition(key, n - 1, axis=1)[:, :n]
            pick = np.take_along_axis(pick, np.argsort(np.take_along_axis(key, pick, axis=1), axis=1), axis=1)
        else:
            pick = np.argsort(key, axis=1)
        seen = np.isfinite(np.take_along_axis(key, pick, axis=1))
        is_top = seen & (pick >= n_faces)
        is_face = seen & ~is_top
        face = np.where(is_face, pick, 0)
        cols = np.arange(len(dx))[:, None]
        spans = _Spans(
            n=n, faces=faces, is_face=is_face, is_top=is_top, face=face,
            top=np.where(is_top, pick - n_faces, 0),
            depth=np.where(seen, np.take_along_axis(key, pick, axis=1), 1.0),
            along=along[cols, face], side=side[face] >= 0, denom=denom[cols, face],
            first_row=np.where(seen, np.ceil(np.clip(np.take_along_axis(row_top, pick, axis=1), -1, canvas_h + 1) - 0.5), 0),
            end_row=np.where(seen, np.ceil(np.clip(np.take_along_axis(row_bot, pick, axis=1), -1, canvas_h + 1) - 0.5), 0),
        )
        return spans

    def _top_spans(self, cam, dx, dy):
        """Per column and obstacle top below the camera: the rows between where the
        ray enters and leaves the obstacle's polygon."""
        f, cy, ch = self.camera.focal_px, self.camera.canvas_cy, self.mount_height_mm
        poly, edge, starts = self._top_edges
        wx, wy = poly[:, 0] - cam[0], poly[:, 1] - cam[1]
        denom = dx[:, None] * edge[:, 1] - dy[:, None] * edge[:, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (wx * edge[:, 1] - wy * edge[:, 0]) / denom
            u = (wx * dy[:, None] - wy * dx[:, None]) / denom
            ok = (t > NEAR_MM) & (u >= 0) & (u <= 1)
        near = np.minimum.reduceat(np.where(ok, t, np.inf), starts, axis=1)
        far = np.maximum.reduceat(np.where(ok, t, -np.inf), starts, axis=1)
        seen = np.isfinite(near) & np.isfinite(far) & (far > near + 1.0)
        drop = ch - self._top_heights[None, :]
        with np.errstate(divide="ignore", invalid="ignore"):
            row_far = np.where(seen, cy + f * drop / far, 0.0)
            row_near = np.where(seen, cy + f * drop / near, 0.0)
        # keyed just behind the obstacle's near side, which meets it at its edge
        return np.where(seen, near + 1e-3, np.inf), row_far, row_near

    def _draw(self, cam, c, s, spans: "_Spans") -> np.ndarray:
        camera = self.camera
        w, h, f, cy = camera.canvas_w, camera.canvas_h, camera.focal_px, camera.canvas_cy
        # floor and ceiling under everything
        world_x = cv2.addWeighted(self._plane_forward, c, self._plane_left, -s, cam[0])
        world_y = cv2.addWeighted(self._plane_forward, s, self._plane_left, c, cam[1])
        bx0, by0, bx1, by1 = self._plane_bounds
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
        label, lengths = _column_runs(spans.first_row, spans.end_row, n, h)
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
        ratio = (self.mount_height_mm - self._top_heights[j]) / self.mount_height_mm
        px = cam[0] + ratio * (world_x.ravel()[pixels] - cam[0])
        py = cam[1] + ratio * (world_y.ravel()[pixels] - cam[1])
        entries = self._top_entry_ids[j]
        bounds = self._top_bounds[j]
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


def _column_runs(first_row: np.ndarray, end_row: np.ndarray, n: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """Split every column into runs of rows that show one layer.

    Layer k covers rows [first_row, end_row) of its column (k = 0 nearest). Sorting
    all span ends cuts each column into 2n + 1 runs (some empty); a run shows the
    nearest layer that covers its first row, or n (floor/ceiling) if none does.
    Returns (label, length), both (columns, 2n + 1)."""
    cols = first_row.shape[0]
    first = np.empty((cols, n + 1), np.int16)
    end = np.empty((cols, n + 1), np.int16)
    np.clip(first_row, 0, height, out=first[:, :n], casting="unsafe")
    np.clip(end_row, 0, height, out=end[:, :n], casting="unsafe")
    np.maximum(end[:, :n], first[:, :n], out=end[:, :n])
    first[:, n], end[:, n] = 0, height  # the floor and ceiling cover every row, behind all
    cuts = np.sort(np.concatenate([first, end], axis=1), axis=1)
    start = cuts[:, :-1]
    lengths = np.diff(cuts, axis=1)
    covers = (first[:, None, :] <= start[:, :, None]) & (start[:, :, None] < end[:, None, :])
    label = covers.argmax(axis=2)
    return label, lengths


@dataclass(frozen=True)
class _Faces:
    """Vertical faces as arrays: start [mm], edge vector [mm], heights [mm] and
    atlas entries (seen from the right, from the left)."""

    p0: np.ndarray
    edge: np.ndarray
    bottom: np.ndarray
    top: np.ndarray
    entry: np.ndarray
    one_sided: np.ndarray  # seen only from the right (a side of a solid): culled when the camera is on its left

    @property
    def length(self) -> np.ndarray:
        return np.linalg.norm(self.edge, axis=1)

    @staticmethod
    def joined(parts: list["_Faces"]) -> "_Faces":
        return _Faces(*(np.concatenate([getattr(p, name) for p in parts])
                        for name in ("p0", "edge", "bottom", "top", "entry", "one_sided")))

    def in_view(self, cam, c: float, s: float, left_offset: float, right_offset: float) -> "_Faces":
        """The faces not entirely behind the camera or beside the field of view,
        and not the back of a solid."""
        rel0 = self.p0 - np.asarray(cam)
        rel1 = rel0 + self.edge
        fwd0, fwd1 = rel0 @ (c, s), rel1 @ (c, s)
        lat0, lat1 = rel0 @ (-s, c), rel1 @ (-s, c)
        behind = (fwd0 < NEAR_MM) & (fwd1 < NEAR_MM)
        beyond_left = (lat0 > fwd0 * left_offset) & (lat1 > fwd1 * left_offset)
        beyond_right = (lat0 < fwd0 * right_offset) & (lat1 < fwd1 * right_offset)
        back = self.one_sided & (rel0[:, 0] * self.edge[:, 1] - rel0[:, 1] * self.edge[:, 0] >= 0.0)
        keep = ~(behind | beyond_left | beyond_right | back)
        return _Faces(self.p0[keep], self.edge[keep], self.bottom[keep], self.top[keep], self.entry[keep],
                      self.one_sided[keep])


@dataclass(frozen=True)
class _Spans:
    """What ``_visible_spans`` found, per (column, layer), nearest layer first."""

    n: int
    faces: _Faces
    is_face: np.ndarray | None = None
    is_top: np.ndarray | None = None
    face: np.ndarray | None = None  # index into faces
    top: np.ndarray | None = None  # index into the visible tops
    depth: np.ndarray | None = None  # forward distance [mm]
    along: np.ndarray | None = None  # where on the face, 0..1 from p0
    side: np.ndarray | None = None  # True: seen from the face's left
    denom: np.ndarray | None = None  # ray x edge (for the angle of incidence)
    first_row: np.ndarray | None = None
    end_row: np.ndarray | None = None

    @staticmethod
    def empty(faces: _Faces) -> "_Spans":
        return _Spans(0, faces)
