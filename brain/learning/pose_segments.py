"""A dataset's segments and their odometry, before the pose map places them.

Odometry is trusted only between consecutive rows of one writer session
(``segments_of``); a segment without odometry gets it made up from each
action's typical motion (``action_motions``, ``dead_reckoning``), measured on
the segments that have it. Everything in mm and radians.
"""

from __future__ import annotations

import numpy as np

from brain.learning.pose_graph import compose, relative


def segments_of(dataset_ids: np.ndarray, seqs: np.ndarray, sessions: np.ndarray | None = None) -> np.ndarray:
    """Segment ids: a new segment at every new dataset, every new writer session
    (a restart: the robot may stand elsewhere) and every jump in seq."""
    dataset_ids = np.asarray(dataset_ids)
    seqs = np.asarray(seqs)
    sessions = np.zeros(len(seqs), dtype=np.int64) if sessions is None else np.asarray(sessions)
    new = np.ones(len(seqs), dtype=bool)
    new[1:] = (dataset_ids[1:] != dataset_ids[:-1]) | (sessions[1:] != sessions[:-1]) | (np.diff(seqs) != 1)
    return np.cumsum(new) - 1


def action_motions(odometry: np.ndarray, segment: np.ndarray, actions: np.ndarray, blocked: np.ndarray,
                   n_actions: int, has_odometry: np.ndarray) -> np.ndarray:
    """(A, 3) the median motion of each action [mm, mm, rad] in the robot's frame,
    from unblocked steps with odometry; NaN rows for actions never seen so."""
    steps = np.flatnonzero((segment[1:] == segment[:-1]) & ~blocked[:-1] & has_odometry[:-1])
    motion = relative(odometry[steps], odometry[steps + 1])
    result = np.full((n_actions, 3), np.nan)
    for a in range(n_actions):
        mine = motion[actions[steps] == a]
        if len(mine):
            result[a] = np.median(mine, axis=0)
    return result


def dead_reckoning(rows: np.ndarray, actions: np.ndarray, blocked: np.ndarray, motions: np.ndarray) -> np.ndarray:
    """Odometry made up for the pictures ``rows`` of a segment that has none: each
    action's typical motion (``motions`` (A, 3)); a blocked action went nowhere."""
    poses = np.zeros((len(rows), 3))
    for k in range(1, len(rows)):
        previous = rows[k - 1]
        step = np.zeros(3) if blocked[previous] else motions[actions[previous]]
        poses[k] = compose(poses[k - 1], step)
    return poses
