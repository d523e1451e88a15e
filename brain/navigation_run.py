"""One navigation run of an experiment: the robot put at a start, shown the goal's
picture, navigating until it stops (``navigate_once``), and the experimenter's
wrappers around the navigator: ``OracleNavigator`` (fed the true pose) and
``TrackedNavigator`` (checks each belief against the truth).

Success is judged twice: the brain's own "goal reached" and whether the robot
really stands at the goal (ground truth from the simulator, within
``AT_GOAL_MM`` and ``AT_GOAL_DEG``). The truth is read here, never by the brain.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from behaviors.base import Status
from brain.learning.errors import LearningError
from brain.session import RobotSession

AT_GOAL_MM = 500.0  # [mm] ground-truth tolerance: one step
AT_GOAL_DEG = 45.0  # [deg]


@dataclass
class RunResult:
    scenario: str
    start: str
    goal: str
    method: str
    run: int
    reached: bool  # the brain stopped, believing it is at the goal
    truly_at_goal: bool  # ground truth at the moment it stopped (or gave up)
    actions: int
    time_s: float  # [s] simulated
    reason: str
    final_error_mm: float
    trail: list = field(default_factory=list)  # true (x_mm, y_mm, theta_deg) along the run
    localized: list = field(default_factory=list)  # per picture: the belief within 500 mm and 45 deg of the truth
    goal_error: tuple | None = None  # (mm, deg) of the goal pose it took from the goal picture from the true one's
    beliefs: list = field(default_factory=list)  # per picture: the belief (x_mm, y_mm, theta_deg) in the world frame
    belief_error_mm: list = field(default_factory=list)  # per picture: the belief's distance from the truth (the map's)
    steps: list = field(default_factory=list)  # per action reported to the navigator: "name:outcome" (back-offs too)

    @property
    def success(self) -> bool:
        return self.reached and self.truly_at_goal


def pose_error(pose, goal) -> tuple[float, float]:
    distance = math.hypot(pose[0] - goal[0], pose[1] - goal[1])
    heading = abs((pose[2] - goal[2] + 180.0) % 360.0 - 180.0)
    return distance, heading


def navigate_once(session: RobotSession, navigator_factory, scenario: str, start: str, goal: str,
                  method: str, run: int, goal_tolerance: float = 0.0, truth_frame=None,
                  run_seed=None) -> RunResult:
    """One run: the robot is put at ``start``, shown a picture taken at ``goal``, and
    navigates with a fresh navigator from ``navigator_factory()``. With
    ``truth_frame`` (``TruthFrame``: the world carried into a pose navigator's map),
    every belief is checked against the truth. With ``run_seed`` the simulator's noise and people
    start anew from it (``SimulatedArena.begin_run``): methods given the same
    ``run_seed`` meet the same world, whatever ran before."""
    arena = session.arena
    if run_seed is not None:
        _wait_for_the_whole_second(session.clock)
        arena.begin_run(run_seed)
    places = arena.world.places
    goal_pose = (places[goal].x_mm, places[goal].y_mm, places[goal].theta_deg)
    start_pose = (places[start].x_mm, places[start].y_mm, places[start].theta_deg)
    # The experimenter shows the robot its goal: a picture taken there, now.
    arena.place_robot(goal_pose)
    goal_picture = session.take_picture()
    arena.place_robot(start_pose)
    session.take_picture()  # the next picture the brain sees is from the start
    navigator = navigator_factory()
    try:
        if isinstance(navigator, OracleNavigator):
            navigator.set_goal_world_pose(goal_pose)
        else:
            navigator.set_goal_picture(goal_picture, goal_tolerance)
    except LearningError as exc:  # the model cannot aim there: a failed run, not a failed benchmark
        error_mm, _ = pose_error(start_pose, goal_pose)
        return RunResult(scenario, start, goal, method, run, False, False, 0, 0.0, f"no plan: {exc}", error_mm)
    truth = arena.body.truth_log
    first = len(truth) if truth is not None else 0
    if truth_frame is not None:
        tracked = TrackedNavigator(navigator, arena.body, truth_frame)
    else:
        tracked = navigator if isinstance(navigator, _PassThrough) else LoggedNavigator(navigator, arena.body)
    goal_error = None
    if truth_frame is not None and getattr(navigator, "goal_pose", None) is not None:
        goal_error = tuple(round(v, 1) for v in map_error(truth_frame, navigator.goal_pose, goal_pose))
    behaviour = session.start_navigation(tracked, seed=None if run_seed is None else [*run_seed, 1])
    session.run_mode()
    trail = [tuple(p[1:]) for p in truth[first:]] if truth is not None else []
    error_mm, error_deg = pose_error(arena.body.true_pose, goal_pose)
    return RunResult(scenario, start, goal, method, run, behaviour.status is Status.SUCCESS,
                     error_mm <= AT_GOAL_MM and error_deg <= AT_GOAL_DEG, behaviour.actions_taken,
                     behaviour.elapsed_s, behaviour.reason, error_mm, trail,
                     list(getattr(tracked, "localized", [])), goal_error, *_belief_notes(navigator, tracked),
                     steps=list(tracked.steps))


def _belief_notes(navigator, tracked) -> tuple[list, list]:
    """(beliefs, their errors [mm]) the notebook kept; none for the oracle, whose belief is the truth."""
    if isinstance(navigator, OracleNavigator) or not isinstance(tracked, TrackedNavigator):
        return [], []
    return list(tracked.beliefs), list(tracked.belief_error_mm)


def _wait_for_the_whole_second(clock) -> None:
    """Start on a whole second of the clock, where the 10 ms physics steps, the
    100 ms SIP cycle and the camera's frames line up the same way for every run."""
    with clock.participant():
        clock.sleep(math.ceil(clock.now()) - clock.now())


def scenario_runs(world) -> list[tuple[str, str, str]]:
    """(scenario, start, goal) for every start of every scenario in the world."""
    return [(s.name, start, s.goal) for s in world.scenarios for start in s.starts]


class _PassThrough:
    """Hands the goal test, the action choice and the reports to the navigator
    inside, and writes down every action reported and how it ended (``steps``);
    a subclass changes what ``observe`` does."""

    def __init__(self, navigator, body) -> None:
        self.navigator = navigator
        self.body = body
        self.steps: list[str] = []

    @property
    def at_goal(self) -> bool:
        return self.navigator.at_goal

    def next_action(self):
        return self.navigator.next_action()

    def report(self, action: str, outcome: str, distance_mm: float | None = None) -> None:
        self.steps.append(f"{action}:{outcome}")
        self.navigator.report(action, outcome, distance_mm)


class LoggedNavigator(_PassThrough):
    """A navigator as it is, its actions written down."""

    def observe(self, image, odom_pose=None):
        return self.navigator.observe(image, odom_pose)


class OracleNavigator(_PassThrough):
    """The experimenter's ceiling: a ``PoseNavigator`` fed the simulator's true pose
    (carried into the map frame through the nearest training pictures: ``TruthFrame``)
    instead of localizing from pictures, and aimed at the goal's true pose. What it
    fails, the training data, the map and the plan fail; what only the pose-map row
    fails, perception does."""

    def __init__(self, navigator, body, truth_frame) -> None:
        super().__init__(navigator, body)
        self.truth_frame = truth_frame

    def _in_map(self, pose) -> np.ndarray:
        x, y, theta_deg = pose
        return self.truth_frame.to_map(np.array([x, y, math.radians(theta_deg)]))

    def set_goal_world_pose(self, pose) -> None:
        self.navigator.set_goal_pose(self._in_map(pose))

    def observe(self, image, odom_pose=None):
        return self.navigator.observe_true_pose(self._in_map(self.body.true_pose))


class TrackedNavigator(_PassThrough):
    """The experimenter's notebook: passes everything to the navigator and, after
    each picture, writes down the belief (carried into the world frame, for the
    trail pictures), how far it lies from where the map has the robot's true pose
    (``TruthFrame.to_map``: on a bent map the belief is judged against the map's own
    corridor there, not against one rigid fit), and whether that is within 500 mm
    and 45 deg."""

    def __init__(self, navigator, body, truth_frame) -> None:
        super().__init__(navigator, body)
        self.truth_frame = truth_frame
        self.localized: list[bool] = []
        self.beliefs: list[tuple[float, float, float]] = []
        self.belief_error_mm: list[float] = []

    def observe(self, image, odom_pose=None):
        estimate = self.navigator.observe(image, odom_pose)
        believed = np.asarray(estimate.pose, dtype=np.float64)
        error_mm, error_deg = map_error(self.truth_frame, believed, self.body.true_pose)
        x, y, theta = self.truth_frame.to_world(believed)
        self.beliefs.append((float(x), float(y), math.degrees(float(theta))))
        self.belief_error_mm.append(round(error_mm, 1))
        self.localized.append(bool(error_mm <= AT_GOAL_MM and error_deg <= AT_GOAL_DEG))
        return estimate


def map_error(truth_frame, map_pose: np.ndarray, world_pose) -> tuple[float, float]:
    """(mm, deg) between a map pose (x_mm, y_mm, theta_rad) and where the map has a true pose (x_mm, y_mm, theta_deg)."""
    x, y, theta_deg = world_pose
    truth = truth_frame.to_map(np.array([x, y, math.radians(theta_deg)]))
    return pose_error((map_pose[0], map_pose[1], math.degrees(map_pose[2])),
                      (truth[0], truth[1], math.degrees(truth[2])))
