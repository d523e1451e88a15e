"""How far along the view a goal picture was taken: the compass strip's zoom.

Walking towards a wall, everything in the picture grows away from its centre.
So if today's strip, magnified about its centre by ``z`` (and slid sideways, the
compass's turn), agrees with the goal picture's strip better than it does
unmagnified, the goal picture was taken ahead of the robot (z > 1) or behind it
(z < 1). That tells a robot one step short of its goal, looking the goal's way
and seeing nearly the goal's picture (a far wall changes little over a step),
that one more move is due. Measured on the default arena, at random poses
within 700 mm along and 400 mm across each scenario goal, 10 deg either way:
every pose 400-700 mm behind its goal had its best zoom at 1.1 or more, and 5%
of those within 200 mm of it. As the navigator's rule (``PoseNavigator``'s
``_goal_ahead``), on the seed-1 benchmark: 70 -> 73 of 80 arrivals, false stops
6 -> 3 (the three a step short now move on).

The strips are grey pictures a few dozen pixels wide (``AppearanceSettings``);
OpenCV warps them. Pure: arrays in, numbers out.

Another day's light and people change the strips, not the keypoints of what
stays (``KeypointHoming``): the keypoints today's picture shares with the goal
picture spread apart when the goal was taken ahead, and slide sideways by more
than the turn between the two cameras when it was taken aside.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from brain.learning.local_features import ViewChange
from brain.learning.place_recognition import AppearanceSettings, strip_part
from brain.learning.pose_graph import wrap

ZOOMS = np.round(np.arange(0.75, 1.451, 0.05), 2)
_LEAST_OVERLAP = 0.4  # of the strip both views must see at a zoom and shift
_ZOOM_GAIN = 0.7  # a zoom counts when it brings the distance down to this share or less


@dataclass(frozen=True)
class Zoom:
    """The best magnification of today's strip onto the goal's, the strips'
    distance there (1 - correlation, 0 alike .. 2) and at no magnification
    (each at its best sideways shift)."""

    factor: float
    distance: float
    unzoomed: float

    @property
    def compass_distance(self) -> float:
        """The distance at the best zoom on the compass's scale (0 alike .. 2)."""
        return float(np.sqrt(2.0 * max(self.distance, 0.0)))


def zoom_to_goal(appearance: np.ndarray, goal: np.ndarray, settings: AppearanceSettings,
                 zooms: np.ndarray = ZOOMS) -> Zoom:
    """The zoom that best turns picture ``appearance``'s strip into ``goal``'s."""
    if not settings.strip_length:
        return Zoom(1.0, 0.0, 0.0)
    shape = (settings.strip_height, settings.strip_width)
    today = strip_part(np.asarray(appearance, dtype=np.float32), settings).reshape(shape)
    wanted = strip_part(np.asarray(goal, dtype=np.float32), settings).reshape(shape)
    height, width = shape
    widest = min(settings.strip_max_shift, width - 2)
    canvas = (width + 2 * widest, height)  # every sideways shift is a slice of one warp per zoom
    ones = np.ones(shape, dtype=np.float32)
    best = {}
    for zoom in zooms:
        warp = np.array([[zoom, 0.0, (1.0 - zoom) * (width - 1) / 2 + widest],
                         [0.0, zoom, (1.0 - zoom) * (height - 1) / 2]], dtype=np.float32)
        grown = cv2.warpAffine(today, warp, canvas, flags=cv2.INTER_LINEAR, borderValue=0.0)
        seen = cv2.warpAffine(ones, warp, canvas, flags=cv2.INTER_NEAREST, borderValue=0.0) > 0.5
        shifted = sliding_window_view(grown, width, axis=1).transpose(1, 0, 2)  # (shifts, height, width)
        masks = sliding_window_view(seen, width, axis=1).transpose(1, 0, 2)
        distances = _correlation_distances(shifted, wanted, masks)
        if np.isfinite(distances).any():
            best[float(zoom)] = float(np.min(distances))
    factor = min(best, key=best.get)
    return Zoom(factor, best[factor], best.get(1.0, best[factor]))


