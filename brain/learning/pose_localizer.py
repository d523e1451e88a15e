"""Where the robot is on the pose map: appearance-based Monte Carlo localization.

Particles are poses in the map frame (Dellaert, Fox, Burgard & Thrun 1999). The
odometry between two pictures (or, without odometry, the reported actions' typical
motions) moves them with noise; each picture's nearest training appearances weigh
them by how close they lie to where those pictures were taken (and, when those agree
poorly, where its keypoints place it, along the view too: ``along_view``). A
look-alike elsewhere wins nothing unless the odometry agrees, and a few particles
are drawn afresh from the matches at every step so that a wrong belief recovers
(sensor resetting, Lenser & Veloso 2000). A drive that ended blocked weighs the
particles by whether that drive would have hit something from where they stand.
``PoseNavigator`` localizes with it and plans on its estimate.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from brain.learning.along_view import along_likelihood
from brain.learning.picture_matcher import PictureMatcher
from brain.learning.pose_belief import ParticleFilter, bump_likelihood, match_likelihood, motion_sigma
from brain.learning.pose_graph import compose, relative


class PoseLocalizer:
    """A particle filter fed pictures (``step``) and the actions done between them (``moved``).

    ``place_sigma`` (mm, rad): how far from a matching training picture's pose the robot
    may stand; ``motion_fraction`` and ``motion_floor`` (mm, rad): odometry noise of one
    action; ``resetting``: share of particles drawn afresh from the matches each step;
    ``along_sigma_mm``: how closely a verified picture's place along its view holds the
    particles (0: not; ``PictureMatcher.along_view_fix``); ``is_free``: which poses are
    free, for a drive that ended blocked."""

    def __init__(self, pictures: PictureMatcher, rng: np.random.Generator, particles: int, place_sigma: np.ndarray,
                 motion_fraction: float, motion_floor: np.ndarray, resetting: float, along_sigma_mm: float,
                 is_free: Callable[[np.ndarray], np.ndarray]) -> None:
        self.pictures = pictures
        self.filter = ParticleFilter(int(particles), rng)
        self.place_sigma = place_sigma
        self.motion_fraction, self.motion_floor = float(motion_fraction), motion_floor
        self.resetting, self.along_sigma_mm = float(resetting), float(along_sigma_mm)
        self.is_free = is_free
        self._last_odom: np.ndarray | None = None
        self._pending_motion, self._pending_blocked = np.zeros(3), False
        self._bumped: np.ndarray | None = None  # the typical motion of a drive that ended blocked

    def moved(self, motion: np.ndarray | None, blocked: bool) -> None:
        """An action done since the last picture: its typical ``motion`` (x_mm, y_mm, theta_rad;
        None for an action the model does not know), and whether it ended blocked."""
        if motion is not None and np.all(np.isfinite(motion)) and not blocked:
            self._pending_motion = compose(self._pending_motion, motion)
        self._pending_blocked = self._pending_blocked or blocked or motion is None
        if blocked and motion is not None and math.hypot(*motion[:2]) > 0:
            self._bumped = np.nan_to_num(motion)

    def step(self, appearance: np.ndarray, odom: np.ndarray | None,
             picture: np.ndarray | None = None) -> tuple[np.ndarray, float, float]:
        """A filter step on a picture's appearance (``picture``: for keypoints) and the odometry
        pose (x_mm, y_mm, theta_rad) it was taken at (None: none): the estimated pose, the share
        of the particles within two place sigmas and 45 deg of it, and the best match's distance."""
        particles = self.filter
        if not particles.empty:
            if odom is not None and self._last_odom is not None:
                motion = relative(self._last_odom, odom)
            else:
                motion = self._pending_motion
            particles.move(motion, motion_sigma(motion, self.motion_floor, self.motion_fraction,
                                                self._pending_blocked))
        poses, weights, best = self.pictures.find(appearance, near=None if particles.empty else particles.poses,
                                                  picture=picture)
        if particles.empty:
            particles.reset(poses, weights, self.place_sigma[0], self.place_sigma[1])
        elif self._bumped is not None:
            particles.weigh(bump_likelihood(particles.poses, self._bumped, self.is_free))
        particles.weigh(match_likelihood(particles.poses, poses, weights, self.place_sigma))
        if self.along_sigma_mm and (fix := self.pictures.along_view_fix()) is not None:
            particles.weigh(along_likelihood(particles.poses, *fix, self.along_sigma_mm))
        particles.resample_if_needed()
        if self.resetting > 0:
            share = self.resetting * min(1.0, float(weights.max()))  # a verified place weighs more than 1
            particles.replace(share, lambda n: particles.draw_from(poses, weights, n, *self.place_sigma))
        self._last_odom, self._pending_motion, self._pending_blocked, self._bumped = odom, np.zeros(3), False, None
        pose = particles.estimate(*self.place_sigma)
        return pose, particles.mass_near(pose, 2 * self.place_sigma[0], math.radians(45.0)), best

    def hold(self, pose: np.ndarray) -> None:
        """Every particle at ``pose`` (the oracle's true pose)."""
        self.filter.poses = np.repeat(np.asarray(pose, dtype=np.float64)[None], self.filter.count, axis=0)
        self.filter.weights = np.full(self.filter.count, 1.0 / self.filter.count)

    def forget(self) -> None:
        """No belief at all: the next picture starts it afresh from its matches."""
        self.filter.poses, self.filter.weights = np.zeros((0, 3)), np.zeros(0)
        self._last_odom = self._bumped = None
