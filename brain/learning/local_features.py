"""Where a goal picture was taken, confirmed by the keypoints it shares with a
training picture.

PHOG, the thumbnail and the compass strip each sum the whole picture. When a
chair stands in front of the goal, a person walks through the view and the
evening light is warm, all three drift towards some other place: measured on
the default arena's seed-1 map on another day (``default-changed``), every
goal place of scenario 3 lay 2.5-3.6 m from where its goal picture was taken.
Keypoints the chair does not hide still match, and pictures taken at one spot
facing about one way are related by a homography (a turn of the camera moves
every point by one projective map; a step aside moves near points more than
far ones). So the count of keypoint matches one homography explains, fitted by
RANSAC, tells the training picture taken where the goal picture was: there,
the best of about 50 candidates lay 125 mm from the truth.

The same check guards a stop: a picture the keypoints place far from the goal
place is a look-alike's (``PoseNavigator._refute_arrival``).

ORB keypoints (OpenCV) on the histogram-equalized grey picture, Lowe's ratio
test, ``cv2.findHomography`` by OpenCV's USAC (its seeded RANSAC: 2 ms a pair
where the classic ``cv2.RANSAC`` took 40 ms on pairs with few true matches).
Training pictures are read from their files, once per process and file
(``PictureKeypoints``); a file that cannot be read is no candidate.
"""

from __future__ import annotations

import logging
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import cv2
import numpy as np

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Keypoints:
    """A picture's keypoints: (N, 2) pixel positions and (N, 32) ORB descriptors."""

    points: np.ndarray
    descriptors: np.ndarray

    def __len__(self) -> int:
        return len(self.points)


@dataclass(frozen=True)
class ViewChange:
    """How the keypoints two pictures share move from the first to the second:
    ``inliers`` (of one homography), the ``scale`` (above 1: they spread apart, as
    when stepping towards them) and the sideways ``shift_px`` of the picture's
    centre (positive: to the right); and, when asked for and told, ``turn_rad``,
    the second camera's heading less the first's (counter-clockwise) by the
    homography (``camera_turn``)."""

    inliers: int
    scale: float
    shift_px: float
    turn_rad: float | None = None


def camera_turn(homography: np.ndarray, width_px: int, height_px: int, focal_px: float,
                facing: float = 0.8) -> float | None:
    """The turn from the first camera to the second (the second's heading less the first's,
    counter-clockwise, [rad]) that a homography between their pictures says, the scene taken
    for a plane facing the cameras; None when no reading of it has a plane facing them within
    ``facing`` (the cosine of the plane's normal to the view).

    A turn and a step aside shift a wall's picture alike, but only a turn also slants it
    (the side it turns to grows), and the homography holds both: OpenCV's decomposition
    gives its up to four readings (rotation, translation over the plane's distance, the
    plane's normal), of which the one whose plane faces the view is the wall's. Measured on
    the default arena against its three goal pictures (``scripts/goal_views.py``): of 112
    pictures within 560 mm aside, 100 mm along and 15 deg of the goals', it told the turn
    for 101, 0.6 deg off in the median (80th percentile 2.0, 90th 3.8); within 400 mm along
    and 30 deg, for 83 of 97, 1.2 deg off (4.7, 7.1), the worst where the pictures share
    fewer than 50 keypoints. The robot's belief of that turn near a goal was 5.2 deg off in
    the median (90th percentile 15 deg)."""
    camera = np.array([[focal_px, 0.0, width_px / 2.0], [0.0, focal_px, height_px / 2.0], [0.0, 0.0, 1.0]])
    _count, rotations, _translations, normals = cv2.decomposeHomographyMat(homography, camera)
    best = max(range(len(rotations)), key=lambda k: abs(float(normals[k][2, 0])))
    if abs(float(normals[best][2, 0])) < facing:
        return None
    rotation = rotations[best]
    turn = float(np.arctan2(rotation[0, 2], rotation[0, 0]))
    return turn if math.isfinite(turn) else None


