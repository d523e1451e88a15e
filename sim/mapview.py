"""A top-down picture of a world: for checking a world file, for showing where the
robot and its sonars are, and for drawing navigation trails like figure 15.

North (+y) is up. Thin walls are drawn in their surface colour, thick ones filled
dark (light over a doorway), floors and rugs pale in their colour, obstacles
filled, places as labelled arrows, scenario starts as green and goals as red
markers.
"""

from __future__ import annotations

import math
from typing import Sequence

import cv2
import numpy as np

from sim.body_models import PIONEER_2DX, Footprint
from sim.world import World

Pose = Sequence[float]
Ray = tuple[tuple[float, float], tuple[float, float]]

_BACKGROUND = (235, 235, 235)
_ARENA_FLOOR = (250, 250, 250)
_GRID = (205, 205, 205)
_WALL = (70, 70, 70)  # a thick wall from the floor
_LINTEL = (185, 185, 185)  # a thick wall above a doorway
_TEXT = (40, 40, 40)
_ROBOT = (0, 140, 255)
_SONAR = (200, 120, 0)
_START = (40, 160, 40)
_GOAL = (30, 30, 210)
_TRAIL_COLOURS = ((160, 60, 0), (0, 120, 200), (120, 0, 160), (0, 150, 90), (80, 80, 80))


class _Canvas:
    """World millimetres to image pixels (y flipped so north is up)."""

    def __init__(self, bounds: tuple[float, float, float, float], scale_px_per_m: float, margin_px: int = 20) -> None:
        self.x0, self.y0, x1, y1 = bounds
        self.scale = scale_px_per_m / 1000.0  # [px/mm]
        self.margin = margin_px
        self.width = int(math.ceil((x1 - self.x0) * self.scale)) + 2 * margin_px
        self.height = int(math.ceil((y1 - self.y0) * self.scale)) + 2 * margin_px
        self.y1 = y1

    def px(self, x_mm: float, y_mm: float) -> tuple[int, int]:
        return (int(round(self.margin + (x_mm - self.x0) * self.scale)),
                int(round(self.margin + (self.y1 - y_mm) * self.scale)))

    def pts(self, points) -> np.ndarray:
        return np.array([self.px(x, y) for x, y in points], dtype=np.int32)


def _bounds(world: World) -> tuple[float, float, float, float]:
    xs = [c for w in world.walls for c in (w.start[0], w.end[0])] + [world.arena[0], world.arena[2]]
    ys = [c for w in world.walls for c in (w.start[1], w.end[1])] + [world.arena[1], world.arena[3]]
    return (min(xs), min(ys), max(xs), max(ys))


def draw_map(
    world: World,
    pose: Pose | None = None,
    sonar_rays: Sequence[Ray] | None = None,
    trails: Sequence[Sequence[Pose]] = (),
    scale_px_per_m: float = 80.0,
    t_s: float = 0.0,
    footprint: Footprint = PIONEER_2DX,
    label_places: bool = True,
) -> np.ndarray:
    """The world seen from above as an H x W x 3 BGR uint8 image.

    ``pose`` draws the robot's footprint, ``sonar_rays`` its (from, to) sonar rays
    [mm], ``trails`` each a polyline of poses with a circle at its start and a square
    at its end; people are drawn where they are at ``t_s`` [s]."""
    if scale_px_per_m <= 0:
        raise ValueError(f"scale_px_per_m must be > 0, got {scale_px_per_m}")
    canvas = _Canvas(_bounds(world), scale_px_per_m)
    image = np.full((canvas.height, canvas.width, 3), _BACKGROUND, dtype=np.uint8)
    ax0, ay0, ax1, ay1 = world.arena
    cv2.rectangle(image, canvas.px(ax0, ay1), canvas.px(ax1, ay0), _ARENA_FLOOR, thickness=-1)
    for patch in world.floors + world.rugs:  # pale, so the places stay readable
        pale = tuple(int(0.35 * c + 0.65 * 255) for c in patch.surface.color_bgr)
        cv2.fillPoly(image, [canvas.pts(patch.polygon)], pale, lineType=cv2.LINE_AA)
    _draw_grid(image, canvas, world.arena)
    for o in world.obstacles:
        corners = canvas.pts(o.polygon)
        cv2.fillPoly(image, [corners], tuple(int(c) for c in o.surface.color_bgr), lineType=cv2.LINE_AA)
        cv2.polylines(image, [corners], True, _TEXT, 1, cv2.LINE_AA)
    for w in world.walls:
        if w.thickness_mm > 0:
            colour = _WALL if w.base_mm == 0 else _LINTEL
            cv2.fillPoly(image, [canvas.pts(w.outline())], colour, lineType=cv2.LINE_AA)
            continue
        thickness = 3 if w.base_mm == 0 else 2
        cv2.line(image, canvas.px(*w.start), canvas.px(*w.end), tuple(int(c) for c in w.surface.color_bgr),
                 thickness, cv2.LINE_AA)
    for person in world.people:
        x, y = person.position_at(t_s)
        cv2.circle(image, canvas.px(x, y), max(2, int(person.radius_mm * canvas.scale)),
                   tuple(int(c) for c in person.surface.color_bgr), -1, cv2.LINE_AA)
    _draw_places(image, canvas, world, label_places)
    for i, trail in enumerate(trails):
        _draw_trail(image, canvas, trail, _TRAIL_COLOURS[i % len(_TRAIL_COLOURS)])
    if sonar_rays:
        for start, end in sonar_rays:
            cv2.line(image, canvas.px(*start), canvas.px(*end), _SONAR, 1, cv2.LINE_AA)
    if pose is not None:
        corners = canvas.pts(footprint.polygon(pose))
        cv2.fillPoly(image, [corners], _ROBOT, lineType=cv2.LINE_AA)
        _arrow(image, canvas, pose, footprint.front_mm + 150, _TEXT, 2)
    return image


