"""A picture's place on the pose map: the training pictures nearest it in
appearance, where they were taken, and how much each match counts.

Distances weigh PHOG and thumbnail by how much each varies at one spot (the
model's same-spot scales); with the compass, every found pose is turned by how
far this picture's camera is turned from the training picture's. A goal picture,
placed alone, may be searched ``sharpen``-ed (PHOG trusted more) or by the
compass over every training picture. Pure: arrays in, arrays out.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from brain.learning.along_view import along_view
from brain.learning.errors import LearningError
from brain.learning.local_features import Keypoints, LocalFeatures, PictureKeypoints
from brain.learning.place_index import PlaceIndex
from brain.learning.place_recognition import CompassTable, compass, nearest, phog_part, thumbnail_part
from brain.learning.pose_belief import best_matches_place, weighted_modes
from brain.learning.pose_belief import near as poses_near  # ``find`` has a parameter named near
from brain.learning.pose_graph import wrap
from brain.learning.pose_model import PoseModel
from brain.learning.triangulation import Triangulator
from brain.learning.visual_homing import Zoom, zoom_to_goal


class Verification(NamedTuple):
    """How ``PictureMatcher.verified_place`` placed a picture: its keypoints and size [px], the
    training pictures that share enough keypoints with it (most first), how many each, the place,
    and those pictures' poses turned by the compass (what the place was weighed from)."""

    keypoints: Keypoints
    width: int
    height: int
    candidates: np.ndarray
    inliers: np.ndarray
    place: np.ndarray
    poses: np.ndarray | None = None


