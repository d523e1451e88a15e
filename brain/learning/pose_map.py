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
3. **Placement.** Segments are placed in windows of ``window`` pictures, longest
   segment first, whose first picture defines the map's frame. A window either
   continues its segment's odometry from the window before it, or -- at a
   segment's start, or after a stretch the map could not place -- is placed by a
   vote: every match implies a transform from the segment's odometry frame into
   the map, and the transform most matches agree on (at least ``min_votes``) wins.
   Matches that agree with the window's pose become loop closures, and the
   window is relaxed against the fixed poses already placed. Back at a place
   seen long ago the odometry may have drifted past the gate: a window whose
   odometry finds fewer than ``min_votes`` matches within it is placed by a
   vote of at least ``loop_votes`` agreeing matches instead (a loop closed; the
   global relaxation then bends the path since).
4. **Relaxation.** One pose graph of every placed picture (odometry factors,
   Cauchy-robust loop closures). Its first guess is global (``pose_guess``:
   headings from every factor's turn, then positions, each a linear problem,
   false matches weighed out by graduated non-convexity), read against each
   segment's odometry carried rigidly to where the placement put it, its
   headings walked in picture order and kept by the matches; it is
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
from dataclasses import asdict, dataclass, replace
from typing import Callable

import numpy as np

from brain.learning.errors import LearningError
from brain.learning.place_recognition import AppearanceSettings, compass_pairs, matching_part, nearest
from brain.learning.pose_graph import GAUSS_NEWTON_STEPS, Factors, compose, inverse, relative, relax, wrap
from brain.learning.pose_guess import headings_in_order, initial_guess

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


def odometry_sigmas(steps: np.ndarray, blocked: np.ndarray, settings: MapSettings) -> np.ndarray:
    """(K, 3) standard deviations of odometry steps (K, 3)."""
    length = np.hypot(steps[:, 0], steps[:, 1])
    turn = np.abs(steps[:, 2])
    xy = settings.odometry_floor_mm + settings.odometry_fraction * length
    theta = (math.radians(settings.odometry_floor_deg) + settings.odometry_fraction * turn
             + math.radians(settings.odometry_deg_per_m) * length / 1000.0)
    sigma = np.stack([xy, xy, theta], axis=1)
    sigma[blocked] *= settings.blocked_factor
    return sigma


