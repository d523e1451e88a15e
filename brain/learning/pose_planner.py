"""Plans on the pose map: value iteration over a fine lattice of poses.

A lattice of 500 mm cells and four headings is coarser than the robot's real
poses: a training robot whose heading drifted 40 degrees and a robot heading
straight share a state, and the plan sends the straight one into the box the
other one passed. So the plan is made where the robot really is, on a fine
lattice (``cell_mm`` cells x ``headings`` bins), with every part of the model
learned from the training data:

* **Free space.** Where a training robot's centre went (the pictures' map poses
  and the straight paths of the moves between them), widened by ``widen_cells``.
* **Motions.** Each action's typical motion from the odometry (``pose_map``).
* **Transitions.** An action from a lattice pose leads to the lattice pose its
  typical motion reaches, if the path stays in free space; otherwise nowhere (a
  self-loop: the way is blocked). A drive that passes where a training move the
  same way was stopped (``past_stops``) costs ``stop_cost`` actions more: it
  may well end early and back off, but a stop's place is known only to the
  map's error, and the last step to a goal a wall's length away passes close
  to where training moves towards that wall were stopped. A bump while driving
  blocks that pose's action at once and the plan is solved again, and with
  ``around`` every drive that passes where the odometry says it was stopped
  (``block``: after a back-off the robot stands a few hundred mm from where it
  bumped, on another lattice pose whose drive meets the same box);
  ``reopen_after`` actions later the way is open again (``acted``), since what
  blocked it may have been someone walking by. Measured on the default arena's
  another day, where a person walks to and fro across the way north from
  scenario 2's start: blocked for good, a run there bumped into them 48 times in
  100 actions and gave up with its belief right. With ``around`` (seed-1 model,
  20 runs per start), for good 70 of 80 arrived there, reopened after 20 actions 75.

Value iteration (thesis 2.1.3) on this deterministic model: goal poses keep the
goal value, every other pose the discounted best successor (discounted once more
for each action a drive past a stop costs). The action values of the belief's
particles are averaged (QMDP) by the navigator.

**The last drive, shortened** (``shortened``). Drives along the axes move a whole
number of cells, so the lattice poses one pose reaches repeat every step (500 mm)
in x and y, and a goal disc narrower than the step's half-diagonal (354 mm) misses
some of those repeats: a robot standing on one had no way to the goal at all,
every action valued 0 and chosen at random (traced on the default arena: 15% of
the pose map's steps, with a 275 mm disc). A forward drive may therefore end
early, whole cells along, where it ends on a goal pose: the robot drives that far
instead of the whole step, as a turn squared to the axes turns less. Every repeat
then has a way into the disc along the goal's axis (the disc is more than a step
wide), and the stop stays as precise as the disc.

A drive that ends in the disc ends where it comes nearest the disc's centre: a
drive from a goal state too, when it passes nearer the centre than where it starts.
The stop needs most of the belief within the disc, so a robot standing near its
edge, the belief's mass half in, did not stop, and every way on led out of the
disc and back: turns to and fro, or whole steps from one edge to the other (the
disc is 550 mm across, more than a step). Traced on the default arena's scenario 1
from start b: 81 of the pose map's 123 actions came after it first stood in the
disc. The plan's values stay as they were (every goal state worth the same).
"""

from __future__ import annotations

import math

import numpy as np

from brain.learning.errors import LearningError
from brain.learning.pose_graph import compose, wrap
from brain.learning.pose_model import drives_ahead


