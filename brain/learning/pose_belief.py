"""Beliefs over poses: weighted particles, and the places weighted poses gather.

Poses are ``(x_mm, y_mm, theta_rad)`` in the map frame; every random draw comes
from the generator the caller hands in, so a seeded run repeats exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from brain.learning.pose_graph import compose, wrap


@dataclass(frozen=True)
class PoseEstimate:
    """Where the robot believes it is: a map pose (x_mm, y_mm, theta_rad), the
    belief's mass within a step and 45 deg of it (0..1), its lattice state (-1:
    none known), and the appearance distance of the picture's best match."""

    pose: tuple[float, float, float]
    confidence: float
    state: int
    match_distance: float


def near(poses: np.ndarray, pose: np.ndarray, radius_mm: float, radius_rad: float) -> np.ndarray:
    """Which of ``poses`` (N, 3) lie within ``radius_mm`` and ``radius_rad`` of ``pose``."""
    return (np.hypot(poses[..., 0] - pose[0], poses[..., 1] - pose[1]) <= radius_mm) & \
           (np.abs(wrap(poses[..., 2] - pose[2])) <= radius_rad)


class ParticleFilter:
    """Poses and weights; every draw from the caller's generator."""

    def __init__(self, count: int, rng: np.random.Generator) -> None:
        self.count = count
        self.rng = rng
        self.poses = np.zeros((0, 3))
        self.weights = np.zeros(0)

    @property
    def empty(self) -> bool:
        return len(self.poses) == 0

    def draw_from(self, centres: np.ndarray, weights: np.ndarray, count: int, spread_mm: float,
                  spread_rad: float) -> np.ndarray:
        chosen = self.rng.choice(len(centres), size=count, p=weights / weights.sum())
        noise = self.rng.normal(size=(count, 3)) * [spread_mm, spread_mm, spread_rad]
        drawn = centres[chosen] + noise
        drawn[:, 2] = wrap(drawn[:, 2])
        return drawn

    def reset(self, centres: np.ndarray, weights: np.ndarray, spread_mm: float, spread_rad: float) -> None:
        self.poses = self.draw_from(centres, weights, self.count, spread_mm, spread_rad)
        self.weights = np.full(self.count, 1.0 / self.count)

    def move(self, motion: np.ndarray, sigma: np.ndarray) -> None:
        noisy = motion[None, :] + self.rng.normal(size=(len(self.poses), 3)) * sigma[None, :]
        self.poses = compose(self.poses, noisy)

    def weigh(self, likelihood: np.ndarray) -> None:
        weights = self.weights * likelihood
        total = weights.sum()
        self.weights = weights / total if total > 0 else np.full(len(weights), 1.0 / len(weights))

    def resample_if_needed(self) -> None:
        effective = 1.0 / float(np.sum(self.weights ** 2))
        if effective >= 0.5 * len(self.weights):
            return
        positions = (self.rng.random() + np.arange(len(self.weights))) / len(self.weights)
        chosen = np.minimum(np.searchsorted(np.cumsum(self.weights), positions), len(self.weights) - 1)
        self.poses = self.poses[chosen]
        self.weights = np.full(len(chosen), 1.0 / len(chosen))

    def replace(self, share: float, drawn_from) -> None:
        """Replace ``share`` of the particles (lowest weights first) by fresh draws."""
        count = int(round(share * len(self.poses)))
        if count <= 0:
            return
        lowest = np.argsort(self.weights)[:count]
        self.poses[lowest] = drawn_from(count)
        self.weights[lowest] = np.median(self.weights)
        self.weights /= self.weights.sum()

    def mass_near(self, pose: np.ndarray, radius_mm: float, radius_rad: float) -> float:
        return float(self.weights[near(self.poses, pose, radius_mm, radius_rad)].sum())

    def estimate(self, radius_mm: float, radius_rad: float) -> np.ndarray:
        """The weighted mean of the particles near the densest one (not the mean of
        two look-alike modes, which lies between them)."""
        sample = self.poses[np.argsort(self.weights)[::-1][:64]]
        around = near(self.poses[None, :, :], sample.T[:, :, None], radius_mm, radius_rad)  # (samples, particles)
        density = np.where(around, self.weights[None, :], 0.0).sum(axis=1)
        centre = sample[int(np.argmax(density))]
        close = near(self.poses, centre, radius_mm, radius_rad)
        w = self.weights[close]
        p = self.poses[close]
        heading = math.atan2(float(np.sum(w * np.sin(p[:, 2]))), float(np.sum(w * np.cos(p[:, 2]))))
        return np.array([np.sum(w * p[:, 0]) / w.sum(), np.sum(w * p[:, 1]) / w.sum(), heading])


