"""Where a picture was taken, triangulated from the training pictures that share its keypoints.

``PictureMatcher.verified_place`` puts a picture where its keypoint-verified training
pictures were taken, weighed by their shared keypoints: a place on the training
robot's lattice. A picture taken between the lattice's lines lies a few hundred mm
from all of them. The keypoints say more: from each training picture's camera, the
keypoints it shares with the picture grow by the picture's step ahead over their
depth, and slide, beyond the turn between the cameras, by its step aside over that
depth (``KeypointHoming``). The training pictures' known map poses then fix the
picture's position and that one unknown depth together: a linear least-squares
problem in three unknowns, reweighed against the candidates that disagree.

Measured on the default arena's seed-1 map at 120 fresh pictures at random free
poses facing along the axes (90th percentile in brackets): the same day the
verified place lay 217 mm from the truth in the median (p90 444), the triangulated
one 111 mm (233); another day (``default-changed``) 398 mm (1218) against 181 (546).
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from brain.learning.local_features import Keypoints, LocalFeatures
from brain.learning.pose_belief import near as poses_near
from brain.learning.pose_graph import wrap


def focal_px(width_px: int, hfov_deg: float) -> float:
    """A pinhole camera's focal length [px] for pictures ``width_px`` wide."""
    return width_px / 2.0 / math.tan(math.radians(hfov_deg) / 2.0)


class Triangulator:
    """Places verified pictures (``PictureMatcher.verification``) by their view changes.

    ``training_keypoints``: a training picture's keypoints by index (None: unreadable);
    ``poses``: the training pictures' map poses; ``depth_mm`` within ``depth_sigma_mm``:
    the scene's depth where the pictures stand too close together to tell it;
    ``spread_mm``: beyond it a candidate's line counts less (Cauchy); ``near_mm``: only
    candidates within it and 45 deg of the verified place (a wall's repeated pattern
    shares keypoints with pictures metres along it); ``least_inliers``: a candidate
    sharing fewer keypoints says nothing."""

    def __init__(self, features: LocalFeatures, training_keypoints: Callable[[int], Keypoints | None],
                 poses: np.ndarray, hfov_deg: float, depth_mm: float = 3000.0, depth_sigma_mm: float = 2000.0,
                 spread_mm: float = 150.0, near_mm: float = 750.0, least_inliers: int = 20) -> None:
        self.features = features
        self.training_keypoints = training_keypoints
        self.poses = poses
        self.hfov_deg = float(hfov_deg)
        self.depth_mm, self.depth_sigma_mm = float(depth_mm), float(depth_sigma_mm)
        self.spread_mm, self.near_mm = float(spread_mm), float(near_mm)
        self.least_inliers = int(least_inliers)

    def place(self, verification) -> np.ndarray | None:
        """The map pose (x_mm, y_mm, theta_rad) ``verification``'s picture was taken at, its
        heading the verified place's; None when no candidate tells, or when one candidate alone
        puts it farther than ``near_mm`` from the verified place: its depth is only the assumed
        one, and a wrong view change carried along it lands anywhere (the office's meeting-room
        goal: verified 97 mm from the truth, triangulated 1.9 m off, outside the building)."""
        origins, directions, weights = self._view_changes(verification)
        if not weights:
            return None
        origins, directions, weights = np.asarray(origins), np.asarray(directions), np.asarray(weights)
        k = len(weights)
        # Unknowns (x, y, depth): x - depth * direction_x = origin_x, and the same in y.
        design = np.zeros((2 * k + 1, 3))
        design[:k, 0] = design[k:2 * k, 1] = 1.0
        design[:2 * k, 2] = -directions.T.ravel()
        target = np.concatenate([origins[:, 0], origins[:, 1], [0.0]])
        prior = math.sqrt(weights.sum()) * self.spread_mm / self.depth_sigma_mm
        design[-1, 2], target[-1] = prior, prior * self.depth_mm
        robust = np.ones(k)
        for _ in range(8):
            root = np.sqrt(np.concatenate([weights * robust, weights * robust, [1.0]]))
            solution = np.linalg.lstsq(design * root[:, None], target * root, rcond=None)[0]
            miss = np.hypot(*(design[:2 * k] @ solution - target[:2 * k]).reshape(2, k))
            robust = 1.0 / (1.0 + (miss / self.spread_mm) ** 2)
        off_mm = math.hypot(solution[0] - verification.place[0], solution[1] - verification.place[1])
        if k < 2 and off_mm > self.near_mm:
            return None
        return np.array([solution[0], solution[1], verification.place[2]])

    def _view_changes(self, verification) -> tuple[list, list, list]:
        """Per verified training picture that tells: its position (mm), the direction of
        the picture's step from it per mm of depth (map frame) and its shared keypoints."""
        width, height = verification.width, verification.height
        focal = focal_px(width, self.hfov_deg)
        origins, directions, weights = [], [], []
        poses = self.poses[verification.candidates]
        near = poses_near(poses, verification.place, self.near_mm, math.radians(45.0))
        for index, inliers, pose in zip(verification.candidates[near], verification.inliers[near], poses[near]):
            training = self.training_keypoints(int(index))
            change = None if training is None else self.features.view_change(training, verification.keypoints,
                                                                              width, height, focal)
            if (change is None or not (math.isfinite(change.scale) and math.isfinite(change.shift_px))
                    or change.scale <= 0 or change.inliers < self.least_inliers):
                continue
            # Where the homography cannot tell the turn, the compass's (the verified place's heading) serves.
            told = change.turn_rad is not None and math.isfinite(change.turn_rad)
            turn = change.turn_rad if told else float(wrap(verification.place[2] - pose[2]))
            ahead = math.log(change.scale)
            left = float(wrap(math.atan2(change.shift_px, focal) - turn))
            c, s = math.cos(pose[2]), math.sin(pose[2])
            origins.append(pose[:2])
            directions.append((c * ahead - s * left, s * ahead + c * left))
            weights.append(float(inliers))
        return origins, directions, weights
