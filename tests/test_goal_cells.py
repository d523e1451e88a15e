"""Looking from across the goal place before stopping (``GoalCells``): a stop whose
picture shares few keypoints with the goal picture is not taken until the spot a step
across the goal place has been seen, and then the better of the two is."""

from __future__ import annotations

import math

import numpy as np
import pytest

from brain.learning.goal_cells import GoalCells, robot_steps
from brain.learning.goal_keypoints import GoalKeypoints
from brain.learning.pose_navigator import PoseNavigator
from tests.test_compass import _arena_grid
from tests.test_keypoint_homing import GOAL, _picture
from tests.test_local_features import _model_of_files


@pytest.fixture(scope="module")
def grid_model(tmp_path_factory):
    return _model_of_files(tmp_path_factory.mktemp("grid"), _arena_grid())

# The goal place between two spots 500 mm apart, two lattice states at each (two headings).
GOALS = np.array([10, 11, 20, 21])
WHERE = np.array([[0.0, 0.0, 1.5], [0.0, 0.0, 1.7], [500.0, 0.0, 1.5], [500.0, 0.0, 1.7]])
PLACE = np.array([250.0, 0.0, math.pi / 2])
NORTH = math.pi / 2
WEST, EAST = (0.0, 0.0, NORTH), (500.0, 0.0, NORTH)


def _cells(patience=8, reference=100, place=PLACE):
    cells = GoalCells(patience, step_mm=500.0, directions=4)
    cells.reference = reference
    cells.aim(GOALS, WHERE, place, 350.0)
    return cells


def test_a_stop_sharing_enough_keypoints_stops_at_once():
    cells = _cells()
    assert cells.at_goal(EAST, 50) is None  # half the best training match's 100
    assert not cells.looking


def test_a_stop_sharing_few_looks_from_across_the_goal_place_and_stops_at_the_better():
    cells = _cells()
    assert cells.at_goal(EAST, 20).tolist() == [10, 11]  # a step west, across the goal place
    assert cells.at_goal((480.0, 30.0, NORTH), 25).tolist() == [10, 11]  # still the east spot
    assert cells.at_goal((30.0, -20.0, NORTH), 90) is None  # the west spot shares more: stop there
    assert cells.done


def test_when_the_first_spot_was_the_better_the_robot_goes_back_there():
    cells = _cells()
    cells.at_goal(EAST, 40)
    assert cells.at_goal(WEST, 10).tolist() == [20, 21]
    assert cells.at_goal((520.0, 10.0, NORTH), 5) is None


def test_a_look_that_cannot_reach_its_spot_ends_after_its_patience():
    cells = _cells(patience=3)
    cells.at_goal(EAST, 20)
    assert [cells.acted() for _ in range(3)] == [None, None, None]
    assert cells.acted().tolist() == GOALS.tolist()  # every goal state again
    assert cells.at_goal(EAST, 10) is None and cells.acted() is None


def test_no_look_when_the_step_across_leaves_the_arrival_radius_or_without_patience():
    near_the_place = _cells(place=np.array([100.0, 0.0, NORTH]))
    assert near_the_place.at_goal(WEST, 1) is None  # a step east lands 400 mm from the place
    assert _cells(patience=0).at_goal(EAST, 1) is None


def test_a_new_goal_place_forgets_the_look():
    cells = _cells()
    cells.at_goal(EAST, 20)
    cells.aim(GOALS, WHERE, PLACE, 350.0)
    assert not cells.looking and not cells.done


def test_the_robots_steps_and_the_ways_it_can_face():
    thesis = np.array([[500.0, 0.0, 0.0], [0.0, 0.0, math.pi / 2], [0.0, 0.0, -math.pi / 2],
                       [-200.0, 0.0, 0.0]])
    assert robot_steps(thesis, 0) == (500.0, 4)
    assert robot_steps(thesis[[0, 3]], 0) == (500.0, 1)
    assert robot_steps(thesis, None) == (0.0, 4)


def test_the_goal_picture_shares_more_keypoints_at_the_goal_than_a_step_aside(grid_model):
    """What the look reads (rendered pictures of the default arena): at the goal, other
    camera noise, the pictures share several times what they share a step east."""
    checks = GoalKeypoints(PoseNavigator(grid_model, rng=np.random.default_rng(0)).pictures, 60.0, sharing=True)
    checks.set_goal(_picture(GOAL, seed=9))
    at_goal = checks.shared_with_goal(_picture((2510.0, 2490.0, 92.0)))
    aside = checks.shared_with_goal(_picture((GOAL[0] + 500.0, GOAL[1], 90.0)))
    assert at_goal >= 50 and at_goal > 2 * aside
    assert checks.shared_with_goal(_picture(GOAL)[:120]) == 0  # another size: nothing to compare


def test_the_navigator_looks_before_it_stops(grid_model):
    """Every stop looks here (a goal picture's best training match said to share a million
    keypoints): the first stop aims the plan at the goal states a step away; when the
    patience runs out, at all of them again, and the next stop is taken."""
    navigator = PoseNavigator(grid_model, rng=np.random.default_rng(0), goal_match=100.0, resetting=0.0,
                              picture_arrive_mm=600.0, goal_cells=3)  # the grid's spots 500 mm apart
    navigator.set_goal_picture(_picture(GOAL, seed=9))
    everywhere = navigator.goal_states
    assert navigator.goal_cells.reference >= 20  # what the goal picture shared with its best training picture
    navigator.goal_cells.reference = 10**6
    navigator.observe_true_pose(navigator.goal_pose)
    navigator.observe(_picture(GOAL))
    assert not navigator.at_goal
    spot, aimed = navigator.goal_cells.first, navigator.goal_states
    assert aimed and set(aimed) < set(everywhere)
    centres = navigator.planner_model.centres[aimed]
    assert np.hypot(centres[:, 0] - spot[0], centres[:, 1] - spot[1]).min() >= 300.0
    for turn in ("left", "right", "left", "right"):  # four actions that lead nowhere
        assert navigator.goal_states == aimed
        navigator.report(turn, "done")
    assert navigator.goal_states == everywhere
    navigator.observe_true_pose(navigator.goal_pose)
    navigator.observe(_picture(GOAL))
    assert navigator.at_goal
    assert math.isfinite(navigator.values.max())