def match_likelihood(particles: np.ndarray, poses: np.ndarray, weights: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """How well each particle agrees with where a picture's matches were taken
    (poses (M, 3), weights (M,)), within ``sigma`` (mm, rad); never quite 0."""
    dxy = np.hypot(particles[:, None, 0] - poses[None, :, 0], particles[:, None, 1] - poses[None, :, 1])
    dth = wrap(particles[:, None, 2] - poses[None, :, 2])
    kernel = np.exp(-0.5 * (dxy / sigma[0]) ** 2 - 0.5 * (dth / sigma[1]) ** 2)
    return 1e-3 + kernel @ weights


def bump_likelihood(particles: np.ndarray, motion: np.ndarray, is_free) -> np.ndarray:
    """A drive that ended blocked happened where the way ahead is not known free:
    particles with free space ahead (``is_free`` of poses) lose most of their
    weight (a bump sensor in Monte Carlo localization). The particles have
    already moved by the odometry of the bump, so the way ahead is judged from
    where they were sent to: half the typical ``motion`` of that drive on."""
    ahead = compose(particles, np.broadcast_to(0.5 * motion, particles.shape))
    return np.where(is_free(ahead), 0.2, 1.0)


def motion_sigma(motion: np.ndarray, floor: np.ndarray, fraction: float, blocked: bool) -> np.ndarray:
    """The odometry noise (x, y, theta) of one relative motion: ``floor`` (mm, rad)
    plus ``fraction`` of its length and turn and 2 deg per metre driven; three
    times that for an action that ended blocked."""
    length = math.hypot(motion[0], motion[1])
    xy = floor[0] + fraction * length
    theta = floor[1] + fraction * abs(motion[2]) + math.radians(2.0) * length / 1000.0
    return np.array([xy, xy, theta]) * (3.0 if blocked else 1.0)


def weighted_modes(poses: np.ndarray, weights: np.ndarray, sigma: np.ndarray, count: int) -> list[np.ndarray]:
    """Up to ``count`` places where weighted match poses gather, the heaviest
    first; a place needs 3 % of the heaviest's weight."""
    remaining = weights.astype(np.float64).copy()
    modes: list[np.ndarray] = []
    first = None
    for _ in range(count):
        if remaining.sum() <= 0:
            break
        support = np.array([remaining[near(poses, p, sigma[0], sigma[1])].sum() for p in poses])
        centre = poses[int(np.argmax(support))]
        close = near(poses, centre, sigma[0], sigma[1]) & (remaining > 0)
        mass = remaining[close].sum()
        if first is None:
            first = mass
        elif mass < 0.03 * first:
            break
        w = remaining[close]
        p = poses[close]
        heading = math.atan2(float(np.sum(w * np.sin(p[:, 2]))), float(np.sum(w * np.cos(p[:, 2]))))
        modes.append(np.array([np.sum(w * p[:, 0]) / mass, np.sum(w * p[:, 1]) / mass, heading]))
        remaining[near(poses, centre, 2 * sigma[0], 2 * sigma[1])] = 0.0
    return modes


def best_matches_place(poses: np.ndarray, weights: np.ndarray, sigma: np.ndarray, count: int = 3) -> np.ndarray:
    """Where the ``count`` best matches (sorted best first) were taken, weighed,
    leaving out any more than two ``sigma`` from the best one. Closer to where a
    goal picture was taken than the mode of all its matches, which leans
    towards where the training robot happened to take more pictures (it seldom
    drove close to a wall): measured on three datasets of the default arena,
    the median error 178-266 mm against 219-299 mm."""
    keep = near(poses[:count], poses[0], 2 * sigma[0], 2 * sigma[1])
    p, w = poses[:count][keep], weights[:count][keep]
    heading = math.atan2(float(np.sum(w * np.sin(p[:, 2]))), float(np.sum(w * np.cos(p[:, 2]))))
    return np.array([np.sum(w * p[:, 0]) / w.sum(), np.sum(w * p[:, 1]) / w.sum(), heading])
