"""Ray casting for the renderer: which faces and obstacle tops every image column sees.

The robot stands on a flat floor and every wall, furniture side and person is a
vertical quad, so a *level* pinhole camera sees each face as a vertical span in every
image column. One numpy pass intersects all columns' rays with all faces; each face
covers only its own rows [top, bottom] and nearer spans win, so a 500 mm arena wall
hides only the lower part of the lab behind it. Sorting the span ends cuts every
column into runs of rows showing one surface (``column_runs``).
Units: millimetres, pixels."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

NEAR_MM = 20.0  # faces closer to the camera than this are not drawn [mm]


@dataclass(frozen=True)
class Faces:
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
    def joined(parts: list[Faces]) -> Faces:
        return Faces(*(np.concatenate([getattr(p, name) for p in parts])
                        for name in ("p0", "edge", "bottom", "top", "entry", "one_sided")))

    def in_view(self, cam, c: float, s: float, left_offset: float, right_offset: float) -> Faces:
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
        return Faces(self.p0[keep], self.edge[keep], self.bottom[keep], self.top[keep], self.entry[keep],
                     self.one_sided[keep])


@dataclass(frozen=True)
class Spans:
    """What ``SpanCaster.visible_spans`` found, per (column, layer), nearest layer first."""

    n: int
    faces: Faces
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
    def empty(faces: Faces) -> Spans:
        return Spans(0, faces)


def column_runs(first_row: np.ndarray, end_row: np.ndarray, n: int, height: int) -> tuple[np.ndarray, np.ndarray]:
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



class SpanCaster:
    """Casts one ray per canvas column of ``camera`` into a ``BakedScene``; column j
    looks along forward + ``col_offset[j]`` * left."""

    def __init__(self, scene, camera, col_offset: np.ndarray) -> None:
        self.scene = scene
        self.camera = camera
        self.col_offset = col_offset

    def visible_spans(self, cam: tuple[float, float], c: float, s: float, t_s: float) -> Spans:
        """Per image column, every face or obstacle top that can be seen, nearest
        first, with the rows it covers."""
        camera = self.camera
        f, cy, canvas_h = camera.focal_px, camera.canvas_cy, camera.canvas_h
        ch = self.scene.mount_height_mm
        faces = self.scene.faces_at(t_s).in_view(cam, c, s, self.col_offset[0], self.col_offset[-1])
        # the ray of column j is forward + offset_j * left, so a hit's t is its forward depth [mm]
        dx = c - self.col_offset * s
        dy = s + self.col_offset * c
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
        full = valid & (((row_top <= 0.0) & (row_bot >= canvas_h)) | ((faces.bottom <= 0.0) & (faces.top >= self.scene.scene_top_mm))[None, :])
        occluder = np.where(full, depth, np.inf).min(axis=1, initial=np.inf)
        key = np.where(valid & (depth <= occluder[:, None]), depth, np.inf)
        n_faces = key.shape[1]
        tops = self._top_spans(cam, dx, dy) if self.scene.tops else None
        if tops is not None:
            tops = (np.where(tops[0] <= occluder[:, None], tops[0], np.inf), tops[1], tops[2])
            key = np.concatenate([key, tops[0]], axis=1)
            row_top = np.concatenate([row_top, tops[1]], axis=1)
            row_bot = np.concatenate([row_bot, tops[2]], axis=1)
        n = int(np.isfinite(key).sum(axis=1).max(initial=0))
        if n == 0:
            return Spans.empty(faces)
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
        spans = Spans(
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
        f, cy, ch = self.camera.focal_px, self.camera.canvas_cy, self.scene.mount_height_mm
        poly, edge, starts = self.scene.top_edges
        wx, wy = poly[:, 0] - cam[0], poly[:, 1] - cam[1]
        denom = dx[:, None] * edge[:, 1] - dy[:, None] * edge[:, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (wx * edge[:, 1] - wy * edge[:, 0]) / denom
            u = (wx * dy[:, None] - wy * dx[:, None]) / denom
            ok = (t > NEAR_MM) & (u >= 0) & (u <= 1)
        near = np.minimum.reduceat(np.where(ok, t, np.inf), starts, axis=1)
        far = np.maximum.reduceat(np.where(ok, t, -np.inf), starts, axis=1)
        seen = np.isfinite(near) & np.isfinite(far) & (far > near + 1.0)
        drop = ch - self.scene.top_heights[None, :]
        with np.errstate(divide="ignore", invalid="ignore"):
            row_far = np.where(seen, cy + f * drop / far, 0.0)
            row_near = np.where(seen, cy + f * drop / near, 0.0)
        # keyed just behind the obstacle's near side, which meets it at its edge
        return np.where(seen, near + 1e-3, np.inf), row_far, row_near
