"""The visual compass: the turn between two pictures taken at one spot, from
rendered pictures of the default arena (seeded, so every run sees the same)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from brain.learning.errors import LearningError
from brain.learning.place_recognition import AppearanceSettings, CompassTable, compass, matching_part
from brain.learning.pose_graph import wrap
from brain.learning.pose_map import MapInput, MapSettings, candidate_matches
from brain.learning.pose_model import PoseModel
from brain.learning.pose_navigator import PoseNavigator
from sim.render import Renderer
from sim.world import load_world

SETTINGS = AppearanceSettings()


@pytest.fixture(scope="module")
def renderer():
    return Renderer(load_world("default"), 320, 240, seed=5)


def test_the_compass_measures_the_turn_between_two_pictures_of_one_spot(renderer):
    query = SETTINGS.describe(renderer.render((1500.0, 1500.0, 0.0)))
    turns_deg = [-12.0, -5.0, 0.0, 5.0, 10.0]
    references = np.stack([SETTINGS.describe(renderer.render((1500.0, 1500.0, t))) for t in turns_deg])
    distance, turn = compass(query, references, SETTINGS)
    # The query camera is turned by minus each reference's heading from it.
    assert np.abs(np.degrees(turn) + np.array(turns_deg)).max() <= 2.5
    assert distance[2] == pytest.approx(0.0, abs=1e-3)
    assert distance[0] > distance[1] > distance[2]


def test_the_compass_tells_a_turned_view_of_one_spot_from_another_place(renderer):
    query = SETTINGS.describe(renderer.render((1500.0, 1500.0, 0.0)))
    turned = SETTINGS.describe(renderer.render((1500.0, 1500.0, 4.0)))
    elsewhere = SETTINGS.describe(renderer.render((3000.0, 3000.0, 180.0)))
    distance, _ = compass(query, np.stack([turned, elsewhere]), SETTINGS)
    assert distance[0] < 0.3 and distance[1] > 0.6


def test_a_turned_view_of_one_spot_becomes_a_map_match_with_its_turn(renderer):
    """Two pictures 2 deg apart at one spot are too far apart for the searched
    descriptor alone, but the compass makes them a match, and the match carries
    the turn into the map's constraint."""
    poses = [(1500.0, 1500.0, 0.0), (2500.0, 1000.0, 90.0), (1000.0, 3000.0, 270.0), (3000.0, 3000.0, 180.0),
             (3500.0, 1500.0, 90.0), (1500.0, 1500.0, 2.0)]
    appearances = np.stack([SETTINGS.describe(renderer.render(p)) for p in poses])
    searched = matching_part(appearances, SETTINGS)
    assert np.linalg.norm(searched[0] - searched[5]) > MapSettings().match_distance
    n = len(poses)
    data = MapInput(appearances, np.zeros((n, 3)), np.arange(n), np.zeros(n, dtype=np.int64),
                    np.zeros(n, dtype=bool), SETTINGS)
    i, j, _ = candidate_matches(data, MapSettings(exclude_steps=0))
    assert (0, 5) in set(zip(i.tolist(), j.tolist()))
    assert math.degrees(data.turns(np.array([5]), np.array([0]))[0]) == pytest.approx(2.0, abs=1.5)


def test_one_picture_against_a_table_of_references_agrees_with_the_pairwise_compass(renderer):
    """The navigator's layout (one query slid over a table of references) gives the
    map's pairwise distances and turns, for every reference or those asked for."""
    poses = [(1500.0, 1500.0, t) for t in (-14.0, -6.0, 3.0, 9.0)] + [(2500.0, 1000.0, 90.0), (1000.0, 3000.0, 270.0)]
    references = np.stack([SETTINGS.describe(renderer.render(p)) for p in poses])
    query = SETTINGS.describe(renderer.render((1600.0, 1500.0, 0.0)))
    pairs_distance, pairs_turn = compass(np.repeat(query[None], len(poses), axis=0), references, SETTINGS)
    table = CompassTable(references, SETTINGS)
    distance, turn = table.compare(query)
    assert np.abs(distance - pairs_distance).max() < 1e-4 and np.array_equal(turn, pairs_turn)
    some_distance, some_turn = table.compare(query, np.array([4, 1]))
    # float32 sums over a subset may round in another order (BLAS blocks by shape)
    assert np.abs(some_distance - distance[[4, 1]]).max() < 1e-5 and np.array_equal(some_turn, turn[[4, 1]])
    assert np.array_equal(compass(query, references, SETTINGS)[1], turn)


def test_settings_saved_before_the_compass_load_without_a_strip():
    saved = AppearanceSettings().to_dict()
    for key in ("strip_width", "strip_height", "strip_max_shift", "hfov_deg"):
        saved.pop(key)
    old = AppearanceSettings.from_dict(saved)
    assert old.strip_length == 0 and old.descriptor_length == old.matching_length
    distance, turn = compass(np.zeros(old.descriptor_length), np.zeros((3, old.descriptor_length)), old)
    assert distance.tolist() == [0.0, 0.0, 0.0] and turn.tolist() == [0.0, 0.0, 0.0]


