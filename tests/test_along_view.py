"""A picture's position along its view from how its keypoints grow against
training pictures facing its way (the fit, and rendered pictures of the default
arena, seeded)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from brain.learning.along_view import along_likelihood, along_view
from brain.learning.pose_navigator import PoseNavigator
from sim.render import Renderer
from tests.test_compass import _arena_grid
from tests.test_keypoint_homing import ARENA
from tests.test_local_features import _model_of_files


def test_the_line_through_the_scales_gives_the_position_and_the_depth():
    positions = np.array([1000.0, 1500.0, 2000.0, 2500.0, 1200.0])
    depth, today = 3000.0, 1800.0
    scales = (positions - today) / depth
    scales[4] += 0.2  # one picture whose keypoints lied: dropped by the refit
    assert along_view(positions, scales, np.ones(5)) == pytest.approx((today, depth))


@pytest.mark.parametrize("positions, scales", [
    ([1000.0, 1500.0], [0.1, 0.2]),  # too few pictures
    ([1000.0, 1010.0, 1020.0], [0.10, 0.105, 0.11]),  # scales spread too little to tell
    ([1000.0, 1500.0, 2000.0], [0.2, 0.0, -0.2]),  # a negative depth: nothing sensible
])
def test_no_position_when_the_scales_cannot_tell(positions, scales):
    assert along_view(np.array(positions), np.array(scales), np.ones(len(positions))) is None


def test_the_likelihood_runs_along_the_view_only():
    particles = np.array([[1000.0, 0.0, 0.0], [1000.0, 900.0, 0.0], [1400.0, 0.0, 0.0]])
    weights = along_likelihood(particles, 0.0, 1000.0, 100.0)
    assert weights[0] == weights[1] == pytest.approx(1.1)  # aside of the view: all the same
    assert weights[2] == pytest.approx(0.1, abs=1e-3)


@pytest.fixture(scope="module")
def offset_grid_model(tmp_path_factory):
    """Training pictures on the 500 mm grid, and facing east also 250 mm off it along x."""
    poses = _arena_grid() + [(x + 250.0, y, 0.0) for x, y, t in _arena_grid() if t == 0.0 and x < 3500]
    return _model_of_files(tmp_path_factory.mktemp("offset-grid"), poses)


def test_a_verified_picture_is_placed_along_its_view(offset_grid_model):
    """Facing east 120 mm east of a grid spot, the nearest training pictures stand 120 mm
    behind and 130 mm ahead: the fit puts it within 60 mm along the view."""
    today = (1620.0, 2500.0, 0.0)
    picture = Renderer(ARENA, 320, 240, seed=11).render(today)
    navigator = PoseNavigator(offset_grid_model, rng=np.random.default_rng(0))
    pictures = navigator.pictures
    pictures.find(navigator.describe(picture))
    assert pictures.along_view_fix() is None  # not verified by find: nothing to fit
    assert pictures.last_verified_place(picture) is not None
    heading, position = pictures.along_view_fix()
    assert abs(math.degrees(heading)) < 10.0
    assert position == pytest.approx(today[0], abs=60.0)
