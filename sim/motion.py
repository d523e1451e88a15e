"""Where the simulated Pioneer really goes and what its sonars really hear.

``SimBody`` is the ``body.world.BodyWorld`` the fake robot drives in when the arena
is plugged in. The fake robot integrates the *commanded* wheel motion into its
odometry; ``SimBody`` moves the *true* pose by the same motion spoiled by actuation
noise, so odometry drifts from the truth as on the real floor. The true pose is for
the renderer and for evaluation logs only: nothing in the brain reads it.

Noise is drawn once per *motion* (a run of steps driving or turning the same way, at
most ``correlation_mm`` of driving or ``correlation_deg`` of turning long) rather than
per physics step, because wheel slip on one floor patch is correlated: a 500 mm move
then ends about ``500 * N(0, distance_slip_sigma)`` mm off, whatever the step size of
the fake robot's physics is.

The footprint, noise and sonar models themselves are ``body_models``'s.
"""

from __future__ import annotations

import math
import threading
from typing import Sequence

import numpy as np

from sim.body_models import (NO_NOISE, PIONEER_2DX, SONAR_MAX_RANGE_MM, ActuationNoise, Footprint, SonarModel,
                              faces_at_height, faces_below)
from sim.errors import SimError
from sim.geometry import (
    segment_distances,
    as_segments,
    PreparedSegments,
    convex_polygons_overlap,
    inside_convex,
    ray_distances,
    transform_points,
)
from sim.world import World

__all__ = ["NEAR_SLACK_MM", "NO_NOISE", "PIONEER_2DX", "SONAR_MAX_RANGE_MM", "ActuationNoise", "Footprint", "SimBody",
           "SonarModel", "faces_at_height", "faces_below"]

NEAR_SLACK_MM = 100.0  # [mm] static geometry near the body is gathered for steps this far about


