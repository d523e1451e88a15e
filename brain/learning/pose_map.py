"""The pose map: every training picture put where it was taken, in one frame.

This is the thesis's future work (fuse odometry with vision) in the shape of
RatSLAM's experience map and SPTM's graph of observations:

1. **Segments.** A dataset's rows split wherever the sequence numbers jump (a
   restart, a crash, a picture left out): odometry is trusted only between
   consecutive rows, and every segment has a frame of its own (a robot's odometry
   starts at zero at every connect). A segment without odometry (all poses zero)
   borrows each action's typical motion from the segments that have it, or the
   caller's nominal motions (``pose_segments``).
2. **Place recognition.** Each picture's nearest appearances among all the
   others (``place_recognition``) below ``match_distance`` are candidate "same
   spot" matches.
3. **Placement** (``pose_placement``). Segments are placed in windows of
   ``window`` pictures, each continuing its odometry or placed by a vote of its
   matches; back at a place seen long ago a vote closes the loop, if it moves the
   window no farther than the odometry could have drifted since the last window
   the map knew (``loop_drift_sigmas``), and the map placed so far is solved
   again after it.
4. **Relaxation.** One pose graph of every placed picture (odometry factors,
   Cauchy-robust loop closures). Its first guess is global (``pose_guess``:
   headings from every factor's turn, then positions, each a linear problem,
   false matches weighed out by graduated non-convexity), read against each
   segment's odometry carried rigidly to where the placement put it, its
   headings walked in picture order and kept by the matches, and, once the
   placement refused a vote, over the matches it does not refute
   (``guess_gate_*``); it is
   relaxed on the matches the guess kept, then again after gating every match
   on the relaxed poses (``relax_passes``; the later passes start at an
   optimum and take ``regate_iterations`` steps). The placement alone bends
   where a long drifted stretch met a loop, and Gauss-Newton from there treats
   the closures that would unbend it as outliers. Heading drift is corrected by
   the loop closures, never by assuming that a commanded turn was exact.

Everything is in mm and radians; headings counter-clockwise from +x.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Callable

import numpy as np

from brain.learning.errors import LearningError
from brain.learning.place_recognition import AppearanceSettings, compass_pairs, matching_part, nearest
from brain.learning.pose_graph import GAUSS_NEWTON_STEPS, Factors, compose, inverse, relax
from brain.learning.pose_guess import headings_in_order, initial_guess
from brain.learning.pose_placement import PlacedGraph, agreeing, place_pictures

Report = Callable[[str], None]


@dataclass(frozen=True)
class MapSettings:
    """How pictures are matched and how much each constraint is trusted.

    ``match_distance``: appearance distance below which two pictures are a
    candidate match; ``neighbours``: candidates per picture; ``window``: pictures
    placed at once; ``min_votes``: agreeing matches needed to place a window
    without odometry continuity; ``gate_mm``/``gate_deg``: how far a match may
    disagree with the current estimate and still count; ``same_place_*``: standard
    deviations of a match [mm along the view, mm across it, deg] (the
    defaults: about the 90th percentile of how far apart, along and across,
    the default arena's matched pairs truly stood: 112 and 202 mm);
    ``odometry_*``: of an odometry step [fraction of its length or turn, deg/m
    of driving, floors in mm and deg].
    """

    match_distance: float = 0.2
    neighbours: int = 8
    window: int = 20
    min_votes: int = 3
    gate_mm: float = 1000.0
    gate_deg: float = 45.0
    vote_mm: float = 400.0
    vote_deg: float = 20.0
    same_place_along_mm: float = 100.0
    same_place_across_mm: float = 200.0
    same_place_deg: float = 6.0
    odometry_fraction: float = 0.05
    odometry_deg_per_m: float = 2.0
    odometry_floor_mm: float = 10.0
    odometry_floor_deg: float = 1.0
    blocked_factor: float = 3.0  # odometry of an action that ended blocked is trusted this much less
    exclude_steps: int = 3  # a match needs this many rows between the two pictures of one segment
    compass_neighbours: int = 16  # of these nearest, a pair whose strips agree at some shift is a match too
    compass_distance: float = 0.2
    relax_passes: int = 2  # global relaxations, the matches gated again before each
    regate_iterations: int = 2  # Gauss-Newton steps of each relaxation after the first (it starts at an optimum)
    loop_votes: int = 6  # agreeing matches that move a window off its drifted odometry (a loop closed)
    global_guess: bool = True  # relax from headings-then-positions over every match (pose_guess), not the placement
    loop_drift_sigmas: float = 1.0  # a loop vote may move a window the gate + this many sds of its drift since its anchor
    guess_gate_mm: float = 2000.0  # matches farther apart than this on the placement are left out of the map
    guess_gate_deg: float = 60.0

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, values: dict) -> "MapSettings":
        return cls(**values)


@dataclass
class MapInput:
    """What the map is made of, one entry per picture, in dataset order.

    ``odometry`` (N, 3) [mm, mm, rad] in each segment's own frame; ``segment``
    (N,) segment ids (consecutive rows of one segment are consecutive actions);
    ``actions`` (N,) action indices; ``blocked`` (N,) True where the action ended
    against an obstacle; ``appearances`` (N, D) as ``appearance`` describes them
    (None: every number is searched and matches carry no measured turn)."""

    appearances: np.ndarray
    odometry: np.ndarray
    segment: np.ndarray
    actions: np.ndarray
    blocked: np.ndarray
    appearance: AppearanceSettings | None = None

    @property
    def searched(self) -> np.ndarray:
        return self.appearances if self.appearance is None else matching_part(self.appearances, self.appearance)

    def turns(self, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """How far picture i's camera is turned from picture j's [rad], by the compass."""
        if self.appearance is None or len(i) == 0:
            return np.zeros(len(i))
        return compass_pairs(self.appearances, i, j, self.appearance)[1]


@dataclass
class PoseMapResult:
    poses: np.ndarray  # (N, 3) in the map frame
    placed: np.ndarray  # (N,) bool
    loop_closures: np.ndarray  # (L, 2) picture pairs kept as inliers
    candidate_matches: int
    iterations: int
    loops_closed: int = 0  # windows a vote moved off their drifted odometry
    loops_refused: int = 0  # votes that would have moved a window farther than its drift allows


def candidate_matches(data: MapInput, settings: MapSettings) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(i, j, distance) of candidate same-spot pairs, each pair once, i < j."""
    segment = data.segment
    index = np.arange(len(segment))

    def exclude(rows: np.ndarray, squared: np.ndarray) -> None:
        # Only the band within exclude_steps of each row can be excluded: index that, not a (rows, N) mask.
        columns = rows[:, None] + np.arange(-settings.exclude_steps, settings.exclude_steps + 1)[None, :]
        inside = (columns >= 0) & (columns < len(segment))
        line, columns = np.nonzero(inside)[0], columns[inside]
        same = segment[rows[line]] == segment[columns]
        squared[line[same], columns[same]] = np.inf

    searched = data.searched
    wanted = max(settings.neighbours, settings.compass_neighbours if data.appearance is not None else 0)
    found, distances = nearest(searched, searched, wanted + 1, exclude=exclude, block=512)
    i = np.repeat(index, found.shape[1])
    j = found.ravel()
    d = distances.ravel()
    rank = np.tile(np.arange(found.shape[1]), len(index))
    keep = np.isfinite(d) & (i != j) & (d <= settings.match_distance) & (rank <= settings.neighbours)
    if data.appearance is not None and data.appearance.strip_length:
        # Views a few degrees apart at one spot: far as searched, close by the compass.
        others = np.flatnonzero(np.isfinite(d) & (i != j) & ~keep)
        turned = compass_pairs(data.appearances, i[others], j[others], data.appearance)[0]
        keep[others[turned <= settings.compass_distance]] = True
    i, j, d = i[keep], j[keep], d[keep]
    low, high = np.minimum(i, j), np.maximum(i, j)
    key = low * len(segment) + high
    _, first = np.unique(key, return_index=True)
    return low[first], high[first], d[first]


def build_pose_map(data: MapInput, settings: MapSettings = MapSettings(), report: Report | None = None,
                   progress: Callable[[int], None] | None = None) -> PoseMapResult:
    """Place and relax every picture (see the module docstring)."""
    n = len(data.segment)
    if n == 0:
        raise LearningError("no pictures to make a map of")
    mi, mj, md = candidate_matches(data, settings)
    turn = data.turns(mi, mj)
    partners: list[dict[int, float]] = [{} for _ in range(n)]  # partner -> this picture's turn from it
    for a, b, t in zip(mi, mj, turn):
        partners[a][b] = t
        partners[b][a] = -t
    placement = place_pictures(data, partners, mi, mj, turn, settings, progress)
    placed = placement.placed
    unplaced = int(np.count_nonzero(~placed))
    if unplaced and report:
        report(f"{unplaced} of {n} pictures match nothing in the map and are left out of it "
               f"(a place the other runs never saw)")
    if unplaced and progress is not None:
        progress(unplaced)
    result_poses, inliers, iterations = _relax_all(data, placement.poses, placed, mi, mj, turn, settings,
                                                   placement.anchor, look_alikes=placement.loops_refused > 0)
    return PoseMapResult(result_poses, placed, inliers, len(mi), iterations, placement.loops_closed,
                         placement.loops_refused)


def _relax_all(data: MapInput, poses: np.ndarray, placed: np.ndarray, mi: np.ndarray, mj: np.ndarray,
               turn: np.ndarray, settings: MapSettings, anchor: int,
               look_alikes: bool = False) -> tuple[np.ndarray, np.ndarray, int]:
    placed_graph = PlacedGraph.of(data, placed, settings)
    rows, local, consecutive = placed_graph.rows, placed_graph.local, placed_graph.consecutive
    both = placed[mi] & placed[mj]
    if look_alikes:
        # The placement refused a vote: there are look-alikes that agree among
        # themselves, and the guess below weighs matches by their consensus. So a
        # match the placement puts far apart is left out; without look-alikes the
        # placement, which drifts between loops, refutes nothing.
        both[both] = agreeing(poses[mi[both]], poses[mj[both]], settings, settings.guess_gate_mm,
                              settings.guess_gate_deg)
    mi, mj, turn = mi[both], mj[both], turn[both]

    def graph(use: np.ndarray) -> Factors:
        return placed_graph.factors(mi[use], mj[use], turn[use], settings)

    current = poses[rows].copy()
    fixed = (int(local[anchor]),)
    iterations = 0
    if settings.global_guess and len(mi):
        # The placement's drifted stretches would hold Gauss-Newton in a bent
        # minimum: start from the global guess over every match the placement
        # does not refute, relax on the matches it kept, then gate them all again below.
        reference = _segments_rigid(data, poses, rows)
        follows = np.zeros(len(rows), dtype=bool)
        turns = np.zeros(len(rows))
        turn_sigmas = np.zeros(len(rows))
        follows[local[consecutive + 1]] = True
        turns[local[consecutive + 1]] = placed_graph.steps[:, 2]
        turn_sigmas[local[consecutive + 1]] = placed_graph.sigmas[:, 2]
        reference[:, 2] = headings_in_order(reference[:, 2], follows, turns, turn_sigmas, local[mj], local[mi], turn,
                                            math.radians(settings.same_place_deg), math.radians(settings.vote_deg))
        guess = initial_guess(reference, graph(np.ones(len(mi), dtype=bool)), fixed=fixed)
        result = relax(guess.poses, graph(guess.inlier), fixed=fixed)
        current, iterations = result.poses, result.iterations
    kept = np.zeros((0, 2), dtype=np.int64)
    for done in range(settings.relax_passes):
        gate = agreeing(current[local[mi]], current[local[mj]], settings)
        steps_allowed = GAUSS_NEWTON_STEPS if done == 0 else settings.regate_iterations
        result = relax(current, graph(gate), fixed=fixed, iterations=steps_allowed)
        current = result.poses
        iterations += result.iterations
        kept = np.stack([mi[gate][result.inlier], mj[gate][result.inlier]], axis=1)
    out = poses.copy()
    out[rows] = current
    return out, kept, iterations


def _segments_rigid(data: MapInput, poses: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """The poses of ``rows`` with each segment's odometry carried rigidly to where
    its first placed picture lies: the global guess reads every turn against
    these, and odometry drifts smoothly, while the placement jumps where a vote
    moved a window."""
    out = np.empty((len(rows), 3))
    segment = data.segment[rows]
    for s in np.unique(segment):
        mine = np.flatnonzero(segment == s)
        first = rows[mine[0]]
        out[mine] = compose(compose(poses[first], inverse(data.odometry[first])), data.odometry[rows[mine]])
    return out

