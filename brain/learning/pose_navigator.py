"""Navigation on the pose map: where am I (a particle filter), what to do (a plan).

``PoseNavigator`` speaks the same API as the thesis's ``Navigator``::

    navigator = PoseNavigator(pose_model, rng=np.random.default_rng(1))
    navigator.set_goal_picture(goal_image)            # or set_goal_pose((x, y, theta_rad))
    while True:
        navigator.observe(camera_image, odom_pose)    # odometry (x_mm, y_mm, theta_deg), or None
        if navigator.at_goal:
            break
        choice = navigator.next_action()              # .name; .rotation_deg, .distance_mm: None or what to do instead
        outcome, distance_mm = robot.do(choice)       # how it ended; how far it drove by odometry
        navigator.report(choice.name, outcome, distance_mm)

Localization is appearance-based Monte Carlo localization on the map's pictures
(``pose_localizer``); about to stop, the picture's keypoints must agree (``goal_keypoints``).

Planning is value iteration over a fine lattice of poses (``pose_planner``); the action is the believed pose's
best (with ``qmdp``: over the particles' action values, weighed), epsilon-greedily, a turn squared to the axes and
the last drive shortened to end on the goal. A move that ended blocked is learned at once, and the plan solved again.

The goal comes as a picture; one picture may stand for several places (a wall seen from close by
looks alike all along it), so the navigator keeps a short list of goal places (``picture_matcher``
finds them, and every picture's matches) and moves on to the next when it stands at one and sees
something other than the goal picture, or a step on when the goal picture looks like its own
magnified (``visual_homing``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from brain.learning.errors import LearningError
from brain.learning.goal_cells import GoalCells, robot_steps
from brain.learning.goal_keypoints import GoalKeypoints
from brain.learning.picture_matcher import PictureMatcher
from brain.learning.policy import choose_action
from brain.learning.pose_belief import PoseEstimate
from brain.learning.pose_localizer import PoseLocalizer
from brain.learning.pose_model import PoseModel
from brain.learning.pose_planner import FreeSpace, LatticePlanner, lattice_for, squared_turn
from brain.learning.visual_homing import KeypointHoming, goal_ahead

PLANNERS = ("value-iteration", "random")
BLOCKED_OUTCOMES = ("stalled", "obstacle")


@dataclass(frozen=True)
class PoseChoice:
    name: str
    state: int
    confidence: float
    greedy: bool
    rotation_deg: float | None = None  # a turn squared to the lattice's axes (``square_turns``); None: the action's own
    distance_mm: float | None = None  # the last drive, shortened to end on the goal (``short_drives``); None: its own


class PoseNavigator:
    """Localize on a ``PoseModel`` and act towards a goal pose.

    ``particles``: filter size; ``matches``: training appearances consulted per picture; ``place_sigma_mm`` /
    ``place_sigma_deg``, ``motion_fraction``, ``motion_floor_mm`` / ``motion_floor_deg``, ``resetting`` and
    ``along_sigma_mm``: see ``PoseLocalizer``; ``arrive_mm`` / ``arrive_deg`` / ``arrive_confidence``: when a goal
    pose counts as reached (``picture_arrive_mm`` / ``picture_arrive_deg`` for a goal picture, whose own match then
    judges the heading; ``close_compass`` / ``close_arrive_mm``: see ``at_goal``); ``goal_match``: how close (in
    same-spot scales) the picture must be to the goal picture; ``goal_hypotheses``: goal places one goal picture may
    stand for; ``goal_sharpness``: how much more PHOG is trusted when placing one picture alone;
    ``search_by_compass``, ``localize_sigma``, ``localize_rows`` and ``compass_rows`` (its ``row_weight``): see
    ``PictureMatcher``; ``home_zoom``, ``home_moves`` (``_goal_ahead``), ``strict_goal``
    (``_picture_matches_goal``); ``verify_goal``: place a goal picture by its keypoints too
    (``PictureMatcher.verified_place``), and localize so (``keypoint_compass``, ``keypoint_share``; ``triangulate``:
    today's pictures placed by ``Triangulator``: ``PictureMatcher.find``), and check a stop so (``GoalKeypoints``:
    ``verify_stop_mm``, ``keypoint_arrive_mm``; ``keypoint_home`` with ``home_depth_mm``, ``home_scale``,
    ``home_turn_deg`` and ``home_camera_turn``: ``KeypointHoming``, ``GoalKeypoints``), and a stop may look from
    across the goal place first (``goal_cells``: ``GoalCells``' patience in actions, 0: not); ``qmdp``: choose on
    the whole belief; ``learn``: bumps block the plan (when the belief holds ``learn_confidence`` near its pose; for
    ``reopen_after`` actions: ``LatticePlanner``); ``square_turns`` [deg]: a turn ends on the nearest of the
    lattice's axes by the believed heading, when that lies within this much of where the action's own turn would end
    (``squared_turn``); ``short_drives``: the last drive may end early, on the goal (``LatticePlanner.shortened``);
    ``stop_cost``: how many actions more the plan counts for a drive past where a training move
    the same way was stopped (``pose_planner.past_stops``; 0: not at all); ``block_around``: a bump blocks the drive
    from every lattice pose whose path the same way passes where it was stopped (``LatticePlanner.block``);
    ``home_goal``: the goal place triangulated from its picture's keypoints (``GoalKeypoints.homed_place``); else
    ``Navigator``.
    """

    def __init__(self, model: PoseModel, epsilon: float = 0.1, planner: str = "value-iteration",
                 rng: np.random.Generator | None = None, particles: int = 400, matches: int = 24,
                 place_sigma_mm: float = 250.0, place_sigma_deg: float = 15.0, motion_fraction: float = 0.06,
                 motion_floor_mm: float = 20.0, motion_floor_deg: float = 2.0, resetting: float = 0.03,
                 arrive_mm: float = 350.0, arrive_deg: float = 40.0, picture_arrive_mm: float = 275.0,
                 picture_arrive_deg: float = 40.0, arrive_confidence: float = 0.6, goal_match: float | None = 2.5,
                 goal_hypotheses: int = 4, goal_sharpness: float = 4.0, qmdp: bool = False, goal_value: float = 100.0,
                 discount: float = 0.95, learn: bool = True, learn_confidence: float = 0.5, use_compass: bool = True,
                 compass_sigma: float = 0.05, goal_compass: float = 0.5, close_compass: float = 0.35,
                 close_arrive_mm: float = 500.0, search_by_compass: bool = True, localize_sigma: float = 0.1,
                 compass_rows: float = 0.5, localize_rows: bool = False, home_zoom: float = 1.1, home_moves: int = 2,
                 strict_goal: float = 0.4, verify_goal: bool = True, verify_stop_mm: float = 750.0,
                 keypoint_compass: float = 0.35, keypoint_share: float = 0.5, reopen_after: int = 20,
                 keypoint_arrive_mm: float = 300.0, keypoint_home: int = 0, home_depth_mm: float = 3000.0,
                 home_scale: float = 0.1, home_turn_deg: float = 5.0, along_sigma_mm: float = 0.0,
                 home_camera_turn: bool = False, goal_cells: int = 0, square_turns: float = 45.0,
                 short_drives: bool = True, stop_cost: float = 0.0, block_around: bool = True, home_goal: bool = True,
                 triangulate: bool = True, keypoint_stop: bool = False) -> None:
        if planner not in PLANNERS:
            raise LearningError(f"planner must be one of {', '.join(PLANNERS)}, not {planner!r}")
        if not 0.0 <= epsilon <= 1.0:
            raise LearningError(f"epsilon must lie in [0, 1], got {epsilon}")
        if not model.selectable_actions:
            raise LearningError("the model has no action the robot may choose")
        self.model, self.epsilon, self.planner = model, float(epsilon), planner
        self.rng = rng if rng is not None else np.random.default_rng()
        self.place_sigma = np.array([place_sigma_mm, math.radians(place_sigma_deg)])
        self.arrive_pose = np.array([arrive_mm, math.radians(arrive_deg)])
        self.arrive_picture = np.array([picture_arrive_mm, math.radians(picture_arrive_deg)])
        self.arrive = self.arrive_pose
        self.arrive_confidence, self.goal_match = float(arrive_confidence), goal_match
        self.goal_hypotheses, self._hypotheses, self._hypothesis, self._misses = int(goal_hypotheses), [], 0, 0
        self.qmdp, self.learn, self.learn_confidence = bool(qmdp), learn, float(learn_confidence)
        self.goal_compass, self.close_compass = float(goal_compass), float(close_compass)
        self.close_arrive_mm, self.home_goal, self.keypoint_stop = float(close_arrive_mm), home_goal, keypoint_stop
        self.home_zoom, self.home_moves, self.strict_goal = float(home_zoom), int(home_moves), float(strict_goal)
        self._homed, self._homing, self._strict, self._refuted = 0, False, False, False  # homing moves made, one due
        self.pictures = PictureMatcher(model, matches, use_compass, compass_sigma, goal_sharpness,
                                       bool(search_by_compass), localize_sigma, compass_rows, localize_rows,
                                       verify_goal, keypoint_compass, keypoint_share, self.place_sigma, triangulate)
        homing = KeypointHoming(float(home_depth_mm), float(home_scale), math.radians(home_turn_deg))
        self.goal_keypoints = GoalKeypoints(self.pictures, model.appearance.hfov_deg, verify_stop_mm,
                                            keypoint_arrive_mm, keypoint_home, homing, bool(home_camera_turn),
                                            goal_cells > 0)
        self._selectable = np.array([a not in model.enforced_actions for a in model.actions])
        self._forward = model.forward_action
        self.goal_cells = GoalCells(goal_cells, *robot_steps(model.motions, self._forward))
        cell_mm, headings = lattice_for(model.motions)
        self.planner_model = LatticePlanner(FreeSpace(model.poses, [model.paths()], cell_mm), model.motions,
                                            self._selectable, headings, discount, goal_value, int(reopen_after),
                                            model.stops() if stop_cost else None, float(stop_cost), bool(short_drives))
        self.localizer = PoseLocalizer(self.pictures, self.rng, particles, self.place_sigma, motion_fraction,
                                       np.array([motion_floor_mm, math.radians(motion_floor_deg)]), resetting,
                                       along_sigma_mm, self.planner_model.free.is_free)
        self.filter = self.localizer.filter
        self.goal_pose: np.ndarray | None = None
        self._goals: np.ndarray | None = None
        self._estimate: PoseEstimate | None = None
        self._reported: int | None = None
        self.square_turns, self.block_around = math.radians(float(square_turns)), bool(block_around)
        self.last_outcome: str | None = None
        self._short_mm: float | None = None  # the last choice's shortened drive

    # ------------------------------------------------------------------ goal
    def describe(self, image: np.ndarray) -> np.ndarray:
        return self.model.appearance.describe(image)

    def set_goal_picture(self, image: np.ndarray, tolerance: float = 0.0) -> list[int]:
        """Aim at where the goal picture's best matches were taken."""
        return self.set_goal_features(self.describe(image), picture=image)

    def set_goal_features(self, appearance: np.ndarray, tolerance: float = 0.0,
                          picture: np.ndarray | None = None) -> list[int]:
        """Aim at where the goal picture was taken. One picture is often ambiguous (a far wall changes little
        over a step; two walls may look alike), so its matches give up to ``goal_hypotheses`` places, the most
        likely first; when the robot believes it stands at one but its picture does not match, it aims at the next."""
        self._hypotheses, best_compass = self.pictures.goal_places(appearance, self.place_sigma,
                                                                   self.goal_hypotheses, picture)
        self._strict = best_compass is not None and best_compass > self.strict_goal
        self.goal_keypoints.set_goal(picture, alone=self.pictures.unverified)
        verified = self.pictures.verification if picture is not None else None
        self.goal_cells.reference = 0 if verified is None else int(verified.inliers[0])  # the most shared
        homed = self.goal_keypoints.homed_place() if self.home_goal and verified is not None else None
        self._hypotheses[0] = self._hypotheses[0] if homed is None else homed
        # A goal place's heading, from pictures taken near it, may be tens of degrees off: the goal picture judges it.
        self.arrive = self.arrive_picture
        self._hypothesis = self._misses = 0
        goals = self._aim(self._hypotheses[0])
        self.pictures.set_goal(appearance)
        return goals

    def set_goal_pose(self, pose) -> list[int]:
        """Aim at a map pose (x_mm, y_mm, theta_rad) at once; the lattice's goal states."""
        self.pictures.set_goal(None)  # a goal given as a pose has no picture to compare with
        self.goal_keypoints.set_goal(None)
        self.goal_cells.reference = 0
        self.arrive = self.arrive_pose
        self._hypotheses, self._hypothesis = [np.asarray(pose, dtype=np.float64)], 0
        return self._aim(self._hypotheses[0])

    def _aim(self, pose) -> list[int]:
        self.goal_pose = np.asarray(pose, dtype=np.float64)
        self._homed = 0
        self._goals = self.planner_model.set_goal(self.goal_pose, *self.arrive)
        self.goal_cells.aim(self._goals, self.planner_model.centres[self._goals], self.goal_pose, self.arrive[0])
        return self._goals.tolist()

    def _next_hypothesis_if_wrong(self) -> None:
        """At the believed goal with a picture unlike the goal picture twice in a
        row: that goal place was a look-alike; aim at the next one."""
        if self.pictures.goal_weighted is None or self.goal_match is None or len(self._hypotheses) < 2:
            return
        if self.filter.mass_near(self.goal_pose, *self.arrive) < self.arrive_confidence or self._picture_matches_goal():
            self._misses = 0
            return
        self._misses += 1
        if self._misses >= 2:
            self._misses = 0
            self._hypothesis = (self._hypothesis + 1) % len(self._hypotheses)
            self._aim(self._hypotheses[self._hypothesis])

    def _picture_matches_goal(self) -> bool:
        """The last picture is close to the goal picture, as searched, or as the compass slides it (a view a
        few degrees off). A goal picture whose best compass match lay farther than ``strict_goal`` (another
        light, things moved: its place is less sure, and look-alikes pass as searched) is matched by the
        compass alone, which may also magnify the picture (a step short: ``visual_homing``); one no training
        picture verified, by its own keypoints first (``GoalKeypoints.unlike_lone_goal``)."""
        if self.goal_keypoints.unlike_lone_goal(self.pictures.last_picture):
            return False
        if not self._strict and self.pictures.searched_distance_to_goal() <= self.goal_match:
            return True
        if self.goal_keypoints.places_at_goal(self.goal_pose, self.arrive[1]):
            return True
        compass_on = self.pictures.use_compass and self.goal_compass
        return bool(compass_on) and self.pictures.compass_to_goal(zoomed=self._strict) <= self.goal_compass

    @property
    def goal_states(self) -> list[int]:
        return [] if self._goals is None else self._goals.tolist()

    @property
    def values(self) -> np.ndarray:
        """V of every planning lattice state for the current goal."""
        self._require_goal()
        return self.planner_model.values.copy()

    # ------------------------------------------------------------------ observing
    def observe(self, image: np.ndarray, odom_pose=None) -> PoseEstimate:
        """``observe_features`` of the picture; about to stop, its keypoints must agree
        (``_refute_arrival``, ``_goal_elsewhere``, ``_look_elsewhere``)."""
        estimate = self.observe_features(self.describe(image), odom_pose, image)
        self._refuted = self._refute_arrival(image) or self._goal_elsewhere(image) or self._look_elsewhere(image)
        return estimate

    def observe_features(self, appearance: np.ndarray, odom_pose=None, picture=None) -> PoseEstimate:
        """A filter step on a picture's appearance (``picture``: for keypoints) and odometry (x_mm, y_mm, theta_deg)."""
        odom = None if odom_pose is None else np.array([odom_pose[0], odom_pose[1], math.radians(odom_pose[2])])
        pose, confidence, best = self.localizer.step(appearance, odom, picture)
        self._refuted = False
        state = int(self.planner_model.states_of(pose[None])[0])
        self._reported = None
        self._estimate = PoseEstimate(tuple(float(v) for v in pose), confidence, state, best)
        if self._goals is not None:
            self._next_hypothesis_if_wrong()
            self._homing = self._goal_ahead()
        return self._estimate

    def observe_true_pose(self, pose) -> PoseEstimate:
        """The oracle: the robot's true map pose (x_mm, y_mm, theta_rad) instead of a picture."""
        pose = np.asarray(pose, dtype=np.float64)
        self.localizer.hold(pose)
        state = int(self.planner_model.states_of(pose[None])[0])
        self._reported = None
        self._estimate = PoseEstimate(tuple(float(v) for v in pose), 1.0, state, 0.0)
        return self._estimate

    @property
    def localization(self) -> PoseEstimate | None:
        return self._estimate

    @property
    def at_goal(self) -> bool:
        """The belief holds ``arrive_confidence`` of its mass within the arrival tolerance of the goal pose, its
        densest part (the estimate) within ``close_arrive_mm`` of it, and, when the goal came as a picture, the
        current picture is within ``goal_match`` (in same-spot scales) of it: a belief that jumped onto a look-alike
        of the goal does not stop the robot, nor one that a look-alike pulled two thirds of the way there in one
        picture. A view the compass finds within ``close_compass`` of the goal picture widens the tolerance to
        ``close_arrive_mm`` (measured: 25 of 80 runs gave up within 500 mm of the goal); so does, with
        ``keypoint_stop``, a picture its keypoints place within ``keypoint_arrive_mm`` of the goal place. Not
        while the goal picture says it was taken a step ahead (``_goal_ahead``)."""
        return self._arrived() and not self._homing and not self._refuted

    def _arrived(self) -> bool:
        here, goal = (None, None) if self._estimate is None else (self._estimate.pose, self.goal_pose)
        if goal is None or math.hypot(here[0] - goal[0], here[1] - goal[1]) > self.close_arrive_mm:
            return False
        if self.pictures.goal_weighted is None or self.goal_match is None or self.pictures.last_weighted is None:
            return self.filter.mass_near(self.goal_pose, *self.arrive) >= self.arrive_confidence
        radius_mm = self.arrive[0]
        if self.pictures.use_compass and self.pictures.compass_to_goal() <= self.close_compass:
            radius_mm = max(radius_mm, self.close_arrive_mm)
        if self.filter.mass_near(self.goal_pose, radius_mm, self.arrive[1]) >= self.arrive_confidence:
            return self._picture_matches_goal()
        return (self.keypoint_stop and self.filter.mass_near(self.goal_pose, self.close_arrive_mm, self.arrive[1])
                >= self.arrive_confidence and self.goal_keypoints.places_at_goal(self.goal_pose, self.arrive[1], True))

    # ------------------------------------------------------------------ acting
    def next_action(self) -> PoseChoice:
        if self._estimate is None:
            raise LearningError("observe a picture before asking for an action")
        q_row = self._belief_q_row()
        state, confidence = self._estimate.state, self._estimate.confidence
        if self._homing:  # on towards the goal picture's spot: to the goal disc's centre if that lies ahead
            self._homed += 1
            self._short_mm = self.planner_model.shortened(state, self._forward)
            return PoseChoice(self.model.actions[self._forward], state, confidence, True, None, self._short_mm)
        if self.planner != "random" and np.isfinite(q_row).any():
            index, greedy = (pick := choose_action(q_row, self.epsilon, self.rng)).index, pick.greedy
            if greedy and self._forward is not None and q_row[self._forward] == q_row[index]:
                index = self._forward  # a tie: drive on (a turn commits to a route the next belief may undo)
        else:
            index, greedy = int(self.rng.choice(np.flatnonzero(self._selectable))), False
        self._short_mm = self.planner_model.shortened(state, index) if greedy else None
        return PoseChoice(self.model.actions[index], state, confidence, greedy, self._squared(index), self._short_mm)

    def report(self, action: str, outcome: str = "done", distance_mm: float | None = None) -> None:
        """What was done since the last picture, how it ended and how far it drove (``distance_mm``, odometry)."""
        if self._estimate is None:
            raise LearningError("observe a picture before reporting an action")
        names, blocked = self.model.actions, str(outcome) in BLOCKED_OUTCOMES
        index = self._reported = names.index(action) if action in names else None
        motion = None if index is None else self.model.motions[index]
        if motion is not None and self._short_mm:  # the last choice, a drive shortened: it went so far
            motion = motion * self._short_mm / math.hypot(motion[0], motion[1])
        self.localizer.moved(motion, blocked)
        self._short_mm, self.last_outcome = None, str(outcome)
        if blocked and self._homing:
            self._homed = self.home_moves  # the way to the goal picture's spot is not free from here
        if (blocked and self.learn and index is not None and self._selectable[index]
                and self._estimate.state >= 0 and self._estimate.confidence >= self.learn_confidence):
            self.planner_model.block(self._estimate.state, index, self.block_around, self._estimate.pose, distance_mm)
        self.planner_model.acted()
        if (goals := self.goal_cells.acted()) is not None:
            self._goals = self.planner_model.aim_at(goals)

    def forget_position(self) -> None:
        self.localizer.forget()
        self._estimate = self._reported = None

    # ------------------------------------------------------------------ internals
    def _squared(self, index: int) -> float | None:
        """``squared_turn`` of action ``index`` from the believed heading when the belief is sure (None: its own)."""
        if self._estimate is None or self._estimate.confidence < self.learn_confidence:
            return None
        return squared_turn(self.model.motions[index], self._estimate.pose[2], self.square_turns)

    def _goal_ahead(self) -> bool:
        """Arrived by the belief and the picture, but the goal picture looks like today's magnified by
        ``home_zoom`` or more (``visual_homing``): it was taken ahead, so the robot moves on, up to ``home_moves``
        times per goal place (estimated from other pictures, it may lie a step from the goal picture's)."""
        if (not self.home_zoom or self._forward is None or self._homed >= self.home_moves
                or self.pictures.goal_raw is None or not self._arrived()):
            return False
        return goal_ahead(self.pictures.zoom_to_goal(), self.home_zoom)

    def _refute_arrival(self, image: np.ndarray) -> bool:
        """About to stop, the keypoints place the picture far from the goal place (``GoalKeypoints.refuting_place``):
        a look-alike's; the robot goes on, half the particles drawn afresh around that place."""
        if self.pictures.goal_weighted is None or not self.at_goal:
            return False
        place = self.goal_keypoints.refuting_place(image, self.goal_pose)
        if place is None:
            return False
        self.filter.replace(0.5, lambda n: self.filter.draw_from(place[None], np.ones(1), n, *self.place_sigma))
        return True

    def _goal_elsewhere(self, image: np.ndarray) -> bool:
        """About to stop, the keypoints today's picture shares with the goal picture say that was
        taken a step ahead, behind or aside (``GoalKeypoints.goal_elsewhere``): the goal place moves there."""
        if not self.goal_keypoints.may_home or not self.at_goal:
            return False
        place = self.goal_keypoints.goal_elsewhere(image, np.asarray(self._estimate.pose), self.goal_pose)
        if place is None:
            return False
        self._hypotheses[self._hypothesis] = place
        self._aim(place)
        return True

    def _look_elsewhere(self, image: np.ndarray) -> bool:
        """About to stop with a picture that shares few keypoints with the goal picture, the spot across
        the goal place is seen first (``GoalCells``): the plan aims there, and back if it shares fewer."""
        if not self.goal_cells.patience or self.goal_cells.done or not self.at_goal:
            return False
        aim = self.goal_cells.at_goal(self._estimate.pose, self.goal_keypoints.shared_with_goal(image))
        if aim is not None:
            self._goals = self.planner_model.aim_at(aim)
        return aim is not None

    def _belief_q_row(self) -> np.ndarray:
        """The action values of the believed pose or, with ``qmdp``, the
        particles' action values weighed by the particles."""
        self._require_goal()
        if self.qmdp:
            return self.planner_model.belief_q(self.filter.poses, self.filter.weights)
        if self._estimate.state < 0:
            return np.full(len(self.model.actions), -np.inf)
        return self.planner_model.q(np.array([self._estimate.state]))[0]

    def _require_goal(self) -> None:
        if self._goals is None:
            raise LearningError("set a goal (picture or pose) before navigating")
