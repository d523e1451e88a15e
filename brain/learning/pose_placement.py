"""Step 3 of the pose map: every picture placed, window by window, in one frame.

Segments are placed in windows of ``window`` pictures, longest segment first,
whose first picture defines the map's frame. A window either continues its
segment's odometry from the window before it, or -- at a segment's start, or
after a stretch the map could not place -- is placed by a vote: every match
implies a transform from the segment's odometry frame into the map, and the
transform most matches agree on (at least ``min_votes``) wins. Matches that
agree with the window's pose become loop closures, and the window is relaxed
against the fixed poses already placed.

A window whose odometry finds at least ``min_votes`` agreeing matches is
*anchored*: the map knows where the robot was there. Back at a place seen long
ago the odometry may have drifted past the gate: a window whose odometry finds
fewer is placed by a vote of at least ``loop_votes`` agreeing matches instead
(a loop closed), but only if that moves it no farther than the odometry could
have drifted since the segment's last anchored window (``gate_mm`` plus
``loop_drift_sigmas`` standard deviations of the position dead-reckoned since
then). Why: on the office floor (20,000 actions) look-alike doors and walls
give sequences of false matches that agree among themselves; a vote of seven
of them moved a window 9 m, 300 mm of driving after an anchored one, and every
picture placed after it inherited the fold. A true loop closure moves a window
as far as the drift since the last anchor allows; a look-alike's, anywhere.

After a loop closed, the whole map placed so far is solved again (``pose_guess``
over the odometry and the matches that agree with it, then Gauss-Newton): the
correction the vote put into one window is spread back along the path since the
anchor, so that the next window is judged against a map that is consistent, as
a robot keeps its map after closing a loop, and not one with a jump in it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Callable

import numpy as np

from brain.learning.pose_graph import Factors, compose, inverse, relative, relax, wrap
from brain.learning.pose_guess import initial_guess

if TYPE_CHECKING:
    from brain.learning.pose_map import MapInput, MapSettings

RESOLVE_NARROWINGS = 3  # the global guess's robust-kernel narrowings when the map is solved again after a loop
RESOLVE_STEPS = 3  # and the Gauss-Newton steps after it


@dataclass
class Placement:
    poses: np.ndarray  # (N, 3) in the map frame
    placed: np.ndarray  # (N,) bool
    anchor: int  # the picture that defines the frame
    loops_closed: int  # windows moved off their odometry by a vote (the map solved again after each)
    loops_refused: int  # votes that would have moved a window farther than its drift allows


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


def same_place(turns) -> np.ndarray:
    """Two matched pictures: taken at one spot, the second turned by ``turns`` from the first."""
    turns = np.asarray(turns, dtype=np.float64)
    return np.column_stack([np.zeros(len(turns)), np.zeros(len(turns)), turns])


def same_place_sigma(settings: MapSettings) -> np.ndarray:
    return np.array([settings.same_place_along_mm, settings.same_place_across_mm,
                     math.radians(settings.same_place_deg)])


def agreeing(a: np.ndarray, b: np.ndarray, settings: MapSettings, gate_mm: float | None = None,
             gate_deg: float | None = None) -> np.ndarray:
    """True where poses ``a`` and ``b`` (K, 3) are within the gate of each other."""
    gate_mm = settings.gate_mm if gate_mm is None else gate_mm
    gate_deg = settings.gate_deg if gate_deg is None else gate_deg
    return (np.hypot(a[:, 0] - b[:, 0], a[:, 1] - b[:, 1]) <= gate_mm) & \
           (np.abs(wrap(a[:, 2] - b[:, 2])) <= math.radians(gate_deg))


@dataclass(frozen=True)
class PlacedGraph:
    """The pose graph over the placed pictures: their indices in it and their
    odometry factors, to which each solve adds the matches it trusts."""

    rows: np.ndarray  # the placed pictures, in order
    local: np.ndarray  # (N,) each picture's index among ``rows`` (-1: not placed)
    consecutive: np.ndarray  # the rows whose next picture is their segment's next one, placed too
    steps: np.ndarray  # (K, 3) odometry from each of those to the next
    sigmas: np.ndarray  # (K, 3) and its standard deviations

    @classmethod
    def of(cls, data: MapInput, placed: np.ndarray, settings: MapSettings) -> "PlacedGraph":
        rows = np.flatnonzero(placed)
        local = np.full(len(placed), -1, dtype=np.int64)
        local[rows] = np.arange(len(rows))
        consecutive = rows[:-1][(np.diff(rows) == 1) & (data.segment[rows[1:]] == data.segment[rows[:-1]])]
        steps = relative(data.odometry[consecutive], data.odometry[consecutive + 1])
        return cls(rows, local, consecutive, steps, odometry_sigmas(steps, data.blocked[consecutive], settings))

    def factors(self, mi: np.ndarray, mj: np.ndarray, turn: np.ndarray, settings: MapSettings) -> Factors:
        """The odometry factors and the matches (mi, mj) as same-place loop closures."""
        factors = Factors()
        factors.add(self.local[self.consecutive], self.local[self.consecutive + 1], self.steps, self.sigmas,
                    robust=False)
        factors.add(self.local[mj], self.local[mi], same_place(turn), same_place_sigma(settings), robust=True)
        return factors


def place_pictures(data: MapInput, partners: list[dict[int, float]], mi: np.ndarray, mj: np.ndarray,
                   turn: np.ndarray, settings: MapSettings,
                   progress: Callable[[int], None] | None = None) -> Placement:
    """Place every picture some window can place (the module docstring); ``partners[i]``
    maps each candidate match of picture i to i's turn from it."""
    n = len(data.segment)
    poses = np.zeros((n, 3))
    placed = np.zeros(n, dtype=bool)
    segments = [np.flatnonzero(data.segment == s) for s in np.unique(data.segment)]
    segments.sort(key=len, reverse=True)
    windows = [rows[start:start + settings.window] for rows in segments
               for start in range(0, len(rows), settings.window)]
    first = windows[0]
    poses[first] = relative(data.odometry[first[0]], data.odometry[first])
    placed[first] = True
    _advance(progress, len(first))
    anchored = {int(data.segment[first[0]]): int(first[-1])}  # segment -> its last anchored picture
    closed = refused = 0
    pending = windows[1:]
    while pending:
        left = []
        for rows in pending:
            outcome = _place_window(rows, data, partners, poses, placed, settings, anchored)
            if outcome is None:
                left.append(rows)
                continue
            _advance(progress, len(rows))
            refused += outcome == "refused"
            if outcome == "closed":
                closed += 1
                _solve_again(data, poses, placed, mi, mj, turn, settings, int(first[0]))
        if len(left) == len(pending):
            break
        pending = left
    return Placement(poses, placed, int(first[0]), closed, refused)