def _draw_grid(image: np.ndarray, canvas: _Canvas, arena, step_mm: float = 500.0) -> None:
    x0, y0, x1, y1 = arena
    for x in np.arange(x0 + step_mm, x1, step_mm):
        for y in np.arange(y0 + step_mm, y1, step_mm):
            cv2.circle(image, canvas.px(x, y), 1, _GRID, -1)


def _arrow(image, canvas: _Canvas, pose: Pose, length_mm: float, colour, thickness: int = 1) -> None:
    x, y, theta = pose
    tip = (x + length_mm * math.cos(math.radians(theta)), y + length_mm * math.sin(math.radians(theta)))
    cv2.arrowedLine(image, canvas.px(x, y), canvas.px(*tip), colour, thickness, cv2.LINE_AA, tipLength=0.35)


def _draw_places(image: np.ndarray, canvas: _Canvas, world: World, label: bool) -> None:
    starts = {s for sc in world.scenarios for s in sc.starts}
    goals = {sc.goal for sc in world.scenarios}
    for place in world.places.values():
        if place.name in goals:
            colour = _GOAL
        elif place.name in starts:
            colour = _START
        else:
            colour = _TEXT
        _arrow(image, canvas, place.pose, 250, colour, 2 if colour != _TEXT else 1)
        if place.name in goals or place.name in starts:
            cv2.circle(image, canvas.px(place.x_mm, place.y_mm), max(3, int(90 * canvas.scale)), colour, 2, cv2.LINE_AA)
        if label:
            # Place the label beside the arrow, away from its head, so two headings at
            # one point do not print over each other.
            a = math.radians(place.theta_deg)
            anchor = canvas.px(place.x_mm + 330 * math.cos(a), place.y_mm + 330 * math.sin(a))
            cv2.putText(image, place.name, (anchor[0] - 10, anchor[1] + 4), cv2.FONT_HERSHEY_SIMPLEX,
                        0.28, colour, 1, cv2.LINE_AA)


def _draw_trail(image: np.ndarray, canvas: _Canvas, trail: Sequence[Pose], colour) -> None:
    if len(trail) == 0:
        return
    points = canvas.pts([(p[0], p[1]) for p in trail])
    if len(points) > 1:
        cv2.polylines(image, [points], False, colour, 2, cv2.LINE_AA)
    cv2.circle(image, tuple(int(v) for v in points[0]), 6, colour, 2, cv2.LINE_AA)
    end = points[-1]
    cv2.rectangle(image, (int(end[0]) - 5, int(end[1]) - 5), (int(end[0]) + 5, int(end[1]) + 5), colour, 2)
    _arrow(image, canvas, trail[-1], 250, colour, 2)
