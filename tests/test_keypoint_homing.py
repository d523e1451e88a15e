"""Homing on the goal picture by the keypoints both pictures share: how they move
tells a step ahead, behind or aside from a turn (rendered pictures of the default
arena, seeded)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from brain.learning.goal_keypoints import GoalKeypoints
from brain.learning.local_features import LocalFeatures, ViewChange
from brain.learning.picture_matcher import Verification
from brain.learning.pose_navigator import PoseNavigator
from brain.learning.visual_homing import KeypointHoming
from sim.render import Renderer
from sim.world import load_world
from tests.test_compass import _arena_grid
from tests.test_local_features import _model_of_files

ARENA = load_world("default")
FOCAL_PX = 160.0 / math.tan(math.radians(30.0))  # 320 px wide, 60 deg across
GOAL = (2500.0, 2500.0, 90.0)  # facing the north wall, 1.5 m away


@pytest.fixture(scope="module")
def grid_model(tmp_path_factory):
    return _model_of_files(tmp_path_factory.mktemp("grid"), _arena_grid())


def _picture(pose, seed=11):
    return Renderer(ARENA, 320, 240, seed=seed).render(pose)


def _change(today_pose) -> ViewChange:
    features = LocalFeatures()
    goal = features.describe(_picture(GOAL, seed=9))
    return features.view_change(features.describe(_picture(today_pose)), goal, 320, 240)


def _turn_deg(change: ViewChange) -> float:
    return math.degrees(math.atan2(change.shift_px, FOCAL_PX))


def test_at_the_goal_the_shared_keypoints_hardly_move():
    change = _change((2510.0, 2490.0, 90.0))
    assert change.inliers >= 50
    assert abs(math.log(change.scale)) < 0.04 and abs(_turn_deg(change)) < 2.0
    assert KeypointHoming().offset(change, 0.0, FOCAL_PX) is None
    assert _change((2510.0, 2490.0, 90.0)) == change  # the RANSACs are seeded


def test_a_turn_shifts_them_by_the_turn_and_is_no_step():
    """Turned 10 deg to the right of the goal's heading, the goal camera is 10 deg to the
    left: the keypoints slide right by that much, which the turn explains."""
    change = _change((2500.0, 2500.0, 80.0))
    assert _turn_deg(change) == pytest.approx(10.0, abs=2.0)
    assert abs(math.log(change.scale)) < 0.05
    assert KeypointHoming().offset(change, math.radians(10.0), FOCAL_PX) is None


@pytest.mark.parametrize("today, ahead, left", [
    ((2500.0, 2000.0, 90.0), 1, 0),  # 500 mm short of the goal: it lies ahead
    ((2500.0, 3000.0, 90.0), -1, 0),  # 500 mm past it
    ((3000.0, 2500.0, 90.0), 0, 1),  # 500 mm east, facing north: the goal is to the left
    ((2000.0, 2500.0, 90.0), 0, -1),
])
def test_a_step_off_the_goal_is_told_by_its_direction(today, ahead, left):
    offset = KeypointHoming().offset(_change(today), 0.0, FOCAL_PX)
    assert offset is not None
    for got, sign in zip(offset, (ahead, left)):
        if sign:
            assert 250.0 <= sign * got <= 750.0
        else:
            assert abs(got) == 0.0


@pytest.mark.parametrize("change, turn_deg, expected", [
    (ViewChange(100, 1.05, 0.0), 0.0, None),  # within both tolerances
    (ViewChange(19, 1.5, 0.0), 0.0, None),  # too few shared keypoints to tell
    (ViewChange(100, 1.2, 0.0), 0.0, (3000.0 * math.log(1.2), 0.0)),
    (ViewChange(100, 0.5, 0.0), 0.0, (-750.0, 0.0)),  # at most ``most_mm`` per look
    (ViewChange(100, 1.0, FOCAL_PX * math.tan(math.radians(20.0))), 20.0, None),  # the turn explains the shift
    (ViewChange(100, 1.0, FOCAL_PX * math.tan(math.radians(-8.0))), 0.0, (0.0, 3000.0 * math.radians(-8.0))),
])
def test_the_offset_of_a_view_change(change, turn_deg, expected):
    offset = KeypointHoming().offset(change, math.radians(turn_deg), FOCAL_PX)
    if expected is None:
        assert offset is None
    else:
        assert offset == pytest.approx(expected, abs=1e-6)


def test_the_goal_place_moves_where_the_goal_picture_says(grid_model):
    """The robot believes it stands at the goal but stands 500 mm east of it: the goal
    place moves about 500 mm west of the believed pose, once per allowed home."""
    navigator = PoseNavigator(grid_model, rng=np.random.default_rng(0))
    checks = GoalKeypoints(navigator.pictures, 60.0, homes=1)
    checks.set_goal(_picture(GOAL, seed=9))
    here = np.array([GOAL[0], GOAL[1], math.radians(GOAL[2])])
    today = _picture((3000.0, 2500.0, 90.0))
    place = checks.goal_elsewhere(today, here, here)
    assert place is not None
    assert place[0] - here[0] == pytest.approx(-500.0, abs=250.0) and abs(place[1] - here[1]) < 150.0
    assert place[2] == here[2]
    assert checks.goal_elsewhere(today, here, here) is None  # no homes left for this goal
    checks.set_goal(_picture(GOAL, seed=9))
    assert checks.goal_elsewhere(_picture((2490.0, 2510.0, 90.0)), here, here) is None  # at the goal


@pytest.mark.parametrize("keypoint_home, stops", [(3, False), (0, True)])
def test_a_stop_a_step_aside_moves_on(grid_model, keypoint_home, stops):
    """The belief and a loose goal check say "arrived" a step east of the goal; the
    keypoints shared with the goal picture say the goal lies west: the robot does not stop."""
    navigator = PoseNavigator(grid_model, rng=np.random.default_rng(0), goal_match=100.0, resetting=0.0,
                              picture_arrive_mm=900.0, keypoint_home=keypoint_home)
    navigator.set_goal_picture(_picture(GOAL, seed=9))
    before = navigator.goal_pose.copy()
    navigator.observe_true_pose(navigator.goal_pose)
    navigator.observe(_picture((3000.0, 2500.0, 90.0)))
    assert navigator.at_goal is stops
    assert np.allclose(navigator.goal_pose, before) is stops


@pytest.mark.parametrize("today, turn_deg", [((2510.0, 2490.0, 90.0), 0.0), ((2500.0, 2500.0, 80.0), 10.0),
                                             ((2500.0, 2500.0, 100.0), -10.0), ((3000.0, 2500.0, 90.0), 0.0)])
def test_the_homography_tells_a_turn_from_a_step_aside(today, turn_deg):
    """The goal camera's heading less today's, by the homography of the two pictures: a
    turn slants the wall's picture, a step aside does not (500 mm east, the keypoints
    shift by 9 deg all the same)."""
    features = LocalFeatures()
    goal = features.describe(_picture(GOAL, seed=9))
    change = features.view_change(features.describe(_picture(today)), goal, 320, 240, FOCAL_PX)
    assert change.turn_rad is not None
    assert math.degrees(change.turn_rad) == pytest.approx(turn_deg, abs=4.0)
    if abs(today[0] - GOAL[0]) >= 400.0:
        assert _turn_deg(change) > 6.0
    assert features.view_change(features.describe(_picture(today)), goal, 320, 240).turn_rad is None  # not asked


@pytest.mark.parametrize("camera_turn, moves", [(True, False), (False, True)])
def test_a_robot_turned_at_the_goal_believing_it_straight_stays_by_the_homography(grid_model, camera_turn, moves):
    """At the goal but turned 10 deg right of it, the robot believes it faces the goal's way:
    the believed turn leaves the keypoints' 10 deg shift to a step aside, the homography's
    turn explains it."""
    navigator = PoseNavigator(grid_model, rng=np.random.default_rng(0))
    checks = GoalKeypoints(navigator.pictures, 60.0, homes=1, camera_turn=camera_turn)
    checks.set_goal(_picture(GOAL, seed=9))
    here = np.array([GOAL[0], GOAL[1], math.radians(GOAL[2])])
    place = checks.goal_elsewhere(_picture((2500.0, 2500.0, 80.0)), here, here)
    assert (place is not None) is moves


@pytest.mark.parametrize("goal", [(2250.0, 2750.0, 90.0), (1750.0, 1500.0, 0.0), (3250.0, 2000.0, 270.0),
                                  (2500.0, 2500.0, 90.0)])
def test_a_goal_between_the_training_pictures_is_triangulated_from_them(grid_model, goal):
    """Training pictures on a 500 mm grid, the goal picture taken between its lines (or on
    one): where its keypoints say it stands from each verified training picture, with the
    keypoints' depth solved from their known poses, puts it within 100 mm (the verified
    place, where the training pictures were taken, 250 mm off for the first)."""
    navigator = PoseNavigator(grid_model, rng=np.random.default_rng(0), home_goal=True)
    navigator.set_goal_picture(_picture(goal, seed=9))
    assert math.hypot(navigator.goal_pose[0] - goal[0], navigator.goal_pose[1] - goal[1]) < 100.0
    assert np.allclose(navigator.goal_pose, navigator.goal_keypoints.homed_place())
    if goal == (2250.0, 2750.0, 90.0):
        plain = PoseNavigator(grid_model, rng=np.random.default_rng(0), home_goal=False)
        plain.set_goal_picture(_picture(goal, seed=9))
        assert math.hypot(plain.goal_pose[0] - goal[0], plain.goal_pose[1] - goal[1]) > 200.0


def test_no_verification_no_triangulated_goal(grid_model):
    navigator = PoseNavigator(grid_model, rng=np.random.default_rng(0), home_goal=True)
    assert navigator.goal_keypoints.homed_place() is None  # no goal picture verified yet


@pytest.mark.parametrize("today", [(2750.0, 1750.0, 0.0), (1750.0, 1500.0, 0.0)])
@pytest.mark.parametrize("triangulate", [True, False])
def test_a_picture_between_the_training_pictures_is_placed_by_triangulation(grid_model, today, triangulate):
    """Today's picture taken between the grid's lines: its verified place is where the
    training pictures were taken, 150-250 mm off; triangulated (``PictureMatcher.triangulate``),
    within 100 mm. Localization and the stop checks then use that place."""
    navigator = PoseNavigator(grid_model, rng=np.random.default_rng(0), triangulate=triangulate)
    picture = _picture(today, seed=13)
    navigator.pictures.find(navigator.describe(picture), picture=picture)
    place = navigator.pictures.last_verified_place(picture)
    error_mm = math.hypot(place[0] - today[0], place[1] - today[1])
    assert (error_mm < 100.0) if triangulate else (error_mm > 140.0)
    assert navigator.pictures.placed_by_keypoints is place


@pytest.mark.parametrize("keypoint_stop", [True, False])
@pytest.mark.parametrize("behind_mm, stops", [(250.0, True), (450.0, False)])
def test_a_stop_beside_the_disc_is_judged_by_the_pictures_keypoints(grid_model, keypoint_stop, behind_mm, stops):
    """The robot stands behind the goal, facing its way, where its 500 mm steps cannot bring
    it into the arrival disc (150 mm here): with ``keypoint_stop``, its picture's keypoints
    placing it within ``keypoint_arrive_mm`` (300) of the goal place stop it there; 450 mm
    behind they do not."""
    navigator = PoseNavigator(grid_model, rng=np.random.default_rng(0), resetting=0.0, home_zoom=0.0,
                              picture_arrive_mm=150.0, keypoint_arrive_mm=300.0, keypoint_stop=keypoint_stop)
    navigator.set_goal_picture(_picture(GOAL, seed=9))
    today = (navigator.goal_pose[0], navigator.goal_pose[1] - behind_mm, navigator.goal_pose[2])
    navigator.observe_true_pose(today)
    navigator.observe(_picture((today[0], today[1], math.degrees(today[2])), seed=13))
    assert navigator.at_goal is (stops and keypoint_stop)


LONE_GOAL = (2500.0, 2500.0, 45.0)  # facing a corner: no grid picture (axes only) shares 20 keypoints with it


def test_a_goal_picture_no_training_picture_verifies_judges_a_stop_by_its_own_keypoints(grid_model):
    """The goal picture is placed at a look-alike (no training picture faced its way, so none
    verifies it); a loose goal check would stop there. Its own keypoints refuse that stop and pass
    a picture of the goal's spot; a verified goal is judged as before."""
    navigator = PoseNavigator(grid_model, rng=np.random.default_rng(0), goal_match=100.0, strict_goal=100.0,
                              resetting=0.0)  # any picture alike by PHOG and the strip passes
    navigator.set_goal_picture(_picture(LONE_GOAL, seed=9))
    assert navigator.pictures.verification is None and navigator.pictures.unverified
    placed = navigator.goal_pose.copy()
    assert math.hypot(placed[0] - LONE_GOAL[0], placed[1] - LONE_GOAL[1]) > 1000.0  # a look-alike's place
    checks = navigator.goal_keypoints
    look_alike = _picture((placed[0], placed[1], math.degrees(placed[2])))
    assert checks.unlike_lone_goal(look_alike)
    assert not checks.unlike_lone_goal(_picture((2480.0, 2520.0, 50.0)))  # the goal's spot, a little off
    navigator.observe_true_pose(placed)
    navigator.observe(look_alike)
    assert not navigator.at_goal
    checks.set_goal(_picture(LONE_GOAL, seed=9), alone=False)
    assert not checks.unlike_lone_goal(look_alike)  # verified: the training pictures judge, as before


