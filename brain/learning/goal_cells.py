"""Which side of the goal place the goal picture was taken on, found by looking.

A goal place comes from training pictures taken near the goal, and when none was
taken right there it lies between the spots the robot's steps reach: scenario 1 of
the default arena places it 271 mm east of the goal, because no training picture
faced north within 140 mm of it, so the spots a 500 mm step apart on either side both
lie about 250 mm from it, inside the arrival radius, and the belief alone stops at
whichever it reaches first. Today's picture shares fewer keypoints with the goal
picture a step aside than at the goal, the more so the better the camera faces the
goal's way (``scripts/goal_views.py``, scenario 1, 10th-90th percentiles: turned
within 8 deg, 41-134 at the goal and 28-62 a step aside; within 15 deg, 25-127 and
25-50), and which of two spots shares more tells them apart where the belief's
heading is too uncertain to read a step aside from how the shared keypoints shift
(``KeypointHoming``).

So a stop whose picture shares fewer keypoints with the goal picture than ``share``
of what the goal picture's best training match shared (``reference``) first looks
from the spot a step across the goal place (the step among the robot's own, in its
lattice's directions, that lands nearest to the spot as far on the goal place's
other side), when that spot lies inside the arrival radius too; then it stops at
whichever of the two spots shared more. Once per goal place; ``patience`` actions
without reaching the spot aimed at end the look, and the robot stops where the goal
checks next let it.
"""

from __future__ import annotations

import math

import numpy as np


def robot_steps(motions: np.ndarray, forward: int | None) -> tuple[float, int]:
    """(step [mm], directions) of typical action motions (A, 3) (x_mm, y_mm, theta_rad): how far the
    ``forward`` action drives (0 without one), and how many ways the turns let the robot face (4 for
    quarter turns, 1 without turns)."""
    motions = np.asarray(motions, dtype=np.float64)
    finite = motions[np.all(np.isfinite(motions), axis=1)]
    turns = np.abs(finite[:, 2])
    turns = turns[turns >= math.radians(10.0)]
    directions = int(round(2.0 * math.pi / float(turns.min()))) if len(turns) else 1
    step = float(motions[forward, 0]) if forward is not None and np.isfinite(motions[forward, 0]) else 0.0
    return step, directions


class GoalCells:
    """The look across one goal place (``aim``; ``at_goal`` at every stop, ``acted`` after every action)."""

    def __init__(self, patience: int = 0, step_mm: float = 500.0, directions: int = 4, share: float = 0.5,
                 near_mm: float = 200.0) -> None:
        """``patience``: actions to reach the spot aimed at (0: never look); ``step_mm`` and
        ``directions``: the robot's step and how many ways it can face (4: quarter turns);
        ``near_mm``: how near a spot the goal states aimed at lie, and the belief must stand
        to be there."""
        self.patience = int(patience)
        self.step_mm, self.directions = float(step_mm), max(1, int(directions))
        self.share, self.near_mm = float(share), float(near_mm)
        self.reference = 0  # the most keypoints the goal picture shared with a training picture
        self.aim(np.zeros(0, dtype=np.int64), np.zeros((0, 3)), np.zeros(3), 0.0)

    def aim(self, goals: np.ndarray, poses: np.ndarray, place: np.ndarray, radius_mm: float) -> None:
        """A new goal place (x_mm, y_mm, theta_rad) and its arrival radius, its goal states and
        where they lie: nothing seen yet."""
        self.goals = np.asarray(goals, dtype=np.int64)
        self._where = np.asarray(poses, dtype=np.float64).reshape(-1, 3)[:, :2]
        self._place, self._radius_mm = np.asarray(place, dtype=np.float64)[:2], float(radius_mm)
        self.first: np.ndarray | None = None  # the spot of the stop that began the look
        self._first_shared = 0
        self.target: np.ndarray | None = None  # the spot aimed at
        self._returning = False  # the target is the first spot again: it shared more
        self._waited = 0
        self.done = False  # looked once for this goal place: stop as the goal checks say

    @property
    def looking(self) -> bool:
        return self.target is not None and not self.done

    def at_goal(self, pose, shared: int) -> np.ndarray | None:
        """The robot believes it stands at the goal place, at ``pose`` (x_mm, y_mm, theta_rad),
        and its picture shares ``shared`` keypoints with the goal picture: None to stop here,
        or the goal states to go to first."""
        spot = np.asarray(pose, dtype=np.float64)[:2]
        if self.done:
            return None
        if self.first is None:
            if not self.patience or shared >= self.share * self.reference:
                return None
            target = self._step_across(spot, float(pose[2]))
            states = np.zeros(0, dtype=np.int64) if target is None else self._near(target)
            if states.size == 0:
                return None
            self.first, self._first_shared, self.target, self._waited = spot, shared, target, 0
            return states
        if np.hypot(*(spot - self.first)) <= self.near_mm:
            self._first_shared = max(self._first_shared, shared)
            if self._returning:  # back at the better spot
                self.done = True
                return None
            return self._near(self.target)
        if shared >= self._first_shared:  # elsewhere, and better than the first spot
            self.done = True
            return None
        self.target, self._returning, self._waited = self.first, True, 0
        return self._near(self.first)

    def acted(self) -> np.ndarray | None:
        """One action done; when the spot aimed at took more than ``patience`` actions, all
        the goal states again (the look ends)."""
        if not self.looking:
            return None
        self._waited += 1
        if self._waited <= self.patience:
            return None
        self.done = True
        return self.goals

    def _step_across(self, spot: np.ndarray, heading_rad: float) -> np.ndarray | None:
        """The spot one step from ``spot`` nearest to its mirror across the goal place, if that
        lies within the arrival radius."""
        if self.step_mm <= 0.0:
            return None
        ways = heading_rad + 2.0 * np.pi * np.arange(self.directions) / self.directions
        steps = spot + self.step_mm * np.column_stack([np.cos(ways), np.sin(ways)])
        mirror = 2.0 * self._place - spot
        best = steps[np.argmin(np.hypot(*(steps - mirror).T))]
        return best if np.hypot(*(best - self._place)) <= self._radius_mm else None

    def _near(self, spot: np.ndarray) -> np.ndarray:
        """The goal states within ``near_mm`` of ``spot``."""
        return self.goals[np.hypot(self._where[:, 0] - spot[0], self._where[:, 1] - spot[1]) <= self.near_mm]
