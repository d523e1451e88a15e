"""The world baked once for the renderer: everything that does not depend on the pose.

Every face side gets a texture image with its lighting baked in (tiles from
``sim.textures``, Lambert shading from the lights, see ``sim.bake``), with a mip-map
pyramid against aliasing, all packed into one 4-channel atlas. Floor, ceiling and
obstacle tops are baked the same way, in world coordinates. Texels are fine where the
robot comes close and coarser far away, within one texel budget.
Units: millimetres."""

from __future__ import annotations

import math

import cv2
import numpy as np

from sim.bake import LightModel, TextureAtlas, _grid_centres, _lit, _person_texture, _plane_texture, _tiled, paint_patches
from sim.spans import Faces
from sim.world import Surface, World

ATLAS_BUDGET_TEXELS = 14_000_000  # all baked textures together, level 0 [texels]
FACE_TEXEL_MM = 2.5  # texel size on faces the robot can touch [mm]
TEXEL_GROWTH_PER_MM = 1 / 400  # texels grow by this [mm] per mm of distance from the arena
FLOOR_TEXEL_MM = 6.0  # [mm]
CEILING_TEXEL_MM = 24.0  # [mm]
TOP_TEXEL_MM = 3.0  # obstacle tops [mm]
PERSON_TEXEL_MM = 4.0  # [mm]
FLOOR_MARGIN_MM = 1000.0  # floor and ceiling extend this far beyond the walls [mm]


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


class BakedScene:
    """The atlas, its entry table and the faces and tops as arrays, for one world
    seen from a camera ``mount_height_mm`` above the floor."""

    def __init__(self, world: World, mount_height_mm: float) -> None:
        self.world = world
        self.mount_height_mm = float(mount_height_mm)
        self._light = LightModel(world.lights)
        faces = world.faces(0.0)
        people = {p.name for p in world.people}
        static = [f for f in faces if f.key.split(":")[0] not in people]
        ends = np.array([[*f.p0, *f.p1] for f in faces] or [[0, 0, 1, 1]], float)
        x0, x1 = float(min(ends[:, 0].min(), ends[:, 2].min())), float(max(ends[:, 0].max(), ends[:, 2].max()))
        y0, y1 = float(min(ends[:, 1].min(), ends[:, 3].min())), float(max(ends[:, 1].max(), ends[:, 3].max()))
        self._inside = (x0 - 1.0, y0 - 1.0, x1 + 1.0, y1 + 1.0)
        # a face from the floor to this height hides all behind it
        self.scene_top_mm = max([world.ceiling_height_mm] + [f.top_mm for f in faces])
        self.plane_bounds = (x0 - FLOOR_MARGIN_MM, y0 - FLOOR_MARGIN_MM, x1 + FLOOR_MARGIN_MM, y1 + FLOOR_MARGIN_MM)

        # texel size: fine where the robot comes close, coarser far away, within budget
        wanted = [FACE_TEXEL_MM + _distance_to_rect(f.p0, f.p1, world.arena) * TEXEL_GROWTH_PER_MM for f in static]
        seen = [self._seen_sides(f) for f in static]
        area = sum(math.dist(f.p0, f.p1) * (f.top_mm - f.bottom_mm) / (m * m) * sum(sides)
                   for f, m, sides in zip(static, wanted, seen))
        bw, bh = self.plane_bounds[2] - self.plane_bounds[0], self.plane_bounds[3] - self.plane_bounds[1]
        area += bw * bh * (FLOOR_TEXEL_MM**-2 + CEILING_TEXEL_MM**-2)
        stretch = max(1.0, math.sqrt(area / ATLAS_BUDGET_TEXELS))

        atlas = TextureAtlas()
        n = len(static)
        entry = np.zeros((n, 2), np.int64)  # [face, 0]: seen from its right side, [face, 1]: from its left
        for i, (face, mm, sides) in enumerate(zip(static, wanted, seen)):
            entry[i] = self._bake_face_sides(atlas, face, mm * stretch, sides)
        p0 = np.array([f.p0 for f in static], float).reshape(n, 2)
        self.static_faces = Faces(p0, np.array([f.p1 for f in static], float).reshape(n, 2) - p0,
                                   np.array([f.bottom_mm for f in static], float),
                                   np.array([f.top_mm for f in static], float), entry,
                                   np.array([f.one_sided for f in static], bool))
        self.tops = [t for t in world.tops() if t.height_mm < self.mount_height_mm - 1.0]
        top_entries, top_bounds = [], []
        for top in self.tops:
            entry_id, bounds = self._bake_top(atlas, top, TOP_TEXEL_MM * stretch)
            top_entries.append(entry_id)
            top_bounds.append(bounds)
        # all tops' polygon edges in one array; starts[j] is where top j's begin
        polys = [np.array(t.polygon, float) for t in self.tops]
        corners = np.concatenate(polys) if polys else np.zeros((0, 2))
        self.top_edges = (corners, np.concatenate([np.roll(p, -1, axis=0) - p for p in polys]) if polys else corners,
                           np.cumsum([0] + [len(p) for p in polys[:-1]]).astype(np.int64))
        self.top_heights = np.array([t.height_mm for t in self.tops], float)
        self.top_entry_ids = np.array(top_entries, np.int64)
        self.top_bounds = np.array(top_bounds, float).reshape(len(self.tops), 4)
        self._person_entries = {p.name: self._bake_person_sides(atlas, p, PERSON_TEXEL_MM * stretch) for p in world.people}
        self.floor_entry = atlas.add(self._bake_plane(world.floor, 0.0, FLOOR_TEXEL_MM * stretch, up=True))
        self.ceiling_entry = atlas.add(self._bake_plane(world.ceiling, world.ceiling_height_mm, CEILING_TEXEL_MM * stretch,
                                                         up=False))
        self.atlas, self.table = atlas.build()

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
        image, w_px, h_px = self._plane_image(surface, self.plane_bounds, height_mm, mm_per_texel, up)
        if not up:
            # the ceiling's lamps: bright panels where the point lights hang
            x0, y0, x1, y1 = self.plane_bounds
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

    def faces_at(self, t_s: float) -> Faces:
        """Every vertical face at time ``t_s``: the static ones and the people where they walk then."""
        if not self.world.people:
            return self.static_faces
        parts = [self.static_faces]
        for person in self.world.people:
            poly = np.array(person.polygon_at(t_s), float)
            n = len(poly)
            entry = np.repeat(self._person_entries[person.name][:, None], 2, axis=1)
            parts.append(Faces(poly, np.roll(poly, -1, axis=0) - poly, np.zeros(n), np.full(n, person.height_mm), entry,
                               np.ones(n, bool)))
        return Faces.joined(parts)
