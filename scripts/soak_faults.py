"""The soak's faults: the seeded plan (one fault every 40-100 s of robot time, the
kinds in shuffled rounds), the camera whose reads can hang, and the ``Watch``, a
clock participant that applies each link and camera fault when due and measures
every spell in which nobody attends the robot. ``bench_soak`` runs them.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, field

from body.fakerobot import FakePioneer
from memory.clock import Clock

KINDS = ("silent", "deaf", "noise", "camera", "kill")
DURATIONS_S = {"silent": (1.5, 12.0), "deaf": (1.5, 12.0), "noise": (10.0, 60.0), "camera": (1.0, 8.0),
               "kill": (2.5, 5.0)}  # [s] kill: the wait before the restart
GAP_S = (40.0, 100.0)  # [s] robot time between two faults
NOISE = 0.01  # fraction of bytes dropped, and again of bytes corrupted
WATCH_PERIOD_S = 0.05  # [s] how often the watch looks at the robot


@dataclass
class Fault:
    at_s: float  # [s, robot time]
    kind: str
    duration_s: float


def fault_plan(minutes: float, seed: int) -> list[Fault]:
    """Faults at seeded times, the kinds in shuffled rounds so each comes up evenly."""
    rng = random.Random(seed)
    plan, t, kinds = [], 0.0, []
    while True:
        t += rng.uniform(*GAP_S)
        if t >= minutes * 60.0 - 20.0:
            return plan
        if not kinds:
            kinds = list(KINDS)
            rng.shuffle(kinds)
        kind = kinds.pop()
        plan.append(Fault(round(t, 2), kind, round(rng.uniform(*DURATIONS_S[kind]), 2)))


class StallingCamera:
    """The session's camera, with reads that hang until ``stalled_until_s``."""

    def __init__(self, camera, clock: Clock) -> None:
        self.camera = camera
        self.clock = clock
        self.stalled_until_s = -math.inf

    def read(self):
        wait_s = self.stalled_until_s - self.clock.now()
        if wait_s > 0:
            self.clock.sleep(wait_s)
        return self.camera.read()

    def close(self) -> None:
        self.camera.close()


@dataclass
class Spell:
    kind: str  # silent, deaf, dead (between a kill and the next brain's connect)
    start_s: float
    end_s: float = math.nan
    driven_s: float = 0.0  # [s] how long after the start the firmware still drove the wheels


@dataclass
class Watch:
    """A clock participant that applies the link and camera faults when due and
    measures every spell in which nobody attends the robot."""

    clock: Clock
    plan: list[Fault]
    spells: list[Spell] = field(default_factory=list)
    robot: FakePioneer | None = None
    camera: StallingCamera | None = None
    dead: bool = False  # no brain connected: from a kill to the next brain's connect
    kill_due: bool = False
    _ends: list = field(default_factory=list)  # (time, undo)
    _next: int = 0
    _spell: Spell | None = None
    _spell_robot: FakePioneer | None = None
    _stop: bool = False

    def start(self) -> "Watch":
        self._thread = self.clock.start_thread(self._run, "soak-watch")
        return self

    def stop(self) -> None:
        self._stop = True
        self.clock.notify()
        self.clock.join(self._thread, 5.0)

    def attach(self, robot: FakePioneer, camera: StallingCamera) -> None:
        self.robot, self.camera, self.dead = robot, camera, False

    def _run(self) -> None:
        while not self._stop:
            self.clock.wait_for(lambda: self._stop, WATCH_PERIOD_S)
            now = self.clock.now()
            for end in [e for e in self._ends if e[0] <= now]:
                self._ends.remove(end)
                end[1]()
            while self._next < len(self.plan) and self.plan[self._next].at_s <= now:
                self._begin(self.plan[self._next])
                self._next += 1
            self._observe(now)

    def _begin(self, fault: Fault) -> None:
        robot, until = self.robot, self.clock.now() + fault.duration_s
        if fault.kind == "kill":
            self.kill_due = True
        elif robot is None or self.dead:
            return
        elif fault.kind == "silent":
            robot.go_silent()
            self._ends.append((until, robot.speak_again))
        elif fault.kind == "deaf":
            robot.go_deaf()
            self._ends.append((until, robot.hear_again))
        elif fault.kind == "noise":
            robot.drop = robot.corrupt = NOISE
            self._ends.append((until, lambda: setattr(robot, "drop", 0.0) or setattr(robot, "corrupt", 0.0)))
        elif fault.kind == "camera" and self.camera is not None:
            self.camera.stalled_until_s = until

    def _observe(self, now: float) -> None:
        robot = self.robot
        kind = "dead" if self.dead else "silent" if robot and robot.silent else "deaf" if robot and robot.deaf else None
        spell = self._spell
        if spell is not None and (kind is None or kind != spell.kind):
            spell.end_s = now
            self.spells.append(spell)
            self._spell = spell = None
        if kind is not None and spell is None:
            self._spell = spell = Spell(kind, now)
            self._spell_robot = robot
        if spell is not None and self._spell_robot is not None:
            driven = self._spell_robot.last_driven_s
            if driven is not None and driven >= spell.start_s:
                spell.driven_s = max(spell.driven_s, driven - spell.start_s)

