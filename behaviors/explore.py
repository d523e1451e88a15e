"""Automatic training: the robot chooses its own actions (thesis 4.3.1, "Data Gathering").

Two strategies, a config choice (``training.explore``):

* ``random``, the thesis's wander: move / turn left / turn right at random, never a
  left straight after a right or the other way round (that would only undo the
  last action);
* ``frontier``: the first action towards the nearest pose not yet photographed,
  by the robot's own odometry (``behaviors.frontier``), skipping actions the
  sonar finds blocked; random when nothing new is in reach. Its turns are squared:
  a quarter turn ends on the lattice's axis nearest to where it would end by the
  heading the walls corrected (``behaviors.wall_compass``), so the turns' errors
  do not pile up and the robot keeps facing along the building's axes.

Both escape a wedge (``behaviors.escape``): once ``escape_after`` outcomes in a row
were blocked (0: never, the thesis as it was), the next action is one the sonar
finds clear, not yet blocked in this wedge, even the turn back. The picture before
each action and the X-second and obstacle rules are the Brain's and the avoid
behaviour's job; this behaviour only chooses.
"""

from __future__ import annotations

import logging
from dataclasses import replace

import numpy as np

from behaviors.base import ActionResult, ActionSet, Behaviour, Status
from behaviors.escape import BodyShape, Escape, clear_actions
from behaviors.frontier import FrontierMap
from behaviors.wall_compass import WallCompass
from body.arcos.angles import normalize_deg
from memory import names

log = logging.getLogger("behaviors.explore")

OPPOSITE_TURNS = {"left": "right", "right": "left"}
SQUARE_WITHIN_DEG = 45.0  # a squared turn differs from its own by at most this
STRATEGIES = ("random", "frontier")


def allowed_actions(names: list[str], last_action: str | None) -> list[str]:
    forbidden = OPPOSITE_TURNS.get(last_action or "")
    return [name for name in names if name != forbidden]