def test_look_alikes_the_keypoints_cannot_tell_apart_come_next_after_the_verified_place(grid_model):
    """Training pictures that share nearly as many keypoints with the goal picture as the best,
    taken elsewhere, are the next goal places (the office's meeting room: 44 and 43 keypoints
    with pictures 2.5 m apart); a weaker or a nearby one is none."""
    navigator = PoseNavigator(grid_model, rng=np.random.default_rng(0))
    pictures, sigma = navigator.pictures, navigator.place_sigma
    poses = grid_model.poses
    best = int(np.argmin(np.hypot(poses[:, 0] - 2000.0, poses[:, 1] - 2000.0) + 1000.0 * np.abs(poses[:, 2])))
    apart_mm = np.hypot(poses[:, 0] - poses[best, 0], poses[:, 1] - poses[best, 1])
    far = [int(i) for i in np.flatnonzero(apart_mm > 1500.0)[:2]]
    appearance = grid_model.appearances[best]

    def look_alikes(candidates, inliers):
        pictures._verified_by = Verification(None, 320, 240, np.array(candidates), np.array(inliers), poses[best],
                                             pictures.turned(appearance, np.array(candidates)))
        return pictures._look_alikes(sigma)

    alikes = look_alikes([best, far[0], far[1]], [100, 85, 70])
    assert len(alikes) == 1 and np.allclose(alikes[0][:2], poses[far[0], :2])  # 70 of 100 is no look-alike
    assert look_alikes([best, best], [100, 95]) == []  # the same place
    navigator.set_goal_picture(_picture((3000.0, 1000.0, 90.0), seed=9))
    alikes = pictures._look_alikes(sigma)
    assert alikes and np.allclose(navigator._hypotheses[1], alikes[0])
