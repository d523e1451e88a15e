"""How far a goal is in actions: a breadth-first search over the free grid.

The thesis robot moves 500 mm straight ahead or turns 90 degrees on the spot, so
from a start pose it can only stand on the grid of poses ``start + step * (i, j)``
(in the start's own axes) facing one of four headings. A navigation scenario is
only a test of finding the way if its goal is many of those actions away; the
benchmark's "shortest path" column is the same number.

A move or turn is allowed when the robot's footprint (the simulator's, tested as
the simulator tests it, so the two agree on what collides) stays free all along
it. People are left out: they walk away. Units: mm, degrees.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import replace
from typing import Sequence

import numpy as np

from sim.errors import SimError
from sim.geometry import convex_polygons_overlap, points_in_convex_polygon, polygon_overlaps_segments, segment_distances
from sim.motion import NO_NOISE, PIONEER_2DX, Footprint, SimBody, faces_below
from sim.world import World

TURN_SAMPLE_DEG = 10.0  # poses tested along a turn [deg]
MAX_CELLS = 200_000  # the search gives up beyond this many grid poses
_STEPS = ((1, 0), (0, 1), (-1, 0), (0, -1))  # one move along heading k = 0..3, in the start's axes


def shortest_actions(world: World, start_pose: Sequence[float], goal_pose: Sequence[float], step_mm: float = 500.0,
                     tolerance_mm: float = 500.0, tolerance_deg: float = 45.0,
                     footprint: Footprint = PIONEER_2DX) -> int | None:
    """The fewest moves of ``step_mm`` and 90 degree turns that take the robot from
    ``start_pose`` to within ``tolerance_mm`` and ``tolerance_deg`` of ``goal_pose``
    (x_mm, y_mm, theta_deg) without touching a wall or obstacle; None if no
    sequence does. The start must be free (SimError otherwise)."""
    if step_mm <= 0:
        raise SimError(f"step_mm must be > 0, got {step_mm}")
    grid = FreeGrid(world, start_pose, step_mm, footprint)
    gx, gy, gtheta = (float(v) for v in goal_pose)

    def at_goal(state: tuple[int, int, int]) -> bool:
        x, y, theta = grid.pose(state)
        heading_error = abs((theta - gtheta + 180.0) % 360.0 - 180.0)
        return math.hypot(x - gx, y - gy) <= tolerance_mm + 1e-6 and heading_error <= tolerance_deg + 1e-6

    start = (0, 0, 0)
    if at_goal(start):
        return 0
    distance = {start: 0}
    queue = deque([start])
    while queue:
        state = queue.popleft()
        for follower in grid.followers(state):
            if follower in distance:
                continue
            distance[follower] = distance[state] + 1
            if at_goal(follower):
                return distance[follower]
            if len(distance) > MAX_CELLS:
                raise SimError(f"world {world.name!r}: more than {MAX_CELLS} grid poses searched; "
                               f"is the world closed by walls?")
            queue.append(follower)
    return None


def scenario_lengths(world: World, **options) -> dict[tuple[str, str], int | None]:
    """``shortest_actions`` for every (scenario, start) of ``world``; ``options``
    as for ``shortest_actions`` (step_mm, tolerance_mm, tolerance_deg, footprint)."""
    return {(s.name, start): shortest_actions(world, world.place(start).pose, world.place(s.goal).pose, **options)
            for s in world.scenarios for start in s.starts}


class FreeGrid:
    """The grid poses reachable by the thesis's actions from one start pose, with
    which moves and turns are free (each tested once).

    The tests are the simulator's (``SimBody``): the footprint polygon against the
    faces that reach below its top, and its centre inside an obstacle. A straight
    move sweeps exactly the footprint stretched forward by the step, so a move is one
    test; a turn is sampled every ``TURN_SAMPLE_DEG`` unless nothing lies within
    the body's reach at all."""

    def __init__(self, world: World, start_pose: Sequence[float], step_mm: float = 500.0,
                 footprint: Footprint = PIONEER_2DX) -> None:
        x, y, theta = (float(v) for v in start_pose)
        self.origin = (x, y, theta)
        self.step_mm = float(step_mm)
        self.world = world
        self.footprint = footprint
        self._sweep = replace(footprint, front_mm=footprint.front_mm + self.step_mm)
        self._reach_mm = footprint.reach_mm * 1.01
        self._blocking = faces_below(replace(world, people=()).faces(), footprint.height_mm)
        self._solids = [np.asarray(o.polygon, float) for o in world.obstacles if o.height_mm > 0]
        self._solid_centres = np.array([p.mean(axis=0) for p in self._solids]).reshape(-1, 2)
        self._solid_radii = np.array([np.linalg.norm(p - p.mean(axis=0), axis=1).max() for p in self._solids])
        if self._hits(footprint.polygon(self.origin)):
            raise SimError(f"world {world.name!r}: the pose {self.origin} collides; "
                           f"move it (or the obstacle) to a free grid point")
        self._free: dict[tuple[int, int, int], bool] = {}  # (i, j, heading): the move ahead is free
        self._turn_free: dict[tuple[int, int, int], bool] = {}  # (i, j, heading): turning left from it is free
        self._spin_free: dict[tuple[int, int], bool] = {}  # (i, j): nothing within the body's reach

    def pose(self, state: tuple[int, int, int]) -> tuple[float, float, float]:
        i, j, k = state
        x0, y0, theta0 = self.origin
        c, s = math.cos(math.radians(theta0)), math.sin(math.radians(theta0))
        d = self.step_mm
        return (x0 + d * (i * c - j * s), y0 + d * (i * s + j * c), theta0 + 90.0 * (k % 4))

    def followers(self, state: tuple[int, int, int]) -> list[tuple[int, int, int]]:
        """The grid poses one action (move, turn left, turn right) from ``state``."""
        i, j, k = state
        out = []
        if self._move_free(state):
            di, dj = _STEPS[k % 4]
            out.append((i + di, j + dj, k))
        if self._turn_left_free((i, j, k)):
            out.append((i, j, (k + 1) % 4))
        if self._turn_left_free((i, j, (k - 1) % 4)):
            out.append((i, j, (k - 1) % 4))
        return out

    def _hits(self, polygon: np.ndarray) -> bool:
        centre = polygon.mean(axis=0)
        radius = float(np.linalg.norm(polygon - centre, axis=1).max())
        near = segment_distances(centre, self._blocking) <= radius * 1.01
        if near.any() and polygon_overlaps_segments(polygon, self._blocking[near]):
            return True
        return self._in_solid(centre)

    def _in_solid(self, point: np.ndarray) -> bool:
        near = np.flatnonzero(np.linalg.norm(self._solid_centres - point, axis=1) <= self._solid_radii + 1e-6)
        return any(points_in_convex_polygon(point[None, :], self._solids[i])[0] for i in near)

    def _move_free(self, state: tuple[int, int, int]) -> bool:
        if state not in self._free:
            self._free[state] = not self._hits(self._sweep.polygon(self.pose(state)))
        return self._free[state]

    def _turn_left_free(self, state: tuple[int, int, int]) -> bool:
        if state not in self._turn_free:
            x, y, theta = self.pose(state)
            if self._spins_freely(state[:2], (x, y)):
                self._turn_free[state] = True
            else:
                samples = max(1, math.ceil(90.0 / TURN_SAMPLE_DEG))
                self._turn_free[state] = not any(self._hits(self.footprint.polygon((x, y, theta + 90.0 * n / samples)))
                                                 for n in range(samples + 1))
        return self._turn_free[state]

    def _spins_freely(self, cell: tuple[int, int], xy: tuple[float, float]) -> bool:
        """Nothing within the body's reach of its centre: every heading is free."""
        if cell not in self._spin_free:
            clear = segment_distances(xy, self._blocking).min(initial=math.inf) > self._reach_mm
            self._spin_free[cell] = bool(clear and not self._in_solid(np.asarray(xy, float)))
        return self._spin_free[cell]


def pose_conflict(world: World, pose: Sequence[float], footprint: Footprint = PIONEER_2DX) -> str | None:
    """What the robot standing at ``pose`` would touch at some time: None if it is
    free of the walls, obstacles and every person's whole walk; else a few words
    saying what (for one-line messages)."""
    try:  # SimBody refuses a start that touches a wall or an obstacle
        SimBody(replace(world, people=()), start=pose, noise=NO_NOISE, footprint=footprint)
    except SimError:
        return "a wall or obstacle"
    polygon = footprint.polygon(pose)
    for person in world.people:
        points = list(person.path) + [person.path[0]]
        length = sum(math.dist(a, b) for a, b in zip(points, points[1:]))
        if person.speed_mm_s <= 0 or length <= 0:
            times = [0.0]
        else:
            times = np.arange(0.0, length / person.speed_mm_s, 20.0 / person.speed_mm_s)  # every 20 mm walked
        for t_s in times:
            if convex_polygons_overlap(polygon, np.asarray(person.polygon_at(float(t_s)))):
                x, y = person.position_at(float(t_s))
                return f"person {person.name!r} walking by ({x:.0f}, {y:.0f}) at t={float(t_s):.1f} s"
    return None