class FreeSpace:
    """A grid of the cells a training robot's centre passed through."""

    def __init__(self, poses: np.ndarray, paths: list[tuple[np.ndarray, np.ndarray]], cell_mm: float = 100.0,
                 widen_cells: int = 1, margin_mm: float = 1000.0) -> None:
        self.cell_mm = float(cell_mm)
        low = poses[:, :2].min(axis=0) - margin_mm
        high = poses[:, :2].max(axis=0) + margin_mm
        self.origin = low
        self.shape = tuple((np.ceil((high - low) / self.cell_mm)).astype(int) + 1)
        points = [poses[:, :2]]
        for start, end in paths:
            for fraction in np.linspace(0.0, 1.0, 11):
                points.append(start[:, :2] + fraction * (end[:, :2] - start[:, :2]))
        cells = self.cells_of(np.vstack(points))
        free = np.zeros(self.shape, dtype=bool)
        free[cells[:, 0], cells[:, 1]] = True
        if widen_cells > 0:
            from scipy.ndimage import binary_dilation

            free = binary_dilation(free, iterations=widen_cells)
        self.free = free

    def cells_of(self, points: np.ndarray) -> np.ndarray:
        cells = np.floor((np.atleast_2d(points)[:, :2] - self.origin) / self.cell_mm).astype(np.int64)
        return np.clip(cells, 0, np.array(self.shape) - 1)

    def is_free(self, points: np.ndarray) -> np.ndarray:
        points = np.atleast_2d(points)
        inside = np.all((points[:, :2] >= self.origin) &
                        (points[:, :2] < self.origin + np.array(self.shape) * self.cell_mm), axis=1)
        cells = self.cells_of(points)
        return inside & self.free[cells[:, 0], cells[:, 1]]


def lattice_for(motions: np.ndarray) -> tuple[float, int]:
    """(cell [mm], heading bins) fine enough for the actions' typical motions
    (A, 3): a fifth of the longest step, and a multiple of the turns' bins of at
    least 16 (a 90 deg turn: 16 bins of 22.5 deg)."""
    finite = motions[np.all(np.isfinite(motions), axis=1)]
    steps = np.hypot(finite[:, 0], finite[:, 1])
    cell = float(steps.max()) / 5.0 if len(steps) and steps.max() >= 100.0 else 100.0
    turns = np.abs(finite[:, 2])
    turns = turns[turns >= math.radians(10.0)]
    base = int(np.clip(round(2 * math.pi / float(turns.min())), 1, 64)) if len(turns) else 4
    return cell, base * int(math.ceil(16 / base))


def squared_turn(motion: np.ndarray, heading: float, limit: float) -> float | None:
    """How far [deg] to turn for a turn action (``motion`` (3,) [mm, mm, rad]) from
    ``heading`` [rad] to end on the nearest of the lattice's axes (multiples of the
    action's turn from the map's heading 0: the training start's, which the
    explorer's lattice keeps), or None to turn as the action does: it is no pure
    turn, or the axis lies more than ``limit`` [rad] from where its turn ends. A
    robot's turns err by a few degrees each, and the headings drift off the axes
    of the corridors it drives along: 20 deg off, every 500 mm move goes 170 mm
    sideways, and a 1.2 m corridor or a doorway takes a bump in a few moves."""
    dx, dy, turn = motion
    if not limit or not np.isfinite(turn) or abs(turn) < 1e-6 or math.hypot(dx, dy) > 1.0:
        return None
    ends = heading + turn
    axis = abs(turn) * round(ends / abs(turn))
    correction = math.remainder(axis - ends, 2.0 * math.pi)
    if abs(correction) > limit:
        return None
    return math.degrees(turn + correction)