class SimBody:
    """The true robot in a ``World``: noisy motion, collisions, sonar echoes.

    Thread-safe: the fake robot's thread moves it while a camera thread reads
    ``true_pose``. Deterministic for a given ``seed`` and call sequence."""

    def __init__(
        self,
        world: World,
        start: str | Sequence[float] | None = None,
        seed: int = 0,
        noise: ActuationNoise = ActuationNoise(),
        sonar: SonarModel = SonarModel(),
        footprint: Footprint = PIONEER_2DX,
        record_truth: bool = False,
        clock=None,
    ) -> None:
        """``start``: a place name or (x_mm, y_mm, theta_deg); ``clock``: anything with
        ``now()`` [s] (a ``memory.clock`` Clock) to walk the people with, else set
        ``time_s`` by hand."""
        self.world = world
        self.noise = noise
        self.sonar = sonar
        self.footprint = footprint
        self._motion_rng, self._sonar_rng = _noise_streams(seed)
        self._lock = threading.Lock()
        self._pose = self._start_pose(start)
        self._clock = clock
        self._time_s = 0.0
        self._people_origin_s = 0.0  # [s] of time_s when the people set out on their walks
        self._motion_kind: tuple[str, int] | None = None  # ("drive"|"turn", sign) of the motion under way
        self._motion_left = 0.0  # [mm] or [rad] before this motion's slip is drawn anew
        self._distance_factor = 1.0
        self._heading_drift_rad_per_mm = 0.0
        self._rotation_factor = 1.0
        # Static geometry once; people move, so their part is built per query.
        static = world.faces()
        people_keys = {p.name for p in world.people}
        static = [f for f in static if f.key.split(":")[0] not in people_keys]
        self._static_blocking = faces_below(static, footprint.height_mm)
        self._static_echoing = faces_at_height(static, sonar.height_mm)
        self._static_echo_rays = PreparedSegments(self._static_echoing)
        self._obstacle_polygons = [np.asarray(o.polygon, dtype=float) for o in world.obstacles if o.height_mm > 0]
        self._obstacle_edges = [(p, np.roll(p, -1, axis=0)) for p in self._obstacle_polygons]  # (corners, next corners)
        # Broad phase: only geometry within reach of the body gets the exact tests.
        self._free_circle: tuple[tuple[float, float], float] | None = None  # (centre, radius) [mm]
        self._near_static: tuple[np.ndarray, PreparedSegments, np.ndarray] | None = None  # (centre, walls, obstacle indices)
        self._obstacle_centres = np.array([p.mean(axis=0) for p in self._obstacle_polygons]).reshape(-1, 2)
        self._obstacle_radii = np.array([np.linalg.norm(p - p.mean(axis=0), axis=1).max()
                                         for p in self._obstacle_polygons])
        self._people_block = any(p.height_mm > 0 for p in world.people)
        self._people_echo = any(p.height_mm >= sonar.height_mm for p in world.people)
        self._ray_offsets = sonar.ray_offsets_rad()
        self._echo_cache: dict[tuple, tuple] = {}  # sonar poses -> (true pose, noise-free ranges)
        self._beams: dict[tuple, tuple] = {}  # sonar poses -> (x_mm, y_mm, heading_deg, ray offset) per ray
        self._centre_ahead_mm = (footprint.front_mm - footprint.rear_mm) / 2.0
        self.truth_log: list[tuple[float, float, float, float]] | None = [] if record_truth else None
        if self.collides(self._pose):
            raise SimError(f"start pose {self._pose} collides with the world {world.name!r}; choose a free place")
        self._log()

    # -- state ---------------------------------------------------------------------
    @property
    def true_pose(self) -> tuple[float, float, float]:
        """(x_mm, y_mm, theta_deg) where the robot really is; theta in [-180, 180)."""
        with self._lock:
            return self._pose

    @property
    def time_s(self) -> float:
        """Simulated time [s]: the clock's, or the one set by hand."""
        return self._clock.now() if self._clock is not None else self._time_s

    @time_s.setter
    def time_s(self, t_s: float) -> None:
        if self._clock is not None:
            raise SimError("this SimBody follows its clock; set the time on the clock, not on the body")
        self._time_s = float(t_s)

    @property
    def people_time_s(self) -> float:
        """[s] since the people set out on their walks (``begin_run`` sends them
        back to their starts)."""
        return self.time_s - self._people_origin_s

    def begin_run(self, seed) -> None:
        """A new trial that owes nothing to the ones before: the motion and sonar
        noise drawn anew from ``seed`` (an int or a list of ints), the people back
        at their starts. The truth log's clock runs on."""
        with self._lock:
            self._motion_rng, self._sonar_rng = _noise_streams(seed)
            self._motion_kind = None
            self._people_origin_s = self.time_s

    def place_at(self, pose: Sequence[float]) -> None:
        """Put the robot down somewhere (a new episode): no noise, no log gap."""
        pose = _normalised(pose)
        if self.collides(pose):
            raise SimError(f"pose {pose} collides with the world {self.world.name!r}; choose a free place")
        with self._lock:
            self._pose = pose
            self._motion_kind = None
        self._log()

    # -- BodyWorld -----------------------------------------------------------------
    def advance(self, wheel_distance_mm: float, wheel_rotation_rad: float) -> bool:
        """One physics step of commanded motion (robot frame) applied to the true pose
        with this motion's slip; False and no change if the footprint would collide.

        Called every 10 ms of simulated driving, so it is written for speed: one
        lock section, the time read only when it is used."""
        moving = bool(wheel_distance_mm or wheel_rotation_rad)
        with self._lock:
            self._begin_motion(wheel_distance_mm, wheel_rotation_rad)
            distance = wheel_distance_mm * self._distance_factor
            rotation = wheel_rotation_rad * self._rotation_factor + self._heading_drift_rad_per_mm * abs(wheel_distance_mm)
            before = self._pose
            x, y, theta_deg = before
            mid = math.radians(theta_deg) + rotation / 2.0
            candidate = (float(x + distance * math.cos(mid)), float(y + distance * math.sin(mid)),
                         (float(theta_deg + math.degrees(rotation)) + 180.0) % 360.0 - 180.0)
            if moving and self._collides_moving(before, candidate):
                return False
            self._pose = candidate
            truth = self.truth_log
            if moving and truth is not None:
                truth.append((self.time_s, *candidate))
        return True

    def sonar_ranges_mm(self, sonar_poses: Sequence[tuple[float, float, float]]) -> list[float]:
        """Range [mm] each sonar hears from the true pose (robot-frame sonar poses
        (x_mm, y_mm, heading_deg) as in ARIA's parameter files)."""
        if not sonar_poses:
            return []
        pose = self.true_pose
        key = tuple(tuple(p) for p in sonar_poses)
        cached = self._echo_cache.get(key)
        if cached is not None and cached[0] == pose and not self._people_echo:
            nearest = cached[1]  # standing still: the same echoes, fresh noise
        else:
            nearest = self._echoes(key, pose)
            if len(self._echo_cache) > 16:
                self._echo_cache.clear()
            self._echo_cache[key] = (pose, nearest)
        sonar = self.sonar
        with self._lock:
            noise = self._sonar_rng.normal(0.0, sonar.range_sigma_mm, len(nearest)) if sonar.range_sigma_mm else 0.0
        top = sonar.max_range_mm
        noises = noise.tolist() if sonar.range_sigma_mm else [0.0] * len(nearest)
        # a few beams: plain floats beat numpy's per-call cost here (same values as np.clip)
        return [top if n >= top else min(max(n + e, 0.0), top) for n, e in zip(nearest.tolist(), noises)]

    def _echoes(self, key: tuple, pose: tuple[float, float, float]) -> np.ndarray:
        """The noise-free nearest echo [mm] of each sonar in ``key`` from ``pose``:
        ``rays_per_beam`` rays per beam, cast at once into the walls made ready in
        ``__init__`` (and the people where they walk now)."""
        beams = self._beams.get(key)
        if beams is None:
            rays = np.repeat(np.asarray(key, dtype=float).reshape(-1, 3), len(self._ray_offsets), axis=0)
            beams = self._beams[key] = (rays[:, 0:1].copy(), rays[:, 1:2].copy(), rays[:, 2].copy(),
                                        np.tile(self._ray_offsets, len(key)))
        bx, by, bheading, offsets = beams  # one row per ray: its sonar's pose, its offset in the beam
        x, y, theta_deg = pose
        c, s = np.cos(np.radians(theta_deg)), np.sin(np.radians(theta_deg))
        ox = x + c * bx - s * by
        oy = y + s * bx + c * by
        angles = np.radians(theta_deg + bheading) + offsets
        walls = self._static_echo_rays
        if self._people_echo:
            walls = PreparedSegments(np.vstack([self._static_echoing,
                                                self._people_segments(self.people_time_s, self.sonar.height_mm)]))
        hits = walls.ray_distances(ox, oy, np.cos(angles)[:, None], np.sin(angles)[:, None], self.sonar.max_range_mm)
        return hits.reshape(len(key), -1).min(axis=1)

    def sonar_rays(self, sonar_poses: Sequence[tuple[float, float, float]]) -> list[tuple[tuple[float, float], tuple[float, float]]]:
        """Noise-free (from, to) world points [mm] of each sonar's central ray up to
        its echo, for drawing maps."""
        pose, t_s = self.true_pose, self.people_time_s
        sonars = np.asarray(sonar_poses, dtype=float).reshape(-1, 3)
        origins = transform_points(sonars[:, :2], pose)
        headings = np.radians(pose[2] + sonars[:, 2])
        segments = np.vstack([self._static_echoing, self._people_segments(t_s, self.sonar.height_mm)])
        ranges = ray_distances(origins, headings, segments, self.sonar.max_range_mm)
        ends = origins + ranges[:, None] * np.column_stack([np.cos(headings), np.sin(headings)])
        return [((float(a[0]), float(a[1])), (float(b[0]), float(b[1]))) for a, b in zip(origins, ends)]

    # -- collisions ----------------------------------------------------------------
    def collides(self, pose: Sequence[float], t_s: float | None = None) -> bool:
        """Whether the footprint at ``pose`` touches a wall, obstacle or person."""
        t_s = self.people_time_s if t_s is None else t_s
        polygon = self.footprint.polygon(pose)
        if self._hits_static(polygon):
            return True
        return any(convex_polygons_overlap(polygon, p) for p in self._people_polygons(t_s))

    def _hits_static(self, polygon: np.ndarray) -> bool:
        centre = polygon.mean(axis=0)
        known_free = self._free_circle
        if known_free is not None and math.dist(centre, known_free[0]) < known_free[1]:
            return False
        reach = self.footprint.half_diagonal_mm * 1.01  # the gaps are measured from the body's centre
        near = self._near_static
        if near is None or math.dist(centre, near[0]) > NEAR_SLACK_MM:
            wall_gaps = segment_distances(centre, self._static_blocking)
            obstacle_gaps = np.linalg.norm(self._obstacle_centres - centre, axis=1) - self._obstacle_radii
            clearance = min(wall_gaps.min(initial=math.inf), obstacle_gaps.min(initial=math.inf)) - reach
            if clearance > 0:
                # Nothing static within ``clearance`` of this body: the physics steps
                # that follow skip the exact tests until the body leaves the circle.
                self._free_circle = ((float(centre[0]), float(centre[1])), float(clearance))
                return False
            # What lies within reach of any centre up to NEAR_SLACK_MM from here: the
            # next steps test only that (nothing farther can touch the body).
            near = (centre, PreparedSegments(self._static_blocking[wall_gaps <= reach + NEAR_SLACK_MM]),
                    np.flatnonzero(obstacle_gaps <= reach + NEAR_SLACK_MM))
            self._near_static = near
        _centre, walls, obstacles = near
        if walls.touch_convex(polygon):
            return True
        point = centre[None, :]
        return any(inside_convex(point, *self._obstacle_edges[i])[0] for i in obstacles)

    def _collides_moving(self, before: Sequence[float], after: Sequence[float]) -> bool:
        if not self._people_block and self._inside_free_circle(after):
            return False  # the common physics step: nothing static near, nobody about
        polygon = self.footprint.polygon(after)
        if self._hits_static(polygon):
            return True
        # Someone who walked into the robot is stepping round it: only people the
        # robot was clear of before this step can block it.
        here = self.footprint.polygon(before)
        return any(
            convex_polygons_overlap(polygon, p) and not convex_polygons_overlap(here, p)
            for p in self._people_polygons(self.people_time_s)
        )

    def _inside_free_circle(self, pose: Sequence[float]) -> bool:
        """Whether the footprint's centre (the mean of its corners) at ``pose`` lies
        in the circle ``_hits_static`` last found clear of everything static."""
        known_free = self._free_circle
        if known_free is None:
            return False
        heading = math.radians(pose[2])
        centre = (pose[0] + self._centre_ahead_mm * math.cos(heading), pose[1] + self._centre_ahead_mm * math.sin(heading))
        return math.dist(centre, known_free[0]) < known_free[1]

    def _people_polygons(self, t_s: float) -> list[np.ndarray]:
        return [np.asarray(p.polygon_at(t_s)) for p in self.world.people if p.height_mm > 0]

    def _people_segments(self, t_s: float, height_mm: float) -> np.ndarray:
        rows = []
        for person in self.world.people:
            if person.height_mm >= height_mm:
                corners = person.polygon_at(t_s)
                rows.extend((*corners[i], *corners[(i + 1) % len(corners)]) for i in range(len(corners)))
        return as_segments(rows)

    # -- noise ---------------------------------------------------------------------
    def _begin_motion(self, distance_mm: float, rotation_rad: float) -> None:
        """Draw a new slip when a new motion starts (caller holds the lock)."""
        if distance_mm == 0 and rotation_rad == 0:
            self._motion_kind = None
            return
        n = self.noise
        if abs(distance_mm) > 0:
            kind, amount = ("drive", int(math.copysign(1, distance_mm))), abs(distance_mm)
        else:
            kind, amount = ("turn", int(math.copysign(1, rotation_rad))), abs(rotation_rad)
        if kind == self._motion_kind and self._motion_left > 1e-9:
            self._motion_left -= amount
            return
        self._motion_kind = kind
        self._motion_left = (n.correlation_mm if kind[0] == "drive" else math.radians(n.correlation_deg)) - amount
        self._distance_factor = 1.0 + self._slip(n.distance_slip_sigma)
        drift = self._slip(n.heading_slip_deg_per_m)
        self._heading_drift_rad_per_mm = math.radians(drift) / 1000.0 if kind[0] == "drive" else 0.0
        self._rotation_factor = 1.0 + self._slip(n.rotation_slip_sigma)

    def _slip(self, sigma: float) -> float:
        """One draw of N(0, sigma), none for sigma 0. A plain float, not a numpy
        scalar: the same IEEE arithmetic, cheaper in every physics step of the motion."""
        return float(self._motion_rng.normal(0.0, sigma)) if sigma else 0.0

    def _start_pose(self, start: str | Sequence[float] | None) -> tuple[float, float, float]:
        if start is None:
            if self.world.scenarios:
                return self.world.place(self.world.scenarios[0].starts[0]).pose
            x0, y0, x1, y1 = self.world.arena
            return ((x0 + x1) / 2.0, (y0 + y1) / 2.0, 0.0)
        if isinstance(start, str):
            return _normalised(self.world.place(start).pose)
        if len(start) != 3:
            raise SimError(f"start pose must be (x_mm, y_mm, theta_deg), got {tuple(start)}")
        return _normalised(start)

    def _log(self) -> None:
        if self.truth_log is not None:
            t_s = self.time_s
            with self._lock:
                x, y, theta = self._pose
                self.truth_log.append((t_s, x, y, theta))


def _noise_streams(seed) -> tuple[np.random.Generator, np.random.Generator]:
    """(motion, sonar) generators from one seed: the sonar fires on its own clock,
    so its draws must not shift the slip the next motion gets."""
    motion, sonar = np.random.SeedSequence(seed).spawn(2)
    return np.random.default_rng(motion), np.random.default_rng(sonar)


def _normalised(pose: Sequence[float]) -> tuple[float, float, float]:
    x, y, theta = (float(v) for v in pose)
    return (x, y, (theta + 180.0) % 360.0 - 180.0)
