"""Exploration that covers: go for the nearest pose not yet photographed.

The robot's own dead-reckoned odometry is the only map: the poses it can stand at
are a lattice anchored where the training started (cells one step apart, one
heading per turn), a lattice pose counts as photographed once a picture was taken
within half a step and half a turn of it (by odometry), and an action that ended
blocked from a lattice pose is not planned from there again. Each choice is the
first action of a shortest path (breadth-first over the actions' nominal motions)
to the nearest lattice pose never photographed, else to the nearest not
photographed recently: the robot first goes where it has never looked, then evens
out what it has. Never photographed poses lie beyond every wall too (the map does
not know walls), so a goal chosen again and again without being photographed is
given up; the first plan that searched all the map holds reachable (at least as
many poses as were ever photographed) and found no never photographed goal is
the explorer's own word that it has covered what it can reach
(``FrontierMap.covered_at``).

Nothing here reads the simulator's truth, and nothing is specific to one world:
walls are learnt by bumping (and avoided by the sonar sweep test of
``behaviors.escape``), not known.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Mapping, Sequence

Pose = tuple[int, int, int]  # (i, j, h): cells ahead, cells to the left (of the start), headings ccw


class FrontierMap:
    """Photographed and blocked lattice poses in the odometry frame of the start,
    remembered for ``memory_pictures`` pictures."""

    def __init__(self, steps: Mapping[str, tuple[float, float]], step_mm: float, turn_deg: float,
                 origin: Sequence[float] = (0.0, 0.0, 0.0), memory_pictures: int = 400,
                 max_search: int = 5_000, give_up_after: int = 8) -> None:
        """``steps``: action name -> (distance_mm, rotation_deg), the actions' nominal
        motions; ``origin``: the odometry pose (x_mm, y_mm, theta_deg) of lattice
        pose (0, 0, 0); ``memory_pictures``: how long a photograph or a block
        counts (odometry's heading drifts a few degrees a turn, so an old
        photograph's lattice pose is no longer where the robot stood);
        ``max_search``: lattice poses a plan looks at, at most; ``give_up_after``:
        how many choices of one goal pose beyond the actions of the path first
        planned to it, without photographing it, before it is given up (a far
        goal is chosen once per step of the way)."""
        self.step_mm = float(step_mm)
        self.turn_deg = float(turn_deg)
        self.headings = max(1, round(360.0 / self.turn_deg))
        self.origin = tuple(float(v) for v in origin)
        self.memory_pictures = memory_pictures
        self.max_search = max_search
        self.give_up_after = give_up_after
        self.moves: dict[str, tuple[int, int]] = {}  # name -> (cells forward, headings ccw)
        for name, (distance, rotation) in steps.items():
            self.moves[name] = (round(distance / self.step_mm), round(rotation / self.turn_deg))
        self.photographed: dict[Pose, int] = {}  # lattice pose -> the last picture's number
        self.blocked: dict[tuple[Pose, str], int] = {}  # (lattice pose, action) -> the picture's number
        self.pictures = 0
        self.seen_ever: set[Pose] = set()
        self.goal_budget: dict[Pose, int] = {}  # lattice pose -> choices as the goal left before it is given up
        self.covered_at: int | None = None  # pictures when a whole search first found nothing never photographed
        self._here: Pose | None = None  # the lattice pose of the last picture
        self._arrived = 0  # the number of the first picture at ``_here`` in the present stay

    # -- where the robot is ---------------------------------------------------------
    def _local(self, odom_pose: Sequence[float]) -> tuple[float, float, float]:
        x0, y0, t0 = self.origin
        dx, dy = odom_pose[0] - x0, odom_pose[1] - y0
        c, s = math.cos(math.radians(t0)), math.sin(math.radians(t0))
        return (c * dx + s * dy) / self.step_mm, (-s * dx + c * dy) / self.step_mm, (odom_pose[2] - t0) / self.turn_deg

    def lattice_pose(self, odom_pose: Sequence[float]) -> Pose:
        """The nearest lattice pose to an odometry pose."""
        i, j, h = self._local(odom_pose)
        return (round(i), round(j), round(h) % self.headings)

    def _recent(self, number: int | None) -> bool:
        return number is not None and self.pictures - number < self.memory_pictures

    def saw(self, odom_pose: Sequence[float]) -> int:
        """A picture taken at ``odom_pose``: every lattice pose within half a step
        and half a turn of it is photographed now. Returns how many of them had not
        been photographed recently."""
        self.pictures += 1
        here = self.lattice_pose(odom_pose)
        if here != self._here:
            self._here, self._arrived = here, self.pictures
        i, j, h = self._local(odom_pose)
        keys = {self.lattice_pose(odom_pose)}  # the nearest, however far off the lattice the robot stands
        for ci in {math.floor(i), math.ceil(i)}:
            for cj in {math.floor(j), math.ceil(j)}:
                for ch in {math.floor(h), math.ceil(h)}:
                    if math.hypot(ci - i, cj - j) <= 0.5 and abs(ch - h) <= 0.5:
                        keys.add((ci, cj, ch % self.headings))
        new = 0
        for key in keys:
            new += not self._recent(self.photographed.get(key))
            self.photographed[key] = self.pictures
            self.goal_budget.pop(key, None)
            self.seen_ever.add(key)
        return new

    def block(self, odom_pose: Sequence[float], action: str) -> None:
        """``action`` from ``odom_pose`` ended blocked, or the sonar says it would:
        do not plan it from there for a while."""
        self.blocked[(self.lattice_pose(odom_pose), action)] = self.pictures

    # -- where to go ----------------------------------------------------------------
    def after(self, pose: Pose, action: str) -> Pose:
        forward, turn = self.moves[action]
        i, j, h = pose
        angle = 2.0 * math.pi * h / self.headings
        return (i + round(forward * math.cos(angle)), j + round(forward * math.sin(angle)),
                (h + turn) % self.headings)

    def _blocked_from(self, pose: Pose, name: str, start: Pose, allowed: Sequence[str]) -> bool:
        """Whether a plan may not take ``name`` from ``pose``. From where the robot
        stands, only the sonar's present judgement (``allowed``) and what ended
        blocked since it came to this lattice pose count: a block remembered from an
        earlier stay was met somewhere else in the cell (half a step off, a few
        degrees turned), and honouring it can leave no way out of the cell at all."""
        number = self.blocked.get((pose, name))
        if pose == start:
            return name not in allowed or (number is not None and number >= self._arrived)
        return self._recent(number)

    def plan(self, odom_pose: Sequence[float], allowed: Sequence[str]) -> tuple[str, Pose] | None:
        """(first action, goal pose) of a shortest path to the nearest lattice pose
        never photographed, else to the nearest not photographed recently;
        ``allowed``: the actions the first step may take (the rest of the path may
        use any not blocked). A pose chosen ``give_up_after`` times more than the
        actions first planned to it, and still not photographed, is no goal any
        more (behind a wall, most likely: walls are only learnt by bumping). None
        when no goal is within reach."""
        start = self.lattice_pose(odom_pose)
        first_of: dict[Pose, str | None] = {start: None}
        depth: dict[Pose, int] = {start: 0}
        queue = deque([start])
        stale: Pose | None = None
        while queue and len(first_of) < self.max_search:
            pose = queue.popleft()
            if pose != start and self.goal_budget.get(pose, 1) > 0:
                if pose not in self.seen_ever:
                    return self._chosen(first_of[pose], pose, depth[pose])
                if stale is None and not self._recent(self.photographed.get(pose)):
                    stale = pose
            for name in self.moves:
                if self._blocked_from(pose, name, start, allowed):
                    continue
                nxt = self.after(pose, name)
                if nxt not in first_of:
                    first_of[nxt] = first_of[pose] or name
                    depth[nxt] = depth[pose] + 1
                    queue.append(nxt)
        if self.covered_at is None and not queue and len(first_of) >= len(self.seen_ever):
            self.covered_at = self.pictures  # every way out is known blocked: not merely boxed in where it stands
        return None if stale is None else self._chosen(first_of[stale], stale, depth[stale])

    def _chosen(self, action: str, goal: Pose, actions_away: int) -> tuple[str, Pose]:
        self.goal_budget[goal] = self.goal_budget.get(goal, actions_away + self.give_up_after) - 1
        return action, goal
