"""How much of a world a training run photographed: the experimenter's measure.

The poses a thesis robot can stand at are a lattice anchored at its start pose:
cells one step (500 mm) apart and four headings 90 deg apart. A lattice pose is
*reachable* when the robot can get there from the start by whole steps and
quarter turns without its footprint touching anything static in the world (the
sweep of every step and turn is checked, not only its end). A reachable pose is
*photographed* once a picture was taken within ``near_mm`` and ``near_deg`` of it
(by the simulator's true pose, which only the experimenter reads).

Nothing here is specific to a world: the lattice, its reach and the coverage come
from the world's geometry and the start pose alone.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np

STEP_MM = 500.0  # [mm] the lattice's cell size: the thesis's move
HEADINGS = 4  # quarter turns
NEAR_MM = 250.0  # [mm] a picture this close to a lattice pose photographs it
NEAR_DEG = 45.0  # [deg] and with a heading this close
_SWEEP_MM = 50.0  # [mm] the footprint is checked this often along a step
_SWEEP_DEG = 5.0  # [deg] and this often along a turn


@dataclass(frozen=True)
class PoseLattice:
    """The reachable lattice poses of a world from one start pose."""

    origin: tuple[float, float, float]  # (x_mm, y_mm, theta_deg) of lattice pose (0, 0, 0)
    step_mm: float
    poses: tuple[tuple[int, int, int], ...]  # (i, j, h): origin + i steps ahead, j to the left, h quarter turns ccw

    def world_pose(self, pose: tuple[int, int, int]) -> tuple[float, float, float]:
        x0, y0, theta0 = self.origin
        i, j, h = pose
        c, s = math.cos(math.radians(theta0)), math.sin(math.radians(theta0))
        return (x0 + self.step_mm * (i * c - j * s), y0 + self.step_mm * (i * s + j * c),
                (theta0 + 90.0 * h + 180.0) % 360.0 - 180.0)

    def world_poses(self) -> np.ndarray:
        """(P, 3) world poses (x_mm, y_mm, theta_deg) of ``poses``."""
        return np.array([self.world_pose(p) for p in self.poses], dtype=float).reshape(-1, 3)


def _step(pose: tuple[int, int, int]) -> tuple[int, int, int]:
    i, j, h = pose
    di, dj = ((1, 0), (0, 1), (-1, 0), (0, -1))[h % HEADINGS]
    return (i + di, j + dj, h)


def reachable_lattice(collides, start: Sequence[float], step_mm: float = STEP_MM,
                      max_poses: int = 100_000) -> PoseLattice:
    """Breadth-first over steps and quarter turns from ``start``; ``collides(pose)``
    says whether the robot's footprint at a world pose (x_mm, y_mm, theta_deg)
    touches the world (``sim.motion.SimBody.collides``)."""
    origin = (float(start[0]), float(start[1]), float(start[2]))
    lattice = PoseLattice(origin, step_mm, ())
    free_cache: dict[tuple, bool] = {}

    def free(pose) -> bool:
        key = tuple(round(v, 3) for v in pose)
        if key not in free_cache:
            free_cache[key] = not collides(pose)
        return free_cache[key]

    def step_clear(a: tuple[int, int, int], b: tuple[int, int, int]) -> bool:
        pa, pb = lattice.world_pose(a), lattice.world_pose(b)
        n = max(1, math.ceil(step_mm / _SWEEP_MM))
        return all(free((pa[0] + (pb[0] - pa[0]) * k / n, pa[1] + (pb[1] - pa[1]) * k / n, pa[2]))
                   for k in range(1, n + 1))

    def turn_clear(a: tuple[int, int, int], sense: int) -> bool:
        x, y, theta = lattice.world_pose(a)
        n = max(1, math.ceil(90.0 / _SWEEP_DEG))
        return all(free((x, y, theta + sense * 90.0 * k / n)) for k in range(1, n + 1))

    first = (0, 0, 0)
    if not free(origin):
        return lattice
    seen = {first}
    queue = deque([first])
    while queue and len(seen) < max_poses:
        pose = queue.popleft()
        i, j, h = pose
        options = [(_step(pose), lambda p=pose: step_clear(p, _step(p)))]
        for sense in (1, -1):
            options.append(((i, j, (h + sense) % HEADINGS), lambda p=pose, s=sense: turn_clear(p, s)))
        for nxt, clear in options:
            if nxt not in seen and clear():
                seen.add(nxt)
                queue.append(nxt)
    return PoseLattice(origin, step_mm, tuple(sorted(seen)))


@dataclass(frozen=True)
class CoverageCurve:
    """Which reachable poses the pictures photographed, and when."""

    reachable: int
    first_seen: np.ndarray  # (P,) index of the first picture that photographed each pose, -1: never

    @property
    def photographed(self) -> int:
        return int(np.count_nonzero(self.first_seen >= 0))

    @property
    def share(self) -> float:
        return self.photographed / self.reachable if self.reachable else 0.0

    def share_after(self, pictures: int) -> float:
        """Share of reachable poses photographed by the first ``pictures`` pictures."""
        if not self.reachable:
            return 0.0
        return float(np.count_nonzero((self.first_seen >= 0) & (self.first_seen < pictures))) / self.reachable

    def pictures_to_reach(self, share: float) -> int | None:
        """How many pictures it took until ``share`` of the reachable poses were
        photographed; None if it never got there."""
        needed = math.ceil(share * self.reachable - 1e-9)
        seen = np.sort(self.first_seen[self.first_seen >= 0])
        if needed <= 0:
            return 0
        if len(seen) < needed:
            return None
        return int(seen[needed - 1]) + 1

    def summary(self, shares: Iterable[float] = (0.5, 0.9, 0.95)) -> dict:
        return {"reachable_poses": self.reachable, "photographed": self.photographed,
                "share": round(self.share, 4),
                "actions_to": {f"{round(s * 100)}%": self.pictures_to_reach(s) for s in shares}}


def coverage(lattice: PoseLattice, picture_poses: Sequence[Sequence[float]] | np.ndarray,
             near_mm: float = NEAR_MM, near_deg: float = NEAR_DEG) -> CoverageCurve:
    """``picture_poses`` (N, 3): the true (x_mm, y_mm, theta_deg) of every picture,
    in the order they were taken."""
    targets = lattice.world_poses()
    first = np.full(len(targets), -1, dtype=np.int64)
    pictures = np.asarray(picture_poses, dtype=float).reshape(-1, 3)
    if len(targets) and len(pictures):
        for start in range(0, len(pictures), 512):
            chunk = pictures[start:start + 512]
            dist = np.hypot(chunk[:, None, 0] - targets[None, :, 0], chunk[:, None, 1] - targets[None, :, 1])
            turn = np.abs((chunk[:, None, 2] - targets[None, :, 2] + 180.0) % 360.0 - 180.0)
            hit = (dist <= near_mm) & (turn <= near_deg)
            any_hit = hit.any(axis=0)
            new = any_hit & (first < 0)
            first[new] = start + np.argmax(hit[:, new], axis=0)
    return CoverageCurve(len(targets), first)