def past_stops(centres: np.ndarray, motion: np.ndarray, stops: np.ndarray, reach_mm: float = 400.0,
               half_width_mm: float = 150.0, turn_rad: float = math.radians(30.0)) -> np.ndarray:
    """Which drives forward of ``motion`` (3,) from ``centres`` (N, 3) pass where a
    training move was stopped (none for a turn or a drive backwards): a stop (S, 3)
    is a pose from which the robot could not go on
    ahead (the sonar heard something within its range, or it stalled), so a drive
    facing within ``turn_rad`` of the stop's heading whose path comes up to
    ``reach_mm`` past it, within ``half_width_mm`` of its line, is likely stopped
    too. Free space alone does not tell: a training robot's centre went to the
    grid pose in front of a box from the side, and driving there facing the box
    ends the move early (traced: 7 of an oracle run's 25 actions on the default
    arena ended so, each followed by a back-off)."""
    from scipy.spatial import cKDTree

    stopped = np.zeros(len(centres), dtype=bool)
    length = math.hypot(motion[0], motion[1])
    if len(stops) == 0 or length < 1.0 or motion[0] <= 0.0:
        return stopped
    fractions = np.linspace(0.0, 1.0, max(2, int(length / 50.0) + 1))
    tree = cKDTree(centres[:, :2])
    heading = centres[:, 2] + 0.5 * motion[2]
    steps = motion[None, :] * np.column_stack([fractions, fractions, np.zeros_like(fractions)])  # (F, 3)
    for stop in stops:
        near = np.asarray(tree.query_ball_point(stop[:2], length + reach_mm + half_width_mm), dtype=np.int64)
        near = near[~stopped[near]]
        near = near[np.abs(wrap(heading[near] - stop[2])) <= turn_rad]
        if len(near) == 0:
            continue
        c, s = math.cos(stop[2]), math.sin(stop[2])
        points = compose(centres[near, None, :], steps)  # (K, F, 3)
        dx, dy = points[..., 0] - stop[0], points[..., 1] - stop[1]
        along, aside = dx * c + dy * s, dy * c - dx * s
        stopped[near[np.any((along >= 0.0) & (along <= reach_mm) & (np.abs(aside) <= half_width_mm), axis=1)]] = True
    return stopped


