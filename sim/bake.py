"""Baking a world's looks before any frame is drawn: light, textures, the atlas.

Everything here is done once per Renderer (see ``sim.render``): each face's texture
image in world units with the lights' Lambert shading multiplied in, the floor and
ceiling images (with the rooms' floors and rugs painted in, ``paint_patches``), and
one atlas holding all of them with their mip-map pyramids.

Units: millimetres, degrees; images H x W x 3 uint8 BGR.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from sim.errors import SimError
from sim.textures import texture_kind, texture_tile
from sim.world import Light, Surface

MAX_LEVELS = 7  # mip-map levels per texture, level 0 included
DIRECTIONAL_ELEVATION_DEG = 30.0  # daylight falls this steeply onto the floor [deg]
POINT_LIGHT_REACH_MM = 3500.0  # a lamp gives half its light at this distance [mm]
LIGHTING_GRID_MM = 100.0  # lighting is evaluated on this grid and interpolated [mm]


# ----------------------------------------------------------------------------------
# Light
# ----------------------------------------------------------------------------------


class LightModel:
    """Lambert lighting from a world's lights: the BGR factor a surface point's
    texture colour is multiplied with.

    Ambient light reaches everything. Directional light (daylight) travels along
    ``direction_deg`` and falls ``DIRECTIONAL_ELEVATION_DEG`` steeply, so it lights
    faces turned towards where it comes from and, weaker, the floor. A point light
    (a lamp at ``height_mm``) lights by the cosine of incidence and fades as
    1 / (1 + (d / POINT_LIGHT_REACH_MM)^2)."""

    def __init__(self, lights: tuple[Light, ...]) -> None:
        self.ambient = np.zeros(3)
        self.directional: list[tuple[np.ndarray, np.ndarray]] = []  # (unit direction xyz, bgr)
        self.points: list[tuple[np.ndarray, np.ndarray]] = []  # (position xyz [mm], bgr)
        elevation = math.radians(DIRECTIONAL_ELEVATION_DEG)
        for light in lights:
            bgr = light.intensity * np.asarray(light.color_bgr, dtype=np.float64)
            if light.kind == "ambient":
                self.ambient += bgr
            elif light.kind == "directional":
                a = math.radians(light.direction_deg)
                travel = np.array([math.cos(a) * math.cos(elevation), math.sin(a) * math.cos(elevation), -math.sin(elevation)])
                self.directional.append((travel, bgr))
            elif light.kind == "point":
                if light.position is None:
                    raise SimError(f"point light without a position in {lights!r}; give it 'position: [x, y]'")
                self.points.append((np.array([*light.position, light.height_mm], dtype=np.float64), bgr))
            else:
                raise SimError(f"unknown light kind {light.kind!r}; use ambient, directional or point")

    def shade(self, points_mm: np.ndarray, normals: np.ndarray) -> np.ndarray:
        """(n, 3) BGR factors for surface points (n, 3) [mm] with unit normals (n, 3)."""
        out = np.broadcast_to(self.ambient, points_mm.shape).copy()
        for travel, bgr in self.directional:
            lambert = np.clip(-(normals @ travel), 0.0, None)
            out += lambert[:, None] * bgr
        for position, bgr in self.points:
            to_light = position[None, :] - points_mm
            dist = np.linalg.norm(to_light, axis=1)
            lambert = np.clip(np.einsum("ij,ij->i", normals, to_light) / np.maximum(dist, 1.0), 0.0, None)
            fade = 1.0 / (1.0 + (dist / POINT_LIGHT_REACH_MM) ** 2)
            out += (lambert * fade)[:, None] * bgr
        return out


def _lit(image: np.ndarray, shade_grid: np.ndarray) -> np.ndarray:
    """Multiply an image by a coarse grid of BGR shading factors, interpolated."""
    h, w = image.shape[:2]
    shade = cv2.resize(shade_grid.astype(np.float32), (w, h), interpolation=cv2.INTER_LINEAR)
    return np.clip(image.astype(np.float32) * shade, 0, 255).astype(np.uint8)


def _grid_centres(length_mm: float, texels: int) -> tuple[np.ndarray, int]:
    """Positions [mm] of a coarse lighting grid along one side of a texture."""
    n = int(min(texels, max(2, math.ceil(length_mm / LIGHTING_GRID_MM) + 1)))
    return np.linspace(0.0, length_mm, n), n


# ----------------------------------------------------------------------------------
# Texture images in world units
# ----------------------------------------------------------------------------------


def _tiled(surface: Surface, width_mm: float, z0_mm: float, z1_mm: float, w_px: int, h_px: int) -> np.ndarray:
    """A face's texture, w_px x h_px, spanning [0, width_mm] along the face and
    heights z1 (row 0) down to z0 (last row); repeated tiles rest on the floor."""
    spec = texture_kind(surface.texture)
    tile = texture_tile(surface.texture, surface.color_bgr, surface.seed)
    if spec.fitted:
        return cv2.resize(tile, (w_px, h_px), interpolation=cv2.INTER_AREA if w_px < tile.shape[1] else cv2.INTER_LINEAR)
    mm_per_px_x = width_mm / w_px
    mm_per_px_z = (z1_mm - z0_mm) / h_px
    small = _tile_at(tile, spec.tile_span * surface.scale_mm, mm_per_px_x, mm_per_px_z)
    th, tw = small.shape[:2]
    below = int(round(z0_mm / mm_per_px_z))  # rows between the floor and this face's bottom
    total_rows = h_px + below
    reps_y = total_rows // th + 2
    reps_x = w_px // tw + 2
    big = np.tile(small, (reps_y, reps_x, 1))
    # the bottom row of a tile sits on the floor: count rows up from the big image's end
    end = reps_y * th - below
    return np.ascontiguousarray(big[end - h_px:end, :w_px])


def _tile_at(tile: np.ndarray, tile_width_mm: float, mm_per_px_x: float, mm_per_px_y: float) -> np.ndarray:
    """One repeat of a tiled texture, ``tile_width_mm`` wide, at the given resolution."""
    tile_height_mm = tile_width_mm * tile.shape[0] / tile.shape[1]
    tw = max(1, int(round(tile_width_mm / mm_per_px_x)))
    th = max(1, int(round(tile_height_mm / mm_per_px_y)))
    return cv2.resize(tile, (tw, th), interpolation=cv2.INTER_AREA if tw < tile.shape[1] else cv2.INTER_LINEAR)


def _plane_texture(surface: Surface, bounds: tuple[float, float, float, float], w_px: int, h_px: int) -> np.ndarray:
    """A horizontal surface's texture over world ``bounds`` (x0, y0, x1, y1) [mm]:
    pixel (r, c) shows world point (x0 + (c + .5) * sx, y0 + (r + .5) * sy)."""
    x0, y0, x1, y1 = bounds
    spec = texture_kind(surface.texture)
    tile = texture_tile(surface.texture, surface.color_bgr, surface.seed)
    if spec.fitted:
        return cv2.resize(tile, (w_px, h_px), interpolation=cv2.INTER_AREA)
    mm_x = (x1 - x0) / w_px
    mm_y = (y1 - y0) / h_px
    small = _tile_at(tile, spec.tile_span * surface.scale_mm, mm_x, mm_y)
    th, tw = small.shape[:2]
    # tiles are anchored at the world origin so neighbouring surfaces line up
    off_x = int(round((x0 / mm_x) % tw))
    off_y = int(round((y0 / mm_y) % th))
    big = np.tile(small, (h_px // th + 3, w_px // tw + 3, 1))
    return np.ascontiguousarray(big[off_y:off_y + h_px, off_x:off_x + w_px])


TROUSERS_BGR = ((140, 95, 60), (100, 140, 160), (95, 95, 100), (60, 60, 70), (150, 150, 140))  # jeans, khaki, greys


def _person_texture(surface: Surface, width_mm: float, height_mm: float, w_px: int, h_px: int) -> np.ndarray:
    """A walking person's side: shoes, trousers, a belt, the coat (the person's
    surface), a face under a mop of hair."""
    image = _tiled(surface, width_mm, 0.0, height_mm, w_px, h_px).copy()
    rng = np.random.default_rng([surface.seed, 0xB0D1])

    def rows(above_floor_mm: float) -> int:
        return int(round(h_px * (1.0 - above_floor_mm / height_mm)))

    trousers = np.array(TROUSERS_BGR[int(rng.integers(len(TROUSERS_BGR)))], np.float32) * rng.uniform(0.8, 1.15)
    legs = image[rows(0.47 * height_mm):]
    legs[:] = np.clip(trousers * (0.92 + 0.08 * np.linspace(1, -1, legs.shape[1]))[None, :, None], 0, 255).astype(np.uint8)
    image[rows(0.47 * height_mm):rows(0.47 * height_mm) + max(1, h_px // 90)] = 35  # belt
    image[rows(80.0):] = np.uint8(40)  # shoes
    skin = np.clip(np.array([120, 150, 200], np.float32) * rng.uniform(0.55, 1.1), 0, 255).astype(np.uint8)
    hair = np.clip(np.array([30, 40, 50], np.float32) * rng.uniform(0.5, 2.5), 0, 255).astype(np.uint8)
    image[:rows(0.87 * height_mm)] = skin
    image[:rows(0.95 * height_mm)] = hair
    return image


# ----------------------------------------------------------------------------------
# The atlas
# ----------------------------------------------------------------------------------


class TextureAtlas:
    """Every baked texture with its mip-map pyramid in one image, so that a whole
    frame is one ``cv2.remap``. Each level sits in its own rectangle with a one
    texel border copied from its edge, so bilinear sampling never bleeds."""

    def __init__(self) -> None:
        self._pyramids: list[list[np.ndarray]] = []

    def add(self, image: np.ndarray) -> int:
        levels = [image]
        while len(levels) < MAX_LEVELS and min(levels[-1].shape[:2]) >= 4:
            levels.append(cv2.pyrDown(levels[-1]))
        self._pyramids.append(levels)
        return len(self._pyramids) - 1

    def build(self) -> tuple[np.ndarray, np.ndarray]:
        """Return (atlas image, table) where ``table[entry, level]`` is
        (x0, y0, width, height) [texels] of that level, the last level repeated."""
        rects = [(e, lvl, img.shape[1] + 2, img.shape[0] + 2)
                 for e, levels in enumerate(self._pyramids) for lvl, img in enumerate(levels)]
        area = sum(w * h for _, _, w, h in rects)
        width = int(min(16000, max(max(w for _, _, w, _ in rects), math.sqrt(area) * 1.15)))
        rects.sort(key=lambda r: -r[3])
        placed = {}
        x = y = shelf_h = 0
        for e, lvl, w, h in rects:
            if x + w > width:
                x, y, shelf_h = 0, y + shelf_h, 0
            placed[(e, lvl)] = (x, y)
            x += w
            shelf_h = max(shelf_h, h)
        height = y + shelf_h
        if height >= 32000:
            raise SimError(f"the world's textures need an atlas of {width} x {height} texels; "
                           f"lower ATLAS_BUDGET_TEXELS or simplify the world")
        atlas = np.full((height, width, 4), 255, np.uint8)  # 4 channels: OpenCV's fast remap path
        table = np.zeros((len(self._pyramids), MAX_LEVELS, 4), np.float64)
        for e, levels in enumerate(self._pyramids):
            for lvl in range(MAX_LEVELS):
                img = levels[min(lvl, len(levels) - 1)]
                x0, y0 = placed[(e, min(lvl, len(levels) - 1))]
                if lvl < len(levels):
                    padded = cv2.copyMakeBorder(img, 1, 1, 1, 1, cv2.BORDER_REPLICATE)
                    atlas[y0:y0 + padded.shape[0], x0:x0 + padded.shape[1], :3] = padded
                table[e, lvl] = (x0 + 1, y0 + 1, img.shape[1], img.shape[0])
        return atlas, table


# ----------------------------------------------------------------------------------
# Floors and rugs
# ----------------------------------------------------------------------------------


def paint_patches(image: np.ndarray, patches, bounds: tuple[float, float, float, float]) -> np.ndarray:
    """The floor image over world ``bounds`` (x0, y0, x1, y1) [mm] (pixel (r, c)
    shows (x0 + (c + .5) sx, y0 + (r + .5) sy)) with each ``FloorPatch`` painted in
    its own surface, in order; each texture is made only over its patch's box."""
    if not patches:
        return image
    image = image.copy()
    h_px, w_px = image.shape[:2]
    x0, y0, x1, y1 = bounds
    sx, sy = w_px / (x1 - x0), h_px / (y1 - y0)
    for patch in patches:
        corners = np.array(patch.polygon, np.float64)
        cols = (corners[:, 0] - x0) * sx - 0.5
        rows = (corners[:, 1] - y0) * sy - 0.5
        c0, c1 = max(0, int(math.floor(cols.min()))), min(w_px, int(math.ceil(cols.max())) + 1)
        r0, r1 = max(0, int(math.floor(rows.min()))), min(h_px, int(math.ceil(rows.max())) + 1)
        if c1 <= c0 or r1 <= r0:
            continue
        box = (x0 + c0 / sx, y0 + r0 / sy, x0 + c1 / sx, y0 + r1 / sy)
        texture = _plane_texture(patch.surface, box, c1 - c0, r1 - r0)
        mask = np.zeros((r1 - r0, c1 - c0), np.uint8)
        shift = 4  # sub-pixel corners for fillPoly
        points = np.round(np.column_stack([cols - c0, rows - r0]) * (1 << shift)).astype(np.int32)
        cv2.fillPoly(mask, [points], 255, lineType=cv2.LINE_AA, shift=shift)
        alpha = (mask.astype(np.float32) / 255.0)[:, :, None]
        window = image[r0:r1, c0:c1]
        window[:] = (window * (1.0 - alpha) + texture * alpha + 0.5).astype(np.uint8)
    return image
