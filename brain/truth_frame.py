"""The simulator's truth carried into a pose map's frame, for the experimenter: the
oracle's pose and goal, and the check of every belief. Nothing in the brain reads it.

A map made from pictures and odometry is right nearby but may bend over tens of
metres. One rigid transform fitted on all its pictures then puts a true pose
metres off the map's own corridors where the map is bent: an oracle fed that pose
plans from a place the map does not have there (on a 20,000-action office map
bent by 1 m in places, 0 of 16 oracle runs arrived), and a belief that agrees
with the map's pictures counts as wrong. So a true pose is carried through the
training pictures taken nearest it: each picture's own transform from the world
into the map (its map pose after its true pose undone) moves the pose as that part
of the map has it, and the transforms that agree (the largest group within a
step of each other: where a map holds one spot twice, one of the two) are
averaged, the pictures nearer the pose weighing more. On a map without bends
this is nearly the rigid transform (on the default arena's 117 mm map, 300
poses near its pictures: median 49 mm and 1 deg apart).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.distance import cdist

from brain.learning.pose_graph import compose, inverse

NEIGHBOURS = 16  # training pictures that carry a pose
AGREE_MM = 500.0  # [mm] carried poses this close count as one
NEAR_MM = 250.0  # [mm] a picture this far from the pose weighs exp(-1/2) of one at it


class TruthFrame:
    """World poses into the map (``to_map``) and back (``to_world``, for drawing beliefs over the world),
    through the training pictures nearest them. Poses (x_mm, y_mm, theta_rad)."""

    def __init__(self, map_poses: np.ndarray, true_poses: np.ndarray, neighbours: int = NEIGHBOURS,
                 agree_mm: float = AGREE_MM) -> None:
        map_poses, true_poses = np.asarray(map_poses, dtype=np.float64), np.asarray(true_poses, dtype=np.float64)
        if len(map_poses) != len(true_poses) or not len(map_poses):
            raise ValueError("a truth frame needs the same pictures' map and true poses, at least one")
        self.neighbours, self.agree_mm = min(int(neighbours), len(map_poses)), float(agree_mm)
        self._into_map = compose(map_poses, inverse(true_poses))
        self._into_world = compose(true_poses, inverse(map_poses))
        self._world_tree, self._map_tree = cKDTree(true_poses[:, :2]), cKDTree(map_poses[:, :2])

    def to_map(self, pose) -> np.ndarray:
        return self._carry(pose, self._world_tree, self._into_map)

    def to_world(self, pose) -> np.ndarray:
        return self._carry(pose, self._map_tree, self._into_world)

    def _carry(self, pose, tree: cKDTree, transforms: np.ndarray) -> np.ndarray:
        pose = np.asarray(pose, dtype=np.float64)
        distance, index = tree.query(pose[:2], k=self.neighbours)
        carried = compose(transforms[np.atleast_1d(index)], pose[None])
        near = cdist(carried[:, :2], carried[:, :2]) <= self.agree_mm
        group = near[int(near.sum(axis=1).argmax())]
        weights = np.exp(-0.5 * (np.atleast_1d(distance)[group] / NEAR_MM) ** 2) + 1e-12
        x, y = weights @ carried[group, :2] / weights.sum()
        return np.array([x, y, np.arctan2(weights @ np.sin(carried[group, 2]), weights @ np.cos(carried[group, 2]))])
