"""A goal picture placed by the keypoints it shares with the training pictures,
when a chair in front of it, people and another light mislead the compass and
PHOG (rendered pictures of the default arena, seeded)."""

from __future__ import annotations

import dataclasses
import math

import cv2
import numpy as np
import pytest

from brain.learning.local_features import LocalFeatures, PictureKeypoints
from brain.learning.place_recognition import AppearanceSettings
from brain.learning.pose_map import MapSettings
from brain.learning.pose_model import PoseModel
from brain.learning.pose_navigator import PoseNavigator
from sim.render import Renderer
from sim.world import load_world
from tests.test_compass import _arena_grid

SETTINGS = AppearanceSettings()
TRAINING = load_world("default")
ANOTHER_DAY = load_world("default-changed")


def _model_of_files(folder, poses, files=None) -> PoseModel:
    """Pictures of the default arena rendered at ``poses`` [mm, mm, deg], saved in
    ``folder`` and placed at their true poses; ``files``: name them so instead."""
    renderer = Renderer(TRAINING, 320, 240, seed=5)
    appearances, paths = [], []
    for i, pose in enumerate(poses):
        picture = renderer.render(pose)
        path = folder / f"{i:06d}.png"
        cv2.imwrite(str(path), picture)
        appearances.append(SETTINGS.describe(picture))
        paths.append(str(path))
    n = len(poses)
    truth = np.array([(x, y, math.radians(t)) for x, y, t in poses])
    motions = np.array([(500.0, 0.0, 0.0), (0.0, 0.0, math.pi / 2), (0.0, 0.0, -math.pi / 2)])
    return PoseModel(SETTINGS, MapSettings(), truth, np.stack(appearances), files or paths, np.arange(n),
                     np.zeros(n, dtype=np.int64), np.zeros(n, dtype=bool), ["move", "left", "right"], motions,
                     match_scales=(0.1, 0.7))


@pytest.fixture(scope="module")
def grid_model(tmp_path_factory):
    return _model_of_files(tmp_path_factory.mktemp("grid"), _arena_grid())


def _goal(name):
    place = ANOTHER_DAY.places[name]
    pose = (place.x_mm, place.y_mm, place.theta_deg)
    return pose, Renderer(ANOTHER_DAY, 320, 240, seed=9).render(pose)


def _error_mm(goal_place, pose) -> float:
    return math.hypot(goal_place[0] - pose[0], goal_place[1] - pose[1])


def test_one_homography_explains_many_keypoints_of_a_turned_view_and_few_of_a_view_elsewhere():
    features = LocalFeatures()
    renderer = Renderer(TRAINING, 320, 240, seed=5)
    here = features.describe(renderer.render((3500.0, 3000.0, 0.0)))
    turned_view = features.describe(renderer.render((3500.0, 3000.0, 12.0)))
    turned = features.inliers(here, turned_view)
    assert features.inliers(here, turned_view) == turned  # the homography's sampling is seeded
    elsewhere = features.inliers(here, features.describe(renderer.render((1000.0, 1000.0, 180.0))))
    assert turned >= 60
    assert elsewhere < 20  # PictureMatcher.least_inliers
    assert features.inliers(here, features.describe(np.zeros((240, 320, 3), np.uint8))) == 0


def test_another_days_goal_picture_is_placed_by_its_keypoints(grid_model):
    """Scenario 3's goal on another day: a chair stands in front of it, a person
    beside it, and the light is dim and warm. The compass and PHOG place it
    nearly 2 m off; the keypoints it shares with the training picture taken
    there put it first."""
    goal, picture = _goal("scenario3-goal")
    summed = PoseNavigator(grid_model, rng=np.random.default_rng(0), verify_goal=False)
    summed.set_goal_picture(picture)
    verified = PoseNavigator(grid_model, rng=np.random.default_rng(0))
    verified.set_goal_picture(picture)
    assert _error_mm(summed.goal_pose, goal) > 1000.0
    assert _error_mm(verified.goal_pose, goal) <= 250.0
    assert abs(math.degrees(verified.goal_pose[2]) - goal[2]) <= 10.0


def test_where_the_summed_places_agree_the_keypoints_change_nothing(grid_model):
    goal, picture = _goal("scenario1-goal")
    places = []
    for verify in (False, True):
        navigator = PoseNavigator(grid_model, rng=np.random.default_rng(0), verify_goal=verify, home_goal=False)
        navigator.set_goal_picture(picture)
        places.append(navigator._hypotheses)
    assert _error_mm(places[0][0], goal) <= 100.0
    assert len(places[0]) == len(places[1])
    assert all(np.allclose(a, b) for a, b in zip(*places))


def test_training_pictures_that_cannot_be_read_leave_the_goal_to_the_summed_matches(grid_model, tmp_path, caplog):
    """A model whose dataset folder is gone (moved, another machine) still places goals, as before,
    and says so once, naming a picture it could not read."""
    missing = [str(tmp_path / "gone" / f"{i}.png") for i in range(len(grid_model.pictures))]
    model = dataclasses.replace(grid_model, pictures=missing)
    goal, picture = _goal("scenario3-goal")
    navigator = PoseNavigator(model, rng=np.random.default_rng(0))
    with caplog.at_level("WARNING", logger="brain.learning.local_features"):
        assert navigator.pictures.verified_place(navigator.describe(picture), picture, navigator.place_sigma) is None
    assert len(caplog.records) == 1 and str(tmp_path / "gone") in caplog.records[0].getMessage()
    unverified = PoseNavigator(grid_model, rng=np.random.default_rng(0), verify_goal=False)
    navigator.set_goal_picture(picture)
    unverified.set_goal_picture(picture)
    assert np.allclose(navigator.goal_pose, unverified.goal_pose)