def _advance(progress, n: int) -> None:
    if progress is not None and n:
        progress(n)


def _place_window(rows: np.ndarray, data: MapInput, partners, poses: np.ndarray, placed: np.ndarray,
                  settings: MapSettings, anchored: dict[int, int]) -> str | None:
    """Place one window of a segment: how ("anchored", "drifting" on its odometry,
    "closed" a loop, "refused" a loop's vote as farther than the drift allows), or
    None if neither continuity nor a vote can."""
    previous = rows[0] - 1
    segment = int(data.segment[rows[0]])
    odom = data.odometry
    transform = None  # segment odometry frame -> map frame
    if previous >= 0 and data.segment[previous] == segment and placed[previous]:
        transform = compose(poses[previous], inverse(odom[previous]))
    matches = [(i, j) for i in rows for j in partners[i] if placed[j]]
    turn = {(i, j): partners[i][j] for i, j in matches}
    outcome = "anchored"
    if transform is None:
        transform = _vote(matches, [turn[m] for m in matches], odom, poses, settings)
        if transform is None:
            return None
        previous = -1
    initial = compose(transform, odom[rows])

    def agreeing_matches(initial: np.ndarray) -> list[tuple[int, int]]:
        if not matches:
            return []
        i = np.array([rows.searchsorted(m[0]) for m in matches])
        j = np.array([m[1] for m in matches])
        return [m for m, ok in zip(matches, agreeing(initial[i], poses[j], settings)) if ok]

    inlier = agreeing_matches(initial)
    if previous >= 0 and len(inlier) < settings.min_votes:
        outcome = "drifting"
        strict = replace(settings, min_votes=settings.loop_votes)
        closing = _vote(matches, [turn[m] for m in matches], odom, poses, strict)
        if closing is not None:
            moved = compose(closing, odom[rows])
            shift = float(np.max(np.hypot(moved[:, 0] - initial[:, 0], moved[:, 1] - initial[:, 1])))
            drift = _drift_mm(data, anchored.get(segment), int(rows[0]), settings)
            if shift <= settings.gate_mm + settings.loop_drift_sigmas * drift:
                initial = moved
                inlier = agreeing_matches(initial)
                previous = -1
                outcome = "closed"
            else:
                outcome = "refused"
    if outcome in ("anchored", "closed"):
        anchored[segment] = int(rows[-1])
    _relax_window(rows, initial, data, poses, placed, inlier, turn, int(previous), settings)
    return outcome


