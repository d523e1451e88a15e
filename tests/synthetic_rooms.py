"""A synthetic world for the pose-map tests: appearances as smooth functions of the
true pose, robots that wander a grid of 500 mm steps and 90 degree turns inside
a walled square, with turn slip so that odometry drifts as on a real floor.

Fast (no rendering), seeded, and with ground truth for every picture.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from brain.learning.place_recognition import AppearanceSettings
from brain.learning.pose_graph import compose, wrap

# The synthetic appearances are smooth functions of the pose, not pictures: no
# compass strip can be slid over them.
SETTINGS = AppearanceSettings(strip_width=0, strip_height=0)
ACTIONS = ["move", "left", "right"]
MOTIONS = {"move": (500.0, 0.0, 0.0), "left": (0.0, 0.0, math.pi / 2), "right": (0.0, 0.0, -math.pi / 2)}


class Appearance:
    """Random Fourier features of (x, y, heading): near poses look alike."""

    def __init__(self, seed: int = 0, settings: AppearanceSettings = SETTINGS) -> None:
        rng = np.random.default_rng(seed)
        self.settings = settings
        self.length = settings.descriptor_length
        self.split = settings.phog.descriptor_length
        self.weights = rng.normal(size=(self.length, 4)) * [1.0 / 1500.0, 1.0 / 1500.0, 2.0, 2.0]
        self.phase = rng.uniform(0, 2 * math.pi, self.length)
        self.look_alikes: list[tuple[np.ndarray, np.ndarray]] = []  # (pose A, pose B): B looks like A

    def __call__(self, poses: np.ndarray) -> np.ndarray:
        poses = np.atleast_2d(np.asarray(poses, dtype=np.float64)).copy()
        for original, copy in self.look_alikes:
            near = (np.hypot(poses[:, 0] - copy[0], poses[:, 1] - copy[1]) < 300) & \
                   (np.abs(wrap(poses[:, 2] - copy[2])) < math.radians(30))
            poses[near] = compose(original, _relative(copy, poses[near]))
        features = np.column_stack([poses[:, 0], poses[:, 1], np.cos(poses[:, 2]), np.sin(poses[:, 2])])
        raw = np.cos(features @ self.weights.T + self.phase)
        raw[:, :self.split] += 1.0  # PHOG is non-negative
        for part in (slice(0, self.split), slice(self.split, None)):
            raw[:, part] /= np.linalg.norm(raw[:, part], axis=1, keepdims=True)
        return raw.astype(np.float32)


def _relative(a, b):
    from brain.learning.pose_graph import relative

    return relative(a, b)


@dataclass
class Walk:
    truth: np.ndarray  # (N, 3) true poses of the pictures
    odometry: np.ndarray  # (N, 3) in the walk's own frame
    actions: np.ndarray  # (N,) action indices
    outcomes: list[str]


def wander(steps: int, seed: int, start=(500.0, 500.0, 0.0), size_mm: float = 4000.0,
           turn_slip: float = 0.02, blocked_at_mm: float = 400.0) -> Walk:
    """A random walk with a picture before every action; a move that would come
    closer than ``blocked_at_mm`` to a wall stalls where it is."""
    rng = np.random.default_rng(seed)
    true = np.array(start, dtype=np.float64)
    odom = np.zeros(3)
    truth, odometry, actions, outcomes = [], [], [], []
    for _ in range(steps):
        a = int(rng.choice(3, p=[0.5, 0.25, 0.25]))
        truth.append(true.copy())
        odometry.append(odom.copy())
        actions.append(a)
        name = ACTIONS[a]
        motion = np.array(MOTIONS[name])
        if name == "move":
            ahead = compose(true, motion)
            if not (blocked_at_mm <= ahead[0] <= size_mm - blocked_at_mm and
                    blocked_at_mm <= ahead[1] <= size_mm - blocked_at_mm):
                outcomes.append("stalled")
                continue
            actual = motion * [1.0 + rng.normal(0, 0.01), 0.0, 0.0] + [0.0, 0.0, rng.normal(0, 0.005)]
        else:
            actual = motion * [0.0, 0.0, 1.0 + rng.normal(0, turn_slip)]
        true = compose(true, actual)
        odom = compose(odom, motion)
        outcomes.append("done")
    return Walk(np.array(truth), np.array(odometry), np.array(actions), outcomes)
