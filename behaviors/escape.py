"""Getting unstuck: wedge detection and the sonar's guess of which action is free.

A robot left alone must not fill its dataset with one wall. Two things wedge the
thesis's random wander:

* The Pioneer 2-DX is not round: its body reaches 210 mm ahead of the centre of
  rotation, 301 mm behind it and 212 mm to each side, so a turn in place sweeps its
  rear corners round a 368 mm circle (the front corners 299 mm). Standing closer
  than that to a wall beside or behind it, a turn swings a corner into the wall and
  stalls part-way (the turn away from a wall on the left is the one that stalls: it
  swings the rear-left corner out). Backing off then pushes the same corner
  further in and stalls too.
* The wander never turns back straight after a turn, so after a stalled ``right``
  only ``move`` or ``right`` again follow, and ``right`` stalls again.

``WedgeWatch`` counts consecutive blocked outcomes (every action's, the enforced
back-offs' too); once ``escape_after`` in a row were blocked, ``Escape`` picks the
next action by ``clear_actions``: the sonar echoes put as points around the robot,
and each action's sweep of the footprint tested against them. The explorer escapes
so while training, and navigation alike: a plan drawn on where training robots'
centres went still sends a robot into a pocket (traced on the default arena: the
oracle stood 30 actions between a box's corner and a wall, every turn stalling).
Every action is still logged, and reported, as what it was, with how it ended.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from behaviors.base import ActionResult
from memory.outcome import BLOCKED_OUTCOMES

SONAR_FAR_MM = 4900.0  # [mm] an echo at least this far is no echo (the Pioneer reports 5000)
_SWEEP_DEG = 5.0  # [deg] the footprint is tested this often along a turn
_SWEEP_MM = 50.0  # [mm] and along a drive


@dataclass(frozen=True)
class BodyShape:
    """The footprint about the centre of rotation [mm] and the sonar ring
    ((x_mm, y_mm, heading_deg) per sonar number, robot frame), as in ARIA's
    parameter files. Defaults: the Pioneer 2-DX."""

    front_mm: float = 210.0
    rear_mm: float = 301.0
    width_mm: float = 425.0
    sonar_poses: tuple = field(default_factory=tuple)
    margin_mm: float = 30.0  # [mm] sonar error and the beam's width: keep this much clear

    @property
    def turn_reach_mm(self) -> float:
        """Radius [mm] of the circle a turn in place sweeps."""
        return math.hypot(max(self.front_mm, self.rear_mm), self.width_mm / 2.0)


def echo_points(ranges_mm: Mapping[int, float], shape: BodyShape) -> np.ndarray:
    """(N, 2) robot-frame points [mm] where the sonars heard an echo."""
    rows = []
    for number, range_mm in ranges_mm.items():
        if 0 <= number < len(shape.sonar_poses) and range_mm < SONAR_FAR_MM:
            x, y, heading = shape.sonar_poses[number]
            a = math.radians(heading)
            rows.append((x + range_mm * math.cos(a), y + range_mm * math.sin(a)))
    return np.array(rows, dtype=float).reshape(-1, 2)


def _inside_body(x: np.ndarray, y: np.ndarray, shape: BodyShape) -> bool:
    """Whether any echo at robot-frame (``x``, ``y``) [mm] lies on the body or its margin."""
    m = shape.margin_mm
    return bool(np.any((x <= shape.front_mm + m) & (x >= -shape.rear_mm - m) & (np.abs(y) <= shape.width_mm / 2.0 + m)))


def sweep_is_clear(points: np.ndarray, shape: BodyShape, distance_mm: float = 0.0, rotation_deg: float = 0.0) -> bool:
    """Whether the body, driven ``distance_mm`` (+ forward) or turned
    ``rotation_deg`` (+ counter-clockwise) from here, keeps clear of every echo.
    Every tested position of the sweep is one row of the arrays, tested at once."""
    if len(points) == 0:
        return True
    x, y = points[:, 0], points[:, 1]
    if rotation_deg:
        n = max(1, math.ceil(abs(rotation_deg) / _SWEEP_DEG))
        turns = [-math.radians(rotation_deg * k / n) for k in range(1, n + 1)]  # the echoes as the turned body sees them
        c = np.array([math.cos(a) for a in turns])[:, None]
        s = np.array([math.sin(a) for a in turns])[:, None]
        if _inside_body(c * x - s * y, s * x + c * y, shape):
            return False
    if distance_mm:
        n = max(1, math.ceil(abs(distance_mm) / _SWEEP_MM))
        shifts = np.array([distance_mm * k / n for k in range(1, n + 1)])[:, None]
        if _inside_body(x - shifts, y, shape):
            return False
    return True


def clear_actions(steps: Mapping[str, tuple[float, float]], ranges_mm: Mapping[int, float] | None,
                  shape: BodyShape | None) -> list[str]:
    """The action names (``steps``: name -> (distance_mm, rotation_deg)) whose
    sweep the sonar finds clear; every name when there is no sonar to ask."""
    if not ranges_mm or shape is None or not shape.sonar_poses:
        return list(steps)
    points = echo_points(ranges_mm, shape)
    return [name for name, (distance, rotation) in steps.items() if sweep_is_clear(points, shape, distance, rotation)]


class WedgeWatch:
    """Consecutive blocked outcomes, the longest such run, all blocked outcomes,
    the escapes begun (``escapes``: wedges met) and those that got out (the wedge
    ended with an outcome not blocked)."""

    def __init__(self, escape_after: int) -> None:
        self.escape_after = escape_after  # 0: never escape (the thesis's wander)
        self.blocked_run = 0
        self.longest_blocked_run = 0
        self.escapes = 0
        self.escaped = 0
        self.blocked_outcomes = 0

    def saw(self, outcome: str) -> None:
        if outcome in BLOCKED_OUTCOMES:
            self.blocked_outcomes += 1
            self.blocked_run += 1
            self.longest_blocked_run = max(self.longest_blocked_run, self.blocked_run)
        else:
            self.blocked_run = 0

    @property
    def wedged(self) -> bool:
        return self.escape_after > 0 and self.blocked_run >= self.escape_after

    def summary(self) -> dict:
        return {"escapes": self.escapes, "escaped": self.escaped, "blocked_outcomes": self.blocked_outcomes,
                "longest_blocked_run": self.longest_blocked_run}


class Escape:
    """Getting out of a wedge, for a behaviour that chooses actions: ``saw`` every
    action's result (the back-offs' too); while ``wedged``, ``choose`` the next action:
    ahead first when the back-off stalled (something behind: gain room before turning),
    otherwise the other kind of motion than the one last blocked (a turn after a
    blocked drive, a drive after a blocked turn: the one likely to change what blocks),
    the least tried in this wedge, then one the sonar finds clear."""

    def __init__(self, escape_after: int) -> None:
        self.wedge = WedgeWatch(escape_after)
        self._tries: dict[str, int] = {}  # action -> times blocked in the present wedge
        self._escaping = False
        self._last_blocked: str | None = None  # the action of the last blocked outcome
        self._last_blocked_safety = False  # ... and it was the safety back-off

    @property
    def wedged(self) -> bool:
        return self.wedge.wedged

    def saw(self, result: ActionResult) -> None:
        self.wedge.saw(result.outcome)
        if result.outcome.blocked:
            action = self._last_blocked = result.request.action
            self._last_blocked_safety = result.request.is_safety
            self._tries[action] = self._tries.get(action, 0) + 1
        else:
            self._tries.clear()
            self.wedge.escaped += self._escaping
            self._escaping = False

    def choose(self, steps: Mapping[str, tuple[float, float]], ranges_mm: Mapping[int, float] | None,
               shape: BodyShape | None, rng: np.random.Generator) -> str:
        """The escape among ``steps`` (name -> (distance_mm, rotation_deg)), the sonar's
        latest ``ranges_mm`` telling which sweeps of ``shape`` are clear (``clear_actions``)."""
        if not self._escaping:
            self._escaping = True
            self.wedge.escapes += 1
        forward = [n for n, (distance, _) in steps.items() if distance > 0]
        if self._last_blocked_safety and forward and not self._tries.get(forward[0]):
            return forward[0]
        clear_names = clear_actions(steps, ranges_mm, shape)
        last_turned = self._last_blocked in steps and steps[self._last_blocked][0] == 0
        other = [n for n, (distance, _) in steps.items() if (distance == 0) != last_turned]
        names = other or list(steps)
        rank = {name: (self._tries.get(name, 0), name not in clear_names) for name in names}
        best = min(rank.values())
        candidates = [name for name in names if rank[name] == best]
        return str(rng.choice(candidates))