class LocalFeatures:
    """ORB keypoints of a picture and the homography inliers two pictures share.

    ``keypoints``: at most so many per picture; ``ratio``: a match counts when
    its descriptor is this much nearer than the second best; ``pixel_error``:
    how far [px] a point may land from where the homography puts it."""

    least_matches = 8  # fewer ratio-test matches than this: no homography is fitted

    def __init__(self, keypoints: int = 500, ratio: float = 0.8, pixel_error: float = 4.0) -> None:
        self.keypoints = int(keypoints)
        self.ratio = float(ratio)
        self.pixel_error = float(pixel_error)
        self._orb = cv2.ORB_create(self.keypoints)
        self._last: tuple[np.ndarray, Keypoints] | None = None  # the last picture described (a copy) and its keypoints

    def describe(self, image: np.ndarray) -> Keypoints:
        """The picture's keypoints. About to stop, one picture is checked several ways
        (where the training pictures place it, what it shares with the goal picture), so the
        same picture twice in a row is described once: a comparison costs about a hundredth
        of a description."""
        last = self._last
        if last is not None and last[0].shape == image.shape and np.array_equal(last[0], image):
            return last[1]
        grey = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        found, descriptors = self._orb.detectAndCompute(cv2.equalizeHist(grey), None)
        points = np.array([k.pt for k in found], dtype=np.float32).reshape(-1, 2)
        if descriptors is None:
            descriptors = np.zeros((0, 32), dtype=np.uint8)
        keypoints = Keypoints(points, descriptors)
        self._last = (image.copy(), keypoints)
        return keypoints

    def inliers(self, a: Keypoints, b: Keypoints) -> int:
        """How many of ``a``'s keypoint matches in ``b`` one homography explains (0: too few to tell)."""
        shared = self._shared(a, b)
        return 0 if shared is None else len(shared[0])

    def view_change(self, a: Keypoints, b: Keypoints, width_px: int, height_px: int,
                    focal_px: float | None = None) -> ViewChange | None:
        """How the keypoints ``a`` and ``b`` share (``inliers``) move from picture ``a`` to ``b``
        (both ``width_px`` x ``height_px``): the scale and the sideways shift of the picture's
        centre of the similarity (scale, turn, shift) that maps them best, by OpenCV's RANSAC
        on the homography's inliers; with the camera's ``focal_px``, the turn between the
        cameras too (``camera_turn``). None when they share too few."""
        shared = self._shared(a, b)
        if shared is None or len(shared[0]) < self.least_matches:
            return None
        turn = None if focal_px is None else camera_turn(shared[2], width_px, height_px, focal_px)
        similarity, _ = cv2.estimateAffinePartial2D(shared[0], shared[1], method=cv2.RANSAC,
                                                    ransacReprojThreshold=self.pixel_error)
        if similarity is None or not np.all(np.isfinite(similarity)):  # a degenerate fit: it tells nothing
            return None
        centre = np.array([width_px / 2.0, height_px / 2.0])
        moved = similarity[:, :2] @ centre + similarity[:, 2]
        return ViewChange(len(shared[0]), float(np.hypot(*similarity[:, 0])), float(moved[0] - centre[0]), turn)

    def _shared(self, a: Keypoints, b: Keypoints) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """The positions in ``a`` and in ``b`` of the keypoint matches one homography explains, and it."""
        if len(a) < self.least_matches or len(b) < 2:
            return None
        # What BFMatcher.knnMatch(k=2) computes (it calls batchDistance), as arrays instead
        # of a DMatch object per keypoint, so the ratio test is one array comparison.
        distances, nearest = cv2.batchDistance(a.descriptors, b.descriptors, cv2.CV_32S,
                                               normType=cv2.NORM_HAMMING, K=2)
        good = np.flatnonzero(distances[:, 0] < self.ratio * distances[:, 1])
        if len(good) < self.least_matches:
            return None
        source = a.points[good]
        target = b.points[nearest[good, 0]]
        homography, mask = cv2.findHomography(source, target, cv2.USAC_DEFAULT, self.pixel_error)
        if homography is None or mask is None:
            return None
        keep = mask.ravel() > 0
        return source[keep], target[keep], homography


class PictureKeypoints:
    """The keypoints of pictures given by their files, read when first asked
    for and kept for the rest of the process (the same file read by the next
    navigator is not read again): ``None`` for a file that cannot be read."""

    _kept: dict[tuple, Keypoints | None] = {}
    _warned: set[str] = set()  # folders whose unreadable pictures were reported (once per process)
    _most_kept = 4_000  # pictures (about 20 kB each); beyond, the oldest are read again when asked for

    def __init__(self, files: Sequence[str], features: LocalFeatures) -> None:
        self.files = list(files)
        self.features = features
        self.any_read = False  # some picture's keypoints came from its file (or the process's cache)

    def __call__(self, index: int) -> Keypoints | None:
        path = Path(self.files[index])
        try:
            stat = path.stat()
        except OSError:
            return self._unreadable(path)
        key = (os.fspath(path), stat.st_mtime_ns, stat.st_size, self.features.keypoints)
        if key not in self._kept:
            image = cv2.imread(os.fspath(path), cv2.IMREAD_GRAYSCALE)
            if len(self._kept) >= self._most_kept:
                self._kept.pop(next(iter(self._kept)))
            self._kept[key] = None if image is None else self.features.describe(image)
        if self._kept[key] is None:
            return self._unreadable(path)
        self.any_read = True
        return self._kept[key]

    def _unreadable(self, path: Path) -> None:
        if os.fspath(path.parent) not in self._warned:
            self._warned.add(os.fspath(path.parent))
            log.warning("%s: cannot read this training picture; the keypoints place and check pictures without it "
                        "(was the dataset moved? process it again where it lies)", path)
        return None

    def view_change(self, picture: Keypoints, index: int, width_px: int, height_px: int) -> ViewChange | None:
        """``LocalFeatures.view_change`` from ``picture`` to the picture ``index`` (None: unreadable)."""
        reference = self(int(index))
        return None if reference is None else self.features.view_change(picture, reference, width_px, height_px)

    def inliers(self, picture: Keypoints, indices: np.ndarray) -> np.ndarray:
        """The homography inliers ``picture`` shares with each picture ``indices`` (0: unreadable)."""
        counts = np.zeros(len(indices), dtype=np.int64)
        for k, index in enumerate(indices):
            reference = self(int(index))
            if reference is not None:
                counts[k] = self.features.inliers(picture, reference)
        return counts