def _drift_mm(data: MapInput, since: int | None, row: int, settings: MapSettings) -> float:
    """One standard deviation of where odometry puts picture ``row`` after dead-reckoning
    from picture ``since`` of its segment: the steps' own deviations, plus the heading's
    accumulated deviation acting on the distance driven (a random walk's average lever
    of a third of it in variance)."""
    if since is None or since >= row:
        return 0.0
    odom = data.odometry
    steps = relative(odom[since:row], odom[since + 1:row + 1])
    sigma = odometry_sigmas(steps, data.blocked[since:row], settings)
    driven = float(np.hypot(steps[:, 0], steps[:, 1]).sum())
    heading = math.sqrt(float(np.sum(sigma[:, 2] ** 2)))
    return math.sqrt(float(np.sum(sigma[:, 0] ** 2))) + heading * driven / math.sqrt(3.0)


def _relax_window(rows: np.ndarray, initial: np.ndarray, data: MapInput, poses: np.ndarray, placed: np.ndarray,
                  inlier: list[tuple[int, int]], turn: dict, previous: int, settings: MapSettings) -> None:
    """The window's poses relaxed from ``initial`` on its odometry and its loop
    closures, the pictures they join it to (and the one before it, when it
    continues) held fixed."""
    odom = data.odometry
    local = {int(r): k for k, r in enumerate(rows)}
    fixed_rows = sorted({j for _, j in inlier} | ({previous} if previous >= 0 else set()))
    for r in fixed_rows:
        local[r] = len(local)
    window_poses = np.vstack([initial, poses[fixed_rows]]) if fixed_rows else initial.copy()
    factors = Factors()
    steps = relative(odom[rows[:-1]], odom[rows[1:]])
    factors.add([local[r] for r in rows[:-1]], [local[r] for r in rows[1:]], steps,
                odometry_sigmas(steps, data.blocked[rows[:-1]], settings), robust=False)
    if previous >= 0:
        step = relative(odom[previous], odom[rows[0]])[None]
        factors.add([local[previous]], [local[int(rows[0])]], step,
                    odometry_sigmas(step, data.blocked[[previous]], settings), robust=False)
    if inlier:
        factors.add([local[j] for _, j in inlier], [local[i] for i, _ in inlier],
                    same_place([turn[m] for m in inlier]), same_place_sigma(settings), robust=True)
    fixed = list(range(len(rows), len(window_poses))) if fixed_rows else [0]
    poses[rows] = relax(window_poses, factors, fixed=fixed).poses[:len(rows)]
    placed[rows] = True


def _vote(matches, turns, odom: np.ndarray, poses: np.ndarray, settings: MapSettings):
    """The odometry-frame -> map transform most matches agree on, or None."""
    if len(matches) < settings.min_votes:
        return None
    i = np.array([m[0] for m in matches])
    j = np.array([m[1] for m in matches])
    seen_from = compose(poses[j], same_place(turns))  # where each match puts picture i
    transforms = compose(seen_from, inverse(odom[i]))
    # Agreement is judged where it matters: at the window's pictures.
    centre = odom[i]
    best, best_votes = None, 0
    for t in transforms:
        votes = int(agreeing(compose(t, centre), seen_from, settings, settings.vote_mm, settings.vote_deg).sum())
        if votes > best_votes:
            best, best_votes = t, votes
    if best_votes < settings.min_votes:
        return None
    return best


def _solve_again(data: MapInput, poses: np.ndarray, placed: np.ndarray, mi: np.ndarray, mj: np.ndarray,
                 turn: np.ndarray, settings: MapSettings, anchor: int) -> None:
    """Every placed picture solved again on its odometry and the matches that agree
    with the map as it is (the global guess from it, then Gauss-Newton)."""
    graph = PlacedGraph.of(data, placed, settings)
    use = placed[mi] & placed[mj]
    use[use] = agreeing(poses[mi[use]], poses[mj[use]], settings)
    factors = graph.factors(mi[use], mj[use], turn[use], settings)
    fixed = (int(graph.local[anchor]),)
    guess = initial_guess(poses[graph.rows], factors, fixed=fixed, steps=RESOLVE_NARROWINGS)
    poses[graph.rows] = relax(guess.poses, factors, fixed=fixed, iterations=RESOLVE_STEPS).poses
