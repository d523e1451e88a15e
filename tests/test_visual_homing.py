"""The goal picture's zoom tells a robot a step short of its goal to move on."""

from __future__ import annotations

import math

import numpy as np
import pytest

from brain.learning.place_recognition import AppearanceSettings
from brain.learning.pose_navigator import PoseNavigator
from brain.learning.visual_homing import zoom_to_goal
from sim.render import Renderer
from sim.world import load_world
from tests.test_compass import _arena_grid, _grid_model

SETTINGS = AppearanceSettings()
WORLD = load_world("default")


@pytest.fixture(scope="module")
def renderer():
    return Renderer(WORLD, 320, 240, seed=5)


@pytest.fixture(scope="module")
def grid_model(renderer):
    return _grid_model(renderer, _arena_grid())


def _along(pose, forward_mm):
    x, y, theta = pose
    return (x + forward_mm * math.cos(math.radians(theta)), y + forward_mm * math.sin(math.radians(theta)), theta)


@pytest.mark.parametrize("goal", ["scenario1-goal", "scenario2-goal", "scenario3-goal"])
def test_a_goal_picture_taken_a_step_ahead_looks_like_todays_magnified(renderer, goal):
    place = WORLD.places[goal]
    goal_pose = (place.x_mm, place.y_mm, place.theta_deg)
    goal_view = SETTINGS.describe(Renderer(WORLD, 320, 240, seed=9).render(goal_pose))
    short = zoom_to_goal(SETTINGS.describe(renderer.render(_along(goal_pose, -500.0))), goal_view, SETTINGS)
    past = zoom_to_goal(SETTINGS.describe(renderer.render(_along(goal_pose, 500.0))), goal_view, SETTINGS)
    there = zoom_to_goal(SETTINGS.describe(renderer.render(goal_pose)), goal_view, SETTINGS)
    assert short.factor >= 1.1 and short.distance <= 0.7 * short.unzoomed
    assert past.factor <= 0.9
    assert there.factor == 1.0


@pytest.mark.parametrize("home_zoom", [1.1, 0.0])
def test_a_robot_a_step_short_of_the_goal_picture_moves_on_and_then_stops(grid_model, home_zoom):
    """The goal place as estimated lies 250 mm short of where the goal picture was
    taken, and the robot stands a step short: by the belief and the compass it
    has arrived; the zoom sends it one move on, where it stops. Without the
    zoom it stops a step short."""
    goal = (1500.0, 2500.0, 180.0)
    short = _along(goal, -500.0)
    navigator = PoseNavigator(grid_model, rng=np.random.default_rng(0), home_zoom=home_zoom, picture_arrive_mm=350.0)
    navigator.set_goal_picture(Renderer(WORLD, 320, 240, seed=9).render(goal))
    navigator._aim((*_along(goal, -250.0)[:2], math.pi))
    here = Renderer(WORLD, 320, 240, seed=11)
    for _ in range(3):
        navigator.observe(here.render(short), (0.0, 0.0, 0.0))
    if not home_zoom:
        assert navigator.at_goal
        return
    assert not navigator.at_goal
    assert navigator.next_action().name == "move"
    navigator.report("move", "done")
    navigator.observe(here.render(goal), (500.0, 0.0, 0.0))
    assert navigator.at_goal


def test_a_strict_goal_matches_a_view_a_step_short_by_the_magnified_strip(grid_model):
    """A goal picture held strict (its best compass match farther than
    ``strict_goal``; here any) is confirmed by the strip alone, not by PHOG: a view
    a step short of its spot is too far from it at every shift, but not once
    magnified."""
    matched = {strict_goal: _matches_goal(grid_model, (2000.0, 2500.0, 180.0), strict_goal, goal_match=0.0)
               for strict_goal in (9.0, 0.0)}
    assert matched == {9.0: False, 0.0: True}


def test_a_strict_goal_is_not_matched_as_searched(grid_model):
    """A view 2 m off that a loose check as searched (6 same-spot scales) takes
    for the goal: held as usual it matches, held strict it does not."""
    matched = {strict_goal: _matches_goal(grid_model, (3500.0, 2500.0, 180.0), strict_goal, goal_match=6.0)
               for strict_goal in (9.0, 0.0)}
    assert matched == {9.0: True, 0.0: False}


def _matches_goal(model, view, strict_goal, goal_match) -> bool:
    goal = (1500.0, 2500.0, 180.0)
    navigator = PoseNavigator(model, rng=np.random.default_rng(0), goal_match=goal_match, strict_goal=strict_goal)
    navigator.set_goal_picture(Renderer(WORLD, 320, 240, seed=9).render(goal))
    navigator.observe(Renderer(WORLD, 320, 240, seed=11).render(view), (0.0, 0.0, 0.0))
    return navigator._picture_matches_goal()