def candidate_matches(data: MapInput, settings: MapSettings) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(i, j, distance) of candidate same-spot pairs, each pair once, i < j."""
    segment = data.segment
    index = np.arange(len(segment))

    def exclude(rows: np.ndarray, squared: np.ndarray) -> None:
        near = (segment[rows][:, None] == segment[None, :]) & \
               (np.abs(rows[:, None] - index[None, :]) <= settings.exclude_steps)
        squared[near] = np.inf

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
    poses = np.zeros((n, 3))
    placed = np.zeros(n, dtype=bool)
    segments = [np.flatnonzero(data.segment == s) for s in np.unique(data.segment)]
    segments.sort(key=len, reverse=True)
    windows = [(k, rows[start:start + settings.window]) for k, rows in enumerate(segments)
               for start in range(0, len(rows), settings.window)]
    anchor = segments[0][0]
    pending = windows
    first = True
    while pending:
        left = []
        for k, rows in pending:
            if first:
                poses[rows] = compose(np.zeros(3), relative(data.odometry[rows[0]], data.odometry[rows]))
                placed[rows] = True
                first = False
                _advance(progress, len(rows))
                continue
            if _place_window(rows, data, partners, poses, placed, settings):
                _advance(progress, len(rows))
            else:
                left.append((k, rows))
        if len(left) == len(pending):
            break
        pending = left
    unplaced = int(np.count_nonzero(~placed))
    if unplaced and report:
        report(f"{unplaced} of {n} pictures match nothing in the map and are left out of it "
               f"(a place the other runs never saw)")
    _advance(progress, unplaced)
    result_poses, inliers, iterations = _relax_all(data, poses, placed, mi, mj, turn, settings, anchor)
    return PoseMapResult(result_poses, placed, inliers, len(mi), iterations)


def _advance(progress, n: int) -> None:
    if progress is not None and n:
        progress(n)


def _place_window(rows: np.ndarray, data: MapInput, partners, poses: np.ndarray, placed: np.ndarray,
                  settings: MapSettings) -> bool:
    """Place one window of a segment; False if neither continuity nor a vote can."""
    previous = rows[0] - 1
    odom = data.odometry
    transform = None  # segment odometry frame -> map frame
    if previous >= 0 and data.segment[previous] == data.segment[rows[0]] and placed[previous]:
        transform = compose(poses[previous], inverse(odom[previous]))
    matches = [(i, j) for i in rows for j in partners[i] if placed[j]]
    turn = {(i, j): partners[i][j] for i, j in matches}
    if transform is None:
        transform = _vote(matches, [turn[m] for m in matches], odom, poses, settings)
        if transform is None:
            return False
        previous = -1
    initial = compose(transform, odom[rows])
    def agreeing(initial: np.ndarray) -> list[tuple[int, int]]:
        return [(i, j) for i, j in matches if _agrees(initial[rows.searchsorted(i)], poses[j], settings)]

    inlier = agreeing(initial)
    if previous >= 0 and len(inlier) < settings.min_votes:
        # Back at a place seen long ago, the odometry has drifted past the gate:
        # a vote of many matches closes the loop here (the global relaxation
        # then bends the path since), not one that few of them agree on.
        strict = replace(settings, min_votes=settings.loop_votes)
        closing = _vote(matches, [turn[m] for m in matches], odom, poses, strict)
        if closing is not None:
            initial = compose(closing, odom[rows])
            inlier = agreeing(initial)
            previous = -1
    local = {int(r): k for k, r in enumerate(rows)}
    fixed_rows = sorted({j for _, j in inlier} | ({int(previous)} if previous >= 0 else set()))
    for r in fixed_rows:
        local[r] = len(local)
    window_poses = np.vstack([initial, poses[fixed_rows]]) if fixed_rows else initial.copy()
    factors = Factors()
    steps = relative(odom[rows[:-1]], odom[rows[1:]])
    factors.add([local[r] for r in rows[:-1]], [local[r] for r in rows[1:]], steps,
                odometry_sigmas(steps, data.blocked[rows[:-1]], settings), robust=False)
    if previous >= 0:
        step = relative(odom[previous], odom[rows[0]])[None]
        factors.add([local[int(previous)]], [local[int(rows[0])]], step,
                    odometry_sigmas(step, data.blocked[[previous]], settings), robust=False)
    if inlier:
        factors.add([local[j] for _, j in inlier], [local[i] for i, _ in inlier],
                    _same_place([turn[m] for m in inlier]), _same_place_sigma(settings), robust=True)
    fixed = list(range(len(rows), len(window_poses))) if fixed_rows else [0]
    relaxed = relax(window_poses, factors, fixed=fixed).poses
    poses[rows] = relaxed[:len(rows)]
    placed[rows] = True
    return True


def _same_place(turns) -> np.ndarray:
    """Two matched pictures: taken at one spot, the second turned by ``turns`` from the first."""
    turns = np.asarray(turns, dtype=np.float64)
    return np.column_stack([np.zeros(len(turns)), np.zeros(len(turns)), turns])


def _same_place_sigma(settings: MapSettings) -> np.ndarray:
    return np.array([settings.same_place_along_mm, settings.same_place_across_mm,
                     math.radians(settings.same_place_deg)])


def _agrees(pose: np.ndarray, other: np.ndarray, settings: MapSettings) -> bool:
    return (math.hypot(pose[0] - other[0], pose[1] - other[1]) <= settings.gate_mm
            and abs(float(wrap(pose[2] - other[2]))) <= math.radians(settings.gate_deg))


def _vote(matches, turns, odom: np.ndarray, poses: np.ndarray, settings: MapSettings):
    """The odometry-frame -> map transform most matches agree on, or None."""
    if len(matches) < settings.min_votes:
        return None
    i = np.array([m[0] for m in matches])
    j = np.array([m[1] for m in matches])
    seen_from = compose(poses[j], _same_place(turns))  # where each match puts picture i
    transforms = compose(seen_from, inverse(odom[i]))
    # Agreement is judged where it matters: at the window's pictures.
    centre = odom[i]
    best, best_votes = None, 0
    for t in transforms:
        predicted = compose(t, centre)
        close = (np.hypot(predicted[:, 0] - seen_from[:, 0], predicted[:, 1] - seen_from[:, 1]) <= settings.vote_mm) & \
                (np.abs(wrap(predicted[:, 2] - seen_from[:, 2])) <= math.radians(settings.vote_deg))
        votes = int(close.sum())
        if votes > best_votes:
            best, best_votes = t, votes
    if best_votes < settings.min_votes:
        return None
    return best


def _relax_all(data: MapInput, poses: np.ndarray, placed: np.ndarray, mi: np.ndarray, mj: np.ndarray,
               turn: np.ndarray, settings: MapSettings, anchor: int) -> tuple[np.ndarray, np.ndarray, int]:
    rows = np.flatnonzero(placed)
    local = np.full(len(poses), -1, dtype=np.int64)
    local[rows] = np.arange(len(rows))
    consecutive = rows[:-1][(np.diff(rows) == 1) & (data.segment[rows[1:]] == data.segment[rows[:-1]])]
    steps = relative(data.odometry[consecutive], data.odometry[consecutive + 1])
    sigmas = odometry_sigmas(steps, data.blocked[consecutive], settings)
    both = placed[mi] & placed[mj]
    mi, mj, turn = mi[both], mj[both], turn[both]

    def graph(use: np.ndarray) -> Factors:
        factors = Factors()
        factors.add(local[consecutive], local[consecutive + 1], steps, sigmas, robust=False)
        factors.add(local[mj[use]], local[mi[use]], _same_place(turn[use]), _same_place_sigma(settings), robust=True)
        return factors

    current = poses[rows].copy()
    fixed = (int(local[anchor]),)
    iterations = 0
    if settings.global_guess and len(mi):
        # The placement's drifted stretches would hold Gauss-Newton in a bent
        # minimum: start from the global guess over every match, relax on the
        # matches it kept, then gate them all again below.
        reference = _segments_rigid(data, poses, rows)
        follows = np.zeros(len(rows), dtype=bool)
        turns = np.zeros(len(rows))
        turn_sigmas = np.zeros(len(rows))
        follows[local[consecutive + 1]] = True
        turns[local[consecutive + 1]] = steps[:, 2]
        turn_sigmas[local[consecutive + 1]] = sigmas[:, 2]
        reference[:, 2] = headings_in_order(reference[:, 2], follows, turns, turn_sigmas, local[mj], local[mi], turn,
                                            math.radians(settings.same_place_deg), math.radians(settings.vote_deg))
        guess = initial_guess(reference, graph(np.ones(len(mi), dtype=bool)), fixed=fixed)
        result = relax(guess.poses, graph(guess.inlier), fixed=fixed)
        current, iterations = result.poses, result.iterations
    kept = np.zeros((0, 2), dtype=np.int64)
    for done in range(settings.relax_passes):
        gate = _gate(current[local[mi]], current[local[mj]], settings)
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


def _gate(a: np.ndarray, b: np.ndarray, settings: MapSettings) -> np.ndarray:
    return (np.hypot(a[:, 0] - b[:, 0], a[:, 1] - b[:, 1]) <= settings.gate_mm) & \
           (np.abs(wrap(a[:, 2] - b[:, 2])) <= math.radians(settings.gate_deg))
