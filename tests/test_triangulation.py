"""The triangulation of a verified picture from the training pictures that share its keypoints:
with one candidate alone the depth is only assumed, and a place carried far along it is refused."""

from __future__ import annotations

import math

import numpy as np

from brain.learning.local_features import ViewChange
from brain.learning.picture_matcher import Verification
from brain.learning.triangulation import Triangulator


class _Changes:
    """Keypoint features that report a fixed view change per training picture."""

    def __init__(self, changes: dict[int, ViewChange]) -> None:
        self.changes = changes

    def view_change(self, training, keypoints, width, height, focal):
        return self.changes[training]


def _triangulator(changes: dict[int, ViewChange], poses: np.ndarray) -> Triangulator:
    return Triangulator(_Changes(changes), lambda index: index, poses, hfov_deg=60.0)


def _verification(candidates, place) -> Verification:
    return Verification(None, 320, 240, np.asarray(candidates), np.full(len(candidates), 40), np.asarray(place))


def test_two_training_pictures_ahead_and_behind_place_a_picture_between_them():
    """Facing east, one picture taken 400 mm behind today's (its keypoints grow by today's step ahead over
    the depth, here the assumed 3 m) and one 400 mm ahead (they shrink): today's lies halfway."""
    depth = 3000.0
    poses = np.array([[1600.0, 1000.0, 0.0], [2400.0, 1000.0, 0.0]])
    changes = {0: ViewChange(40, math.exp(400.0 / depth), 0.0, 0.0),
               1: ViewChange(40, math.exp(-400.0 / depth), 0.0, 0.0)}
    place = _triangulator(changes, poses).place(_verification([0, 1], [1600.0, 1000.0, 0.0]))
    assert abs(place[0] - 2000.0) < 30.0 and abs(place[1] - 1000.0) < 1.0


def test_one_candidate_carried_far_along_an_assumed_depth_is_refused():
    """The office's meeting-room goal: one candidate, its keypoints shrunk and shifted as if the picture
    stood 1.9 m off at the assumed depth; the verified place, 97 mm from the truth, serves instead."""
    poses = np.array([[8434.0, 1571.0, 0.0]])
    far = {0: ViewChange(40, math.exp(0.28), 0.0, -0.6)}  # 0.6 rad aside unexplained by the turn
    assert _triangulator(far, poses).place(_verification([0], poses[0])) is None
    near = {0: ViewChange(40, math.exp(0.05), 0.0, 0.0)}  # a step 150 mm ahead at the assumed 3 m
    place = _triangulator(near, poses).place(_verification([0], poses[0]))
    assert place is not None and 100.0 < place[0] - 8434.0 < 200.0


def test_a_view_change_that_tells_nothing_finite_is_left_out():
    """A degenerate homography's numbers (a turn or shift not finite) must not reach the solver: the
    candidate whose turn is unknown is turned by the compass, the one whose shift is not finite is left out."""
    poses = np.array([[1600.0, 1000.0, 0.0], [2400.0, 1000.0, 0.0], [2000.0, 1000.0, 0.0]])
    changes = {0: ViewChange(40, math.exp(400.0 / 3000.0), 0.0, math.nan),
               1: ViewChange(40, math.exp(-400.0 / 3000.0), 0.0, 0.0),
               2: ViewChange(40, 1.0, math.inf, 0.0)}
    place = _triangulator(changes, poses).place(_verification([0, 1, 2], [2000.0, 1000.0, 0.0]))
    assert place is not None and np.all(np.isfinite(place)) and abs(place[0] - 2000.0) < 30.0
