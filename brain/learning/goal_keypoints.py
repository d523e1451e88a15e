"""What the keypoints say about a stop at the goal place (``PoseNavigator``'s checks).

The belief and the strip compass may both agree that the robot stands at the
goal when it stands a look-alike away, or one lattice step aside: on another
day a step aside can look closer to the goal picture than the goal itself. The
keypoints of what stays in view tell these apart: where they place today's
picture among the training pictures (``PictureMatcher.verified_place``), and
how they move between today's picture and the goal picture itself
(``KeypointHoming``).
"""

from __future__ import annotations

import math

import numpy as np

from brain.learning.picture_matcher import PictureMatcher
from brain.learning.pose_belief import near as poses_near
from brain.learning.pose_graph import compose, wrap
from brain.learning.triangulation import focal_px
from brain.learning.visual_homing import KeypointHoming


class GoalKeypoints:
    """The keypoint checks of a stop, for one goal at a time (``set_goal``).

    ``verify_stop_mm``: a picture the keypoints place farther from the goal place
    refutes the stop (0: never); ``arrive_mm``: one they place nearer passes the
    goal picture check (0: never); ``homes``: how many times per goal the goal
    picture itself may move the goal place (``goal_elsewhere``; 0: never), and with
    ``camera_turn`` the turn between today's camera and the goal's comes from the
    homography of their pictures where it can tell (``local_features.camera_turn``),
    not from the belief; ``sharing``: keep the goal picture's keypoints for
    ``shared_with_goal``."""

    def __init__(self, pictures: PictureMatcher, hfov_deg: float, verify_stop_mm: float = 0.0,
                 arrive_mm: float = 0.0, homes: int = 0, homing: KeypointHoming | None = None,
                 camera_turn: bool = False, sharing: bool = False) -> None:
        verifying = pictures.local_features is not None
        self.pictures = pictures
        self.hfov_deg = float(hfov_deg)
        self.verify_stop_mm = float(verify_stop_mm) if verifying else 0.0
        self.arrive_mm = float(arrive_mm)
        self.homes = int(homes) if verifying else 0
        self.sharing = bool(sharing) and verifying
        self.homing = homing or KeypointHoming()
        self.camera_turn = bool(camera_turn)
        self._goal = None  # the goal picture's keypoints
        self._alone = False  # a goal picture no training picture verified
        self._goal_size = (0, 0)  # and its (width, height) [px]
        self._homed = 0

    def set_goal(self, picture: np.ndarray | None, alone: bool = False) -> None:
        """The goal picture (None: a goal pose); ``alone``: no training picture verified it, though
        they were compared (``PictureMatcher.unverified``)."""
        self._homed = 0
        self._goal = None
        self._alone = picture is not None and alone
        if (self.homes or self.sharing or self._alone) and picture is not None:
            self._goal = self.pictures.local_features.describe(picture)
            self._goal_size = (picture.shape[1], picture.shape[0])

    def homed_place(self) -> np.ndarray | None:
        """Where the goal picture was taken, triangulated from the training pictures its
        verification found (``PictureMatcher.verified_place``, ``Triangulator``); None without
        a verification or when no picture tells. Why: the verified place is where those
        pictures were taken, and a goal between the training lattice's lines lies a few
        hundred mm from every one of them (scenario 1 of the default arena: 280-350 mm east
        of it)."""
        verification = self.pictures.verification  # None without keypoints, and so without a triangulator
        return None if verification is None else self.pictures.triangulator.place(verification)

    @property
    def may_home(self) -> bool:
        """A goal picture to home on, and homes left for it (``goal_elsewhere``)."""
        return self._goal is not None and self._homed < self.homes

    def shared_with_goal(self, image: np.ndarray) -> int:
        """How many keypoints today's picture shares with the goal picture under one homography
        (0 without a goal picture kept, or of another size)."""
        if self._goal is None or image.shape[1::-1] != self._goal_size:
            return 0
        features = self.pictures.local_features
        return features.inliers(features.describe(image), self._goal)

    def unlike_lone_goal(self, image: np.ndarray | None) -> bool:
        """A goal picture no training picture verified (taken where no training robot looked
        that way) is its own only judge: a picture sharing fewer than ``least_inliers``
        keypoints with it under one homography is not the goal's, however alike its strip and
        PHOG. Measured on the office (its 20,000-action dataset, the map from the truth): of
        fresh pictures within 250 mm and 15 deg of the R2 desk's goal, which no training
        picture verifies, the fewest shared 20 keypoints with it; at the look-alike R1 desk,
        where the robot stopped falsely 4 m away, 5."""
        if not self._alone or image is None:
            return False
        return self.shared_with_goal(image) < self.pictures.least_inliers

    def places_at_goal(self, goal_pose: np.ndarray, radius_rad: float, verify: bool = False) -> bool:
        """The last picture's keypoints, if ``find`` placed it by them (or, with ``verify``,
        once asked here), put it within ``arrive_mm`` and ``radius_rad`` of the goal place:
        another day's people and light may change the picture too much for the goal
        picture's compass, but not the keypoints of what stays."""
        last = self.pictures.last_picture
        place = self.pictures.placed_by_keypoints
        if verify and self.arrive_mm and last is not None:
            place = self.pictures.last_verified_place(last)
        return (bool(self.arrive_mm) and place is not None
                and bool(poses_near(place[None], goal_pose, self.arrive_mm, radius_rad).any()))

    def refuting_place(self, image: np.ndarray, goal_pose: np.ndarray) -> np.ndarray | None:
        """Where the keypoints place today's picture (``verified_place``) when that lies
        farther than ``verify_stop_mm`` or 45 deg from the goal place: a look-alike's."""
        if not self.verify_stop_mm:
            return None
        place = self.pictures.last_verified_place(image)
        if place is None or poses_near(place[None], goal_pose, self.verify_stop_mm, math.radians(45.0)).any():
            return None
        return place

    def goal_elsewhere(self, image: np.ndarray, here: np.ndarray, goal_pose: np.ndarray) -> np.ndarray | None:
        """The goal place moved to where the keypoints today's picture shares with the goal
        picture put it from the believed pose ``here`` (``KeypointHoming``), at most
        ``homes`` times per goal; None when they put it here or cannot tell."""
        width, height = self._goal_size
        if not self.may_home or image.shape[:2] != (height, width):
            return None
        features = self.pictures.local_features
        focal = focal_px(width, self.hfov_deg)
        change = features.view_change(features.describe(image), self._goal, width, height,
                                      focal if self.camera_turn else None)
        turn = float(wrap(goal_pose[2] - here[2])) if change is None or change.turn_rad is None else change.turn_rad
        offset = self.homing.offset(change, turn, focal)
        if offset is None:
            return None
        self._homed += 1
        place = compose(here, np.array([offset[0], offset[1], 0.0]))
        place[2] = goal_pose[2]
        return place