def test_a_pictures_keypoints_are_read_once_per_file(tmp_path):
    path = tmp_path / "a.png"
    cv2.imwrite(str(path), Renderer(TRAINING, 320, 240, seed=5).render((2000.0, 500.0, 90.0)))
    features = LocalFeatures()
    first = PictureKeypoints([str(path)], features)(0)
    second = PictureKeypoints([str(path)], features)(0)
    assert first is second and len(first) > 100
    path.write_bytes(b"not a picture")
    assert PictureKeypoints([str(path)], features)(0) is None


@pytest.mark.parametrize("verify_stop_mm, stops", [(750.0, False), (0.0, True)])
def test_a_stop_at_a_look_alike_is_refuted_by_the_keypoints(grid_model, verify_stop_mm, stops):
    """The belief stands at the goal place and the picture passes the goal check
    (made loose here, as a look-alike passes it), but the robot stands 1.5 m
    away: its keypoints place it there, so it does not stop, and half its
    particles are drawn there afresh."""
    goal, elsewhere = (3500.0, 3000.0, 0.0), (2000.0, 3000.0, 0.0)
    navigator = PoseNavigator(grid_model, rng=np.random.default_rng(0), goal_match=100.0, resetting=0.0,
                              verify_stop_mm=verify_stop_mm)
    navigator.set_goal_picture(Renderer(TRAINING, 320, 240, seed=9).render(goal))
    navigator.observe_true_pose(navigator.goal_pose)
    navigator.observe(Renderer(TRAINING, 320, 240, seed=11).render(elsewhere))
    assert navigator.at_goal is stops
    moved = np.hypot(navigator.filter.poses[:, 0] - elsewhere[0], navigator.filter.poses[:, 1] - elsewhere[1]) < 500
    assert (moved.mean() == 0.0) if stops else (0.3 <= moved.mean() <= 0.5)


def test_a_stop_where_the_keypoints_agree_stands(grid_model):
    goal = (3500.0, 3000.0, 0.0)
    navigator = PoseNavigator(grid_model, rng=np.random.default_rng(0))
    navigator.set_goal_picture(Renderer(TRAINING, 320, 240, seed=9).render(goal))
    navigator.observe_true_pose(navigator.goal_pose)
    navigator.observe(Renderer(TRAINING, 320, 240, seed=11).render((3480.0, 3020.0, 4.0)))
    assert navigator.at_goal


def _counting_verifications(navigator) -> list:
    calls, verify = [], navigator.pictures.verified_place
    navigator.pictures.verified_place = lambda *args, **kw: calls.append(1) or verify(*args, **kw)
    return calls


@pytest.mark.parametrize("keypoint_compass", [0.35, 0.0])
def test_a_picture_the_compass_misplaces_is_localized_by_its_keypoints(grid_model, keypoint_compass):
    """Another day's picture at scenario 3's goal, the robot's first: the compass
    agrees poorly with every training strip (above 0.35) and its matches lie
    nearly 2 m off; the verified place joins them and holds half the weight."""
    goal, picture = _goal("scenario3-goal")
    navigator = PoseNavigator(grid_model, rng=np.random.default_rng(0), keypoint_compass=keypoint_compass)
    calls = _counting_verifications(navigator)
    estimate = navigator.observe(picture)
    assert navigator.pictures.last_compass > 0.35
    if keypoint_compass:
        assert _error_mm(estimate.pose, goal) <= 250.0
        assert _error_mm(navigator.pictures.last_verified_place(picture), goal) <= 250.0
        assert len(calls) == 1  # the stop check would ask again: it is not computed twice
    else:
        assert _error_mm(estimate.pose, goal) > 1000.0
        assert not calls


def test_a_picture_the_compass_is_sure_of_is_not_verified(grid_model):
    goal, picture = _goal("scenario1-goal")
    navigator = PoseNavigator(grid_model, rng=np.random.default_rng(0), keypoint_compass=0.35)
    calls = _counting_verifications(navigator)
    estimate = navigator.observe(picture)
    assert navigator.pictures.last_compass < 0.35
    assert not calls
    assert _error_mm(estimate.pose, goal) <= 100.0


def test_a_verified_place_among_the_matches_keeps_the_filters_size(grid_model):
    """The verified place weighs more than any compass match; drawing afresh from the matches stays a share."""
    _, picture = _goal("scenario3-goal")
    navigator = PoseNavigator(grid_model, rng=np.random.default_rng(0), keypoint_compass=0.35, resetting=0.5)
    for _ in range(3):
        navigator.observe(picture)
        navigator.report("left")
    assert len(navigator.filter.poses) == navigator.filter.count


@pytest.mark.parametrize("keypoint_arrive_mm, arrives", [(350.0, True), (0.0, False)])
def test_at_the_goal_with_the_view_half_hidden_the_keypoints_say_arrived(grid_model, keypoint_arrive_mm, arrives):
    """Someone close in front of the camera hides 40% of another day's view at
    scenario 3's goal: the compass no longer matches the goal picture (about 1.0
    against 0.5), but the keypoints of what stays in view place it at the goal."""
    goal, picture = _goal("scenario3-goal")
    today = Renderer(ANOTHER_DAY, 320, 240, seed=11).render(goal).copy()
    today[:, :128] = (60, 70, 90)
    navigator = PoseNavigator(grid_model, rng=np.random.default_rng(0), keypoint_compass=0.35,
                              keypoint_arrive_mm=keypoint_arrive_mm)
    navigator.set_goal_picture(picture)
    navigator.observe_true_pose(navigator.goal_pose)
    navigator.observe(today)
    assert navigator.pictures.compass_to_goal(zoomed=True) > 0.5
    assert navigator.at_goal is arrives