class Explore(Behaviour):
    def __init__(self, actions: ActionSet, steps: int, seed: int, timeout_s: float, memory=None,
                 strategy: str = "random", escape_after: int = 0, shape: BodyShape | None = None,
                 step_mm: float = 500.0, turn_deg: float = 90.0, memory_pictures: int = 400,
                 wall_compass: bool = True) -> None:
        """``memory``: where the sonar and the odometry are read (the frontier
        strategy and the escapes need it); ``wall_compass``: the frontier strategy
        plans on odometry whose heading the walls correct (``behaviors.wall_compass``),
        given the sonar ring's poses (``shape``)."""
        super().__init__("explore")
        if strategy not in STRATEGIES:
            raise ValueError(f"exploration strategy must be one of {', '.join(STRATEGIES)}, not {strategy!r}")
        if strategy == "frontier" and memory is None:
            raise ValueError("the frontier strategy reads the odometry: give it the memory")
        self.actions = actions
        self.steps = steps
        self.timeout_s = timeout_s
        self.memory = memory
        self.strategy = strategy
        self.shape = shape
        self.rng = np.random.default_rng(seed)
        self.done_steps = 0
        self.last_action: str | None = None
        self.escape = Escape(escape_after)
        self.wedge = self.escape.wedge
        self.map = FrontierMap(actions.steps, step_mm, turn_deg, memory_pictures=memory_pictures) if strategy == "frontier" else None
        self.compass = (WallCompass(shape.sonar_poses, axis_deg=turn_deg)
                        if self.map is not None and wall_compass and shape is not None and shape.sonar_poses else None)
        self._origin_set = False
        self._start_pose = None  # odometry when the present request was chosen
        self.random_fallbacks = 0  # frontier choices made at random: nothing unphotographed in reach
        self.first_fallback_at: int | None = None  # actions when nothing unphotographed was first out of reach
        self.covered_at: int | None = None  # actions when nothing never photographed was first out of reach

    # -- reading the robot ---------------------------------------------------------
    def _latest(self, name: str):
        if self.memory is None:
            return None
        entry = self.memory.latest(name)
        return None if entry is None else entry.value

    def _clear(self) -> list[str]:
        return clear_actions(self.actions.steps, self._latest(names.ROBOT_SONAR), self.shape)

    # -- choosing --------------------------------------------------------------------
    def _random_choice(self) -> str:
        return str(self.rng.choice(allowed_actions(self.actions.names, self.last_action)))

    def _frontier_choice(self, pose) -> str:
        clear = self._clear()
        for name in self.actions.names:
            if name not in clear:
                self.map.block(pose, name)
        allowed = clear or self.actions.names
        covered = self.map.covered_at
        planned = self.map.plan(pose, allowed)
        if covered is None and self.map.covered_at is not None:
            log.info("exploration: every lattice pose in reach photographed at least once (by odometry) after %d "
                     "actions (%d lattice poses)", self.done_steps, len(self.map.seen_ever))
            self.covered_at = self.done_steps
        if planned is not None:
            return planned[0]
        if self.first_fallback_at is None:
            self.first_fallback_at = self.done_steps
            log.info("exploration: no pose left unphotographed within reach after %d actions (%d lattice poses "
                     "photographed, by odometry); random actions until there is one", self.done_steps,
                     len(self.map.seen_ever))
        self.random_fallbacks += 1
        return str(self.rng.choice(allowed_actions(allowed, self.last_action) or allowed))

    def update(self) -> Status:
        if self.done_steps >= self.steps:
            self.reason = f"{self.done_steps} actions recorded"
            return Status.SUCCESS
        if self.request is None:
            pose = self._latest(names.ROBOT_POSE)
            if self.compass is not None and pose is not None:
                pose = self.compass.update(pose, self._latest(names.ROBOT_SONAR))
            if self.map is not None and pose is not None and not self._origin_set:
                self.map.origin = tuple(float(v) for v in pose)
                self._origin_set = True
            self._start_pose = pose
            if self.map is not None and pose is not None:
                self.map.saw(pose)
            if self.escape.wedged:
                name = self.escape.choose(self.actions.steps, self._latest(names.ROBOT_SONAR), self.shape, self.rng)
            elif self.map is not None and pose is not None:
                name = self._frontier_choice(pose)
            else:
                name = self._random_choice()
            self.request = self._squared(self.actions.request(name, self.name, timeout_s=self.timeout_s), pose)
        return Status.RUNNING

    def _squared(self, request, pose):
        """A turn on the spot that ends on the lattice axis nearest to where it would end by the corrected
        heading (within ``SQUARE_WITHIN_DEG`` of its own turn), the same action still; anything else as it is.
        Why: a commanded quarter turn errs by a few degrees and odometry reports the command, so without it
        the robot's true heading wanders off the building's axes (on the office's 20,000 actions, 24 deg off the
        nearest axis in the median: as if at random), and two visits of one spot seldom face the same way."""
        if self.compass is None or pose is None or request.distance_mm or not request.rotation_deg:
            return request
        axis = self.map.turn_deg
        heading = float(pose[2])
        target = axis * round((heading + request.rotation_deg) / axis)
        rotation = normalize_deg(target - heading)
        if abs(normalize_deg(rotation - request.rotation_deg)) > SQUARE_WITHIN_DEG:
            return request
        return replace(request, rotation_deg=float(rotation))

    def on_result(self, result: ActionResult) -> None:
        self.escape.saw(result)
        if self.request is not None and result.request.request_id == self.request.request_id:
            if self.map is not None and self._start_pose is not None and result.outcome.blocked:
                self.map.block(self._start_pose, result.request.action)
            self.request = None
            self.done_steps += 1
            self.last_action = result.request.action
        elif result.request.source != self.name and self.wedge.escape_after:
            # Another behaviour's action (the back-off) ran while ours waited: choose again from
            # where that left the robot, with its outcome known.
            self.request = None

    def summary(self) -> dict:
        """What the training behaviour did, for the training summary."""
        summary = {"strategy": self.strategy, "actions": self.done_steps, **self.wedge.summary()}
        if self.map is not None:
            summary["lattice_poses_photographed"] = len(self.map.seen_ever)
            summary["random_fallbacks"] = self.random_fallbacks
            summary["first_fallback_at"] = self.first_fallback_at
            summary["covered_at"] = self.covered_at
        if self.compass is not None:
            summary["heading_corrections"] = self.compass.corrections
            summary["compass_readings"] = self.compass.readings
        return summary
