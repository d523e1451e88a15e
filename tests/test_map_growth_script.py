"""scripts/map_growth.py: the pose map of a dataset's prefixes against the truth."""

import numpy as np

from brain.learning.pose_map import MapSettings
from tests.scripts import loaded_script
from tests.synthetic_rooms import Appearance, wander
from tests.test_pose_map import _map_input


def test_each_prefix_is_mapped_and_its_matches_judged_against_the_truth():
    walk = wander(800, seed=7)
    data, truth = _map_input([walk], Appearance(seed=1))
    # a "truth" whose last 300 pictures stood 3 m elsewhere: the pictures still match
    # the earlier ones, so by it those matches are false and the map is off
    moved = truth.copy()
    moved[500:, 0] += 3000.0
    with loaded_script("map_growth") as script:
        rows = [script.prefix_row(data, truth, n, MapSettings()) for n in (300, 800)]
        wrong = [script.prefix_row(data, moved, n, MapSettings()) for n in (300, 800)]
    assert [r["pictures"] for r in rows] == [300, 800]
    assert all(r["placed"] == r["pictures"] for r in rows)
    assert rows[0]["candidate_matches"] < rows[1]["candidate_matches"]
    assert rows[0]["within_step"] == 1.0 and rows[1]["false_candidates"] == 0
    assert wrong[0] == rows[0]  # the first 300 pictures' truth is unchanged
    assert wrong[1]["false_candidates"] > 0 and wrong[1]["false_loop_closures"] > 0
    assert wrong[1]["ate_mm"] > 2 * rows[1]["ate_mm"]


def test_the_first_broken_prefix_and_the_default_sizes():
    with loaded_script("map_growth") as script:
        assert script.default_sizes(21235, 3) == [7078, 14157, 21235]
        rows = [{"pictures": 3000, "within_step": 0.9}, {"pictures": 6000, "within_step": 0.4},
                {"pictures": 9000, "within_step": 0.8}]
        assert script.first_broken(rows) == 6000
        assert script.false_matches(np.array([0, 0]), np.array([1, 2]),
                                    np.array([[0.0, 0.0, 0.0], [900.0, 0.0, 0.5], [0.0, 0.0, 1.0]])).tolist() \
            == [False, True]
