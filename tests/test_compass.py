"""The visual compass: the turn between two pictures taken at one spot, from
rendered pictures of the default arena (seeded, so every run sees the same)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from brain.learning.place_recognition import AppearanceSettings, compass, matching_part
from brain.learning.pose_map import MapInput, MapSettings, candidate_matches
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


def test_settings_saved_before_the_compass_load_without_a_strip():
    saved = AppearanceSettings().to_dict()
    for key in ("strip_width", "strip_height", "strip_max_shift", "hfov_deg"):
        saved.pop(key)
    old = AppearanceSettings.from_dict(saved)
    assert old.strip_length == 0 and old.descriptor_length == old.matching_length
    distance, turn = compass(np.zeros(old.descriptor_length), np.zeros((3, old.descriptor_length)), old)
    assert distance.tolist() == [0.0, 0.0, 0.0] and turn.tolist() == [0.0, 0.0, 0.0]
