"""Plane geometry of the arena in numpy: segments, convex polygons, rays.

Pure functions, arrays in and arrays out, all lengths in millimetres. A segment set
is an (S, 4) array of rows (x0, y0, x1, y1); a polygon an (N, 2) array of corners;
a pose (x_mm, y_mm, theta_deg) with theta counter-clockwise from +x.
"""

from __future__ import annotations

from typing import Iterable, Sequence

import numpy as np

_EPS = 1e-9


def _cross(ax, ay, bx, by):
    return ax * by - ay * bx


def _line_parameters(origins: np.ndarray, dx: np.ndarray, dy: np.ndarray, seg: np.ndarray):
    """Where lines ``origin + t (dx, dy)`` (one per row) meet the segments
    ``seg[j]`` at ``start + u (end - start)``: (t, u, parallel) as (N, M) arrays."""
    ex, ey = (seg[:, 2] - seg[:, 0])[None, :], (seg[:, 3] - seg[:, 1])[None, :]
    wx, wy = seg[:, 0][None, :] - origins[:, 0:1], seg[:, 1][None, :] - origins[:, 1:2]
    denom = _cross(dx, dy, ex, ey)
    parallel = np.abs(denom) < _EPS
    safe = np.where(parallel, 1.0, denom)
    return _cross(wx, wy, ex, ey) / safe, _cross(wx, wy, dx, dy) / safe, parallel


def as_segments(rows: Iterable[Sequence[float]] | np.ndarray) -> np.ndarray:
    """Any iterable of (x0, y0, x1, y1) as an (S, 4) float array (S may be 0)."""
    segments = np.asarray(list(rows) if not isinstance(rows, np.ndarray) else rows, dtype=float)
    return segments.reshape(-1, 4)


def polygon_edges(polygon: np.ndarray | Sequence[Sequence[float]]) -> np.ndarray:
    """The closed outline of a polygon as (N, 4) segments."""
    p = np.asarray(polygon, dtype=float).reshape(-1, 2)
    return np.hstack([p, np.roll(p, -1, axis=0)])


def transform_points(points: np.ndarray, pose: Sequence[float]) -> np.ndarray:
    """Robot-frame points (N, 2) [mm] into the world frame of ``pose``."""
    x, y, theta_deg = pose
    c, s = np.cos(np.radians(theta_deg)), np.sin(np.radians(theta_deg))
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    return np.column_stack([x + c * p[:, 0] - s * p[:, 1], y + s * p[:, 0] + c * p[:, 1]])


def rectangle_footprint(pose: Sequence[float], front_mm: float, rear_mm: float, width_mm: float) -> np.ndarray:
    """The corners (4, 2) of a robot body reaching ``front_mm`` ahead of and
    ``rear_mm`` behind its centre of rotation, ``width_mm`` wide, ccw."""
    half = width_mm / 2.0
    local = np.array([[-rear_mm, -half], [front_mm, -half], [front_mm, half], [-rear_mm, half]])
    return transform_points(local, pose)


def ray_distances(origins: np.ndarray, angles_rad: np.ndarray, segments: np.ndarray, max_range_mm: float) -> np.ndarray:
    """Distance [mm] along each ray to the nearest segment it hits, or ``max_range_mm``.

    ``origins`` (R, 2) and ``angles_rad`` (R,) give R rays; every ray is tested
    against every segment at once (an R x S problem)."""
    o = np.asarray(origins, dtype=float).reshape(-1, 2)
    a = np.asarray(angles_rad, dtype=float).reshape(-1)
    return PreparedSegments(segments).ray_distances(o[:, 0:1], o[:, 1:2], np.cos(a)[:, None], np.sin(a)[:, None],
                                                    max_range_mm)