def _grid_model(renderer, poses) -> PoseModel:
    """A pose model of pictures rendered at ``poses`` [mm, mm, deg], placed at their true poses."""
    appearances = np.stack([SETTINGS.describe(renderer.render(p)) for p in poses])
    truth = np.array([(x, y, math.radians(t)) for x, y, t in poses])
    n = len(poses)
    motions = np.array([(500.0, 0.0, 0.0), (0.0, 0.0, math.pi / 2), (0.0, 0.0, -math.pi / 2)])
    return PoseModel(SETTINGS, MapSettings(), truth, appearances, [f"p{i}" for i in range(n)], np.arange(n),
                     np.zeros(n, dtype=np.int64), np.zeros(n, dtype=bool), ["move", "left", "right"], motions,
                     match_scales=(0.1, 0.7))


def _arena_grid(skip=()) -> list[tuple[float, float, float]]:
    return [(x, y, t) for x in range(500, 4000, 500) for y in range(500, 4000, 500) for t in (0.0, 90.0, 180.0, 270.0)
            if (x, y) not in ((2000, 2000), (3000, 1000)) and (x, y, t) not in skip and (x, y) not in skip]


def test_a_goal_picture_facing_where_no_training_picture_faced_finds_its_place_and_heading(renderer):
    """Training pictures on the arena's 500 mm grid facing the four walls, but at
    the goal's spot only 6 and 12 deg to its right (and none facing
    that way a step to either side): the first goal place is that spot, at the
    goal's heading, by the compass."""
    goal = (1500.0, 2500.0, 180.0)
    poses = _arena_grid(skip={goal[:2], (1500, 2000, 180.0), (1500, 3000, 180.0)})
    poses += [(goal[0], goal[1], goal[2] + d) for d in (-6.0, -12.0)] + [(goal[0], goal[1], 0.0)]
    model = _grid_model(renderer, poses)
    goal_picture = Renderer(load_world("default"), 320, 240, seed=9).render(goal)
    navigator = PoseNavigator(model, rng=np.random.default_rng(0))
    navigator.set_goal_picture(goal_picture)
    x, y, theta = navigator.goal_pose
    assert math.hypot(x - goal[0], y - goal[1]) <= 100.0
    assert abs(math.degrees(wrap(theta - math.pi))) <= 4.0


@pytest.mark.parametrize("close_compass, stops", [(0.35, True), (0.0, False)])
def test_a_view_like_the_goal_picture_stops_the_robot_though_the_goal_place_lies_off(renderer, close_compass, stops):
    """The goal place estimated from the training pictures lies 350 mm from where
    the goal picture was taken (as often, measured); standing at the goal, the
    robot's own picture matches the goal picture so well by the compass that the
    belief need only hold the goal within 500 mm; without that rule it never stops."""
    goal = (1500.0, 2500.0, 180.0)
    model = _grid_model(renderer, _arena_grid())
    goal_picture = Renderer(load_world("default"), 320, 240, seed=9).render(goal)
    navigator = PoseNavigator(model, rng=np.random.default_rng(0), close_compass=close_compass)
    navigator.set_goal_picture(goal_picture)
    navigator._aim((goal[0] + 350.0, goal[1], math.pi))  # the goal place as estimated, 350 mm behind the robot
    here = Renderer(load_world("default"), 320, 240, seed=11).render(goal)
    for _ in range(3):
        navigator.observe(here, (0.0, 0.0, 0.0))
    assert navigator.at_goal is stops


def test_a_picture_turned_from_every_training_picture_at_its_spot_is_placed_by_the_compass(renderer):
    """Training pictures face the four walls on the 500 mm grid; the robot stands
    on the grid turned 12 deg from them (headings drift by that much between a
    training run and a navigation run). One picture, one filter step: the
    compass search places it within 300 mm and 20 deg at 20 of 24 spots, the
    PHOG-and-thumbnail search at 1 (measured)."""
    model = _grid_model(renderer, _arena_grid())
    camera = Renderer(load_world("default"), 320, 240, seed=11)
    placed = {True: 0, False: 0}
    for k, spot in enumerate([(1000, 1000), (2500, 1500), (1500, 3000), (3500, 2500), (500, 2000), (3000, 3500)]):
        for facing in (0.0, 90.0, 180.0, 270.0):
            pose = (spot[0], spot[1], facing + (12.0 if k % 2 else -12.0))
            picture = camera.render(pose)
            for by_compass in placed:
                navigator = PoseNavigator(model, rng=np.random.default_rng(0), search_by_compass=by_compass)
                x, y, theta = navigator.observe(picture, (0.0, 0.0, 0.0)).pose
                turned_deg = abs(math.degrees(wrap(theta - math.radians(pose[2]))))
                placed[by_compass] += math.hypot(x - pose[0], y - pose[1]) < 300.0 and turned_deg < 20.0
    assert placed[True] >= 18 and placed[False] <= 4, placed