class PictureMatcher:
    """Finds a picture's matches among a ``PoseModel``'s training pictures.

    ``matches``: training appearances consulted per picture; ``use_compass``:
    turn found poses by the strip compass (old models have no strip);
    ``compass_sigma``: the compass distance that halves a goal match's weight
    (about); ``goal_sharpness``: how much more PHOG is trusted when placing one
    picture alone. ``last_weighted`` / ``last_raw`` keep the last searched
    picture (as searched, and as described) for comparing it with the goal
    picture (``set_goal``; ``goal_weighted`` None: no goal picture).

    ``search_by_compass``: a picture's matches are the training pictures whose
    strips agree best at any sideways shift, weighed by ``localize_sigma`` (the
    compass distance above the best one that halves a weight, about), instead
    of its nearest neighbours by PHOG and thumbnail. Those change with every few
    degrees of turn, and the robot's headings drift between the training
    pictures': measured on fresh pictures at random free poses of the default
    arena, the first match lay within 500 mm and 45 deg of the truth for 80% by
    the compass against 44% by PHOG and thumbnail (2630 training pictures). It
    compares every training picture (about 15 ms at 2630) up to ``compass_budget``
    of them; beyond, see ``find``.

    ``row_weight``: how much the compass also compares each strip row by row,
    which another light changes less (see ``CompassTable``; 0: the whole strip
    alone), when placing a picture alone (a goal) among the training pictures;
    ``localize_rows``: also in ``find``. Measured on the default arena's seed-1
    map, 20 runs per start: rows in goal placement alone arrived in 71 of 80
    runs (70 without) and on another day in 29 (24); rows in every search too,
    62 and 35, with twice the false stops on the same day. Today's pictures
    are compared with the goal picture, taken in today's light, by the whole
    strip.

    ``verify_goal``: keypoints (``verified_place``) place goal pictures and, with
    ``keypoint_compass`` above 0, the pictures ``find`` searches whose best compass
    distance exceeds it (``_with_verified_place``: the verified place joins the
    matches with ``keypoint_share`` of their weight, spread by ``place_sigma``
    (mm, rad)); with ``triangulate``, that place (``last_verified_place``) is
    triangulated from the training pictures' view changes (``Triangulator``), not
    where they were taken.
    """

    def __init__(self, model: PoseModel, matches: int = 24, use_compass: bool = True,
                 compass_sigma: float = 0.05, goal_sharpness: float = 4.0, search_by_compass: bool = False,
                 localize_sigma: float = 0.05, row_weight: float = 0.0, localize_rows: bool = False,
                 verify_goal: bool = True, keypoint_compass: float = 0.0, keypoint_share: float = 0.5,
                 place_sigma: tuple[float, float] = (250.0, 0.26), triangulate: bool = False) -> None:
        self.model = model
        self.matches = int(matches)
        self.use_compass = bool(use_compass) and model.appearance.strip_length > 0
        self.compass_sigma = float(compass_sigma)
        self.goal_sharpness = float(goal_sharpness)
        self.search_by_compass = bool(search_by_compass) and self.use_compass
        self.localize_sigma = float(localize_sigma)
        self.compass_budget = 4096  # training pictures the compass may compare per picture (about 20 ms)
        self.global_candidates = 256
        self._places = PlaceIndex(model.poses)
        self.row_weight = float(row_weight)
        self.localize_rows = bool(localize_rows)
        self._strips = (CompassTable(model.appearances, model.appearance, self.row_weight)
                        if model.appearance.strip_length else None)
        self._goal_weighted: np.ndarray | None = None
        self.last_weighted: np.ndarray | None = None
        self.last_raw: np.ndarray | None = None
        self.last_picture: np.ndarray | None = None  # the last searched picture itself, if given
        self.goal_weighted: np.ndarray | None = None
        self.goal_raw: np.ndarray | None = None
        self._compass_to_goal: float | None = None  # of the last searched picture, once asked
        self._zoom_to_goal: Zoom | None = None  # likewise
        self.local_features = LocalFeatures() if verify_goal else None
        self._keypoints = PictureKeypoints(model.pictures, self.local_features) if verify_goal else None
        self.triangulator = (Triangulator(self.local_features, self._keypoints, model.poses, model.appearance.hfov_deg)
                             if verify_goal else None)
        self.triangulate = bool(triangulate) and verify_goal
        self.least_inliers = 20  # keypoint matches one homography explains, for a verified goal place
        self.unverified = False  # ``verified_place`` last compared readable training pictures, and none shared enough
        self.keypoint_compass = float(keypoint_compass) if verify_goal else 0.0
        self.keypoint_share = float(keypoint_share)
        self.place_sigma = np.asarray(place_sigma, dtype=np.float64)  # (mm, rad) for a verified place in ``find``
        self.last_compass: float | None = None  # the last searched picture's best compass distance
        self._last_verified: np.ndarray | None = None  # its verified place, once computed
        self._verified_last = False
        self._verified_by: Verification | None = None  # how the last verified picture was placed
        self._weighted = weighted_appearances(model.appearances, model)
        self._weighted_sq = np.einsum("ij,ij->i", self._weighted, self._weighted)

    def find(self, appearance: np.ndarray, count: int | None = None, sharpen: bool = False,
             near: np.ndarray | None = None, picture: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, float]:
        """Poses of the nearest training appearances, their weights, the best
        distance. ``picture``: the picture itself; when its best compass distance
        exceeds ``keypoint_compass`` (0: never), its verified place joins the matches
        with ``keypoint_share`` of their weight (``_with_verified_place``).
        ``near``: poses (N, 3) the robot may stand at (the particles);
        with more training pictures than ``compass_budget``, the compass then
        compares only those taken within a cell of them and the
        ``global_candidates`` nearest by PHOG and thumbnail (a way back from a
        wrong belief). Measured on the default arena's 2630 pictures, where all
        fit the budget: pruned so, 74 of 80 seeded runs arrived against 77."""
        appearance = np.asarray(appearance, dtype=np.float32)
        if appearance.shape != (self.model.appearances.shape[1],):
            raise LearningError(f"an appearance of this model has {self.model.appearances.shape[1]} numbers, "
                                f"not shape {appearance.shape}")
        if sharpen:
            # One picture alone (a goal): trust its best matches more, PHOG above all
            # (measured: the right place first 70 % of the time against 60 %).
            found, distances = self._sharpened_nearest(appearance, count or self.matches)
            d = distances[0].astype(np.float64)
            weights = np.exp(-0.5 * (d ** 2 - d.min() ** 2)) + 1e-12
            return self.turned(appearance, found[0]), weights, float(d[0])
        weighted = weighted_appearances(appearance[None], self.model)
        self.last_weighted = weighted[0]
        self.last_raw, self.last_picture = appearance, picture
        self._compass_to_goal = self._zoom_to_goal = None
        self.last_compass = self._last_verified = None
        self._verified_last = False
        count = count or self.matches
        pruned = (self.search_by_compass and near is not None and len(near) > 0
                  and len(self.model.poses) > self.compass_budget)
        searched = max(count, self.global_candidates) if pruned else count
        found, distances = nearest(weighted, self._weighted, searched, reference_sq=self._weighted_sq)
        d = distances[0].astype(np.float64)
        if self.search_by_compass:
            among = None
            if pruned:
                local = self._places.near(near)
                if len(local) + self.global_candidates < len(self.model.poses):
                    among = np.union1d(local, found[0][:self.global_candidates])
            poses, weights, self.last_compass = self.compass_matches(appearance, count, self.localize_sigma, among,
                                                                     self.localize_rows)
            if picture is not None and self.keypoint_compass and self.last_compass > self.keypoint_compass:
                poses, weights = self._with_verified_place(appearance, picture, poses, weights)
            return poses, weights, float(d[0])
        weights = np.exp(-0.5 * (d ** 2 - 2.0)) + 1e-12
        return self.turned(appearance, found[0], self.localize_rows), weights, float(d[0])

    def goal_places(self, appearance: np.ndarray, sigma: np.ndarray, count: int,
                    picture: np.ndarray | None = None) -> tuple[list[np.ndarray], float | None]:
        """Up to ``count`` distinct places (x_mm, y_mm, theta_rad) where a picture
        alone (a goal) may have been taken, the most likely first: where its best
        compass matches were taken, then the modes of its compass, sharpened and
        plain matches, each at least two ``sigma`` (mm, rad) from those before;
        and its best compass distance (None without the compass). Given the
        ``picture`` itself, its verified place (``verified_place``) comes first
        when it lies farther than that from the first of the others, and the
        look-alikes its keypoints cannot tell from it (``_look_alikes``) next."""
        poses, weights, best = self.find(appearance, count=2 * self.matches)
        if best > 4.0:
            raise LearningError(f"the goal picture matches no training picture well (best distance {best:.2f}); "
                                f"take it where the robot was trained")
        sharp_poses, sharp_weights, _ = self.find(appearance, count=2 * self.matches, sharpen=True)
        found = [weighted_modes(sharp_poses, sharp_weights, sigma, count)]
        best_compass = None
        if self.use_compass:
            *poses_w, best_compass = self.compass_matches(appearance, 2 * self.matches)
            found[:0] = [[best_matches_place(*poses_w, sigma)], weighted_modes(*poses_w, sigma, count)]
        found.append(weighted_modes(poses, weights, sigma, count))
        verified = None if picture is None else self.verified_place(appearance, picture, sigma)
        if verified is not None:
            alikes = self._look_alikes(sigma)  # next after the verified place
            if not poses_near(found[0][0][None], verified, 2 * sigma[0], 2 * sigma[1]).any():
                found[:0] = [[verified], alikes]
            else:
                found.insert(1, alikes)
        first = found[0][0]
        others = []
        for mode in (m for modes in found for m in modes):
            if not poses_near(np.array([first] + others), mode, 2 * sigma[0], 2 * sigma[1]).any():
                others.append(mode)
        return [first] + others[:count - 1], best_compass

    def verified_place(self, appearance: np.ndarray, picture: np.ndarray, sigma: np.ndarray,
                       shortlist: int = 24) -> np.ndarray | None:
        """Where the training pictures sharing the most keypoints with ``picture``
        under one homography were taken (``local_features``), weighed by those
        inliers and turned by the compass; the candidates are the ``shortlist``
        best by the compass (with rows and without), sharpened and plain PHOG.
        None without ``verify_goal``, or when no candidate shares
        ``least_inliers`` (its files unreadable, say)."""
        if self._keypoints is None:
            return None
        candidates = self._keypoint_candidates(np.asarray(appearance, dtype=np.float32), shortlist)
        keypoints = self.local_features.describe(picture)
        inliers = self._keypoints.inliers(keypoints, candidates)
        order = np.argsort(-inliers, kind="stable")
        inliers, candidates = inliers[order], candidates[order]
        enough = inliers >= self.least_inliers
        self.unverified = not enough.any() and self._keypoints.any_read
        if not enough.any():
            self._verified_by = None
            return None
        poses = self.turned(appearance, candidates[enough])
        place = best_matches_place(poses, inliers[enough].astype(np.float64), sigma)
        self._verified_by = Verification(keypoints, picture.shape[1], picture.shape[0], candidates[enough],
                                         inliers[enough], place, poses)
        return place

    def _look_alikes(self, sigma: np.ndarray, share: float = 0.8) -> list[np.ndarray]:
        """The other places where training pictures sharing at least ``share`` of the most keypoints
        the last verification found were taken, each more than two ``sigma`` from the verified place
        and from those before, the most shared first: look-alikes the keypoints cannot tell apart.
        Why: on the office (the map from the truth), the meeting room's goal picture shared 44 and 43
        keypoints with pictures taken 2.5 m from it, facing 90 deg another way, and 43 with one taken
        100 mm from it; the robot went to the first, saw there that it was not the goal, and went on to
        the compass's next places, 8-11 m away."""
        verification = self._verified_by
        if verification is None:
            return []
        places = [verification.place]
        for pose in verification.poses[verification.inliers >= share * verification.inliers[0]]:
            if not poses_near(np.array(places), pose, 2 * sigma[0], 2 * sigma[1]).any():
                places.append(pose)
        return places[1:]

    def along_view_fix(self, within_rad: float = math.radians(25.0)) -> tuple[float, float] | None:
        """The last searched picture's (view heading [rad], position along it [mm]), if ``find``
        verified it: by how its keypoints grow against its verified candidates taken facing
        within ``within_rad`` of its verified place (``along_view``); None when they do not tell."""
        if self._last_verified is None or self._verified_by is None:
            return None
        keypoints, width, height, candidates, inliers, place, _ = self._verified_by
        facing = np.abs(wrap(self.model.poses[candidates, 2] - place[2])) < within_rad
        changes = [self._keypoints.view_change(keypoints, int(c), width, height) for c in candidates[facing]]
        known = [k for k, change in enumerate(changes) if change is not None and change.scale > 0]
        if len(known) < 3:
            return None
        poses = self.model.poses[candidates[facing][known]]
        positions = poses[:, 0] * math.cos(place[2]) + poses[:, 1] * math.sin(place[2])
        fix = along_view(positions, np.log([changes[k].scale for k in known]), inliers[facing][known])
        return None if fix is None else (float(place[2]), fix[0])

    def _with_verified_place(self, appearance: np.ndarray, picture: np.ndarray, poses: np.ndarray,
                             weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The matches and the picture's verified place, which holds ``keypoint_share``
        of the weight. Why only when the compass is unsure: at random free poses of the
        default arena (seed-1 map, 200 pictures each), the compass's first match was right
        (500 mm, 45 deg) for 97% on the same day, the verified place for 96%; on another
        day 48% against 69%, and there 163 of 200 best compass distances exceeded 0.35
        against 10 of 200 on the same day. A verification costs 0.1-0.2 s."""
        place = self.last_verified_place(picture)
        if place is None:
            return poses, weights
        share = self.keypoint_share
        return np.vstack([poses, place[None]]), np.append(weights, weights.sum() * share / (1.0 - share))

    @property
    def verification(self) -> Verification | None:
        """How the last verified picture was placed (None: not verified)."""
        return self._verified_by

    @property
    def placed_by_keypoints(self) -> np.ndarray | None:
        """The last searched picture's verified place if computed (``find``, ``last_verified_place``)."""
        return self._last_verified

    def last_verified_place(self, picture: np.ndarray) -> np.ndarray | None:
        """``verified_place`` of the last searched picture (``picture`` itself), computed once."""
        if not self._verified_last:
            place = self.verified_place(self.last_raw, picture, self.place_sigma)
            if place is not None and self.triangulate:
                exact = self.triangulator.place(self._verified_by)
                place = place if exact is None else exact
            self._last_verified = place
            self._verified_last = True
        return self._last_verified

    def _keypoint_candidates(self, appearance: np.ndarray, count: int) -> np.ndarray:
        lists = []
        if self.use_compass:
            lists += [np.argsort(self._compare(appearance, None, rows)[0], kind="stable")[:count]
                      for rows in (True, False)]
        sharp, _ = self._sharpened_nearest(appearance, count)
        plain, _ = nearest(weighted_appearances(appearance[None], self.model), self._weighted, count,
                           reference_sq=self._weighted_sq)
        return np.unique(np.concatenate(lists + [sharp[0], plain[0]]).astype(np.int64))

    def _sharpened_nearest(self, appearance: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
        """``nearest`` with PHOG trusted ``goal_sharpness`` times more, for one picture alone."""
        if self._goal_weighted is None:
            self._goal_weighted = weighted_appearances(self.model.appearances, self.model, self.goal_sharpness)
        return nearest(weighted_appearances(appearance[None], self.model, self.goal_sharpness),
                       self._goal_weighted, count)

    def set_goal(self, appearance: np.ndarray | None) -> None:
        """The goal picture's appearance, as described, to compare searched pictures with (None: none)."""
        self.goal_raw = None if appearance is None else np.asarray(appearance, dtype=np.float32)
        self.goal_weighted = None if appearance is None else weighted_appearances(self.goal_raw[None], self.model)[0]
        self._compass_to_goal = self._zoom_to_goal = None

    def searched_distance_to_goal(self) -> float:
        """The last searched picture's distance to the goal picture, as searched (in same-spot scales)."""
        return float(np.linalg.norm(self.last_weighted - self.goal_weighted))

    def compass_to_goal(self, zoomed: bool = False) -> float:
        """How well the last searched picture's strip agrees with the goal picture's at
        its best shift; computed once per picture however often it is asked.
        ``zoomed``: at its best zoom too, if that agrees better (``zoom_to_goal``)."""
        if self._compass_to_goal is None:
            self._compass_to_goal = float(compass(self.last_raw, self.goal_raw[None], self.model.appearance)[0][0])
        if zoomed:
            return min(self._compass_to_goal, self.zoom_to_goal().compass_distance)
        return self._compass_to_goal

    def zoom_to_goal(self) -> Zoom:
        """How the last searched picture's strip, magnified, agrees with the goal
        picture's (``visual_homing``); computed once per picture."""
        if self._zoom_to_goal is None:
            self._zoom_to_goal = zoom_to_goal(self.last_raw, self.goal_raw, self.model.appearance)
        return self._zoom_to_goal

    def compass_matches(self, appearance: np.ndarray, count: int, sigma: float | None = None,
                        among: np.ndarray | None = None, rows: bool = True) -> tuple[np.ndarray, np.ndarray, float]:
        """Poses (turned by the compass) and weights of the ``count`` training
        pictures whose strips agree best with this one at any sideways shift: a
        goal picture taken a few tens of degrees from every training picture
        there still finds its place. Every training picture is compared, or
        those indexed by ``among``; and the best distance."""
        distance, turn = self._compare(appearance, among, rows)
        order = np.argsort(distance, kind="stable")[:count]
        found = order if among is None else np.asarray(among, dtype=np.int64)[order]
        distance, turn = distance[order], turn[order]
        poses = self.model.poses[found].copy()
        poses[:, 2] = wrap(poses[:, 2] + turn)
        sigma = self.compass_sigma if sigma is None else sigma
        weights = np.exp(-0.5 * ((distance - distance.min()) / sigma) ** 2) + 1e-12
        return poses, weights, float(distance[0])

    def turned(self, appearance: np.ndarray, found: np.ndarray, rows: bool = True) -> np.ndarray:
        """The poses of training pictures ``found``, each turned by how far the
        compass says this picture's camera is turned from that one's."""
        poses = self.model.poses[found].copy()
        if self.use_compass:
            _, turn = self._compare(appearance, found, rows)
            poses[:, 2] = wrap(poses[:, 2] + turn)
        return poses

    def _compare(self, appearance: np.ndarray, among: np.ndarray | None,
                 rows: bool = True) -> tuple[np.ndarray, np.ndarray]:
        if self._strips is None:
            count = len(self.model.poses) if among is None else len(among)
            return np.zeros(count), np.zeros(count)
        return self._strips.compare(appearance, among, rows=rows)


def weighted_appearances(appearances: np.ndarray, model: PoseModel, phog_sharpness: float = 1.0) -> np.ndarray:
    """Appearances with each half divided by its same-spot scale: one distance
    then weighs PHOG and thumbnail by how much each varies at one spot."""
    phog_scale, thumbnail_scale = model.match_scales
    phog_scale /= phog_sharpness
    return np.ascontiguousarray(np.hstack([phog_part(appearances, model.appearance) / phog_scale,
                                           thumbnail_part(appearances, model.appearance) / thumbnail_scale]),
                                dtype=np.float32)