class PreparedSegments:
    """Segments made ready once for many tests (the walls a sonar hears on every
    cycle, the walls near the body on every physics step): their starts and edge
    vectors as (1, S) rows, so a test is a handful of array operations and nothing
    is converted or sliced per test. Each test does the arithmetic of its plain
    counterpart step for step, so the same inputs give the same bits."""

    def __init__(self, segments: np.ndarray) -> None:
        seg = as_segments(segments)
        self.count = len(seg)
        self._starts = seg[:, :2]
        self._x0, self._y0 = seg[:, 0][None, :], seg[:, 1][None, :]
        self._ex, self._ey = (seg[:, 2] - seg[:, 0])[None, :], (seg[:, 3] - seg[:, 1])[None, :]

    def _crossings(self, ox: np.ndarray, oy: np.ndarray, dx: np.ndarray, dy: np.ndarray):
        """Lines from (ox, oy) along (dx, dy), all (R, 1) columns, against every
        segment: (R, S) the line parameter t of each crossing and whether the line
        meets the segment itself (0 <= u <= 1) at t >= 0, not parallel to it. The
        arithmetic of ``_line_parameters``, step for step, so the same inputs give
        the same bits."""
        wx, wy = self._x0 - ox, self._y0 - oy
        denom = dx * self._ey
        denom -= dy * self._ex
        with np.errstate(divide="ignore", invalid="ignore"):
            t = wx * self._ey
            t -= wy * self._ex
            t /= denom
            u = wx * dy
            u -= wy * dx
            u /= denom
        meets = np.abs(denom) >= _EPS
        meets &= t >= 0.0
        meets &= u >= 0.0
        meets &= u <= 1.0
        return t, meets

    def touch_convex(self, polygon: np.ndarray) -> bool:
        """``polygon_overlaps_segments(polygon, segments)``: an edge of the convex
        ``polygon`` (N, 2) crosses a segment, or a segment starts inside it."""
        if self.count == 0:
            return False
        p = np.asarray(polygon, dtype=float).reshape(-1, 2)
        q = np.roll(p, -1, axis=0)
        dx, dy = (q[:, 0] - p[:, 0])[:, None], (q[:, 1] - p[:, 1])[:, None]
        t, crossing = self._crossings(p[:, 0:1], p[:, 1:2], dx, dy)
        crossing &= t <= 1.0
        if crossing.any():
            return True
        return bool(inside_convex(self._starts, p, q).any())

    def ray_distances(self, ox: np.ndarray, oy: np.ndarray, dx: np.ndarray, dy: np.ndarray,
                      max_range_mm: float) -> np.ndarray:
        """(R,) distances [mm] along rays from (ox, oy) in unit directions (dx, dy),
        all (R, 1) columns, to the nearest segment hit, at most ``max_range_mm``.
        The same arithmetic as ``_line_parameters``, step for step, so the same
        rays give the same bits."""
        if self.count == 0 or len(ox) == 0:
            return np.full(len(ox), float(max_range_mm))
        t, hit = self._crossings(ox, oy, dx, dy)
        nearest = np.where(hit, t, np.inf).min(axis=1)
        return np.minimum(float(max_range_mm), nearest)


def segment_distances(point: Sequence[float] | np.ndarray, segments: np.ndarray) -> np.ndarray:
    """(S,) distances [mm] from one point to each segment."""
    seg = as_segments(segments)
    p = np.asarray(point, dtype=float).reshape(2)
    a, d = seg[:, :2], seg[:, 2:] - seg[:, :2]
    length2 = np.einsum("ij,ij->i", d, d)
    t = np.clip(np.einsum("ij,ij->i", p - a, d) / np.where(length2 > 0, length2, 1.0), 0.0, 1.0)
    return np.linalg.norm(a + t[:, None] * d - p, axis=1)


def segments_cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N, M) booleans: does segment ``a[i]`` touch or cross segment ``b[j]``?
    Parallel pairs count as apart (a polygon test catches overlaps that matter)."""
    a, b = as_segments(a), as_segments(b)
    if len(a) == 0 or len(b) == 0:
        return np.zeros((len(a), len(b)), dtype=bool)
    t, u, parallel = _line_parameters(a[:, :2], (a[:, 2] - a[:, 0])[:, None], (a[:, 3] - a[:, 1])[:, None], b)
    return ~parallel & (t >= 0.0) & (t <= 1.0) & (u >= 0.0) & (u <= 1.0)


def points_in_convex_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """(N,) booleans: which points lie inside (or on) a convex polygon of either
    orientation."""
    corners = np.asarray(polygon, dtype=float).reshape(-1, 2)
    return inside_convex(np.asarray(points, dtype=float).reshape(-1, 2), corners, np.roll(corners, -1, axis=0))


def inside_convex(points: np.ndarray, corners: np.ndarray, next_corners: np.ndarray) -> np.ndarray:
    """``points_in_convex_polygon`` with the polygon's edges given as their start
    and end corners (N, 2) each."""
    side = _cross(
        (next_corners[:, 0] - corners[:, 0])[None, :], (next_corners[:, 1] - corners[:, 1])[None, :],
        points[:, 0:1] - corners[:, 0][None, :], points[:, 1:2] - corners[:, 1][None, :],
    )
    return np.all(side >= -_EPS, axis=1) | np.all(side <= _EPS, axis=1)


def polygon_overlaps_segments(polygon: np.ndarray, segments: np.ndarray) -> bool:
    """Whether a convex polygon touches any of the segments: an edge crossing one
    or a segment lying wholly inside."""
    seg = as_segments(segments)
    if len(seg) == 0:
        return False
    if segments_cross(polygon_edges(polygon), seg).any():
        return True
    return bool(points_in_convex_polygon(seg[:, :2], polygon).any())


def convex_polygons_overlap(p: np.ndarray, q: np.ndarray) -> bool:
    """Whether two convex polygons share any point (separating-axis test)."""
    p, q = np.asarray(p, dtype=float).reshape(-1, 2), np.asarray(q, dtype=float).reshape(-1, 2)
    for poly in (p, q):
        edges = np.roll(poly, -1, axis=0) - poly
        normals = np.column_stack([-edges[:, 1], edges[:, 0]])
        proj_p, proj_q = p @ normals.T, q @ normals.T
        if np.any((proj_p.max(axis=0) < proj_q.min(axis=0) - _EPS) | (proj_q.max(axis=0) < proj_p.min(axis=0) - _EPS)):
            return False
    return True