def test_beyond_its_budget_the_compass_compares_the_pictures_near_the_particles(renderer, monkeypatch):
    """With more training pictures than the compass may compare, the second
    picture is compared only with those around the particles and the global
    candidates: fewer comparisons, the same place."""
    model = _grid_model(renderer, _arena_grid())
    pose = (2500.0, 1500.0, 78.0)
    picture = Renderer(load_world("default"), 320, 240, seed=11).render(pose)
    navigator = PoseNavigator(model, rng=np.random.default_rng(0))
    navigator.pictures.compass_budget, navigator.pictures.global_candidates = 20, 8
    compared = []
    real_compare = CompassTable.compare

    def counting_compare(table, query, among=None, **kw):
        compared.append(len(table) if among is None else len(among))
        return real_compare(table, query, among, **kw)

    monkeypatch.setattr(CompassTable, "compare", counting_compare)
    for _ in range(2):
        x, y, theta = navigator.observe(picture, (0.0, 0.0, 0.0)).pose
        assert math.hypot(x - pose[0], y - pose[1]) < 300.0
        assert abs(math.degrees(wrap(theta - math.radians(pose[2])))) < 20.0
    searches = [n for n in compared if n > 1]  # the strip compass of the matches found
    assert searches[0] == len(model.poses) and searches[-1] < 0.6 * len(model.poses)


def test_a_goal_picture_in_another_light_is_placed_where_it_was_taken_when_rows_count(renderer):
    """A warm evening light brightens the lab's east wall against the floor: the
    whole strip's zero mean does not cancel that, and facing east the goal
    pictures match a view metres away; compared row by row as well, each is
    placed at its spot."""
    model = _grid_model(renderer, _arena_grid())
    warm = Renderer(load_world("default-warm"), 320, 240, seed=9)
    goals = [(500.0, 2000.0, 0.0), (1000.0, 1500.0, 0.0), (2500.0, 1500.0, 0.0), (3500.0, 2500.0, 0.0)]
    errors = {}
    for rows in (0.0, 0.5):
        navigator = PoseNavigator(model, rng=np.random.default_rng(0), compass_rows=rows)
        errors[rows] = []
        for goal in goals:
            navigator.set_goal_picture(warm.render(goal))
            errors[rows].append(math.hypot(navigator.goal_pose[0] - goal[0], navigator.goal_pose[1] - goal[1]))
    assert max(errors[0.5]) <= 250.0
    assert min(errors[0.0]) > 1000.0


def test_rows_leave_the_turn_between_two_pictures_of_one_spot_as_it_was(renderer):
    query = SETTINGS.describe(renderer.render((1500.0, 1500.0, 0.0)))
    turns_deg = [-12.0, -5.0, 0.0, 5.0, 10.0]
    references = np.stack([SETTINGS.describe(renderer.render((1500.0, 1500.0, t))) for t in turns_deg])
    whole = CompassTable(references, SETTINGS).compare(query)
    both = CompassTable(references, SETTINGS, row_weight=0.5).compare(query)
    assert np.array_equal(both[1], whole[1])
    assert both[0][2] == pytest.approx(0.0, abs=1e-3) and both[0][0] > both[0][1] > both[0][2]
    assert np.array_equal(compass(query, references, SETTINGS, row_weight=0.5)[0], both[0])
    with pytest.raises(LearningError):
        compass(np.stack([query, query]), references[:2], SETTINGS, row_weight=0.5)


@pytest.mark.parametrize("localize_rows", [False, True])
def test_localization_compares_rows_only_when_asked(renderer, localize_rows):
    """Each step's search keeps the whole strip unless ``localize_rows``: in the
    warm light facing east its best match then lies at the robot's spot."""
    model = _grid_model(renderer, _arena_grid())
    warm = Renderer(load_world("default-warm"), 320, 240, seed=9)
    navigator = PoseNavigator(model, rng=np.random.default_rng(0), localize_rows=localize_rows)
    errors = []
    for spot in [(500.0, 2000.0, 0.0), (1000.0, 1500.0, 0.0), (2500.0, 1500.0, 0.0), (3500.0, 2500.0, 0.0)]:
        poses, weights, _ = navigator.pictures.find(navigator.describe(warm.render(spot)))
        best = poses[int(np.argmax(weights))]
        errors.append(math.hypot(best[0] - spot[0], best[1] - spot[1]))
    assert (max(errors) <= 250.0) if localize_rows else (min(errors) > 1000.0)