class LatticePlanner:
    """Value iteration over (free cell, heading bin) for the actions' typical motions."""

    def __init__(self, free: FreeSpace, motions: np.ndarray, selectable: np.ndarray, headings: int = 16,
                 discount: float = 0.95, goal_value: float = 100.0, reopen_after: int = 0,
                 stops: np.ndarray | None = None, stop_cost: float = 2.0, short_drives: bool = True) -> None:
        if headings < 1:
            raise LearningError("the planning lattice needs at least one heading")
        self.free = free
        self.headings = int(headings)
        self.discount = float(discount)
        self.goal_value = float(goal_value)
        self.motions = np.asarray(motions, dtype=np.float64)
        self.selectable = np.asarray(selectable, dtype=bool) & np.all(np.isfinite(self.motions), axis=1)
        cells = np.argwhere(free.free)
        n_cells = len(cells)
        self.cell_index = np.full(free.shape, -1, dtype=np.int64)
        self.cell_index[cells[:, 0], cells[:, 1]] = np.arange(n_cells)
        self.n_states = n_cells * self.headings
        centres_xy = free.origin + (cells + 0.5) * free.cell_mm
        bins = np.arange(self.headings)
        self.centres = np.column_stack([np.repeat(centres_xy, self.headings, axis=0),
                                        np.tile(wrap(bins * 2 * math.pi / self.headings), n_cells)])
        self.successor = np.tile(np.arange(self.n_states)[:, None], (1, len(self.motions)))
        stops = np.zeros((0, 3)) if stops is None else np.asarray(stops, dtype=np.float64).reshape(-1, 3)
        self.gain = np.full(self.successor.shape, self.discount)  # (state, action): the successor's value's factor
        for a in np.flatnonzero(self.selectable):
            self.successor[:, a] = self._reach(a)
            self.gain[past_stops(self.centres, self.motions[a], stops), a] = self.discount ** (1.0 + float(stop_cost))
        self.values = np.zeros(self.n_states)
        self._goals = np.zeros(0, dtype=np.int64)
        self.short_mm = np.zeros(self.successor.shape)  # (state, action): a drive this long ends on a goal (0: none)
        self._short_ends = {int(a): ends for a in np.flatnonzero(self.selectable)  # none without ``short_drives``
                            if short_drives and (ends := self._ends_short_of(a)) is not None}
        self.reopen_after = int(reopen_after)  # actions a blocked way stays blocked (0: for good)
        self._blocked: dict[tuple[int, int], tuple[int, float, int]] = {}  # (state, action): (successor, short, when)
        self._actions = 0

    def states_of(self, poses: np.ndarray) -> np.ndarray:
        """Lattice state of each pose (N, 3); -1 outside free space."""
        poses = np.atleast_2d(poses)
        cells = self.free.cells_of(poses)
        cell = np.where(self.free.is_free(poses), self.cell_index[cells[:, 0], cells[:, 1]], -1)
        heading = np.floor(wrap(poses[:, 2]) / (2 * math.pi / self.headings) + 0.5).astype(np.int64) % self.headings
        return np.where(cell >= 0, cell * self.headings + heading, -1)

    def _reach(self, action: int) -> np.ndarray:
        motion = self.motions[action]
        ends = compose(self.centres, np.broadcast_to(motion, self.centres.shape))
        ok = np.ones(self.n_states, dtype=bool)
        length = math.hypot(motion[0], motion[1])
        for fraction in np.linspace(0.0, 1.0, max(2, int(length / (0.5 * self.free.cell_mm)) + 1)):
            ok &= self.free.is_free(compose(self.centres, np.broadcast_to(motion * [fraction, fraction, 0.0],
                                                                          self.centres.shape)))
        target = self.states_of(ends)
        return np.where(ok & (target >= 0), target, np.arange(self.n_states))

    def set_goal(self, pose: np.ndarray, radius_mm: float, radius_rad: float) -> np.ndarray:
        """Goal states: lattice poses within the radii of ``pose`` (at least the
        nearest free one); solves the plan."""
        distance = np.hypot(self.centres[:, 0] - pose[0], self.centres[:, 1] - pose[1])
        turn = np.abs(wrap(self.centres[:, 2] - pose[2]))
        goals = np.flatnonzero((distance <= radius_mm) & (turn <= radius_rad))
        if goals.size == 0:
            score = distance + turn * 1000.0
            goals = np.array([int(np.argmin(score))])
            if distance[goals[0]] > 2 * radius_mm + self.free.cell_mm:
                raise LearningError("the goal lies where no training robot went; train there first")
        return self.aim_at(goals)

    def aim_at(self, goals: np.ndarray) -> np.ndarray:
        """These lattice states as the goal states; solves the plan."""
        self._goals = np.asarray(goals, dtype=np.int64)
        self.short_mm = self._short_drives_to(self._goals)
        for (state, action), (successor, _, when) in self._blocked.items():  # still blocked: short drives too
            self._blocked[(state, action)] = (successor, float(self.short_mm[state, action]), when)
            self.short_mm[state, action] = 0.0
        self.values = np.zeros(self.n_states)
        self.solve()
        return self._goals

    def _ends_short_of(self, action: int) -> list[tuple[float, np.ndarray, np.ndarray, np.ndarray]] | None:
        """Where a forward drive ends from every lattice pose, whole cells along and short of its whole
        step: per cell (length [mm], the ends (N, 3), their lattice states (N,), whether the way there is
        free (N,)); None for an action that is no drive ahead. The lattice alone decides it: found once."""
        motion = self.motions[action]
        length = math.hypot(motion[0], motion[1])
        cells = int(length / self.free.cell_mm + 1e-6)
        if not drives_ahead(motion) or cells < 2:
            return None
        short_of = []
        free = np.ones(self.n_states, dtype=bool)
        for k in range(1, cells):
            for half in (k - 0.5, k):
                step = motion * np.array([half / cells, half / cells, 0.0])
                free &= self.free.is_free(compose(self.centres, np.broadcast_to(step, self.centres.shape)))
            end = compose(self.centres, np.broadcast_to(motion * [k / cells, k / cells, 0.0], self.centres.shape))
            short_of.append((k / cells * length, end, self.states_of(end), free.copy()))
        return short_of

    def _short_drives_to(self, goals: np.ndarray) -> np.ndarray:
        """(state, action) [mm]: how far a forward drive goes, whole cells along and short of its
        whole step, to end on a goal state, the end nearest the goals' centre; 0 where it does not,
        or does not end half a cell nearer the centre than the whole step's end or the start, when
        either is a goal state."""
        short = np.zeros(self.successor.shape)
        is_goal = np.zeros(self.n_states, dtype=bool)
        is_goal[goals] = True
        centre = self.centres[goals, :2].mean(axis=0)
        goal_off = np.where(is_goal, np.hypot(self.centres[:, 0] - centre[0], self.centres[:, 1] - centre[1]), np.inf)
        for a, short_of in self._short_ends.items():
            nearest = np.full(self.n_states, np.inf)
            for length, end, target, free in short_of:
                off = np.hypot(end[:, 0] - centre[0], end[:, 1] - centre[1])
                better = free & (target >= 0) & is_goal[np.maximum(target, 0)] & (off < nearest)
                short[better, a] = length
                nearest[better] = off[better]
            beaten = nearest > np.minimum(goal_off, goal_off[self.successor[:, a]]) - 0.5 * self.free.cell_mm
            short[beaten, a] = 0.0
        return short

    def solve(self, max_sweeps: int = 10_000, threshold: float = 1e-6) -> int:
        """Value iteration to convergence from the current values."""
        chosen = self.successor[:, self.selectable]
        gain = self.gain[:, self.selectable]
        values = self.values.copy()
        values[self._goals] = self.goal_value
        shortened = np.where(self.short_mm[:, self.selectable] > 0, gain * self.goal_value, 0.0).max(axis=1)
        for sweep in range(1, max_sweeps + 1):
            new = np.maximum((gain * values[chosen]).max(axis=1), shortened)
            new[self._goals] = self.goal_value
            change = float(np.max(np.abs(new - values)))
            values = new
            if change < threshold:
                break
        self.values = values
        return sweep

    def q(self, states: np.ndarray) -> np.ndarray:
        """(N, A) action values of lattice states; -inf for actions never chosen."""
        q = self.gain[states] * self.values[self.successor[states]]
        q = np.where(self.short_mm[states] > 0, np.maximum(q, self.gain[states] * self.goal_value), q)
        return np.where(self.selectable[None, :], q, -np.inf)

    def shortened(self, state: int, action: int) -> float | None:
        """How far [mm] to drive for ``action`` from lattice ``state`` when it ends on a goal
        only shortened (None: the whole step); nothing the whole step leads to is worth more."""
        return float(self.short_mm[state, action]) if state >= 0 and self.short_mm[state, action] > 0.0 else None

    def belief_q(self, poses: np.ndarray, weights: np.ndarray) -> np.ndarray:
        """(A,) action values over a belief (particle poses and weights), each
        particle's weighed by it (QMDP); -inf where no particle stands in free space."""
        states = self.states_of(poses)
        known = states >= 0
        if not known.any():
            return np.full(len(self.selectable), -np.inf)
        q = self.q(states[known])
        w = weights[known]
        return w @ np.where(np.isfinite(q), q, 0.0) / w.sum() + np.where(self.selectable, 0.0, -np.inf)

    def block(self, state: int, action: int, around: bool = False, pose=None, distance_mm: float | None = None) -> None:
        """The action went nowhere from this lattice state: learn it and replan. With
        ``around``, a drive ends blocked from every state whose path the same way passes
        where this one was stopped (``past_stops``): ``distance_mm`` (the odometry's) ahead of
        ``pose`` (x_mm, y_mm, theta_rad: where it set out), else halfway along the action's motion."""
        states = np.array([state])
        if around:
            if pose is None or distance_mm is None:
                stop = compose(self.centres[state], 0.5 * self.motions[action])
            else:
                stop = compose(np.asarray(pose, dtype=np.float64), np.array([float(distance_mm), 0.0, 0.0]))
            states = np.union1d(states, np.flatnonzero(past_stops(self.centres, self.motions[action], stop[None])))
        changed = False
        for s in states.tolist():
            if self.successor[s, action] != s or self.short_mm[s, action] > 0.0:
                self._blocked[(s, action)] = (int(self.successor[s, action]), float(self.short_mm[s, action]),
                                              self._actions)
                self.successor[s, action], self.short_mm[s, action] = s, 0.0
                changed = True
        if changed:
            self.solve()

    def acted(self) -> None:
        """One more action done: a way blocked ``reopen_after`` actions before this one opens again."""
        self._actions += 1
        if not self.reopen_after:
            return
        due = [key for key, (_, _, when) in self._blocked.items() if self._actions - when > self.reopen_after]
        for state, action in due:
            self.successor[state, action], self.short_mm[state, action], _ = self._blocked.pop((state, action))
        if due:
            self.solve()