def goal_ahead(zoom: Zoom, least_zoom: float = 1.1) -> bool:
    """The goal picture was taken ahead along the view: today's strip magnified by
    ``least_zoom`` or more agrees with it clearly better than unmagnified."""
    return zoom.factor >= least_zoom and zoom.distance <= _ZOOM_GAIN * zoom.unzoomed


@dataclass(frozen=True)
class KeypointHoming:
    """Where the goal picture was taken, seen from today's camera, by how their shared
    keypoints move (``ViewChange``): the log of the scale is the step along the view
    over the scene's depth, and the shift's angle less the turn between the cameras
    is the step aside over it. Measured on the default arena at its three goals,
    today's camera within 120 mm and 6 deg of the goal's: the scale within
    0.96-1.04 and the unexplained shift within 2.2 deg (10th-90th percentiles),
    on the same day and another day alike; a step of 500 mm behind, 1.12-1.24;
    ahead, 0.79-0.85; aside, 7-14 deg (the strip compass, on another day, found
    one step aside closer to the goal picture than the goal itself). Both fit a
    ``depth_mm`` of about 3 m there.

    ``scale_tolerance`` (of the log scale) and ``turn_tolerance_rad``: within both,
    the goal picture was taken here; ``least_inliers``: fewer shared keypoints
    say nothing; ``most_mm``: the longest step one look may ask for."""

    depth_mm: float = 3000.0
    scale_tolerance: float = 0.1
    turn_tolerance_rad: float = math.radians(5.0)
    least_inliers: int = 20
    most_mm: float = 750.0

    def offset(self, change: ViewChange | None, turn_to_goal_rad: float,
               focal_px: float) -> tuple[float, float] | None:
        """Where the goal picture's camera stands from today's, (ahead, left) in mm, when
        beyond the tolerances; None when the goal picture was taken here, or the pictures
        share too little to tell. ``turn_to_goal_rad``: the goal camera's heading less
        today's (counter-clockwise), as the robot believes; ``focal_px``: the camera's."""
        if change is None or change.inliers < self.least_inliers or change.scale <= 0:
            return None
        along = math.log(change.scale)
        aside = float(wrap(math.atan2(change.shift_px, focal_px) - turn_to_goal_rad))
        if abs(along) <= self.scale_tolerance and abs(aside) <= self.turn_tolerance_rad:
            return None
        ahead_mm = along * self.depth_mm if abs(along) > self.scale_tolerance else 0.0
        left_mm = aside * self.depth_mm if abs(aside) > self.turn_tolerance_rad else 0.0
        return (float(np.clip(ahead_mm, -self.most_mm, self.most_mm)),
                float(np.clip(left_mm, -self.most_mm, self.most_mm)))


def _correlation_distances(shifted: np.ndarray, wanted: np.ndarray, masks: np.ndarray) -> np.ndarray:
    """1 - the correlation of each shifted strip with ``wanted`` over its mask
    (inf where the mask covers less than ``_LEAST_OVERLAP``)."""
    a = np.where(masks, shifted, 0.0).astype(np.float64)
    b = np.where(masks, wanted[None], 0.0).astype(np.float64)
    n = masks.sum(axis=(1, 2)).astype(np.float64)
    sa, sb = a.sum(axis=(1, 2)), b.sum(axis=(1, 2))
    n_safe = np.maximum(n, 1.0)
    cross = (a * b).sum(axis=(1, 2)) - sa * sb / n_safe
    norms = np.sqrt(np.maximum((a * a).sum(axis=(1, 2)) - sa * sa / n_safe, 0.0)
                    * np.maximum((b * b).sum(axis=(1, 2)) - sb * sb / n_safe, 0.0))
    distances = 1.0 - np.divide(cross, norms, out=np.zeros_like(cross), where=norms > 0)
    return np.where(n >= _LEAST_OVERLAP * masks[0].size, distances, np.inf)
